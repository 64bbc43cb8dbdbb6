// ByteFile: a file read front to back, mapped with its pages behind given back, or read through a
// buffer.
#include <algorithm>
#include <sys/mman.h>
#include <unistd.h>

#include "gyrocal/core/signals.hpp"

#include "binary_internal.hpp"

namespace gyrocal::internal {

namespace {
constexpr std::uint64_t kKeptBehind = std::uint64_t(8) << 20;
}

ByteFile::ByteFile(const std::string& path) : path_(path), in_(path) {
  in_.complete();
  size_ = in_.size();
  if (size_ > 0) {
    void* m = ::mmap(nullptr, static_cast<std::size_t>(size_), PROT_READ, MAP_PRIVATE, in_.fd(), 0);
    if (m != MAP_FAILED) {
      map_ = static_cast<const std::uint8_t*>(m);
      map_slot_ = register_mapping(m, static_cast<std::size_t>(size_), path);
      ::madvise(m, static_cast<std::size_t>(size_), MADV_SEQUENTIAL);
      return;
    }
  }
  buffer_.resize(1 << 20);
}

ByteFile::~ByteFile() {
  unregister_mapping(map_slot_);
  if (map_) ::munmap(const_cast<std::uint8_t*>(map_), static_cast<std::size_t>(size_));
}

void ByteFile::release_behind() {
  if (offset_ < released_ + 2 * kKeptBehind) return;
  const std::uint64_t page = static_cast<std::uint64_t>(::sysconf(_SC_PAGESIZE));
  const std::uint64_t to = (offset_ - kKeptBehind) / page * page;
  if (to <= released_) return;
  ::madvise(const_cast<std::uint8_t*>(map_) + released_, static_cast<std::size_t>(to - released_), MADV_DONTNEED);
  released_ = to;
}

const std::uint8_t* ByteFile::need(std::size_t n) {
  if (map_) return n <= size_ - std::min(size_, offset_) ? map_ + offset_ : nullptr;
  if (end_ - pos_ >= n) return buffer_.data() + pos_;
  if (n > size_ - std::min(size_, offset_)) return nullptr;  // the file ends first: no read, no allocation
  std::memmove(buffer_.data(), buffer_.data() + pos_, end_ - pos_);
  end_ -= pos_;
  pos_ = 0;
  if (buffer_.size() < n) buffer_.resize(std::max(n, buffer_.size() * 2));
  while (end_ < n) {
    const std::size_t want = std::max(n - end_, std::min<std::size_t>(buffer_.size() - end_, 1 << 20));
    const std::size_t got = in_.read_at(reinterpret_cast<char*>(buffer_.data()) + end_,
                                        std::min(want, buffer_.size() - end_), offset_ + end_);
    end_ += got;
    if (got == 0) return nullptr;
  }
  return buffer_.data() + pos_;
}

std::size_t ByteFile::available() { return static_cast<std::size_t>(size_ - std::min(size_, offset_)); }

void ByteFile::skip(std::size_t n) {
  if (map_) {
    offset_ += n;
    release_behind();
    return;
  }
  if (end_ - pos_ >= n) {
    pos_ += n;
  } else {  // past the buffer: seek
    seek(offset_ + n);
    return;
  }
  offset_ += n;
}

void ByteFile::seek(std::uint64_t offset) {
  if (map_) {
    offset_ = offset;
    // Back before what was given back: those pages come again from the page cache on use.
    if (offset_ < released_)
      released_ = offset_ / static_cast<std::uint64_t>(::sysconf(_SC_PAGESIZE)) *
                  static_cast<std::uint64_t>(::sysconf(_SC_PAGESIZE));
    release_behind();
    return;
  }
  if (offset >= offset_ && offset - offset_ <= end_ - pos_) {
    pos_ += static_cast<std::size_t>(offset - offset_);
    offset_ = offset;
    return;
  }
  offset_ = offset;
  pos_ = end_ = 0;
}

}  // namespace gyrocal::internal
