#include "gyrocal/core/error.hpp"

namespace gyrocal {

void throw_at(const std::string& file, std::size_t line, const std::string& message) {
  std::string what;
  what.reserve(file.size() + message.size() + 24);
  what.append(file);
  if (line > 0) what.append(":").append(std::to_string(line));
  what.append(": ").append(message);
  throw Error(what, file, line);
}

void throw_usage(const std::string& message) { throw Error(message, ErrorKind::usage); }

}  // namespace gyrocal
