// gyrocal's Python module: the module itself, its error type and the helpers its parts share.
#include <filesystem>
#include <pybind11/stl.h>
#include <regex>

#include "gyrocal/core/error.hpp"
#include "gyrocal/core/files.hpp"
#include "gyrocal/core/version.hpp"

#include "bindings.hpp"

namespace gyrocal::python {

py::object to_python(const Json& doc) { return py::module_::import("json").attr("loads")(doc.dump()); }

Json from_python(py::handle obj, const std::string& what) {
  const std::string text = py::module_::import("json").attr("dumps")(obj).cast<std::string>();
  return parse_json(text, what);
}

namespace {

std::string shape_text(const py::array& a) {
  std::string s = "(";
  for (py::ssize_t i = 0; i < a.ndim(); ++i) s += (i > 0 ? ", " : "") + std::to_string(a.shape(i));
  return s + (a.ndim() == 1 ? ",)" : ")");
}

}  // namespace

void require_rows3(const Doubles& a, const std::string& name) {
  if (a.ndim() != 2 || a.shape(1) != 3)
    throw Error(name + ": expected an (n, 3) array, one row per sample, not one of shape " + shape_text(a));
}

void require_length(const Doubles& a, py::ssize_t n, const std::string& name) {
  if (a.ndim() != 1 || a.shape(0) != n)
    throw Error(name + ": expected " + std::to_string(n) + " values, one a sample, not an array of shape " +
                shape_text(a));
}

void add_input(Inputs& inputs, const std::string& path) {
  if (!path.empty()) inputs.push_back(std::filesystem::absolute(path).string());
}

void add_inputs(Inputs& inputs, const Inputs& more) { inputs.insert(inputs.end(), more.begin(), more.end()); }

void refuse_inputs(const Inputs& inputs, const std::string& out) { check_outputs(inputs, {out}); }

void warn_all(const std::vector<std::string>& messages) {
  for (const std::string& w : messages) PyErr_WarnEx(PyExc_UserWarning, w.c_str(), 1);
}

namespace {

// The place an error names: the library's own when it threw at one, else a "file:line: " start.
void error_place(const Error& e, std::string& file, std::size_t& line) {
  file = e.file();
  line = e.line();
  if (!file.empty()) return;
  static const std::regex at(R"(^([^:\n]+):([0-9]+): )");
  std::smatch match;
  const std::string what = e.what();
  if (std::regex_search(what, match, at)) {
    file = match[1];
    line = std::stoul(match[2]);
    return;
  }
  // "path: message": a file named as a whole
  const std::size_t colon = what.find(": ");
  std::error_code ec;
  if (colon != std::string::npos && colon > 0 && std::filesystem::exists(what.substr(0, colon), ec))
    file = what.substr(0, colon);
}

}  // namespace

void bind_errors(py::module_& m) {
  static py::exception<Error> error(m, "Error", PyExc_ValueError);
  error.doc() =
      "Bad input: a file gyrocal cannot read, a setting out of range, data a computation refuses.\n\n"
      "A ValueError. str(e) is the program's message. Attributes: file (the file named, or None), line\n"
      "(its line, or the 1-based row of an array, or None) and kind ('data' or 'usage').";
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const Error& e) {
      std::string file;
      std::size_t line = 0;
      error_place(e, file, line);
      py::object exc = py::reinterpret_borrow<py::object>(error)(py::str(e.what()));
      exc.attr("file") = file.empty() ? py::object(py::none()) : py::object(py::str(file));
      exc.attr("line") = line == 0 ? py::object(py::none()) : py::object(py::int_(line));
      exc.attr("kind") = py::str(e.kind() == ErrorKind::usage ? "usage" : "data");
      PyErr_SetObject(error.ptr(), exc.ptr());
    }
  });
}

}  // namespace gyrocal::python

PYBIND11_MODULE(_gyrocal, m) {
  using namespace gyrocal::python;
  m.doc() =
      "gyrocal: MEMS gyroscope calibration and compensation, from Python.\n\n"
      "Logs, plateau means, model fits, compensation, Allan deviation, simulation and the export to\n"
      "firmware, with numpy arrays in and out, computed by the same library as the gyrocal program.\n"
      "Rates are deg/s, specific force m/s^2, temperature deg C, time s.";
  m.attr("__version__") = gyrocal::kVersion;
  bind_errors(m);
  bind_log(m);
  bind_models(m);
  bind_analysis(m);
}
