// What the export's files share apart from their public interface.
#pragma once

#include <Eigen/Core>
#include <string>

#include "gyrocal/core/random.hpp"
#include "gyrocal/deploy/export.hpp"

namespace gyrocal {

// A raw output drawn uniformly from the range.
Eigen::Vector3d uniform_in(const ExportRange& range, Rng& rng);
// "(+1.5, -2, +0.25)": a vector in one number format.
std::string vec3(const Eigen::Vector3d& v, const char* format = "{:+.6g}");

}  // namespace gyrocal
