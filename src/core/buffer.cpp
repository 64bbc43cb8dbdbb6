#include "gyrocal/core/buffer.hpp"

#include <algorithm>
#include <cstdint>
#include <new>
#include <sys/mman.h>

namespace gyrocal {

void reserve_huge_pages(std::vector<double>& v, std::size_t n) {
  v.reserve(n);
  advise_huge_pages(v.data(), n);
}

void advise_huge_pages([[maybe_unused]] double* p, [[maybe_unused]] std::size_t n) {
#ifdef MADV_HUGEPAGE
  const std::size_t bytes = n * sizeof(double);
  constexpr std::size_t huge = std::size_t(2) << 20;
  if (p && bytes >= 4 * huge) {
    const auto first = (reinterpret_cast<std::uintptr_t>(p) + huge - 1) & ~(huge - 1);
    const auto last = (reinterpret_cast<std::uintptr_t>(p) + bytes) & ~(huge - 1);
    if (last > first) ::madvise(reinterpret_cast<void*>(first), last - first, MADV_HUGEPAGE);
  }
#endif
}

DoubleBuffer::DoubleBuffer(std::size_t n) : size_(n) {
  constexpr std::size_t huge = std::size_t(2) << 20;
  bytes_ = std::max<std::size_t>(n * sizeof(double), 1);
  if (bytes_ >= 4 * huge) bytes_ = (bytes_ + huge - 1) / huge * huge;
  void* p = ::mmap(nullptr, bytes_, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
  if (p == MAP_FAILED) throw std::bad_alloc();
  data_ = static_cast<double*>(p);
  if (bytes_ >= 4 * huge) {
#ifdef MADV_HUGEPAGE
    ::madvise(p, bytes_, MADV_HUGEPAGE);
#endif
#ifdef MADV_POPULATE_WRITE
    ::madvise(p, bytes_, MADV_POPULATE_WRITE);  // best effort: pages fault in on first use otherwise
#endif
  }
}

void DoubleBuffer::grow(std::size_t n) {
  if (n <= size_) return;
  if (!data_) {
    *this = DoubleBuffer(n);
    return;
  }
  constexpr std::size_t huge = std::size_t(2) << 20;
  std::size_t bytes = n * sizeof(double);
  if (bytes >= 4 * huge) bytes = (bytes + huge - 1) / huge * huge;
  if (bytes > bytes_) {
    void* p = ::mremap(data_, bytes_, bytes, MREMAP_MAYMOVE);
    if (p == MAP_FAILED) throw std::bad_alloc();
#ifdef MADV_HUGEPAGE
    if (bytes >= 4 * huge) ::madvise(p, bytes, MADV_HUGEPAGE);
#endif
    data_ = static_cast<double*>(p);
    bytes_ = bytes;
  }
  size_ = n;
}

DoubleBuffer::DoubleBuffer(DoubleBuffer&& o) noexcept : data_(o.data_), size_(o.size_), bytes_(o.bytes_) {
  o.data_ = nullptr;
  o.size_ = o.bytes_ = 0;
}

DoubleBuffer& DoubleBuffer::operator=(DoubleBuffer&& o) noexcept {
  if (this != &o) {
    if (data_) ::munmap(data_, bytes_);
    data_ = o.data_;
    size_ = o.size_;
    bytes_ = o.bytes_;
    o.data_ = nullptr;
    o.size_ = o.bytes_ = 0;
  }
  return *this;
}

DoubleBuffer::~DoubleBuffer() {
  if (data_) ::munmap(data_, bytes_);
}

}  // namespace gyrocal
