// gyrocal's Python module: the Allan deviation and the simulator (gyrocal.allan, gyrocal.allan_log,
// gyrocal.simulate).
#include <mutex>
#include <pybind11/stl.h>

#include "gyrocal/core/error.hpp"
#include "gyrocal/noise/allan.hpp"
#include "gyrocal/plan/plan.hpp"
#include "gyrocal/plan/procedure.hpp"
#include "gyrocal/sim/device.hpp"
#include "gyrocal/sim/handheld.hpp"
#include "gyrocal/sim/sim.hpp"

#include "bindings.hpp"

namespace gyrocal::python {

namespace {

// One column's curve and terms; the arrays are made from the library's points. For an array the
// noise terms are computed when first asked for (terms, to_dict), from the phase kept here.
struct PyAllan {
  AllanColumn column;
  std::shared_ptr<PhaseSeries> phase;  // until the terms are computed
  AllanLogOptions options;
  Json json_doc;    // allan_to_json's entry for the column: the program's --json
  std::mutex lock;  // two threads asking for the terms at once compute them once

  const Json& doc() {
    py::gil_scoped_release free;
    const std::lock_guard<std::mutex> hold(lock);
    if (phase) {
      column.terms = allan_column_terms({phase.get()}, column, options);
      json_doc = allan_to_json({column}).begin().value();
      phase.reset();
    }
    return json_doc;
  }

  const char* kind() const {
    static const char* const names[] = {"overlapping", "plain", "modified"};
    return names[static_cast<int>(column.extra_kind.value_or(AllanKind::overlapping))];
  }
};

py::array_t<double> field(const PyAllan& a, double AllanPoint::*member, bool extra) {
  const std::vector<AllanPoint>& points = extra && a.column.extra_kind ? a.column.extra : a.column.adev;
  py::array_t<double> out(static_cast<py::ssize_t>(points.size()));
  double* p = out.mutable_data();
  for (const AllanPoint& q : points) *p++ = q.*member;
  return out;
}

AllanOptions allan_options(const std::string& kind, double confidence, unsigned threads) {
  AllanOptions o;
  o.confidence = confidence;
  o.threads = threads;
  if (kind == "overlapping")
    o.kind = AllanKind::overlapping;
  else if (kind == "plain")
    o.kind = AllanKind::plain;
  else if (kind == "modified")
    o.kind = AllanKind::modified;
  else
    throw Error("kind: expected overlapping, plain or modified, not '" + kind + "'", ErrorKind::usage);
  o.validate();
  return o;
}

// What allan and allan_log share: the curve's taus and kind, the intervals' confidence, the cores.
AllanLogOptions log_options(const py::object& taus, const std::string& kind, double confidence, unsigned threads) {
  AllanLogOptions o;
  o.taus = py::str(taus);
  o.allan = allan_options("overlapping", confidence, threads);
  if (kind != "overlapping") o.extra = allan_options(kind, confidence, threads).kind;
  return o;
}

std::shared_ptr<PyAllan> allan_py(const Doubles& x,
                                  double rate_hz,
                                  const py::object& taus,
                                  const std::string& kind,
                                  double confidence,
                                  bool accelerometer,
                                  unsigned threads) {
  if (x.ndim() != 1) throw Error("x: expected a one-dimensional array of rate samples");
  if (!(rate_hz > 0) || !std::isfinite(rate_hz))
    throw Error("rate_hz: the sample rate must be > 0 Hz", ErrorKind::usage);
  AllanLogOptions o = log_options(taus, kind, confidence, threads);
  o.validate();
  auto out = std::make_shared<PyAllan>();
  {
    py::gil_scoped_release free;
    for (py::ssize_t i = 0; i < x.shape(0); ++i)
      if (!std::isfinite(x.data()[i]))
        throw_at("<array>", static_cast<std::size_t>(i) + 1, "the rate is not a finite number");
    out->phase = std::make_shared<PhaseSeries>(1.0 / rate_hz, threads);
    out->phase->append(x.data(), static_cast<std::size_t>(x.shape(0)));
    out->column = allan_column({out->phase.get()}, accelerometer ? "a" : "g", accelerometer, o, "<array>", false);
    out->options = o;
  }
  return out;
}

std::map<std::string, std::shared_ptr<PyAllan>> allan_log_py(const std::string& path,
                                                             const py::object& taus,
                                                             const std::string& kind,
                                                             double confidence,
                                                             double rate_hz,
                                                             const std::string& gaps,
                                                             unsigned threads) {
  AllanLogOptions o = log_options(taus, kind, confidence, threads);
  o.rate_hz = rate_hz;
  o.gaps = kAllanGaps.parse(gaps);
  o.validate();
  AllanLog log;
  Json doc;
  {
    py::gil_scoped_release free;
    log = allan_of_log(path, o);
    doc = allan_to_json(log.columns);
  }
  warn_all(log.warnings);
  std::map<std::string, std::shared_ptr<PyAllan>> out;
  for (AllanColumn& c : log.columns) {
    auto a = std::make_shared<PyAllan>();
    a->json_doc = doc[c.name];
    a->column = std::move(c);
    out[a->column.name] = a;
  }
  return out;
}

std::shared_ptr<PyLog> simulate_py(const py::object& plan,
                                   const std::string& device,
                                   std::uint64_t seed,
                                   double static_hours) {
  DeviceProfile d = load_device(device);
  auto out = std::make_shared<PyLog>();
  if (plan.is_none()) {
    if (!(static_hours > 0 && static_hours * 3600 <= kMaxPlanSeconds))
      throw Error("simulate: give a plan, or static_hours > 0 (the table at rest)", ErrorKind::usage);
    const RatePlan p = make_static_plan(static_hours * 3600);
    py::gil_scoped_release free;
    *out->log = simulate(p, d, SimOptions(seed));
    return out;
  }
  const Json doc = py::isinstance<py::str>(plan) ? read_json_file(plan.cast<std::string>()) : from_python(plan, "plan");
  const std::string source = py::isinstance<py::str>(plan) ? plan.cast<std::string>() : "plan";
  if (py::isinstance<py::str>(plan)) add_input(out->inputs, source);
  if (is_procedure(doc)) {
    const Procedure proc = with_json_errors(source, [&] { return procedure_from_json(doc, source); });
    HandheldOptions o;
    o.seed = seed;
    py::gil_scoped_release free;
    *out->log = simulate_handheld(proc, d, o);
    return out;
  }
  const RatePlan p = plan_from_json(doc, source);
  py::gil_scoped_release free;
  *out->log = simulate(p, d, SimOptions(seed));
  return out;
}

}  // namespace

void bind_analysis(py::module_& m) {
  py::class_<PyAllan, std::shared_ptr<PyAllan>>(
      m, "Allan",
      "An Allan deviation curve with its confidence intervals and the IEEE Std 952 noise terms.\n\n"
      "Arrays: tau_s, adev (the kind asked), adev_low, adev_high, edf, noise_alpha (2 white PM ... -2\n"
      "random-walk FM). terms: the noise terms with their units in their names (deg/s for a gyro:\n"
      "angle_random_walk_deg_rth, bias_instability_dph, rate_random_walk_dph_rth, ...; None where the\n"
      "data cannot give one). to_dict(): the entry of gyrocal allan --json for the column.")
      .def_property_readonly("tau_s", [](const PyAllan& a) { return field(a, &AllanPoint::tau_s, true); })
      .def_property_readonly("adev", [](const PyAllan& a) { return field(a, &AllanPoint::dev, true); })
      .def_property_readonly("adev_low", [](const PyAllan& a) { return field(a, &AllanPoint::dev_low, true); })
      .def_property_readonly("adev_high", [](const PyAllan& a) { return field(a, &AllanPoint::dev_high, true); })
      .def_property_readonly("edf", [](const PyAllan& a) { return field(a, &AllanPoint::edf, true); })
      .def_property_readonly("noise_alpha",
                             [](const PyAllan& a) {
                               const auto& pts = a.column.extra_kind ? a.column.extra : a.column.adev;
                               std::vector<int> v;
                               for (const AllanPoint& p : pts) v.push_back(p.alpha);
                               return py::array_t<int>(static_cast<py::ssize_t>(v.size()), v.data());
                             })
      .def_property_readonly(
          "kind", [](const PyAllan& a) { return a.kind(); },
          "The deviation the arrays hold: overlapping, plain or modified")
      .def_property_readonly("unit",
                             [](const PyAllan& a) { return std::string(a.column.accelerometer ? "m/s^2" : "deg/s"); })
      .def_property_readonly("rate_hz", [](const PyAllan& a) { return a.column.rate_hz; })
      .def_property_readonly("samples", [](const PyAllan& a) { return a.column.samples; })
      .def_property_readonly("terms",
                             [](PyAllan& a) {
                               Json t = Json::object();
                               for (const auto& [k, v] : a.doc().items())
                                 if (!v.is_array() && k != "kind" && k != "unit" && k != "rate_hz" && k != "samples")
                                   t[k] = v;
                               return to_python(t);
                             })
      .def("to_dict", [](PyAllan& a) { return to_python(a.doc()); })
      .def("__repr__", [](const PyAllan& a) {
        return "<gyrocal.Allan " + std::string(a.kind()) + ", " + std::to_string(a.column.adev.size()) + " taus of " +
               std::to_string(a.column.samples) + " samples>";
      });
  m.def("allan", &allan_py, py::arg("x"), py::arg("rate_hz"), py::arg("taus") = "octave",
        py::arg("kind") = "overlapping", py::arg("confidence") = 0.683, py::arg("accelerometer") = false,
        py::arg("threads") = 0u,
        "The Allan deviation of one axis' rate samples x (deg/s; m/s^2 with accelerometer=True) at rate_hz.\n\n"
        "taus: octave, decade, all, or a number of taus per decade. kind: overlapping (default), plain or\n"
        "modified; the noise terms always come from the overlapping deviation at 10 taus per decade, as\n"
        "gyrocal allan reads them, when .terms or .to_dict() first asks for them (the phase, 8 bytes a\n"
        "sample, is kept until then). confidence: of the intervals (0.683: 1 sigma). x is read in place when it\n"
        "is C-contiguous float64, else converted once. The GIL is released.\n"
        "The program's figures for a file come from allan_log(path); on the same samples this function\n"
        "agrees with them to about 1e-15 relative (the phase is summed in one piece here, block by block\n"
        "as the file streams there).");
  m.def("allan_log", &allan_log_py, py::arg("path"), py::arg("taus") = "octave", py::arg("kind") = "overlapping",
        py::arg("confidence") = 0.683, py::arg("rate_hz") = 0.0, py::arg("gaps") = "split", py::arg("threads") = 0u,
        "gyrocal allan on a static log file: a dict of Allan results keyed by column (gx, gy, gz, and ax,\n"
        "ay, az when the log has them), the same numbers as gyrocal allan --json. rate_hz: the nominal\n"
        "rate (default: the median interval); gaps: split (pool the unbroken stretches) or longest.");
  m.def("simulate", &simulate_py, py::arg("plan") = py::none(), py::arg("device") = "paper", py::arg("seed") = 1,
        py::arg("static_hours") = 0.0,
        "Runs a plan on the built-in rate table and MEMS gyro, as gyrocal simulate: a Log.\n\n"
        "plan: a plan file's path or its JSON as a dict: a rate plan (gyrocal plan), or a hand-held\n"
        "procedure (gyrocal plan --procedure); None with static_hours for the table at rest.\n"
        "device: paper, mpu6050, mpu6050-hand, bmi088, or a profile file. The same seed gives the same log.");
}

}  // namespace gyrocal::python
