// gyrocal's Python module: logs (gyrocal.read_log, gyrocal.Log).
#include <cmath>
#include <mutex>
#include <pybind11/stl.h>

#include "gyrocal/core/error.hpp"
#include "gyrocal/log/timing.hpp"

#include "bindings.hpp"

namespace gyrocal::python {

namespace {

// A view of a column: no copy, its base the Log that owns the numbers.
py::array column_view(const py::object& self, const std::string& name) {
  std::vector<double>& c = self.cast<PyLog&>().log->column(name);
  return py::array_t<double>({static_cast<py::ssize_t>(c.size())}, {static_cast<py::ssize_t>(sizeof(double))}, c.data(),
                             self);
}

constexpr const char* kGyro[3] = {"gx", "gy", "gz"};
constexpr const char* kAccel[3] = {"ax", "ay", "az"};

// Three columns side by side, one row per sample: a new array.
py::array_t<double> rows_of(const RateLog& log, const char* const names[3]) {
  const std::size_t n = log.rows();
  const std::vector<double>* c[3] = {&log.column(names[0]), &log.column(names[1]), &log.column(names[2])};
  py::array_t<double> out({static_cast<py::ssize_t>(n), py::ssize_t{3}});
  double* p = out.mutable_data();
  {
    py::gil_scoped_release free;
    for (std::size_t r = 0; r < n; ++r)
      for (int i = 0; i < 3; ++i) p[3 * r + static_cast<std::size_t>(i)] = (*c[i])[r];
  }
  return out;
}

std::shared_ptr<PyLog> log_from_columns(const py::dict& columns, const std::string& source) {
  auto out = std::make_shared<PyLog>();
  out->log->source = source.empty() ? "<arrays>" : source;
  std::size_t n = 0;
  bool first = true;
  for (const auto& [key, value] : columns) {
    const std::string name = py::str(key);
    const Doubles a = Doubles::ensure(value);
    if (!a || a.ndim() != 1) throw Error("Log: column '" + name + "' must be a one-dimensional array of numbers");
    const auto size = static_cast<std::size_t>(a.shape(0));
    if (!first && size != n)
      throw Error("Log: column '" + name + "' has " + std::to_string(size) + " values, the others " +
                  std::to_string(n));
    n = size, first = false;
    if (out->log->has(name)) throw Error("Log: column '" + name + "' given twice");
    out->log->add_column(name, std::vector<double>(a.data(), a.data() + size));
  }
  for (const char* need : {"gx", "gy", "gz"})
    if (!out->log->has(need)) throw Error(std::string("Log: the columns need ") + need + " (deg/s)");
  return out;
}

double log_rate_hz(const RateLog& log) {
  if (!log.has("t")) return 0;
  const double dt = median_interval_s(log.t_s());
  return dt > 0 ? 1.0 / dt : 0;
}

std::shared_ptr<PyLog> read_log_py(const std::string& path,
                                   const std::optional<std::string>& topic,
                                   const std::optional<int>& instance,
                                   double lsb_per_dps,
                                   double accel_lsb_per_g,
                                   double start_s,
                                   double end_s,
                                   double rate_hz,
                                   const std::vector<std::string>& columns,
                                   unsigned threads) {
  auto out = std::make_shared<PyLog>();
  LogReadOptions o;
  o.gyro_lsb_per_dps = lsb_per_dps;
  o.accel_lsb_per_g = accel_lsb_per_g;
  o.topic = topic.value_or("");
  o.instance = instance.value_or(-1);
  o.start_s = start_s;
  o.end_s = end_s;
  o.rate_hz = rate_hz;
  o.columns = columns;
  o.threads = threads;
  std::mutex lock;
  o.notice = [&](const std::string& message) {
    const std::lock_guard<std::mutex> hold(lock);
    out->notices.push_back(message);
  };
  {
    py::gil_scoped_release free;
    o.validate();
    out->format = log_format_name(detect_log_format(path));
    *out->log = read_log(path, o);
  }
  add_input(out->inputs, path);
  return out;
}

constexpr const char* kLogDoc =
    "A gyro log in columns: t (s), gx, gy, gz (deg/s), and where the log has them wx, wy, wz (true rate,\n"
    "deg/s), ax, ay, az (m/s^2), temp (deg C) and any other column.\n\n"
    "log.gx, log['gx'] are numpy views of the log's own numbers (no copy; writing to them changes the\n"
    "log). log.gyro() and log.accel() are new (n, 3) arrays. Log({'t': t, 'gx': gx, ...}) builds one\n"
    "from arrays (copied once into the log).";

}  // namespace

void bind_log(py::module_& m) {
  py::class_<PyLog, std::shared_ptr<PyLog>>(m, "Log", kLogDoc)
      .def(py::init(&log_from_columns), py::arg("columns"), py::arg("source") = "",
           "A log from a dict of equal-length arrays; gx, gy, gz (deg/s) are required. The arrays are copied.")
      .def_property_readonly(
          "source", [](const PyLog& l) { return l.log->source; }, "The file read, or the source given")
      .def_property_readonly(
          "format", [](const PyLog& l) { return l.format; },
          "The file's format as gyrocal names it (CSV, PX4 ULog, ArduPilot DataFlash, ROS 1 bag, rosbag2 "
          "sqlite3, MCAP, rosbag2 folder), or memory for a Log built from arrays")
      .def_property_readonly(
          "topic", [](const PyLog& l) { return l.log->topic; },
          "A binary log's stream read (ULog topic, DataFlash message, bag topic); '' for CSV")
      .def_property_readonly(
          "names", [](const PyLog& l) { return l.log->names; }, "The column names, in file order")
      .def_property_readonly(
          "rate_hz", [](const PyLog& l) { return log_rate_hz(*l.log); },
          "The sample rate, Hz: 1 / the median interval of t (of the first 10000), 0 without t")
      .def_property_readonly(
          "notices", [](const PyLog& l) { return l.notices; },
          "What the reader said: the stream it chose, the units it converted, channels no sensor gives")
      .def("__len__", [](const PyLog& l) { return l.log->rows(); })
      .def("__contains__", [](const PyLog& l, const std::string& name) { return l.log->has(name); })
      .def("__getitem__", &column_view, py::arg("name"), "The column as a numpy view (no copy)")
      .def(
          "__getattr__",
          [](const py::object& self, const std::string& name) -> py::object {
            if (!self.cast<PyLog&>().log->has(name)) throw py::attribute_error("Log has no column '" + name + "'");
            return column_view(self, name);
          },
          py::arg("name"))
      .def(
          "gyro", [](const PyLog& l) { return rows_of(*l.log, kGyro); }, "gx, gy, gz as a new (n, 3) array, deg/s")
      .def(
          "accel", [](const PyLog& l) { return rows_of(*l.log, kAccel); },
          "ax, ay, az as a new (n, 3) array, m/s^2 (gyrocal.Error when the log has none)")
      .def(
          "save",
          [](const PyLog& l, const std::string& path, const std::string& comment) {
            refuse_inputs(l.inputs, path);
            py::gil_scoped_release free;
            write_log(path, *l.log, comment);
          },
          py::arg("path"), py::arg("comment") = "",
          "Writes the log as gyrocal's CSV (every number in its shortest exact form; nothing at path until "
          "it is whole). gyrocal.Error when path is a file the log was made from.")
      .def("__repr__", [](const PyLog& l) {
        std::string names;
        for (const std::string& n : l.log->names) names += (names.empty() ? "" : ",") + n;
        return "<gyrocal.Log " + l.log->source + ": " + std::to_string(l.log->rows()) + " rows of " + names + ">";
      });
  m.def("read_log", &read_log_py, py::arg("path"), py::arg("topic") = py::none(), py::arg("instance") = py::none(),
        py::arg("lsb_per_dps") = 0.0, py::arg("accel_lsb_per_g") = 0.0, py::arg("start_s") = 0.0,
        py::arg("end_s") = INFINITY, py::arg("rate_hz") = 0.0, py::arg("columns") = std::vector<std::string>{},
        py::arg("threads") = 0u,
        "Reads a log as the program does: CSV, PX4 ULog, ArduPilot DataFlash, ROS 1 bag, rosbag2 (.db3, .mcap\n"
        "or its folder), told by the first bytes.\n\n"
        "topic, instance: a binary log's stream (default: the raw gyro stream; log.notices says which).\n"
        "lsb_per_dps, accel_lsb_per_g: read gx.. and ax.. as raw counts with these sensitivities.\n"
        "start_s, end_s: keep the rows between these times after the first sample, s.\n"
        "rate_hz: a CSV without t gets t = row / rate_hz. columns: the names of a CSV without a header.\n"
        "threads: the cores that parse (0: all). The GIL is released while it reads.\n"
        "Raises gyrocal.Error naming the file and line (or byte offset) of what is wrong.");
}

}  // namespace gyrocal::python
