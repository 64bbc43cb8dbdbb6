#include "gyrocal/deploy/compensate.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <exception>
#include <fmt/format.h>
#include <memory>

#include "gyrocal/core/error.hpp"
#include "gyrocal/core/files.hpp"
#include "gyrocal/core/number_text.hpp"
#include "gyrocal/core/parallel.hpp"
#include "gyrocal/models/thermal.hpp"

namespace gyrocal {

namespace {

// The thermal part: its offset at each row's temperature removed from gx, gy, gz in place.
void remove_thermal(const ThermalCorrection& c, RateLog& block, ThermalState& state) {
  if (!block.has("temp"))
    throw Error(
        fmt::format("{}: the model has a thermal part, which needs the gyro's temperature: the log has no temp "
                    "column (deg C)",
                    block.source));
  double* g[3] = {block.column("gx").data(), block.column("gy").data(), block.column("gz").data()};
  const std::vector<double>& temp = block.column("temp");
  for (std::size_t r = 0; r < block.rows(); ++r)
    if (!std::isfinite(temp[r]))
      throw_at(block.source, block.line_of(r),
               fmt::format("temp is {}: the thermal model needs a temperature", temp[r]));
  remove_thermal_offset(c, block.has("t") ? block.t_s().data() : nullptr, temp.data(), g, block.rows(), state);
}

void compensate_columns(const Model& model,
                        RateLog& block,
                        std::array<std::vector<double>, 3>& scratch,
                        std::vector<unsigned>& flags,
                        unsigned threads,
                        ThermalState& thermal) {
  const std::size_t n = block.rows();
  if (const ThermalCorrection* c = model.thermal_correction()) remove_thermal(*c, block, thermal);
  const bool blind = model.reports_blind();
  if (blind)
    for (const char* name : {"blind_x", "blind_y", "blind_z"})
      if (!block.has(name)) block.add_column(name, std::vector<double>(n));
  const int gi[3] = {block.index("gx"), block.index("gy"), block.index("gz")};
  for (auto& s : scratch) s.resize(n);
  // The accelerometer part: ax, ay, az corrected in place; the gyro's g-sensitivity removed from
  // its input (in scratch, then swapped in) before the gyro part is applied.
  if (const AccelCorrection* a = model.accel_correction()) {
    const int ai[3] = {block.index("ax"), block.index("ay"), block.index("az")};
    const bool has_accel = ai[0] >= 0 && ai[1] >= 0 && ai[2] >= 0;
    if (a->has_g_sensitivity && !has_accel)
      throw Error("the model removes the gyro's g-sensitivity, which needs the accelerometer: the log has no ax,ay,az");
    if (has_accel) {
      double* ac[3];
      for (int i = 0; i < 3; ++i) ac[i] = block.columns[static_cast<std::size_t>(ai[i])].data();
      for (std::size_t r = 0; r < n; ++r) {
        const Eigen::Vector3d f = a->specific_force_mps2(Eigen::Vector3d(ac[0][r], ac[1][r], ac[2][r]));
        for (int i = 0; i < 3; ++i) ac[i][r] = f[i];
        if (a->has_g_sensitivity) {
          const Eigen::Vector3d gf = a->g_sensitivity_dps_per_mps2 * f;
          for (int i = 0; i < 3; ++i)
            scratch[static_cast<std::size_t>(i)][r] = block.columns[static_cast<std::size_t>(gi[i])][r] - gf[i];
        }
      }
      if (a->has_g_sensitivity)
        for (int i = 0; i < 3; ++i)
          block.columns[static_cast<std::size_t>(gi[i])].swap(scratch[static_cast<std::size_t>(i)]);
    }
  }
  const double* in[3] = {block.columns[static_cast<std::size_t>(gi[0])].data(),
                         block.columns[static_cast<std::size_t>(gi[1])].data(),
                         block.columns[static_cast<std::size_t>(gi[2])].data()};
  double* out[3] = {scratch[0].data(), scratch[1].data(), scratch[2].data()};
  if (blind) {
    flags.resize(n);
    model.rate_dps_batch_flagged(in, out, flags.data(), n, threads);
    double* flag[3] = {block.column("blind_x").data(), block.column("blind_y").data(), block.column("blind_z").data()};
    for (std::size_t r = 0; r < n; ++r)
      for (int i = 0; i < 3; ++i) flag[i][r] = (flags[r] >> i) & 1u;
  } else {
    model.rate_dps_batch(in, out, n, threads);
  }
  for (int i = 0; i < 3; ++i) block.columns[static_cast<std::size_t>(gi[i])].swap(scratch[static_cast<std::size_t>(i)]);
}

// The output columns: the input's, and the blind flags at the end when the model reports them.
std::vector<std::string> output_names(const Model& model, std::vector<std::string> names) {
  if (model.reports_blind())
    for (const char* flag : {"blind_x", "blind_y", "blind_z"})
      if (std::find(names.begin(), names.end(), flag) == names.end()) names.push_back(flag);
  return names;
}

// The text of rows [first, last) of a compensated block: the rounded columns rounded, every
// number as the CSV writer writes it. A non-finite compensated value stops the rows there and is
// reported by its row.
struct RowsText {
  std::unique_ptr<char[]> buffer;  // grown, never cleared: only the text written is read
  std::size_t capacity = 0, size = 0;
  std::string_view text() const { return {buffer.get(), size}; }
  std::size_t bad_row = SIZE_MAX;  // in the block
  std::size_t bad_column = 0;
  double bad_value = 0;
};

void format_rows(
    const RateLog& block, const std::vector<double>& scale, std::size_t first, std::size_t last, RowsText& out) {
  const std::size_t ncols = block.columns.size();
  out.bad_row = SIZE_MAX;
  // Room for the longest text of every number and its separator.
  const std::size_t room = (last - first) * ncols * (kCsvNumberMax + 1);
  if (out.capacity < room) {
    out.buffer.reset(new char[room]);
    out.capacity = room;
  }
  char* const start = out.buffer.get();
  char* p = start;
  for (std::size_t r = first; r < last; ++r)
    for (std::size_t c = 0; c < ncols; ++c) {
      double v = block.columns[c][r];
      if (scale[c] > 0) {
        if (!std::isfinite(v)) {
          out.bad_row = r, out.bad_column = c, out.bad_value = v;
          out.size = 0;
          return;
        }
        const double steps = round_half_away(v * scale[c]);
        if (scale[c] == 1e6 && std::abs(steps) < 9e15) {  // already the millionths the text is
          p = write_millionths(p, static_cast<long long>(steps));
          *p++ = c + 1 < ncols ? ',' : '\n';
          continue;
        }
        v = steps / scale[c];
        if (v == 0.0) v = 0.0;
      }
      p = write_csv_number(p, v);
      *p++ = c + 1 < ncols ? ',' : '\n';
    }
  out.size = static_cast<std::size_t>(p - start);
}

}  // namespace

void CompensateOptions::validate() const {
  read.validate();
  if (!(resolution_dps > 0 && resolution_dps <= 1))
    throw_usage(fmt::format("compensate: the rates' resolution must be more than 0 and at most 1 deg/s, not {:g}",
                            resolution_dps));
}

CompensateSummary compensate_file(const Model& model,
                                  const std::string& in_path,
                                  const std::string& out_path,
                                  const CompensateOptions& options) {
  options.validate();
  check_outputs({in_path}, {out_path});
  // The reader parses on one core: the pipeline below keeps the others (of those allowed) formatting.
  const unsigned threads = thread_count(options.read.threads);
  LogReadOptions read = options.read;
  read.threads = 1;
  LogReader reader(in_path, read);
  if (model.thermal_correction() != nullptr &&
      std::find(reader.names().begin(), reader.names().end(), "temp") == reader.names().end())
    throw_at(in_path, 0,
             "the model has a thermal part, which needs the gyro's temperature: the log has no temp column (deg C)");
  AtomicFile file(out_path);
  const std::vector<std::string> names = output_names(model, reader.names());
  {
    std::string header;
    append_csv_header(header, names);
    file.write(header);
  }
  std::array<std::vector<double>, 3> scratch;
  std::vector<unsigned> flags;
  CompensateSummary summary;
  // Compensated columns are rounded: gx, gy, gz to resolution_dps, and ax, ay, az (when the model
  // corrects them) to 1e-6 m/s^2; scale is the reciprocal of the resolution (0: not rounded).
  std::vector<double> scale;
  const bool accel = model.accel_correction() != nullptr;
  for (const std::string& name : names) {
    const double resolution = name == "gx" || name == "gy" || name == "gz"              ? options.resolution_dps
                              : accel && (name == "ax" || name == "ay" || name == "az") ? 1e-6
                                                                                        : 0.0;
    scale.push_back(resolution > 0 ? 1.0 / resolution : 0.0);
  }
  // A pipeline in constant memory: while the current block's rows are formatted in pieces on the
  // cores allowed, one of them reads and parses the next block and another writes the block
  // before. The pieces are written in order, so the file is the same whatever the cores, and a
  // block is written only once all of its rows have been formatted without an error.
  constexpr std::size_t kPieces = 8;
  std::array<std::vector<RowsText>, 2> pieces{std::vector<RowsText>(kPieces), std::vector<RowsText>(kPieces)};
  std::size_t side = 0;       // pieces[side]: the current block's; the other: the block before's
  bool have_written = false;  // the block before is formatted and waits to be written
  RateLog current, next;
  ThermalState thermal;
  bool have = reader.next(current);
  while (have) {
    compensate_columns(model, current, scratch, flags, threads, thermal);
    const std::size_t n = current.rows();
    bool have_next = false;
    std::exception_ptr read_error, write_error;
    std::vector<RowsText>& now = pieces[side];
    std::vector<RowsText>& before = pieces[1 - side];
    parallel_for(kPieces + 2, threads, [&](std::size_t task) {
      if (task == 0) {  // the first task taken, so that the other cores format meanwhile
        try {           // reported only after this block's own errors, which come first in the file
          have_next = reader.next(next);
        } catch (...) {
          read_error = std::current_exception();
        }
        return;
      }
      if (task == 1) {
        try {
          if (have_written)
            for (const RowsText& piece : before) file.write(piece.text());
        } catch (...) {
          write_error = std::current_exception();
        }
        return;
      }
      const auto [first, last] = chunk_bounds(n, kPieces, task - 2);
      format_rows(current, scale, first, last, now[task - 2]);
    });
    if (write_error) std::rethrow_exception(write_error);
    for (const RowsText& piece : now)
      if (piece.bad_row != SIZE_MAX) {
        const std::string& name = names[piece.bad_column];
        throw_at(
            in_path, 0,
            fmt::format("data row {}: the model gives a non-finite {} ({}) for this raw output; the "
                        "model does not hold there (outside its range, or a damaged model file)",
                        summary.rows + piece.bad_row + 1, name[0] == 'a' ? "specific force" : "rate", piece.bad_value));
      }
    have_written = true;
    side = 1 - side;
    summary.rows += n;
    if (read_error) std::rethrow_exception(read_error);
    if (options.progress && reader.file_size() > 0)
      options.progress(static_cast<double>(reader.bytes_read()) / static_cast<double>(reader.file_size()));
    std::swap(current, next);
    have = have_next;
  }
  if (have_written)
    for (const RowsText& piece : pieces[1 - side]) file.write(piece.text());
  if (summary.rows == 0) throw_at(in_path, 0, "no data rows after the header");
  file.commit();
  summary.bytes_in = reader.bytes_read();
  if (const ThermalCorrection* c = model.thermal_correction())
    if (std::string w = thermal.clamp_warning(*c, in_path); !w.empty()) summary.warnings.push_back(std::move(w));
  return summary;
}

namespace {

// The rows of compensate_rows' blocks: their columns stay in a core's cache. A part of the rows per
// thread has at least one block.
constexpr std::size_t kBlockRows = 8192;

// Rows [first, last) of in, block by block through compensate_columns, into the rows of out.
void compensate_row_range(const Model& model,
                          const SampleRows& in,
                          std::size_t first,
                          std::size_t last,
                          double* rate_dps,
                          double* accel_out_mps2,
                          unsigned threads,
                          ThermalState& thermal) {
  RateLog block;
  block.source = "<array>";
  std::vector<const double*> rows{in.gyro_dps};  // the n x 3 inputs, in the block's column order
  block.names = {"gx", "gy", "gz"};
  if (in.accel_mps2) {
    block.names.insert(block.names.end(), {"ax", "ay", "az"});
    rows.push_back(in.accel_mps2);
  }
  if (in.temp_c) block.names.emplace_back("temp");
  if (in.t_s) block.names.emplace_back("t");
  block.columns.resize(block.names.size());
  std::array<std::vector<double>, 3> scratch;
  std::vector<unsigned> flags;
  for (std::size_t a = first; a < last; a += kBlockRows) {
    const std::size_t b = std::min(last, a + kBlockRows), m = b - a;
    for (auto& c : block.columns) c.resize(m);
    for (std::size_t k = 0; k < rows.size(); ++k)
      for (std::size_t r = 0; r < m; ++r)
        for (std::size_t i = 0; i < 3; ++i) block.columns[3 * k + i][r] = rows[k][3 * (a + r) + i];
    std::size_t c = 3 * rows.size();
    if (in.temp_c) std::copy(in.temp_c + a, in.temp_c + b, block.columns[c++].begin());
    if (in.t_s) std::copy(in.t_s + a, in.t_s + b, block.columns[c].begin());
    block.line_marks = {{0, a + 1}};
    compensate_columns(model, block, scratch, flags, threads, thermal);
    for (std::size_t r = 0; r < m; ++r)
      for (std::size_t i = 0; i < 3; ++i) rate_dps[3 * (a + r) + i] = block.columns[i][r];
    if (accel_out_mps2 && in.accel_mps2)
      for (std::size_t r = 0; r < m; ++r)
        for (std::size_t i = 0; i < 3; ++i) accel_out_mps2[3 * (a + r) + i] = block.columns[3 + i][r];
  }
}

}  // namespace

CompensateSummary compensate_rows(
    const Model& model, const SampleRows& in, double* rate_dps, double* accel_out_mps2, unsigned threads) {
  CompensateSummary summary;
  summary.rows = in.n;
  const ThermalCorrection* c = model.thermal_correction();
  if (c && !in.temp_c)
    throw Error("the model has a thermal part, which needs the gyro's temperature: give temp (deg C, one a sample)");
  if (c && c->lag_s > 0 && !in.t_s)
    throw Error(fmt::format(
        "the model's thermal part follows the temperature through a lag of {:g} s, which needs the samples' times: "
        "give t (s, one a sample)",
        c->lag_s));
  if (const AccelCorrection* a = model.accel_correction(); a && a->has_g_sensitivity && !in.accel_mps2)
    throw Error("the model removes the gyro's g-sensitivity, which needs the accelerometer: give accel (m/s^2, n x 3)");
  if (in.n == 0) return summary;
  if (c) {
    // the lag carries its state from sample to sample: one pass in order
    ThermalState thermal;
    compensate_row_range(model, in, 0, in.n, rate_dps, accel_out_mps2, threads, thermal);
    if (std::string w = thermal.clamp_warning(*c, "<array>"); !w.empty()) summary.warnings.push_back(std::move(w));
    return summary;
  }
  // Only the gyro part: the model's own row path, which compensate_columns' batch path equals bit
  // for bit; else the rows through compensate_columns itself.
  const AccelCorrection* a = model.accel_correction();
  const bool gyro_only = !model.reports_blind() && (!a || (!a->has_g_sensitivity && !in.accel_mps2));
  const std::size_t parts = std::min<std::size_t>(thread_count(threads), (in.n + kBlockRows - 1) / kBlockRows);
  parallel_for(parts, threads, [&](std::size_t p) {
    const auto [first, last] = chunk_bounds(in.n, parts, p);
    if (gyro_only) return model.rate_dps_rows(in.gyro_dps + 3 * first, rate_dps + 3 * first, last - first, 1);
    ThermalState unused;
    compensate_row_range(model, in, first, last, rate_dps, accel_out_mps2, 1, unused);
  });
  return summary;
}

RateLog compensate_log(const Model& model, const RateLog& log) {
  RateLog out = log;
  std::array<std::vector<double>, 3> scratch;
  std::vector<unsigned> flags;
  ThermalState thermal;
  compensate_columns(model, out, scratch, flags, 0, thermal);
  return out;
}

}  // namespace gyrocal
