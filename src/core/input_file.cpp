#include "gyrocal/core/input_file.hpp"

#include <algorithm>
#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <fcntl.h>
#include <map>
#include <mutex>
#include <sys/stat.h>
#include <unistd.h>
#include <utility>
#include <vector>

#include "gyrocal/core/error.hpp"
#include "gyrocal/core/files.hpp"

namespace gyrocal {

namespace {

[[noreturn]] void fail(const std::string& path, const std::string& what) {
  throw_at(path, 0, what + ": " + std::strerror(errno));
}

// An unnamed file in TMPDIR (else /tmp), gone when its last descriptor closes.
int unnamed_temporary(const std::string& for_path) {
  const char* env = std::getenv("TMPDIR");
  const std::string folder = env && *env ? env : "/tmp";
#ifdef O_TMPFILE
  const int fd = ::open(folder.c_str(), O_TMPFILE | O_RDWR | O_CLOEXEC, 0600);
  if (fd >= 0) return fd;
#endif
  std::string name = folder + "/.gyrocal-stream-XXXXXX";
  std::vector<char> buffer(name.begin(), name.end());
  buffer.push_back('\0');
  const int t = ::mkstemp(buffer.data());
  if (t < 0) fail(for_path, "cannot make a temporary file in " + folder + " to keep the stream's bytes");
  ::unlink(buffer.data());
  return t;
}

std::size_t pread_all(int fd, char* buffer, std::size_t n, std::uint64_t offset, const std::string& path) {
  std::size_t got = 0;
  while (got < n) {
    const ssize_t k = ::pread(fd, buffer + got, n - got, static_cast<off_t>(offset + got));
    if (k < 0 && errno == EINTR) continue;
    if (k < 0) fail(path, "read error");
    if (k == 0) break;
    got += static_cast<std::size_t>(k);
  }
  return got;
}

}  // namespace

// A stream's bytes as they are read, kept for every InputFile of it in this run.
struct InputFile::Spool {
  std::mutex mutex;
  std::string path;
  int source = -1;  // the stream; closed at its end
  int file = -1;    // the unnamed temporary file with every byte read so far
  std::uint64_t kept = 0;
  bool ended = false;

  Spool() = default;
  Spool(const Spool&) = delete;
  Spool& operator=(const Spool&) = delete;
  ~Spool() {
    if (source >= 0) ::close(source);
    if (file >= 0) ::close(file);
  }

  // Reads from the stream until `want` bytes are kept or it ends. The caller holds the mutex.
  void fill(std::uint64_t want) {
    static constexpr std::size_t kStep = std::size_t(1) << 20;
    std::vector<char> buffer;
    while (!ended && kept < want) {
      buffer.resize(kStep);
      const ssize_t k = ::read(source, buffer.data(), buffer.size());
      if (k < 0 && errno == EINTR) continue;
      if (k < 0) fail(path, "read error");
      if (k == 0) {
        ended = true;
        ::close(source);
        source = -1;
        break;
      }
      std::size_t done = 0;
      while (done < static_cast<std::size_t>(k)) {
        const ssize_t w =
            ::pwrite(file, buffer.data() + done, static_cast<std::size_t>(k) - done, static_cast<off_t>(kept + done));
        if (w < 0 && errno == EINTR) continue;
        if (w < 0) fail(path, "cannot keep the stream's bytes in a temporary file");
        done += static_cast<std::size_t>(w);
      }
      kept += static_cast<std::uint64_t>(k);
    }
  }
};

namespace {

// The spools alive, by the stream's device and inode: one per stream while any InputFile of it
// is open (a reader opened again before the last is closed reads the same bytes; once all are
// closed, a new opening reads the stream anew).
std::mutex g_spools_mutex;
std::map<std::pair<dev_t, ino_t>, std::weak_ptr<InputFile::Spool>>& spools() {
  static std::map<std::pair<dev_t, ino_t>, std::weak_ptr<InputFile::Spool>> map;
  return map;
}

}  // namespace

InputFile::InputFile(const std::string& path) : path_(path) {
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0) fail(path, "cannot open for reading");
  if (S_ISDIR(st.st_mode)) throw_at(path, 0, "is a folder, not a file to read");
  note_input(path);
  if (S_ISREG(st.st_mode)) {
    fd_ = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
    if (fd_ < 0) fail(path, "cannot open for reading");
    struct stat opened {};
    if (::fstat(fd_, &opened) != 0) fail(path, "cannot read");
    size_ = static_cast<std::uint64_t>(opened.st_size);
    seekable_ = true;
    return;
  }
  std::lock_guard lock(g_spools_mutex);
  std::weak_ptr<Spool>& entry = spools()[{st.st_dev, st.st_ino}];
  spool_ = entry.lock();
  if (!spool_) {
    auto s = std::make_shared<Spool>();
    s->path = path;
    s->source = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
    if (s->source < 0) fail(path, "cannot open for reading");
    s->file = unnamed_temporary(path);
    spool_ = s;
    entry = s;
  }
  std::lock_guard spool_lock(spool_->mutex);
  if (spool_->ended) {
    seekable_ = true;
    size_ = spool_->kept;
  }
}

InputFile::~InputFile() {
  if (fd_ >= 0) ::close(fd_);
}

InputFile::InputFile(InputFile&& other) noexcept
    : path_(std::move(other.path_)),
      fd_(std::exchange(other.fd_, -1)),
      spool_(std::move(other.spool_)),
      pos_(other.pos_),
      size_(other.size_),
      seekable_(other.seekable_) {}

int InputFile::fd() const { return spool_ ? spool_->file : fd_; }

std::size_t InputFile::read_at(char* buffer, std::size_t n, std::uint64_t offset) {
  if (!spool_) return pread_all(fd_, buffer, n, offset, path_);
  std::lock_guard lock(spool_->mutex);
  spool_->fill(offset + n);
  if (offset >= spool_->kept) return 0;
  return pread_all(spool_->file, buffer, static_cast<std::size_t>(std::min<std::uint64_t>(n, spool_->kept - offset)),
                   offset, path_);
}

std::size_t InputFile::read(char* buffer, std::size_t n) {
  const std::size_t got = read_at(buffer, n, pos_);
  pos_ += got;
  return got;
}

std::string InputFile::head(std::size_t n) {
  std::string s(n, '\0');
  s.resize(read_at(s.data(), n, 0));
  return s;
}

void InputFile::complete() {
  if (!spool_) return;
  std::lock_guard lock(spool_->mutex);
  spool_->fill(UINT64_MAX);
  size_ = spool_->kept;
  seekable_ = true;
}

}  // namespace gyrocal
