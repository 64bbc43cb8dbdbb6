// An input file opened for reading, whatever the path names: a regular file, or a pipe, a FIFO, a
// terminal or another device (/dev/stdin, a named pipe).
//
// A regular file is read where it is: any offset, mapped by the readers that map. Anything else can
// be read once only, so its bytes are kept, as they are read, in an unnamed temporary file (in
// TMPDIR, else /tmp): the first bytes can be looked at to tell the format, and another InputFile
// of the same stream opened while one is still open (the reader after the format check, a second
// pass) reads the same bytes from the start, then goes on with the stream. Once every InputFile of
// a stream is closed, its bytes are gone: a new one reads the stream anew. Only what the readers ask for is taken from
// the stream; complete() takes the rest, for readers that need the whole file (a binary log's
// index, summary or size).
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>
#include <string_view>

namespace gyrocal {

class InputFile {
 public:
  // Opens path (throws Error naming it when it cannot be opened or is a folder) and records it as
  // an input of the run (note_input).
  explicit InputFile(const std::string& path);
  ~InputFile();
  InputFile(const InputFile&) = delete;
  InputFile& operator=(const InputFile&) = delete;
  InputFile(InputFile&& other) noexcept;
  InputFile& operator=(InputFile&&) = delete;

  const std::string& path() const { return path_; }
  // True for a regular file, and for a stream once complete(): size() is then known, and fd() can
  // be mapped or read at any offset.
  bool seekable() const { return seekable_; }
  std::uint64_t size() const { return size_; }
  int fd() const;
  // Up to n of the first bytes (fewer when the input has fewer), without reading past them.
  std::string head(std::size_t n);
  // Up to n bytes from the current position into buffer; 0 at the end. Throws Error on a read error.
  std::size_t read(char* buffer, std::size_t n);
  // Up to n bytes at offset (of a seekable input; of a stream, from what has been kept or read).
  std::size_t read_at(char* buffer, std::size_t n, std::uint64_t offset);
  // The next read() starts at offset (of a stream: one it has kept, or the bytes up to it are
  // read and kept first).
  void seek(std::uint64_t offset) { pos_ = offset; }
  // A stream's remaining bytes taken into its temporary file, which then stands in for it
  // (seekable); nothing for a regular file.
  void complete();

  struct Spool;  // a stream's bytes, shared by its InputFiles (input_file.cpp)

 private:
  std::string path_;
  int fd_ = -1;  // a regular file's own descriptor
  std::shared_ptr<Spool> spool_;
  std::uint64_t pos_ = 0;
  std::uint64_t size_ = 0;
  bool seekable_ = false;
};

}  // namespace gyrocal
