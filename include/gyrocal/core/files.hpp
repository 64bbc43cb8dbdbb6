// Reading and writing files, shared by every stage.
//
// Every output goes through AtomicFile. What it does depends on what the path names:
// - a new or existing regular file: the data goes to a hidden temporary file beside it
//   (".gyrocal-PID-N.tmp"), which replaces the file only when commit() succeeds, keeping the old
//   file's permission bits; a failed or interrupted run never leaves a half-written file and
//   never touches an existing one;
// - a symlink: the same for the file it points to, so the symlink stays a symlink;
// - a character device, a FIFO, a socket or a terminal (/dev/null, a named pipe): opened and
//   written in place, never replaced;
// - "-": standard output.
// A path that is an input of the run (note_input, within an OutputBatch) is refused, as a usage
// error.
//
// While an OutputBatch is alive, commit() only completes the temporary file; the batch moves all
// of them into place at once, or removes all of them, so that a verb writing several files writes
// all of them or none. With the program's signal handlers (core/signals.hpp), SIGINT, SIGTERM and
// SIGHUP remove every temporary file before the program ends. Numbers are formatted with std::to_chars, shortest form
// that reads back to the same double.
#pragma once

#include <cstddef>
#include <cstdio>
#include <string>
#include <string_view>
#include <vector>

namespace gyrocal {

// The whole file as a string; throws Error naming the file when it cannot be read or holds more
// than max_bytes (a model from /dev/zero is refused at once, not read until memory runs out).
// The file is recorded as an input (note_input); a pipe or FIFO is read through an InputFile.
inline constexpr std::size_t kMaxTextFileBytes = std::size_t(64) << 20;
std::string read_text_file(const std::string& path, std::size_t max_bytes = kMaxTextFileBytes);

// Records path as an input of the run, while an OutputBatch is alive: no output of the batch may
// then replace it. Paths that do not exist are ignored.
void note_input(const std::string& path);

// Throws a usage error, before anything is read, when an output is the same file as an input
// (also through a symlink, a hard link or another spelling of the path) or as another output, or
// when two outputs are "-". Empty paths are skipped.
void check_outputs(const std::vector<std::string>& inputs, const std::vector<std::string>& outputs);

// True when the two paths name one existing file.
bool same_file(const std::string& a, const std::string& b);

class AtomicFile {
 public:
  explicit AtomicFile(std::string path);
  AtomicFile(const AtomicFile&) = delete;
  AtomicFile& operator=(const AtomicFile&) = delete;
  ~AtomicFile();  // removes the temporary file unless committed

  void write(std::string_view text);
  void put(char c) { write(std::string_view(&c, 1)); }
  void commit();  // flush, close, and move into place (at once, or with the OutputBatch)
  // The same at once, whatever the batch: for a diagnostic written because the verb fails (the
  // static intervals a refused hand-held fit found), which the batch would otherwise remove.
  void commit_alone();
  const std::string& path() const { return path_; }
  // Where the data is until it is in place: the temporary file, or path() when written in place.
  const std::string& staging_path() const { return staging_; }

 private:
  std::string path_;
  std::string target_;   // the regular file replaced (the symlink's target for a symlink)
  std::string staging_;  // the temporary file, or the path itself in place
  std::FILE* file_ = nullptr;
  bool in_place_ = false;
  bool to_stdout_ = false;
  bool committed_ = false;
  int slot_ = -1;  // the temporary file's entry in the list the signal handler removes
  void finish(bool with_batch);
};

// Writes text to path atomically.
void write_text_file(const std::string& path, std::string_view text);

// All outputs of one verb: files committed while a batch is alive are moved into place by the
// batch's commit(), or removed when the batch ends without it. A batch made while another is
// alive joins it: the outermost commits.
class OutputBatch {
 public:
  OutputBatch();
  OutputBatch(const OutputBatch&) = delete;
  OutputBatch& operator=(const OutputBatch&) = delete;
  ~OutputBatch();
  void commit();
  // A temporary file for path that another program (gnuplot) is to write, beside path's target;
  // moved into place with the batch, unless dropped. Its file name has no character that needs
  // quoting.
  std::string reserve(const std::string& path);
  void drop(const std::string& path);  // forgets a reserved path and removes what was written there

 private:
  bool root_;
  bool committed_ = false;
};

// Creates the folder (and its parents) when missing. While an OutputBatch is alive, the folders
// created are removed again when the batch ends without commit() and they are empty.
void make_output_folder(const std::string& path);

}  // namespace gyrocal
