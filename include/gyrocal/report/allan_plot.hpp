// The Allan deviation plot: every column's curve with its intervals and its fitted noise model
// on log-log axes, through gnuplot.
#pragma once

#include <string>
#include <vector>

#include "gyrocal/noise/allan.hpp"

namespace gyrocal {

// Returns "" or why no PNG was made. Writes the PNG and, beside it, the PNG's name without its
// extension plus .dat (the curves) and .gp (the script); those two stay either way.
std::string write_allan_plot(const std::vector<AllanColumn>& columns, const std::string& png_path);

}  // namespace gyrocal
