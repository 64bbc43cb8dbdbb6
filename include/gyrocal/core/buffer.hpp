// Memory for large arrays of samples: transparent huge pages for std::vector, and a buffer of
// doubles mapped for itself alone that grows by remapping instead of copying.
#pragma once

#include <cstddef>
#include <vector>

namespace gyrocal {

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
