// The paper's network plots, written next to a model file through gnuplot:
//   BASE-regression.png   network output against target for the training, validation and test
//                         subsets and all together, with R and the least-squares line (deg/s)
//   BASE-performance.png  MSE per epoch of the three subsets on a log scale, best validation
//                         epoch marked
// The data files (BASE-regression.dat, BASE-performance.dat) and the gnuplot script
// (BASE-plots.gp) are always written; without gnuplot the result says so.
#pragma once

#include <string>
#include <vector>

#include "gyrocal/core/stats.hpp"
#include "gyrocal/models/nn.hpp"

namespace gyrocal {

struct PlotResult {
  std::vector<std::string> files;  // everything written
  std::string note;                // empty, or why no PNG was made
};

PlotResult write_nn_plots(const NnFit& fit, const std::string& base);

}  // namespace gyrocal
