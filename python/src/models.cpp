// gyrocal's Python module: plateau means, model fits and the Model (gyrocal.segment, gyrocal.fit,
// gyrocal.fit_procedure, gyrocal.Model).
#include <filesystem>
#include <pybind11/stl.h>

#include "gyrocal/core/error.hpp"
#include "gyrocal/core/files.hpp"
#include "gyrocal/core/sha256.hpp"
#include "gyrocal/core/units.hpp"
#include "gyrocal/deploy/compensate.hpp"
#include "gyrocal/evaluate/validate.hpp"
#include "gyrocal/models/handheld.hpp"
#include "gyrocal/models/linear.hpp"
#include "gyrocal/models/thermal.hpp"
#include "gyrocal/models/thermal_fit.hpp"
#include "gyrocal/plan/plan.hpp"
#include "gyrocal/plan/procedure.hpp"
#include "gyrocal/report/tables.hpp"
#include "gyrocal/segment/segment.hpp"

#include "bindings.hpp"

namespace gyrocal::python {

namespace {

// One plateau as a row of the means' structured array (the columns of the means file).
struct MeansRow {
  char axis[1];  // b'x', b'y', b'z'
  double rate_dps;
  std::int64_t n;
  double gx, gy, gz, sd_gx, sd_gy, sd_gz, wx, wy, wz, t_start_s, t_end_s;
};

py::array_t<MeansRow> means_array(const PlateauTable& t) {
  py::array_t<MeansRow> out(static_cast<py::ssize_t>(t.rows.size()));
  MeansRow* row = out.mutable_data();
  for (const Plateau& p : t.rows)
    *row++ = {{static_cast<char>('x' + p.axis)},
              p.rate_dps,
              static_cast<std::int64_t>(p.n),
              p.raw_dps[0],
              p.raw_dps[1],
              p.raw_dps[2],
              p.raw_sd_dps[0],
              p.raw_sd_dps[1],
              p.raw_sd_dps[2],
              p.true_dps[0],
              p.true_dps[1],
              p.true_dps[2],
              p.t_start_s,
              p.t_end_s};
  return out;
}

RatePlan plan_of(const py::object& plan) {
  if (py::isinstance<py::str>(plan)) return read_plan(plan.cast<std::string>());
  return plan_from_json(from_python(plan, "plan"), "plan");
}

std::shared_ptr<PyMeans> segment_py(const py::object& log,
                                    const py::object& plan,
                                    double settle_s,
                                    double min_hold_s,
                                    std::size_t min_samples,
                                    double full_scale_dps,
                                    double rate_tolerance_dps,
                                    bool accept_plan_mismatch) {
  SegmentOptions o;
  o.settle_s = settle_s, o.min_hold_s = min_hold_s, o.min_samples = min_samples;
  o.full_scale_dps = full_scale_dps, o.rate_tolerance_dps = rate_tolerance_dps;
  o.accept_plan_mismatch = accept_plan_mismatch;
  o.validate();
  std::optional<RatePlan> p;
  if (!plan.is_none()) p = plan_of(plan);
  SegmentResult r;
  auto out = std::make_shared<PyMeans>();
  if (py::isinstance<py::str>(plan)) add_input(out->inputs, plan.cast<std::string>());
  if (py::isinstance<py::str>(log)) {
    const std::string path = log.cast<std::string>();
    add_input(out->inputs, path);
    py::gil_scoped_release free;
    r = segment_file(path, {}, p ? &*p : nullptr, o);
  } else {
    const std::shared_ptr<PyLog> l = log.cast<std::shared_ptr<PyLog>>();
    add_inputs(out->inputs, l->inputs);
    py::gil_scoped_release free;
    r = segment(*l->log, p ? &*p : nullptr, o);
  }
  out->table = std::move(r.table);
  out->warnings = std::move(r.warnings);
  out->method = to_string(r.method);
  warn_all(out->warnings);
  return out;
}

std::shared_ptr<PyModel> wrap(std::unique_ptr<Model> model, Inputs inputs = {}) {
  auto out = std::make_shared<PyModel>();
  out->model = std::move(model);
  out->inputs = std::move(inputs);
  return out;
}

std::shared_ptr<PyModel> fit_py(const py::object& means,
                                const std::string& model,
                                const py::object& log,
                                const py::kwargs& settings) {
  FitData data;
  Inputs inputs;
  if (py::isinstance<py::str>(means)) {
    data.means = read_means(means.cast<std::string>());
    add_input(inputs, means.cast<std::string>());
  } else {
    const std::shared_ptr<PyMeans> m = means.cast<std::shared_ptr<PyMeans>>();
    data.means = m->table;
    add_inputs(inputs, m->inputs);
  }
  std::shared_ptr<PyLog> held;
  if (!log.is_none()) {
    held = log.cast<std::shared_ptr<PyLog>>();
    data.log = held->log.get();
    add_inputs(inputs, held->inputs);
  }
  const ModelType& type = find_model_type(model);
  const Json s = from_python(settings, "settings");
  std::unique_ptr<Model> fitted;
  {
    py::gil_scoped_release free;
    fitted = type.fit(data, s);
  }
  warn_all(plausibility_warnings(*fitted, data.means));
  return wrap(std::move(fitted), std::move(inputs));
}

// The result of a hand-held calibration: the model and what the program prints of the session.
struct PyProcedureFit {
  std::shared_ptr<PyModel> model;
  py::dict standard_errors;
  std::vector<std::string> warnings;
  std::string report;
  std::size_t static_intervals = 0, motions_used = 0;
  double gyro_direction_rms_deg = 0;
};

PyProcedureFit fit_procedure_py(const std::shared_ptr<PyLog>& log,
                                const std::string& procedure,
                                double turn_deg,
                                double gravity_mps2,
                                bool g_sensitivity,
                                double full_scale_dps) {
  HandheldFitOptions o;
  o.procedure = parse_procedure(procedure);
  o.turn_deg = turn_deg, o.gravity_mps2 = gravity_mps2, o.g_sensitivity = g_sensitivity;
  o.full_scale_dps = full_scale_dps;
  o.validate();
  PyProcedureFit out;
  {
    py::gil_scoped_release free;
    HandheldFit fit = fit_handheld(*log->log, o);
    out.report = handheld_report(fit);
    out.warnings = fit.warnings;
    out.static_intervals = fit.detection.intervals.size();
    out.motions_used = fit.motions_used;
    out.gyro_direction_rms_deg = fit.gyro_direction_rms_deg;
    out.model = wrap(std::make_unique<LinearModel>(std::move(fit.model)), log->inputs);
  }
  // the fit's 1-sigma standard errors, named as the parameters they belong to (K_sd: K's)
  const Json fit = out.model->model->to_json().at("fit");
  for (const char* key : {"bias_sd_dps", "K_sd", "accel_bias_sd_mps2", "accel_K_sd", "g_sensitivity_sd_dps_per_mps2"})
    if (fit.contains(key)) {
      std::string name = key;
      name.erase(name.find("_sd"), 3);
      out.standard_errors[py::str(name)] = to_python(fit.at(key));
    }
  warn_all(out.warnings);
  return out;
}

std::shared_ptr<PyModel> fit_thermal_py(const py::object& log,
                                        const py::object& degree,
                                        const std::string& hysteresis,
                                        double bin_c,
                                        double min_span_c,
                                        const std::string& weights,
                                        const std::optional<std::shared_ptr<PyModel>>& base) {
  ThermalFitOptions o;
  o.bin_c = bin_c, o.min_span_c = min_span_c;
  o.hysteresis = parse_hysteresis(hysteresis);
  if (weights != "temperature" && weights != "time")
    throw Error("weights: expected temperature or time, not '" + weights + "'", ErrorKind::usage);
  o.equal_temperature_weights = weights == "temperature";
  if (py::isinstance<py::str>(degree)) {
    if (degree.cast<std::string>() != "auto") throw Error("degree: expected 0 to 6 or 'auto'", ErrorKind::usage);
    o.degree = -1;
  } else {
    o.degree = degree.cast<int>();
  }
  o.validate();
  std::unique_ptr<Model> b;
  if (base) {
    if ((*base)->model->thermal_correction())
      throw Error("base: the model has a thermal part already; give the model without it", ErrorKind::usage);
    b = model_from_json((*base)->model->to_json(), "base");
  }
  ThermalFit fit;
  std::vector<std::string> warnings;
  Inputs inputs;
  if (base) add_inputs(inputs, (*base)->inputs);
  {
    const bool path = py::isinstance<py::str>(log);
    const std::string file = path ? log.cast<std::string>() : std::string();
    const std::shared_ptr<PyLog> held = path ? nullptr : log.cast<std::shared_ptr<PyLog>>();
    if (path) add_input(inputs, file);
    if (held) add_inputs(inputs, held->inputs);
    py::gil_scoped_release free;
    const ThermalSeries series = path ? read_thermal_series(file, {}) : thermal_series(*held->log);
    fit = fit_thermal(series, o, std::move(b));
  }
  warn_all(fit.report.warnings);
  return wrap(std::move(fit.model), std::move(inputs));
}

std::shared_ptr<PyModel> load_py(const std::string& path) {
  // parsed from the very bytes that are hashed, as export does
  const std::string text = read_text_file(path);
  auto out = wrap(model_from_json(parse_json(text, path), path));
  add_input(out->inputs, path);
  out->name = std::filesystem::path(path).filename().string();
  out->sha256 = sha256_hex(text);
  return out;
}

// Model.compensate on (n, 3) rows: into a new array or out=, the GIL released, on `threads` cores.
py::array_t<double> compensate_py(const PyModel& m,
                                  const Doubles& raw,
                                  const std::optional<Doubles>& temp,
                                  const std::optional<Doubles>& t,
                                  const std::optional<Doubles>& accel,
                                  std::optional<py::array_t<double>> out,
                                  unsigned threads) {
  require_rows3(raw, "raw");
  const py::ssize_t n = raw.shape(0);
  if (temp) require_length(*temp, n, "temp");
  if (t) require_length(*t, n, "t");
  if (accel) {
    require_rows3(*accel, "accel");
    if (accel->shape(0) != n) throw Error("accel: expected as many rows as raw");
  }
  if (out) {
    const py::array_t<double>& o = *out;
    if (o.ndim() != 2 || o.shape(0) != n || o.shape(1) != 3 || !(o.flags() & py::array::c_style) || !o.writeable())
      throw Error("out: expected a writeable C-contiguous float64 array of shape (n, 3), as raw");
    if (py::module_::import("numpy").attr("shares_memory")(o, raw).cast<bool>())
      throw Error("out: may not share memory with raw");
  } else {
    out = py::array_t<double>({n, py::ssize_t{3}});
  }
  SampleRows in;
  in.gyro_dps = raw.data();
  in.accel_mps2 = accel ? accel->data() : nullptr;
  in.temp_c = temp ? temp->data() : nullptr;
  in.t_s = t ? t->data() : nullptr;
  in.n = static_cast<std::size_t>(n);
  double* rate = out->mutable_data();
  CompensateSummary s;
  {
    py::gil_scoped_release free;
    s = compensate_rows(*m.model, in, rate, nullptr, threads);
  }
  warn_all(s.warnings);
  return *out;
}

std::shared_ptr<PyLog> compensate_log_py(const PyModel& m, const PyLog& log) {
  auto out = std::make_shared<PyLog>();
  out->format = log.format;
  out->inputs = log.inputs;
  add_inputs(out->inputs, m.inputs);
  {
    py::gil_scoped_release free;
    *out->log = compensate_log(*m.model, *log.log);
  }
  return out;
}

constexpr const char* kCompensateDoc =
    "The compensated rates, deg/s, of raw gyro output in deg/s: an (n, 3) array, one row per sample.\n\n"
    "The same code as gyrocal compensate, so the same bits (the program writes them to 1e-6 deg/s).\n"
    "temp (n, deg C) is needed by a thermal model, t (n, s) by one whose thermal part has a lag, accel\n"
    "((n, 3), m/s^2) by a hand-held model that removes the gyro's g-sensitivity.\n"
    "raw and the others are read in place when they are C-contiguous float64; anything else is\n"
    "converted once (a copy). The result goes to a new array, or to out= (C-contiguous float64,\n"
    "(n, 3), not raw). The GIL is released; threads: the cores used (0: all; a thermal model's lag\n"
    "runs on one). Samples outside a thermal model's range are compensated at its ends, with a warning.\n"
    "compensate(log) returns a new Log with gx, gy, gz compensated (and ax, ay, az for a hand-held\n"
    "model's accelerometer part), as gyrocal compensate writes it.";

}  // namespace

void bind_models(py::module_& m) {
  PYBIND11_NUMPY_DTYPE(MeansRow, axis, rate_dps, n, gx, gy, gz, sd_gx, sd_gy, sd_gz, wx, wy, wz, t_start_s, t_end_s);
  py::class_<PyMeans, std::shared_ptr<PyMeans>>(
      m, "Means", "Plateau means, one row per constant-rate plateau (the means file: gyrocal segment's output).")
      .def_property_readonly(
          "table", [](const PyMeans& p) { return means_array(p.table); },
          "A numpy structured array: axis (b'x'..), rate_dps, n, gx, gy, gz, sd_gx.. (deg/s), wx, wy, wz "
          "(true rate, deg/s), t_start_s, t_end_s (a copy)")
      .def_property_readonly("warnings", [](const PyMeans& p) { return p.warnings; })
      .def_property_readonly(
          "method", [](const PyMeans& p) { return p.method; }, "How the plateaus were found")
      .def("__len__", [](const PyMeans& p) { return p.table.rows.size(); })
      .def(
          "save",
          [](const PyMeans& p, const std::string& path) {
            refuse_inputs(p.inputs, path);
            write_means(path, p.table);
          },
          py::arg("path"),
          "Writes the means file (CSV), as gyrocal segment does (gyrocal.Error when path is a file the means "
          "were made from)")
      .def("__repr__", [](const PyMeans& p) {
        return "<gyrocal.Means " + p.table.label() + ": " + std::to_string(p.table.rows.size()) + " plateaus>";
      });
  m.def(
      "read_means",
      [](const std::string& path) {
        auto out = std::make_shared<PyMeans>();
        out->table = read_means(path);
        out->method = "file";
        add_input(out->inputs, path);
        return out;
      },
      py::arg("path"), "Reads a means file (CSV) written by gyrocal segment");
  m.def("segment", &segment_py, py::arg("log"), py::arg("plan") = py::none(), py::arg("settle_s") = 2.0,
        py::arg("min_hold_s") = 10.0, py::arg("min_samples") = 20, py::arg("full_scale_dps") = 250.0,
        py::arg("rate_tolerance_dps") = 1e-3, py::arg("accept_plan_mismatch") = false,
        "Plateau means of a rate-table log (a Log, or a file's path, read in blocks), as gyrocal segment.\n\n"
        "By the true-rate columns wx, wy, wz when the log has them; else plan (a plan file's path or its\n"
        "JSON as a dict) places the holds by the rate changes in the gyro signal. settle_s is dropped at\n"
        "each end of a hold; samples at full_scale_dps are saturated and left out with a warning.");
  py::class_<PyModel, std::shared_ptr<PyModel>> model(
      m, "Model", "A compensation model: raw gyro output (deg/s, sensor axes) to rate (deg/s, calibrated axes).");
  model.def_static("load", &load_py, py::arg("path"), "Reads a model file (JSON), as every gyrocal verb does")
      .def_static(
          "from_dict", [](const py::dict& d) { return wrap(model_from_json(from_python(d, "model"), "model")); },
          py::arg("doc"), "A model from its JSON document as a dict (Model.to_dict's form)")
      .def(
          "save",
          [](const PyModel& p, const std::string& path) {
            refuse_inputs(p.inputs, path);
            save_model(path, *p.model);
          },
          py::arg("path"),
          "Writes the model file (JSON; nothing at path until it is whole). gyrocal.Error when path is a "
          "file the model was made from (loaded from, or fitted on).")
      .def(
          "to_dict", [](const PyModel& p) { return to_python(p.model->to_json()); },
          "The model file's JSON as a dict: parameters, standard errors, fit statistics")
      .def_property_readonly("type", [](const PyModel& p) { return p.model->type(); })
      .def_property_readonly("parameter_count", [](const PyModel& p) { return p.model->parameter_count(); })
      .def_property_readonly(
          "summary", [](const PyModel& p) { return p.model->summary(); }, "What the program prints of the model")
      .def_property_readonly(
          "thermal", [](const PyModel& p) { return p.model->thermal_correction() != nullptr; },
          "True when compensate needs temp")
      .def_property_readonly(
          "source", [](const PyModel& p) { return p.name; }, "The file it was loaded from ('' otherwise)")
      .def("compensate", &compensate_log_py, py::arg("log"))
      .def("compensate", &compensate_py, py::arg("raw"), py::kw_only(), py::arg("temp") = py::none(),
           py::arg("t") = py::none(), py::arg("accel") = py::none(), py::arg("out") = py::none(),
           py::arg("threads") = 0u, kCompensateDoc)
      .def("__repr__", [](const PyModel& p) {
        return "<gyrocal.Model " + p.model->type() + ", " + std::to_string(p.model->parameter_count()) + " parameters>";
      });
  bind_export(model);
  m.def("fit_thermal", &fit_thermal_py, py::arg("log"), py::arg("degree") = 3, py::arg("hysteresis") = "auto",
        py::arg("bin_c") = 1.0, py::arg("min_span_c") = 10.0, py::arg("weights") = "temperature",
        py::arg("base") = py::none(),
        "The bias against temperature from a static thermal session (a Log with temp, deg C, or a file's\n"
        "path, read in blocks), as gyrocal fit --thermal: a thermal model, which compensate then needs\n"
        "temp= (and t= when it keeps a lag) for. degree: 0 to 6, or 'auto' (by held-out error);\n"
        "hysteresis: auto, lag or off (the temperature's lag behind the sensor); bin_c: the width of the\n"
        "temperature bins, each counted once (weights='time': every second counts once); base: a Model\n"
        "whose bias, taken at one temperature, the thermal curve replaces.");
  m.def("fit", &fit_py, py::arg("means"), py::arg("model") = "linear", py::arg("log") = py::none(),
        "Fits a model to plateau means (a Means, or a means file's path), as gyrocal fit --model.\n\n"
        "model: linear, linear-asym, poly, table or nn. The keyword arguments are the model's settings as\n"
        "its file and the docs name them (poly: degree=3; nn: hidden=[5], samples='raw', ...); log: the\n"
        "Log the means came from, for the network's raw samples. Plausibility warnings are issued as\n"
        "UserWarning. Raises gyrocal.Error for an unknown model or setting.");
  py::class_<PyProcedureFit>(m, "ProcedureFit", "A hand-held calibration: the model and the session's account.")
      .def_readonly("model", &PyProcedureFit::model)
      .def_readonly("standard_errors", &PyProcedureFit::standard_errors,
                    "1-sigma standard errors by parameter: bias_dps, K, and accel_bias_mps2, accel_K (and "
                    "g_sensitivity_dps_per_mps2) for the accelerometer part")
      .def_readonly("warnings", &PyProcedureFit::warnings)
      .def_readonly("report", &PyProcedureFit::report, "The poses, turns and residuals, as gyrocal fit prints them")
      .def_readonly("static_intervals", &PyProcedureFit::static_intervals)
      .def_readonly("motions_used", &PyProcedureFit::motions_used)
      .def_readonly("gyro_direction_rms_deg", &PyProcedureFit::gyro_direction_rms_deg);
  m.def("fit_procedure", &fit_procedure_py, py::arg("log"), py::arg("procedure") = "multi-position",
        py::arg("turn_deg") = 360.0, py::arg("gravity_mps2") = kStandardGravity, py::arg("g_sensitivity") = false,
        py::arg("full_scale_dps") = 250.0,
        "Calibrates without a rate table from a hand-held session (a Log with ax, ay, az), as gyrocal fit\n"
        "--procedure: 'ferraris' (six faces and three turns of turn_deg) or 'multi-position'. Returns a\n"
        "ProcedureFit: .model (linear, with the accelerometer part; its standard errors in to_dict()),\n"
        ".warnings, .report. The GIL is released while it fits.");
}

}  // namespace gyrocal::python
