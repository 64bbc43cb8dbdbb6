// What the program does on a signal, so that a run that is stopped leaves nothing half-written.
//
// The library never installs a handler itself: the program calls install_output_cleanup_on_signals()
// once (apps/main.cpp), and a process embedding the library keeps its own signal handling. The
// registries below work either way: they only record what a handler would need.
#pragma once

#include <cstddef>
#include <string>

namespace gyrocal {

// Installs the handlers:
// - SIGINT, SIGTERM, SIGHUP: every registered temporary output file is removed, and the program
//   ends by the signal (a handler the process ignores, as under nohup, stays ignored);
// - SIGBUS, raised when a mapped input shrinks while it is read (another program truncated it):
//   the temporary files are removed, "gyrocal: error: FILE: the file shrank while it was read"
//   is written, and the program exits 1;
// - SIGXFSZ is ignored, so that a file-size limit (ulimit -f) fails the write with EFBIG, which
//   the writer reports as any write error.
void install_output_cleanup_on_signals();

// While it lives, SIGINT, SIGTERM and SIGHUP do not end the program: they are recorded, for a loop
// that keeps what it has (gyrocal record) to end cleanly; the handlers before it come back after.
// A signal the process ignores stays ignored. One at a time.
class SignalStop {
 public:
  SignalStop();
  ~SignalStop();
  SignalStop(const SignalStop&) = delete;
  SignalStop& operator=(const SignalStop&) = delete;
  int signal() const;  // the first signal received, 0 before one
};

// A temporary output file the handlers remove; -1 when the registry is full or the path too long
// (the file is then still removed by every other way out).
int register_temporary(const std::string& path);
void unregister_temporary(int slot);

// A mapped input, [start, start + bytes), so that SIGBUS inside it names the file; -1 when full.
int register_mapping(const void* start, std::size_t bytes, const std::string& path);
void unregister_mapping(int slot);

}  // namespace gyrocal
