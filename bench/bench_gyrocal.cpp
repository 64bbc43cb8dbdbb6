// Throughput of gyrocal's stages: simulation, log parsing and writing, segmentation, fitting,
// compensation. Run with `make bench`; the README lists the numbers measured on the project's
// 2-core machine.
#include <array>
#include <benchmark/benchmark.h>
#include <cmath>
#include <filesystem>

#include "gyrocal/core/files.hpp"
#include "gyrocal/core/json.hpp"
#include "gyrocal/core/random.hpp"
#include "gyrocal/deploy/compensate.hpp"
#include "gyrocal/deploy/export.hpp"
#include "gyrocal/evaluate/compare.hpp"
#include "gyrocal/evaluate/metrics.hpp"
#include "gyrocal/evaluate/validate.hpp"
#include "gyrocal/models/asymmetric.hpp"
#include "gyrocal/models/handheld.hpp"
#include "gyrocal/models/linear.hpp"
#include "gyrocal/models/nn.hpp"
#include "gyrocal/models/polynomial.hpp"
#include "gyrocal/models/table.hpp"
#include "gyrocal/models/thermal_fit.hpp"
#include "gyrocal/noise/allan.hpp"
#include "gyrocal/paper/reproduce.hpp"
#include "gyrocal/segment/segment.hpp"
#include "gyrocal/sim/handheld.hpp"
#include "gyrocal/sim/sim.hpp"

namespace gyrocal {
namespace {

RatePlan plan_with_hold(double hold_s) {
  SeriesPlanOptions o;
  o.timing.hold_s = hold_s;
  return make_series_plan(o);
}

const RateLog& sample_log() {
  static const RateLog log = simulate(plan_with_hold(20), load_device("paper"));
  return log;
}

std::string temp_path(const std::string& name) {
  return (std::filesystem::temp_directory_path() / ("gyrocal-bench-" + name)).string();
}

void BM_Simulate(benchmark::State& state) {
  const RatePlan plan = plan_with_hold(20);
  const DeviceProfile device = load_device("paper");
  std::size_t rows = 0;
  for (auto _ : state) {
    const RateLog log = simulate(plan, device);
    rows = log.rows();
    benchmark::DoNotOptimize(log.columns.data());
  }
  state.SetItemsProcessed(static_cast<int64_t>(state.iterations() * rows));
  state.counters["samples"] = static_cast<double>(rows);
}
BENCHMARK(BM_Simulate)->Unit(benchmark::kMillisecond);

void BM_ParseLog(benchmark::State& state) {
  std::string text;
  append_csv_header(text, sample_log().names);
  append_csv_rows(text, sample_log(), 0, sample_log().rows());
  LogReadOptions o;
  o.threads = static_cast<unsigned>(state.range(0));
  for (auto _ : state) {
    const RateLog log = parse_log(text, "bench", o);
    benchmark::DoNotOptimize(log.columns.data());
  }
  state.SetBytesProcessed(static_cast<int64_t>(state.iterations() * text.size()));
  state.SetItemsProcessed(static_cast<int64_t>(state.iterations() * sample_log().rows()));
}
BENCHMARK(BM_ParseLog)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond);

void BM_WriteLog(benchmark::State& state) {
  const std::string path = temp_path("write.csv");
  for (auto _ : state) write_log(path, sample_log());
  state.SetBytesProcessed(static_cast<int64_t>(state.iterations() * std::filesystem::file_size(path)));
  state.SetItemsProcessed(static_cast<int64_t>(state.iterations() * sample_log().rows()));
  std::filesystem::remove(path);
}
BENCHMARK(BM_WriteLog)->Unit(benchmark::kMillisecond);

void BM_Segment(benchmark::State& state) {
  const RatePlan plan = plan_with_hold(20);
  RateLog log = sample_log();
  if (state.range(0) == 0) {  // without true-rate columns: plan timing matched to the signal
    for (const char* name : {"wx", "wy", "wz"}) {
      const int i = log.index(name);
      log.names.erase(log.names.begin() + i);
      log.columns.erase(log.columns.begin() + i);
    }
  }
  for (auto _ : state) benchmark::DoNotOptimize(segment(log, &plan).table.rows.size());
  state.SetItemsProcessed(static_cast<int64_t>(state.iterations() * log.rows()));
}
BENCHMARK(BM_Segment)->Arg(1)->Arg(0)->Unit(benchmark::kMillisecond);

void BM_FitLinear(benchmark::State& state) {
  const RatePlan plan = plan_with_hold(20);
  const PlateauTable means = segment(sample_log(), &plan).table;
  for (auto _ : state) benchmark::DoNotOptimize(fit_linear(means).K()(0, 0));
}
BENCHMARK(BM_FitLinear)->Unit(benchmark::kMicrosecond);

// Samples per second of a model's batch path over the sample log's raw columns.
void batch_throughput(benchmark::State& state, const Model& model) {
  const RateLog& log = sample_log();
  const std::size_t n = log.rows();
  std::vector<double> x(n), y(n), z(n);
  const double* in[3] = {log.raw_dps(0).data(), log.raw_dps(1).data(), log.raw_dps(2).data()};
  double* out[3] = {x.data(), y.data(), z.data()};
  for (auto _ : state) {
    model.rate_dps_batch(in, out, n);
    benchmark::ClobberMemory();
  }
  state.SetItemsProcessed(static_cast<int64_t>(state.iterations() * n));
}

void BM_CompensateBatch(benchmark::State& state) {
  const RatePlan plan = plan_with_hold(20);
  batch_throughput(state, fit_linear(segment(sample_log(), &plan).table));
}
BENCHMARK(BM_CompensateBatch)->Unit(benchmark::kMicrosecond);

// The same batch path on 10 million samples in three columns, as the Python module's
// Model.compensate is measured against (bench/compare_python.sh): the paper's linear model,
// standard-normal raw outputs. Arg: 0 the columns (rate_dps_batch), 1 rows (compensate_rows, all
// cores, the module's path).
void BM_Compensate10M(benchmark::State& state) {
  constexpr std::size_t n = 10'000'000;
  static const std::vector<double> rows = [] {
    Rng rng(1, Stream::user);
    std::vector<double> v(3 * n);
    for (double& x : v) x = rng.normal();
    return v;
  }();
  const RatePlan plan = plan_with_hold(20);
  const LinearModel model = fit_linear(segment(sample_log(), &plan).table);
  std::vector<double> out(3 * n);
  if (state.range(0) == 0) {
    std::array<std::vector<double>, 3> in, w;
    for (int i = 0; i < 3; ++i) {
      in[i].resize(n), w[i].resize(n);
      for (std::size_t r = 0; r < n; ++r) in[i][r] = rows[3 * r + i];
    }
    const double* ip[3] = {in[0].data(), in[1].data(), in[2].data()};
    double* op[3] = {w[0].data(), w[1].data(), w[2].data()};
    for (auto _ : state) {
      model.rate_dps_batch(ip, op, n);
      benchmark::ClobberMemory();
    }
  } else {
    SampleRows in;
    in.gyro_dps = rows.data();
    in.n = n;
    for (auto _ : state) {
      compensate_rows(model, in, out.data());
      benchmark::ClobberMemory();
    }
  }
  state.SetItemsProcessed(static_cast<int64_t>(state.iterations() * n));
}
BENCHMARK(BM_Compensate10M)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);

// The thermal part in front of a linear model, in memory: its offset at each sample's temperature
// removed in place (arg 1: through a 90 s lag), then the linear model's batch. Samples per second.
void BM_CompensateThermal(benchmark::State& state) {
  const RatePlan plan = plan_with_hold(20);
  const LinearModel base = fit_linear(segment(sample_log(), &plan).table);
  ThermalCorrection c;
  c.tref_c = 25, c.tmin_c = -10, c.tmax_c = 60, c.lag_s = state.range(0) == 1 ? 90 : 0;
  c.coefficients_dps.resize(3, 4);
  c.coefficients_dps << 0.4, 0.02, 1e-4, 2e-6, -0.2, -0.015, 5e-5, -1e-6, 0.1, 0.01, -2e-5, 3e-7;
  c.zero_dps = base.bias_dps();
  const RateLog& log = sample_log();
  const std::size_t n = log.rows();
  std::vector<double> temp(n);
  for (std::size_t r = 0; r < n; ++r) temp[r] = -10 + 70.0 * static_cast<double>(r) / static_cast<double>(n);
  std::array<std::vector<double>, 3> g = {log.raw_dps(0), log.raw_dps(1), log.raw_dps(2)};
  std::vector<double> x(n), y(n), z(n);
  double* gp[3] = {g[0].data(), g[1].data(), g[2].data()};
  const double* in[3] = {g[0].data(), g[1].data(), g[2].data()};
  double* out[3] = {x.data(), y.data(), z.data()};
  for (auto _ : state) {
    ThermalState st;
    remove_thermal_offset(c, log.t_s().data(), temp.data(), gp, n, st);
    base.rate_dps_batch(in, out, n);
    benchmark::ClobberMemory();
  }
  state.SetItemsProcessed(static_cast<int64_t>(state.iterations() * n));
}
BENCHMARK(BM_CompensateThermal)->Arg(0)->Arg(1)->Unit(benchmark::kMicrosecond);

// The thermal fit of a day's session at 100 Hz (86 400 one-second means, a cycle with a lag and
// noise), the lag searched for (hysteresis auto) and the degree chosen by held-out bands (arg 1).
void BM_FitThermalDay(benchmark::State& state) {
  ThermalSeries s;
  s.source = "day";
  Rng rng(1, Stream::sim_white);
  double lagged = -10;
  for (int k = 0; k < 86400; ++k) {
    const double phase = static_cast<double>(k) / 86400.0;
    const double temp = -10 + 70 * (phase < 0.5 ? 2 * phase : 2 - 2 * phase);
    lagged += (temp - lagged) * (1 - std::exp(-1.0 / 90));
    s.t_s.push_back(k);
    s.temp_c.push_back(temp);
    for (int i = 0; i < 3; ++i)
      s.raw_dps[static_cast<std::size_t>(i)].push_back(0.02 * (i + 1) * lagged + 0.0005 * rng.normal());
    s.samples.push_back(100);
    s.min_temp_c = std::min(s.min_temp_c, temp);
    s.max_temp_c = std::max(s.max_temp_c, temp);
  }
  s.total_samples = 8640000;
  ThermalFitOptions o;
  o.degree = state.range(0) == 1 ? -1 : 3;
  for (auto _ : state) benchmark::DoNotOptimize(fit_thermal(s, o, nullptr).model->correction().lag_s);
}
BENCHMARK(BM_FitThermalDay)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);

// The five model types fitted to the sample log's plateaus.
const std::vector<std::unique_ptr<Model>>& all_models() {
  static const std::vector<std::unique_ptr<Model>> models = [] {
    const RatePlan plan = plan_with_hold(20);
    const PlateauTable means = segment(sample_log(), &plan).table;
    std::vector<std::unique_ptr<Model>> v;
    v.push_back(std::make_unique<LinearModel>(fit_linear(means)));
    v.push_back(std::make_unique<AsymmetricLinearModel>(fit_linear_asym(means)));
    v.push_back(std::make_unique<PolynomialModel>(fit_poly(means)));
    v.push_back(std::make_unique<TableModel>(fit_table(means)));
    v.push_back(std::move(fit_nn(FitData{means, nullptr, {}}, NnSettings{}).model));
    return v;
  }();
  return models;
}

// One sample at a time, as firmware compensates: the runtime's kernels (the exported header's
// code, here on the host) in f64, f32 and q31, against the library's own rate_dps of the same
// model. Args: model (0 linear, 1 linear-asym, 2 poly, 3 table, 4 nn), form (0 f64, 1 f32, 2 q31;
// 3: the library).
void BM_CompensateSample(benchmark::State& state) {
  const Model& model = *all_models()[static_cast<std::size_t>(state.range(0))];
  const RateLog& log = sample_log();
  const std::size_t n = std::min<std::size_t>(log.rows(), 65536);
  const auto& x = log.raw_dps(0);
  const auto& y = log.raw_dps(1);
  const auto& z = log.raw_dps(2);
  state.SetLabel(model.type());
  if (state.range(1) == 3) {
    for (auto _ : state)
      for (std::size_t r = 0; r < n; ++r) benchmark::DoNotOptimize(model.rate_dps({x[r], y[r], z[r]}));
  } else {
    ExportOptions o;
    o.numeric = state.range(1) == 0 ? Numeric::f64 : state.range(1) == 1 ? Numeric::f32 : Numeric::q31;
    o.lsb_per_dps = 131;
    const auto form = make_compensator(model, o);
    if (o.numeric == Numeric::q31) {
      std::vector<std::int16_t> counts(3 * n);
      for (std::size_t r = 0; r < n; ++r)
        for (int i = 0; i < 3; ++i) counts[3 * r + i] = to_counts(log.raw_dps(i)[r], o.lsb_per_dps);
      std::int32_t out[3];
      for (auto _ : state)
        for (std::size_t r = 0; r < n; ++r) benchmark::DoNotOptimize(form->evaluate_q(&counts[3 * r], out));
    } else {
      double out[3];
      for (auto _ : state)
        for (std::size_t r = 0; r < n; ++r) {
          const double in[3] = {x[r], y[r], z[r]};
          benchmark::DoNotOptimize(form->evaluate(in, out));
        }
    }
  }
  state.SetItemsProcessed(static_cast<int64_t>(state.iterations() * n));
}
BENCHMARK(BM_CompensateSample)->ArgsProduct({{0, 1, 2, 3, 4}, {0, 1, 2, 3}})->Unit(benchmark::kMillisecond);

// Bytes and rows per second of a pass over the log file `in`; removes the files afterwards.
void file_counters(benchmark::State& state, const std::string& in, const std::string& out) {
  state.SetBytesProcessed(static_cast<int64_t>(state.iterations() * std::filesystem::file_size(in)));
  state.SetItemsProcessed(static_cast<int64_t>(state.iterations() * sample_log().rows()));
  std::filesystem::remove(in);
  std::filesystem::remove(out);
}

// The file path: stream a CSV log through the model into another CSV, against the same pass
// with no model (read, then write the same columns).
void BM_CompensateFile(benchmark::State& state) {
  const std::string in = temp_path("in.csv"), out = temp_path("out.csv");
  write_log(in, sample_log());
  const RatePlan plan = plan_with_hold(20);
  const LinearModel m = fit_linear(segment(sample_log(), &plan).table);
  for (auto _ : state) compensate_file(m, in, out);
  file_counters(state, in, out);
}
BENCHMARK(BM_CompensateFile)->Unit(benchmark::kMillisecond);

void BM_StreamReadWrite(benchmark::State& state) {
  const std::string in = temp_path("in2.csv"), out = temp_path("out2.csv");
  write_log(in, sample_log());
  for (auto _ : state) {
    LogReader reader(in);
    AtomicFile file(out);
    std::string text;
    append_csv_header(text, reader.names());
    RateLog block;
    while (reader.next(block)) {
      append_csv_rows(text, block, 0, block.rows());
      file.write(text);
      text.clear();
    }
    file.commit();
  }
  file_counters(state, in, out);
}
BENCHMARK(BM_StreamReadWrite)->Unit(benchmark::kMillisecond);

// The paper's network trained to convergence on the 69 plateau means (LM, early stopping).
void BM_FitNnMeans(benchmark::State& state) {
  const RatePlan plan = plan_with_hold(20);
  const PlateauTable means = segment(sample_log(), &plan).table;
  int epochs = 0;
  for (auto _ : state) {
    const NnFit fit = fit_nn(FitData{means, nullptr, {}}, NnSettings{});
    epochs = fit.model->training.epochs.back().epoch;
    benchmark::DoNotOptimize(fit.model->network().parameters().data());
  }
  state.counters["epochs"] = epochs;
}
BENCHMARK(BM_FitNnMeans)->Unit(benchmark::kMillisecond);

// Compensation through the 3-5-3 network, batch path.
void BM_NnPredict(benchmark::State& state) {
  const RatePlan plan = plan_with_hold(20);
  batch_throughput(state, *fit_nn(FitData{segment(sample_log(), &plan).table, nullptr, {}}, NnSettings{}).model);
}
BENCHMARK(BM_NnPredict)->Unit(benchmark::kMillisecond);

// The same on one core: batches of 32768 samples (smaller batches are not split over the cores),
// the columns of the sample log in memory.
void BM_NnPredictOneCore(benchmark::State& state) {
  const RatePlan plan = plan_with_hold(20);
  const auto model = std::move(fit_nn(FitData{segment(sample_log(), &plan).table, nullptr, {}}, NnSettings{}).model);
  const RateLog& log = sample_log();
  const std::size_t n = log.rows();
  std::vector<double> x(n), y(n), z(n);
  constexpr std::size_t kBatch = 32768;
  for (auto _ : state) {
    for (std::size_t first = 0; first < n; first += kBatch) {
      const double* in[3] = {log.raw_dps(0).data() + first, log.raw_dps(1).data() + first,
                             log.raw_dps(2).data() + first};
      double* out[3] = {x.data() + first, y.data() + first, z.data() + first};
      model->rate_dps_batch(in, out, std::min(kBatch, n - first));
    }
    benchmark::ClobberMemory();
  }
  state.SetItemsProcessed(static_cast<int64_t>(state.iterations() * n));
}
BENCHMARK(BM_NnPredictOneCore)->Unit(benchmark::kMillisecond);

// Leave-one-rate-out cross-validation of all five model types on the 69 plateau means, as the
// demo runs it (11 folds, the network with 5 restarts per fold, 2000 bootstrap resamples), on
// all cores or on one.
void BM_CompareModels(benchmark::State& state) {
  const RatePlan plan = plan_with_hold(20);
  const PlateauTable means = segment(sample_log(), &plan).table;
  CompareOptions o;
  for (const ModelType& t : model_types()) o.models.push_back({t.name, Json::object(), t.name});
  for (CompareModel& m : o.models)
    if (m.type == "nn") m.settings = {{"restarts", 5}};
  o.threads = static_cast<unsigned>(state.range(0));
  for (auto _ : state) benchmark::DoNotOptimize(compare_models(means, o).models.size());
  state.counters["fits"] = static_cast<double>(o.models.size() * 12);
}
BENCHMARK(BM_CompareModels)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);

// The figures of merit of 69 plateaus, with the bias stability from the 20 s zero-rate holds.
void BM_Metrics(benchmark::State& state) {
  const RatePlan plan = plan_with_hold(20);
  const PlateauTable means = segment(sample_log(), &plan).table;
  for (auto _ : state) benchmark::DoNotOptimize(compute_metrics(means, &sample_log()).axes[0].scale_factor);
}
BENCHMARK(BM_Metrics)->Unit(benchmark::kMicrosecond);

// Overlapping Allan deviation at octave taus (23 of them) of 10 million samples in memory, as
// bench/allan_numpy.py times numpy; Arg: threads (0: all). The phase integration is included.
void BM_AllanOctave(benchmark::State& state) {
  static const std::vector<double> y = [] {
    Rng rng(1, Stream::user);
    std::vector<double> v(10'000'000);
    for (double& x : v) x = rng.normal();
    return v;
  }();
  const std::vector<std::size_t> m = allan_clusters(y.size(), "octave");
  AllanOptions o;
  o.threads = static_cast<unsigned>(state.range(0));
  for (auto _ : state) {
    PhaseSeries x(0.01);
    x.append(y.data(), y.size());
    benchmark::DoNotOptimize(allan_deviation(x, m, o).back().dev);
  }
  state.SetItemsProcessed(static_cast<int64_t>(state.iterations() * y.size()));
  state.counters["taus"] = static_cast<double>(m.size());
}
BENCHMARK(BM_AllanOctave)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);

// The paper's whole experiment in memory, both models, as `gyrocal demo` runs it but without files.
void BM_DemoPipeline(benchmark::State& state) {
  const RatePlan plan = make_series_plan({});
  RateListPlanOptions vo;
  vo.rates_dps = paper_validation_rates_dps();
  const RatePlan vplan = make_rate_list_plan(vo);
  const DeviceProfile device = load_device("paper");
  for (auto _ : state) {
    const RateLog cal = simulate(plan, device, SimOptions(1));
    const RateLog val = simulate(vplan, device, SimOptions(2));
    const PlateauTable means = segment(cal, &plan).table;
    const LinearModel linear = fit_linear(means);
    const NnFit nn = fit_nn(FitData{means, nullptr, {}}, NnSettings{});
    benchmark::DoNotOptimize(
        validate(segment(val, &vplan).table, {{"linear", &linear}, {"nn", nn.model.get()}}).size());
  }
}
BENCHMARK(BM_DemoPipeline)->Unit(benchmark::kMillisecond)->Iterations(3);

// Hand-held sessions of the mpu6050 profile, seed 1: Ferraris (67 s) and multi-position with 36
// poses (230 s), as plan --procedure writes them.
const RateLog& handheld_log(ProcedureKind kind) {
  static const auto make = [](ProcedureKind k) {
    ProcedureOptions o;
    o.kind = k;
    return simulate_handheld(make_procedure(o), load_device("mpu6050"));
  };
  static const RateLog ferraris = make(ProcedureKind::ferraris);
  static const RateLog multi = make(ProcedureKind::multi_position);
  return kind == ProcedureKind::ferraris ? ferraris : multi;
}

void BM_SimulateHandheld(benchmark::State& state) {
  ProcedureOptions o;
  o.kind = ProcedureKind::multi_position;
  const Procedure p = make_procedure(o);
  const DeviceProfile device = load_device("mpu6050");
  std::size_t rows = 0;
  for (auto _ : state) {
    const RateLog log = simulate_handheld(p, device);
    rows = log.rows();
    benchmark::DoNotOptimize(log.columns.data());
  }
  state.SetItemsProcessed(static_cast<int64_t>(state.iterations() * rows));
}
BENCHMARK(BM_SimulateHandheld)->Unit(benchmark::kMillisecond);

void BM_DetectStatic(benchmark::State& state) {
  const RateLog& log = handheld_log(ProcedureKind::multi_position);
  for (auto _ : state) benchmark::DoNotOptimize(detect_static(log).intervals.size());
  state.SetItemsProcessed(static_cast<int64_t>(state.iterations() * log.rows()));
}
BENCHMARK(BM_DetectStatic)->Unit(benchmark::kMillisecond);

// Arg 0: Ferraris; 1: multi-position.
void BM_FitHandheld(benchmark::State& state) {
  const ProcedureKind kind = state.range(0) == 0 ? ProcedureKind::ferraris : ProcedureKind::multi_position;
  const RateLog& log = handheld_log(kind);
  HandheldFitOptions o;
  o.procedure = kind;
  for (auto _ : state) benchmark::DoNotOptimize(fit_handheld(log, o).model.K()(0, 0));
}
BENCHMARK(BM_FitHandheld)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace gyrocal

BENCHMARK_MAIN();
