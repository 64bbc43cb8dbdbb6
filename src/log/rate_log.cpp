// RateLog: columns by name, and the file lines of its rows.
#include <algorithm>

#include "gyrocal/core/error.hpp"
#include "gyrocal/log/log.hpp"

namespace gyrocal {

int RateLog::index(std::string_view name) const {
  for (std::size_t i = 0; i < names.size(); ++i)
    if (names[i] == name) return static_cast<int>(i);
  return -1;
}

const std::vector<double>& RateLog::column(std::string_view name) const {
  const int i = index(name);
  if (i < 0) throw_at(source, 0, "the log has no column '" + std::string(name) + "'");
  return columns[static_cast<std::size_t>(i)];
}

std::vector<double>& RateLog::column(std::string_view name) {
  return const_cast<std::vector<double>&>(static_cast<const RateLog&>(*this).column(name));
}

const std::vector<double>& RateLog::raw_dps(int axis) const {
  static const char* const names[] = {"gx", "gy", "gz"};
  return column(names[axis]);
}

const std::vector<double>& RateLog::true_dps(int axis) const {
  static const char* const names[] = {"wx", "wy", "wz"};
  return column(names[axis]);
}

std::size_t RateLog::line_of(std::size_t row) const {
  if (line_marks.empty()) return 0;
  auto it = std::upper_bound(line_marks.begin(), line_marks.end(), row,
                             [](std::size_t r, const auto& mark) { return r < mark.first; });
  if (it == line_marks.begin()) return 0;
  --it;
  return it->second + (row - it->first);
}

void RateLog::add_column(std::string name, std::vector<double> values) {
  names.push_back(std::move(name));
  columns.push_back(std::move(values));
}

}  // namespace gyrocal
