// Plateau means: one row per constant-rate plateau of a rate-table run (the paper's Table 1).
//
// File (CSV): axis,rate_dps,n,gx,gy,gz,sd_gx,sd_gy,sd_gz,wx,wy,wz[,t_start_s,t_end_s]. `axis` is
// the sensor axis (x, y, z) the rotating frame is aligned with; for a zero-rate plateau, the
// frame whose series it belongs to. gx..gz are mean raw outputs and sd_* their sample standard
// deviations (deg/s); wx..wz the mean true rate of the table's outer/middle/inner frames (deg/s).
#pragma once

#include <Eigen/Core>
#include <cmath>
#include <cstddef>
#include <string>
#include <vector>

#include "gyrocal/core/stats.hpp"

namespace gyrocal {

struct Plateau {
  int axis = 0;                                          // 0, 1, 2 for x, y, z
  double rate_dps = 0;                                   // commanded rate about that axis
  std::size_t n = 0;                                     // samples averaged
  Eigen::Vector3d raw_dps = Eigen::Vector3d::Zero();     // mean gx, gy, gz
  Eigen::Vector3d raw_sd_dps = Eigen::Vector3d::Zero();  // their standard deviations
  Eigen::Vector3d true_dps = Eigen::Vector3d::Zero();    // mean wx, wy, wz
  double t_start_s = NAN, t_end_s = NAN;                 // samples averaged lie in [start, end]
};

struct PlateauTable {
  std::string source;  // the file or run the means came from, for messages
  std::vector<Plateau> rows;
  // The source, or "plateau means" when there is none.
  std::string label() const { return source.empty() ? "plateau means" : source; }
};

void write_means(const std::string& path, const PlateauTable& table, const std::string& comment = "");
PlateauTable read_means(const std::string& path);
PlateauTable parse_means(const std::string& text, const std::string& source);

}  // namespace gyrocal
