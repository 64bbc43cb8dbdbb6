// File input and output shared by every stage.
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

// Appends the shortest decimal form of value that reads back exactly ("0.01", "-1.5e-09").
void append_number(std::string& out, double value);
// The same value, faster for the common case of a decimal with at most 6 fraction digits
// (printed from its integer count of millionths); any other value goes to append_number. Both
// read back to exactly the same double.
void append_csv_number(std::string& out, double value);
// Appends value rounded to a multiple of resolution (for example 1e-6), in shortest form.
void append_rounded(std::string& out, double value, double resolution);

// Reserves room for n values in v and, for large ones, asks for transparent huge pages before
// the memory is first touched: it then faults in 2 MiB at a time instead of 4 KiB, which is most
// of the cost of filling a large array on machines where page faults are dear.
void reserve_huge_pages(std::vector<double>& v, std::size_t n);
// The same advice for n doubles at p, not yet touched.
void advise_huge_pages(double* p, std::size_t n);

// n doubles in memory mapped for them alone, asking for transparent huge pages and faulted in
// with one call (MADV_POPULATE_WRITE where the kernel has it) rather than a trap per 4 KiB page.
// Contents start at zero. Move-only.
class DoubleBuffer {
 public:
  DoubleBuffer() = default;
  explicit DoubleBuffer(std::size_t n);
  DoubleBuffer(DoubleBuffer&& other) noexcept;
  DoubleBuffer& operator=(DoubleBuffer&& other) noexcept;
  DoubleBuffer(const DoubleBuffer&) = delete;
  DoubleBuffer& operator=(const DoubleBuffer&) = delete;
  ~DoubleBuffer();
  double* data() { return data_; }
  const double* data() const { return data_; }
  std::size_t size() const { return size_; }
  // Grows to n doubles keeping the contents, by remapping rather than copying; the new part
  // faults in as it is first used.
  void grow(std::size_t n);

 private:
  double* data_ = nullptr;
  std::size_t size_ = 0, bytes_ = 0;
};

}  // namespace gyrocal
