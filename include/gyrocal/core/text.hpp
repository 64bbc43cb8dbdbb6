// Small text helpers shared by the readers of lists on the command line and in files.
#pragma once

#include <string>
#include <string_view>
#include <vector>

namespace gyrocal {

// The items of a separated list ("outer, middle" -> "outer", "middle"), each with the blanks
// (spaces and tabs) around it removed; an empty text gives no items, an empty item stays ("").
std::vector<std::string> split_list(std::string_view text, char separator = ',');

}  // namespace gyrocal
