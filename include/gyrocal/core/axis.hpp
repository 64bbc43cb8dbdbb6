// The three sensor axes by index (0, 1, 2) and by letter (x, y, z), as every file and table
// names them.
#pragma once

#include <string>

namespace gyrocal {

inline constexpr int kAxes = 3;

// 'x', 'y' or 'z' for axis 0, 1 or 2.
constexpr char axis_letter(int axis) { return "xyz"[axis]; }
// The same as a string ("x"), for JSON keys and column names.
inline std::string axis_name(int axis) { return std::string(1, axis_letter(axis)); }

}  // namespace gyrocal
