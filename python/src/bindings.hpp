// gyrocal's Python module: what its parts share.
//
// The module is a thin layer over the library's public API (include/gyrocal/): every number it
// returns is computed by the library, by the code the program runs. numpy arrays come in without a
// copy when they are C-contiguous float64 (forcecast converts anything else once), and the library's
// own columns go out as views whose base is the object that owns them.
#pragma once

#include <memory>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <string>
#include <vector>

#include "gyrocal/core/json.hpp"
#include "gyrocal/log/log.hpp"
#include "gyrocal/models/model.hpp"
#include "gyrocal/segment/plateau.hpp"

namespace gyrocal::python {

namespace py = pybind11;

// An input array as the library reads it: C-contiguous float64, the caller's own memory when it
// is one already, else one converted copy.
using Doubles = py::array_t<double, py::array::c_style | py::array::forcecast>;

// The files an object was made from, as absolute paths: its save() refuses to write over any of
// them, as the program refuses an output that is one of its inputs (check_outputs).
using Inputs = std::vector<std::string>;
void add_input(Inputs& inputs, const std::string& path);
void add_inputs(Inputs& inputs, const Inputs& more);
void refuse_inputs(const Inputs& inputs, const std::string& out);

// A log and what read_log said of it.
struct PyLog {
  std::shared_ptr<RateLog> log = std::make_shared<RateLog>();
  std::string format = "memory";  // log_format_name(), or "memory" for a log built from arrays
  std::vector<std::string> notices;
  Inputs inputs;
};

// A model, and the file it was read from (export states its name and SHA-256, as the program does).
struct PyModel {
  std::shared_ptr<const Model> model;
  std::string name, sha256;
  Inputs inputs;
};

// Plateau means and what the segmentation said.
struct PyMeans {
  PlateauTable table;
  std::vector<std::string> warnings;
  std::string method;
  Inputs inputs;
};

// JSON across the boundary, by Python's json module on the library's own text: doubles keep their
// bits (the text is the shortest that reads back to the same double).
py::object to_python(const Json& doc);
Json from_python(py::handle obj, const std::string& what);

// The (n, 3) shape check every per-sample input makes; name is the argument's.
void require_rows3(const Doubles& a, const std::string& name);
void require_length(const Doubles& a, py::ssize_t n, const std::string& name);

// Issues a Python UserWarning for each message.
void warn_all(const std::vector<std::string>& messages);

void bind_errors(py::module_& m);
void bind_log(py::module_& m);
void bind_models(py::module_& m);
void bind_analysis(py::module_& m);
void bind_export(py::class_<PyModel, std::shared_ptr<PyModel>>& model);

}  // namespace gyrocal::python
