#include "gyrocal/core/files.hpp"

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <unistd.h>

#include "gyrocal/core/error.hpp"

namespace gyrocal {

std::string read_text_file(const std::string& path) {
  std::FILE* f = std::fopen(path.c_str(), "rb");
  if (!f) throw_at(path, 0, std::string("cannot open for reading: ") + std::strerror(errno));
  std::string text;
  char buffer[1 << 16];
  std::size_t n;
  while ((n = std::fread(buffer, 1, sizeof buffer, f)) > 0) text.append(buffer, n);
  const bool failed = std::ferror(f);
  std::fclose(f);
  if (failed) throw_at(path, 0, "read error");
  return text;
}

AtomicFile::AtomicFile(std::string path) : path_(std::move(path)) {
  // The temporary file sits beside the target so that rename() stays within one file system.
  tmp_path_ = path_ + ".tmp." + std::to_string(::getpid());
  file_ = std::fopen(tmp_path_.c_str(), "wb");
  if (!file_) throw_at(path_, 0, std::string("cannot open for writing: ") + std::strerror(errno));
  std::setvbuf(file_, nullptr, _IOFBF, 1 << 20);
}

AtomicFile::~AtomicFile() {
  if (!committed_) {
    if (file_) std::fclose(file_);
    std::remove(tmp_path_.c_str());
  }
}

void AtomicFile::write(std::string_view text) {
  if (text.empty()) return;
  if (std::fwrite(text.data(), 1, text.size(), file_) != text.size())
    throw_at(path_, 0, std::string("write failed: ") + std::strerror(errno));
}

void AtomicFile::commit() {
  const bool ok = std::fflush(file_) == 0;
  const bool closed = std::fclose(file_) == 0;
  file_ = nullptr;
  if (!ok || !closed) throw_at(path_, 0, std::string("write failed: ") + std::strerror(errno));
  if (std::rename(tmp_path_.c_str(), path_.c_str()) != 0)
    throw_at(path_, 0, std::string("cannot replace the file: ") + std::strerror(errno));
  committed_ = true;
}

void write_text_file(const std::string& path, std::string_view text) {
  AtomicFile file(path);
  file.write(text);
  file.commit();
}

void append_number(std::string& out, double value) {
  char buffer[32];
  const auto result = std::to_chars(buffer, buffer + sizeof buffer, value);
  out.append(buffer, result.ptr);
}

void append_csv_number(std::string& out, double value) {
  // n / 1e6 is the double nearest n millionths, so when it equals value the decimal digits of n
  // (with the point six places in) read back to value exactly.
  if (std::abs(value) < 9e9) {
    const double scaled = value * 1e6;
    const long long n = std::llround(scaled);
    if (static_cast<double>(n) / 1e6 == value && !(n == 0 && std::signbit(value))) {
      char text[32];
      int pos = sizeof text;
      unsigned long long a = n < 0 ? static_cast<unsigned long long>(-n) : static_cast<unsigned long long>(n);
      unsigned long long whole = a / 1000000;
      unsigned fraction = static_cast<unsigned>(a % 1000000);
      if (fraction != 0) {
        int places = 6;
        while (fraction % 10 == 0) fraction /= 10, --places;
        for (int i = 0; i < places; ++i, fraction /= 10) text[--pos] = static_cast<char>('0' + fraction % 10);
        text[--pos] = '.';
      }
      do text[--pos] = static_cast<char>('0' + whole % 10);
      while ((whole /= 10) > 0);
      if (n < 0) text[--pos] = '-';
      out.append(text + pos, sizeof text - static_cast<std::size_t>(pos));
      return;
    }
  }
  append_number(out, value);
}

void append_rounded(std::string& out, double value, double resolution) {
  // Dividing by the reciprocal of a decimal resolution (1e6 for 1e-6) gives the double nearest
  // the rounded decimal, which to_chars prints in its short form.
  const double scale = 1.0 / resolution;
  double rounded = std::round(value * scale) / scale;
  if (rounded == 0.0) rounded = 0.0;  // no "-0"
  append_number(out, rounded);
}

void append_comment(std::string& out, std::string_view comment) {
  std::size_t start = 0;
  while (start < comment.size()) {
    std::size_t nl = comment.find('\n', start);
    if (nl == std::string_view::npos) nl = comment.size();
    out += "# ";
    out += comment.substr(start, nl - start);
    out += '\n';
    start = nl + 1;
  }
}

}  // namespace gyrocal
