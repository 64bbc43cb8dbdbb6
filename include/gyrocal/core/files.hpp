// Reading and writing files, shared by every stage.
//
// Output files are written through AtomicFile: the data goes to a temporary file beside the
// target, which replaces the target only when commit() succeeds, so a failed run never leaves a
// half-written file and never touches an existing one. Numbers are formatted with std::to_chars,
// shortest form that reads back to the same double.
#pragma once

#include <cstdio>
#include <string>
#include <string_view>
#include <vector>

namespace gyrocal {

// The whole file as a string; throws Error naming the file when it cannot be read.
std::string read_text_file(const std::string& path);

class AtomicFile {
 public:
  explicit AtomicFile(std::string path);
  AtomicFile(const AtomicFile&) = delete;
  AtomicFile& operator=(const AtomicFile&) = delete;
  ~AtomicFile();  // removes the temporary file unless committed

  void write(std::string_view text);
  void put(char c) { write(std::string_view(&c, 1)); }
  void commit();  // flush, close, rename over the target
  const std::string& path() const { return path_; }

 private:
  std::string path_;
  std::string tmp_path_;
  std::FILE* file_ = nullptr;
  bool committed_ = false;
};

// Writes text to path atomically.
void write_text_file(const std::string& path, std::string_view text);

// Appends each line of comment as "# line\n", the comment lines that open gyrocal's CSV files
// (nothing for an empty comment; a final newline adds no empty line).
void append_comment(std::string& out, std::string_view comment);

// Appends the shortest decimal form of value that reads back exactly ("0.01", "-1.5e-09").
void append_number(std::string& out, double value);
// The same value, faster for the common case of a decimal with at most 6 fraction digits
// (printed from its integer count of millionths); any other value goes to append_number. Both
// read back to exactly the same double.
void append_csv_number(std::string& out, double value);
// Appends value rounded to a multiple of resolution (for example 1e-6), in shortest form.
void append_rounded(std::string& out, double value, double resolution);

}  // namespace gyrocal
