// gyrocal's Python module: Model.export_c, Model.export_px4, Model.export_ardupilot.
#include "gyrocal/deploy/export.hpp"

#include <pybind11/stl.h>

#include "bindings.hpp"

namespace gyrocal::python {

namespace {

ExportOptions export_options(const PyModel& m, double lsb_per_dps, double accel_lsb_per_g, double range_dps) {
  ExportOptions o;
  o.lsb_per_dps = lsb_per_dps;
  o.accel_lsb_per_g = accel_lsb_per_g;
  o.range_dps = range_dps;
  o.model_name = m.name;
  o.model_sha256 = m.sha256;
  return o;
}

std::string export_c_py(const PyModel& m,
                        const std::string& numeric,
                        const std::string& prefix,
                        double lsb_per_dps,
                        double accel_lsb_per_g,
                        double range_dps,
                        const std::string& header_name,
                        std::size_t test_inputs,
                        std::uint64_t seed) {
  ExportOptions o = export_options(m, lsb_per_dps, accel_lsb_per_g, range_dps);
  o.numeric = parse_numeric(numeric);
  o.prefix = prefix;
  o.header_name = header_name;
  o.test_inputs = test_inputs;
  o.seed = seed;
  o.validate();
  check_c_prefix(o.prefix);
  py::gil_scoped_release free;
  return export_c_header(*m.model, o).text;
}

std::string export_params_py(const PyModel& m,
                             FlightStack stack,
                             const std::string& device,
                             long long device_id,
                             double lsb_per_dps,
                             double accel_lsb_per_g,
                             double range_dps,
                             double max_dropped_percent,
                             double max_dropped_dps,
                             bool allow_partial) {
  ExportOptions o = export_options(m, lsb_per_dps, accel_lsb_per_g, range_dps);
  o.device_id = device_id;
  o.validate();
  ParameterFile p;
  std::string note;
  {
    py::gil_scoped_release free;
    p = export_parameters(*m.model, stack, o, device);
    note = check_dropped(p, stack, max_dropped_percent, max_dropped_dps, allow_partial);
  }
  warn_all({note});
  return p.text;
}

constexpr const char* kParamsDoc =
    "The flight stack's parameter file as text, as gyrocal export --format {} writes it: the gyro offsets\n"
    "in rad/s (and a hand-held model's accelerometer offsets and scales, a thermal model's curve).\n"
    "What the stack cannot hold (scale, misalignment, nonlinearity) is issued as a UserWarning; beyond\n"
    "max_dropped_percent of the rate (or max_dropped_dps over the range, when given) it raises\n"
    "gyrocal.Error unless allow_partial. device: named in the file's comment; device_id: px4, a thermal\n"
    "model's CAL_GYRO0_ID.";

}  // namespace

void bind_export(py::class_<PyModel, std::shared_ptr<PyModel>>& model) {
  model.def("export_c", &export_c_py, py::kw_only(), py::arg("numeric") = "f32", py::arg("prefix") = "gyrocal",
            py::arg("lsb_per_dps") = 0.0, py::arg("accel_lsb_per_g") = 0.0, py::arg("range_dps") = 0.0,
            py::arg("header_name") = "", py::arg("test_inputs") = std::size_t{20000}, py::arg("seed") = 1,
            "The self-contained C header's text, as gyrocal export --format c writes it.\n\n"
            "numeric: f32, f64 or q31 (int16 counts to int32 rates in 2^-16 deg/s; needs lsb_per_dps,\n"
            "LSB/(deg/s)). prefix: the C names' (PREFIX_compensate ...). range_dps: the valid raw output,\n"
            "+- deg/s (default: the model's own). header_name: the header's file name for its first line\n"
            "(default PREFIX.h). A model loaded from a file is named with its SHA-256, as the program does.\n"
            "Raises gyrocal.Error when the form misses its tolerance against the library.");
  for (const FlightStack stack : {FlightStack::px4, FlightStack::ardupilot}) {
    const std::string name = to_string(stack);
    std::string doc = kParamsDoc;
    doc.replace(doc.find("{}"), 2, name);
    model.def(("export_" + name).c_str(),
              [stack](const PyModel& m, const std::string& device, long long device_id, double lsb_per_dps,
                      double accel_lsb_per_g, double range_dps, double max_dropped_percent, double max_dropped_dps,
                      bool allow_partial) {
                return export_params_py(m, stack, device, device_id, lsb_per_dps, accel_lsb_per_g, range_dps,
                                        max_dropped_percent, max_dropped_dps, allow_partial);
              },
              py::kw_only(), py::arg("device") = "", py::arg("device_id") = -1, py::arg("lsb_per_dps") = 0.0,
              py::arg("accel_lsb_per_g") = 0.0, py::arg("range_dps") = 0.0,
              py::arg("max_dropped_percent") = kDefaultMaxDroppedPercent, py::arg("max_dropped_dps") = 0.0,
              py::arg("allow_partial") = false, doc.c_str());
  }
}

}  // namespace gyrocal::python
