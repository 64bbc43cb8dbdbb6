#include "gyrocal/core/files.hpp"

#include <algorithm>
#include <array>
#include <atomic>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <fcntl.h>
#include <filesystem>
#include <fmt/format.h>
#include <mutex>
#include <sys/stat.h>
#include <unistd.h>
#include <utility>

#include "gyrocal/core/error.hpp"
#include "gyrocal/core/input_file.hpp"
#include "gyrocal/core/signals.hpp"

namespace gyrocal {

namespace {

bool is_input(const struct stat& st);

std::string parent_folder(const std::string& path) {
  const std::string parent = std::filesystem::path(path).parent_path().string();
  return parent.empty() ? std::string(".") : parent;
}

// The path with every symlink followed (up to 40), existing or not at the end.
std::string follow_symlinks(const std::string& path) {
  std::string p = path;
  for (int i = 0; i < 40; ++i) {
    struct stat st {};
    if (::lstat(p.c_str(), &st) != 0 || !S_ISLNK(st.st_mode)) return p;
    std::vector<char> buffer(static_cast<std::size_t>(st.st_size > 0 ? st.st_size : 255) + 2);
    const ssize_t n = ::readlink(p.c_str(), buffer.data(), buffer.size() - 1);
    if (n < 0) throw_at(path, 0, std::string("cannot read the symlink: ") + std::strerror(errno));
    const std::string link(buffer.data(), static_cast<std::size_t>(n));
    p = link.starts_with('/') ? link : (std::filesystem::path(parent_folder(p)) / link).string();
  }
  throw_at(path, 0, "too many levels of symbolic links");
}

// What an output path names.
struct Target {
  enum class Kind { replace, in_place, standard_output } kind = Kind::replace;
  std::string file;  // the regular file to replace (symlinks followed)
  bool exists = false;
  struct stat st {};
};

Target resolve_output(const std::string& path) {
  Target t;
  if (path == "-") {
    t.kind = Target::Kind::standard_output;
    return t;
  }
  if (path.empty()) throw_usage("an output path is empty");
  t.file = follow_symlinks(path);
  if (::stat(t.file.c_str(), &t.st) == 0) {
    t.exists = true;
    if (S_ISDIR(t.st.st_mode)) throw_usage(path + ": is a folder, not a file to write");
    if (!S_ISREG(t.st.st_mode)) t.kind = Target::Kind::in_place;
    if (is_input(t.st)) throw_usage(path + ": is an input of this run; inputs are never overwritten");
  }
  return t;
}

// Creates a new temporary file beside for_path's target, named ".gyrocal-PID-N.tmp" (short, so
// that any valid target name works, and with no character that needs quoting); returns its
// descriptor, and its path in full.
int create_temporary(const std::string& target, const std::string& for_path, std::string& full) {
  static std::atomic<unsigned> counter{0};
  const std::string folder = parent_folder(target);
  for (int attempt = 0; attempt < 1000; ++attempt) {
    const std::string name = ".gyrocal-" + std::to_string(::getpid()) + "-" + std::to_string(counter++) + ".tmp";
    full = folder == "." ? name : folder + "/" + name;
    const int fd = ::open(full.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0666);
    if (fd >= 0) return fd;
    if (errno != EEXIST) throw_at(for_path, 0, std::string("cannot open for writing: ") + std::strerror(errno));
  }
  throw_at(for_path, 0, "cannot create a temporary file beside it");
}

// Files written and waiting for the batch's commit.
struct Pending {
  std::string path;     // as given
  std::string staging;  // the temporary file
  std::string target;   // the file it replaces
  int slot = -1;
  bool keep_mode = false;  // give it the old file's permission bits at commit (written by another program)
};
struct BatchState {
  std::vector<Pending> pending;
  std::vector<std::string> folders;  // created for this run: removed when empty after a failure
};
BatchState* g_batch = nullptr;

// Inputs of the run (the outermost OutputBatch), by device and inode.
std::mutex g_input_mutex;
std::vector<std::pair<dev_t, ino_t>> g_inputs;

bool is_input(const struct stat& st) {
  std::lock_guard lock(g_input_mutex);
  return std::find(g_inputs.begin(), g_inputs.end(), std::make_pair(st.st_dev, st.st_ino)) != g_inputs.end();
}

void keep_old_mode(const std::string& staging, const std::string& target) {
  struct stat st {};
  if (::stat(target.c_str(), &st) == 0 && S_ISREG(st.st_mode)) {
    ::chmod(staging.c_str(), st.st_mode & 07777);
    [[maybe_unused]] const int ignored = ::chown(staging.c_str(), st.st_uid, st.st_gid);  // best effort
  }
}

void move_into_place(const Pending& p) {
  if (p.keep_mode) keep_old_mode(p.staging, p.target);
  if (std::rename(p.staging.c_str(), p.target.c_str()) != 0)
    throw_at(p.path, 0, std::string("cannot replace the file: ") + std::strerror(errno));
  unregister_temporary(p.slot);
}

void remove_pending(const Pending& p) {
  ::unlink(p.staging.c_str());
  unregister_temporary(p.slot);
}

}  // namespace

void note_input(const std::string& path) {
  struct stat st {};
  if (!g_batch || path.empty() || path == "-" || ::stat(path.c_str(), &st) != 0) return;
  std::lock_guard lock(g_input_mutex);
  g_inputs.resize(g_inputs.size() + 1);
  g_inputs.back().first = st.st_dev;
  g_inputs.back().second = st.st_ino;
}

bool same_file(const std::string& a, const std::string& b) {
  struct stat sa {
  }, sb{};
  return ::stat(a.c_str(), &sa) == 0 && ::stat(b.c_str(), &sb) == 0 && sa.st_dev == sb.st_dev && sa.st_ino == sb.st_ino;
}

void check_outputs(const std::vector<std::string>& inputs, const std::vector<std::string>& outputs) {
  int to_stdout = 0;
  for (std::size_t i = 0; i < outputs.size(); ++i) {
    const std::string& out = outputs[i];
    if (out.empty()) continue;
    if (out == "-") {
      if (++to_stdout > 1) throw_usage("two outputs are '-': standard output can take one");
      continue;
    }
    for (const std::string& in : inputs)
      if (!in.empty() && (in == out || same_file(in, out)))
        throw_usage("the output '" + out + "' is the input '" + in + "': inputs are never overwritten");
    // Two outputs that do not exist yet are one file when their spellings resolve alike.
    const auto norm = [](const std::string& p) {
      return std::filesystem::weakly_canonical(std::filesystem::absolute(follow_symlinks(p))).string();
    };
    for (std::size_t j = 0; j < i; ++j)
      if (!outputs[j].empty() && outputs[j] != "-" && (same_file(outputs[j], out) || norm(outputs[j]) == norm(out)))
        throw_usage("the outputs '" + outputs[j] + "' and '" + out + "' are one file");
  }
}

std::string read_text_file(const std::string& path, std::size_t max_bytes) {
  InputFile in(path);
  std::string text;
  char buffer[1 << 16];
  std::size_t n;
  while ((n = in.read(buffer, sizeof buffer)) > 0) {
    if (text.size() + n > max_bytes)
      throw_at(path, 0,
               fmt::format("more than {} MiB: expected a text file of gyrocal's (a model, a plan, plateau means); is "
                           "this the right file?",
                           max_bytes >> 20));
    text.append(buffer, n);
  }
  return text;
}

AtomicFile::AtomicFile(std::string path) : path_(std::move(path)) {
  const Target t = resolve_output(path_);
  switch (t.kind) {
    case Target::Kind::standard_output:
      to_stdout_ = true;
      file_ = stdout;
      return;
    case Target::Kind::in_place:
      in_place_ = true;
      staging_ = path_;
      file_ = std::fopen(path_.c_str(), "wb");
      if (!file_) throw_at(path_, 0, std::string("cannot open for writing: ") + std::strerror(errno));
      return;
    case Target::Kind::replace:
      break;
  }
  target_ = t.file;
  // The temporary file sits beside the target so that rename() stays within one file system.
  const int fd = create_temporary(target_, path_, staging_);
  slot_ = register_temporary(staging_);
  if (t.exists) {  // the replacement keeps the old file's permission bits and, where allowed, owner
    ::fchmod(fd, t.st.st_mode & 07777);
    [[maybe_unused]] const int ignored = ::fchown(fd, t.st.st_uid, t.st.st_gid);
  }
  file_ = ::fdopen(fd, "wb");
  if (!file_) {
    ::close(fd);
    ::unlink(staging_.c_str());
    unregister_temporary(slot_);
    throw_at(path_, 0, std::string("cannot open for writing: ") + std::strerror(errno));
  }
  std::setvbuf(file_, nullptr, _IOFBF, 1 << 20);
}

AtomicFile::~AtomicFile() {
  if (committed_) return;
  if (to_stdout_) return;
  if (file_) std::fclose(file_);
  if (!in_place_) {
    ::unlink(staging_.c_str());
    unregister_temporary(slot_);
  }
}

void AtomicFile::write(std::string_view text) {
  if (text.empty()) return;
  if (std::fwrite(text.data(), 1, text.size(), file_) != text.size())
    throw_at(path_, 0, std::string("write failed: ") + std::strerror(errno));
}

void AtomicFile::commit() { finish(g_batch != nullptr); }

void AtomicFile::commit_alone() { finish(false); }

void AtomicFile::finish(bool with_batch) {
  if (to_stdout_) {
    if (std::fflush(stdout) != 0 || std::ferror(stdout))
      throw_at("standard output", 0, std::string("write failed: ") + std::strerror(errno));
    committed_ = true;
    return;
  }
  const bool ok = std::fflush(file_) == 0;
  const bool closed = std::fclose(file_) == 0;
  file_ = nullptr;
  if (!ok || !closed) throw_at(path_, 0, std::string("write failed: ") + std::strerror(errno));
  committed_ = true;
  if (in_place_) return;
  Pending p{path_, staging_, target_, slot_, false};
  if (with_batch) {
    g_batch->pending.push_back(std::move(p));
    return;
  }
  try {
    move_into_place(p);
  } catch (...) {
    remove_pending(p);
    throw;
  }
}

void write_text_file(const std::string& path, std::string_view text) {
  AtomicFile file(path);
  file.write(text);
  file.commit();
}

OutputBatch::OutputBatch() : root_(g_batch == nullptr) {
  if (root_) g_batch = new BatchState();
}

OutputBatch::~OutputBatch() {
  if (!root_) return;
  if (!committed_) {
    for (const Pending& p : g_batch->pending) remove_pending(p);
    for (auto it = g_batch->folders.rbegin(); it != g_batch->folders.rend(); ++it) ::rmdir(it->c_str());
  }
  delete g_batch;
  g_batch = nullptr;
  std::lock_guard lock(g_input_mutex);
  g_inputs.clear();
}

void OutputBatch::commit() {
  if (!root_) return;
  std::vector<Pending>& pending = g_batch->pending;
  while (!pending.empty()) {
    move_into_place(pending.front());
    pending.erase(pending.begin());
  }
  committed_ = true;
}

std::string OutputBatch::reserve(const std::string& path) {
  const Target t = resolve_output(path);
  if (t.kind != Target::Kind::replace) throw_usage(path + ": a plot is written to a file, not to a device or '-'");
  Pending p{path, "", t.file, -1, true};
  ::close(create_temporary(t.file, path, p.staging));
  p.slot = register_temporary(p.staging);
  g_batch->pending.push_back(p);
  return p.staging;
}

void make_output_folder(const std::string& path) {
  namespace fs = std::filesystem;
  std::error_code ec;
  if (fs::is_directory(path, ec)) return;
  // Each folder created, outermost first, so that a failed run removes them innermost first.
  std::vector<std::string> created;
  for (fs::path p = fs::path(path); !p.empty() && !fs::exists(p, ec); p = p.parent_path()) {
    created.insert(created.begin(), p.string());
    if (p == p.parent_path()) break;
  }
  fs::create_directories(path, ec);
  if (ec) throw_at(path, 0, "cannot create the folder: " + ec.message());
  if (g_batch) g_batch->folders.insert(g_batch->folders.end(), created.begin(), created.end());
}

void OutputBatch::drop(const std::string& path) {
  std::vector<Pending>& pending = g_batch->pending;
  for (auto it = pending.begin(); it != pending.end(); ++it)
    if (it->path == path) {
      remove_pending(*it);
      pending.erase(it);
      return;
    }
}

}  // namespace gyrocal
