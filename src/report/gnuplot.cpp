#include "gyrocal/report/gnuplot.hpp"

#include <cstdlib>

namespace gyrocal {

std::string run_gnuplot(const std::string& script) {
  if (std::system("command -v gnuplot >/dev/null 2>&1") != 0)
    return "gnuplot is not installed: wrote the plot data and " + script +
           " (run it with gnuplot to make the PNGs; scripts/install-deps installs gnuplot)";
  std::string quoted = "'";
  for (char c : script) quoted += c == '\'' ? std::string("'\\''") : std::string(1, c);
  quoted += "'";
  if (std::system(("gnuplot " + quoted + " 2>&1").c_str()) != 0)
    return "gnuplot failed on " + script + "; the plot data files are written";
  return "";
}

}  // namespace gyrocal
