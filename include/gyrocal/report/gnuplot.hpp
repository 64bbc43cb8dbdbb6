// Plots through gnuplot, with no user-supplied text in what gnuplot runs.
//
// A plot's data files and PNGs are written under temporary names (OutputBatch), all in one
// folder; gnuplot runs there with a script that names only those temporary files, so neither a
// file name nor a column name can end a string or start a command. The script kept for the user
// names the final files, each quoted by gnuplot_string. The files move into place with the
// caller's OutputBatch (or at the end of the plot when there is none); PNGs only when gnuplot
// made them.
#pragma once

#include <functional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace gyrocal {

// text as a gnuplot double-quoted string: every byte but letters, digits and " _./+,=:()-" is an
// octal escape (\ooo), so no quote, backslash, backquote, '@', '$', newline or other byte of it
// reaches gnuplot's command line as itself.
std::string gnuplot_string(std::string_view text);

// Gives the quoted name, for the script, of one of the plot's files (given by its path).
using PlotFileName = std::function<std::string(const std::string& path)>;

struct GnuplotFiles {
  std::vector<std::pair<std::string, std::string>> data;  // path, contents
  std::vector<std::string> pngs;                          // paths gnuplot writes
  std::string script_path;                                // the script kept for the user
};

// Writes the data files and the user's script, runs gnuplot on script(temporary names) and keeps
// the PNGs it made. Returns "" when the plots were made, otherwise why not (gnuplot missing, or
// failed); the data files and the script are written either way.
std::string plot_with_gnuplot(const GnuplotFiles& files, const std::function<std::string(const PlotFileName&)>& script);

}  // namespace gyrocal
