// The export registry (export_types.hpp): the one list of the model types that export knows.
#include "export_types.hpp"

#include <fmt/format.h>

#include "export_internal.hpp"

namespace gyrocal {

const std::vector<ExportType>& export_types() {
  static const std::vector<ExportType> types = {linear_export_type(), linear_asym_export_type(), poly_export_type(),
                                                table_export_type(), nn_export_type()};
  return types;
}

const ExportType& export_type_of(const Model& model) {
  const std::string type = model.type();
  for (const ExportType& t : export_types())
    if (t.model == type) return t;
  throw Error("the " + type + " model has no C form");
}

std::vector<std::string> residual_rms_lines(const Eigen::Vector3d& rms) {
  return {
      fmt::format("fit residual RMS (deg/s) x y z: ({:.6f}, {:.6f}, {:.6f}); the model file holds no "
                  "standard errors",
                  rms[0], rms[1], rms[2])};
}

}  // namespace gyrocal
