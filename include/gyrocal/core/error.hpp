// gyrocal::Error: the one exception type for bad input from outside (files, flags).
//
// Every message names where the problem is (file and line when there is one) and what was
// expected. The library throws it; only the command-line program catches it, prints it and exits
// with the status of its kind (1 for bad data or a failed computation, 2 for bad usage).
#pragma once

#include <cstddef>
#include <stdexcept>
#include <string>
#include <utility>

namespace gyrocal {

enum class ErrorKind { data, usage };

class Error : public std::runtime_error {
 public:
  explicit Error(const std::string& what, ErrorKind kind = ErrorKind::data) : std::runtime_error(what), kind_(kind) {}
  // An error at a place in a file (throw_at): the file and its line (0: the file as a whole).
  Error(const std::string& what, std::string file, std::size_t line)
      : std::runtime_error(what), kind_(ErrorKind::data), file_(std::move(file)), line_(line) {}
  ErrorKind kind() const noexcept { return kind_; }
  // Where, when the error was thrown at a place (throw_at); empty and 0 otherwise.
  const std::string& file() const noexcept { return file_; }
  std::size_t line() const noexcept { return line_; }

 private:
  ErrorKind kind_;
  std::string file_;
  std::size_t line_ = 0;
};

// "file:line: message", or "file: message" when line is 0.
[[noreturn]] void throw_at(const std::string& file, std::size_t line, const std::string& message);
[[noreturn]] void throw_usage(const std::string& message);

}  // namespace gyrocal
