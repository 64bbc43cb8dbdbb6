// The export registry: what deploy knows of each model type, beside the model registry
// (models/registry.cpp). Each model type's entry is in src/deploy/form_TYPE.cpp, the one file of
// deploy that names the model's class; the headers, the parameter files and the measurements ask
// the entry and know no concrete model. A new model type adds its file and its line in
// export_types.cpp.
#pragma once

#include <Eigen/Core>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "gyrocal/core/error.hpp"
#include "gyrocal/deploy/export.hpp"
#include "gyrocal/models/model.hpp"

namespace gyrocal {

struct ExportType {
  std::string model;  // the model type's name, Model::type()
  // The model in one numeric form (q31 from int16 counts at lsb_per_dps > 0). Throws Error when
  // the model cannot be put in it, saying why.
  std::unique_ptr<Compensator> (*make)(const Model& model, Numeric numeric, double lsb_per_dps) = nullptr;
  // The raw outputs the model was calibrated over, where it holds them (a table's knots); nullptr:
  // a linear map, valid at any rate.
  ExportRange (*calibrated_range)(const Model& model) = nullptr;
  // Golden inputs of the model's own, after the common ones (the middle of each blind band).
  void (*more_golden_inputs)(const Model& model, std::vector<Eigen::Vector3d>& inputs) = nullptr;
  // The fit's statistics, as lines of the header's comment; none: "no fit statistics".
  std::vector<std::string> (*fit_lines)(const Model& model) = nullptr;
  // Lines the form's kernel adds to the header's accuracy (the network's tanh).
  std::vector<std::string> (*accuracy_notes)(Numeric numeric) = nullptr;
  // The raw output at zero rate, for a model that holds it (its bias); nullptr: found by Newton's
  // method on the model.
  Eigen::Vector3d (*zero_rate_output)(const Model& model) = nullptr;
  // The header's parts besides the gyro's compensation (the accelerometer part of a hand-held
  // calibration), after the interface; "" when the model has none. upper: the prefix in capitals.
  std::string (*more_parts)(const Model& model, const ExportOptions& options, const std::string& upper) = nullptr;
  // Flight stacks: the range the dropped part is measured over, when the model says (nullptr:
  // export_range), and what the stack's offsets drop, as lines, with the exact share of the rate
  // where it is known (a negative share: the measured one is given).
  ExportRange (*stack_range)(const Model& model, const ExportOptions& options) = nullptr;
  double (*stack_dropped)(const Model& model, std::vector<std::string>& lines) = nullptr;
  // What the model adds to "the TYPE model's nonlinearity" in the list of what a stack drops.
  const char* nonlinearity_note = "";
};

// Every model type that export knows, and the entry of one model (an Error names a type with none).
const std::vector<ExportType>& export_types();
const ExportType& export_type_of(const Model& model);

// The model as its class: the entry's one cast, checked.
template <class M>
const M& model_as(const Model& model) {
  const auto* m = dynamic_cast<const M*>(&model);
  if (m == nullptr) throw Error("internal: the export entry of '" + model.type() + "' was given another model class");
  return *m;
}

// An entry's make: the real form Real<R> for f32 and f64, Fixed for q31, of the model class M.
template <template <class> class Real, class Fixed, class M>
std::unique_ptr<Compensator> make_form(const Model& model, Numeric numeric, double lsb_per_dps) {
  const M& m = model_as<M>(model);
  switch (numeric) {
    case Numeric::f64:
      return std::make_unique<Real<double>>(m);
    case Numeric::f32:
      return std::make_unique<Real<float>>(m);
    case Numeric::q31:
      return std::make_unique<Fixed>(m, lsb_per_dps);
  }
  throw Error("internal: unknown numeric form");
}

// The entries, one per file of src/deploy/form_*.cpp.
ExportType linear_export_type();
ExportType linear_asym_export_type();
ExportType poly_export_type();
ExportType table_export_type();
ExportType nn_export_type();

}  // namespace gyrocal
