#include "gyrocal/core/builtin_data.hpp"

#include <string>

#include "gyrocal/core/error.hpp"

namespace gyrocal {

std::string_view builtin_data(std::string_view path) {
  for (const auto& [name, text] : builtin_data_texts())
    if (name == path) return text;
  throw Error("no built-in data file '" + std::string(path) + "'");
}

}  // namespace gyrocal
