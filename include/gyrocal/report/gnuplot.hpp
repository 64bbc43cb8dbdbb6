// Plots through gnuplot: the caller writes the data files and a script; run_gnuplot runs it.
#pragma once

#include <string>

namespace gyrocal {

// Runs gnuplot on the script. Returns "" when the plots were made, otherwise why not (gnuplot
// missing, or failed); the script and its data files stay either way.
std::string run_gnuplot(const std::string& script_path);

}  // namespace gyrocal
