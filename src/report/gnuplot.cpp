#include "gyrocal/report/gnuplot.hpp"

#include <cerrno>
#include <csignal>
#include <cstring>
#include <filesystem>
#include <map>
#include <pthread.h>
#include <sys/wait.h>
#include <unistd.h>

#include "gyrocal/core/error.hpp"
#include "gyrocal/core/files.hpp"

namespace gyrocal {

namespace {

bool plain_byte(unsigned char c) {
  return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') ||
         std::strchr(" _./+,=:()-", static_cast<char>(c)) != nullptr;
}

std::string folder_of(const std::string& path) {
  const std::string parent = std::filesystem::path(path).parent_path().string();
  return parent.empty() ? "." : parent;
}

enum class Run { done, missing, failed };

// Runs gnuplot in folder on script (given on its standard input); its messages go to standard
// error. No shell is involved.
Run run_gnuplot(const std::string& folder, const std::string& script) {
  int pipe_fds[2];
  if (::pipe(pipe_fds) != 0) return Run::failed;
  const pid_t pid = ::fork();
  if (pid < 0) {
    ::close(pipe_fds[0]);
    ::close(pipe_fds[1]);
    return Run::failed;
  }
  if (pid == 0) {
    for (int sig : {SIGINT, SIGTERM, SIGHUP, SIGPIPE}) ::signal(sig, SIG_DFL);
    ::close(pipe_fds[1]);
    if (::chdir(folder.c_str()) != 0) ::_exit(126);
    ::dup2(pipe_fds[0], 0);
    ::dup2(2, 1);
    ::close(pipe_fds[0]);
    ::execlp("gnuplot", "gnuplot", static_cast<char*>(nullptr));
    ::_exit(127);
  }
  ::close(pipe_fds[0]);
  // gnuplot ending early must not end this program with SIGPIPE: the signal is blocked in this
  // thread while it writes, and one its writes raised is taken before it is unblocked. No
  // disposition of the process changes (another thread's SIGPIPE is its own).
  sigset_t pipe_signal, old_mask, pending;
  sigemptyset(&pipe_signal);
  sigaddset(&pipe_signal, SIGPIPE);
  ::pthread_sigmask(SIG_BLOCK, &pipe_signal, &old_mask);
  sigpending(&pending);
  const bool already_pending = sigismember(&pending, SIGPIPE) == 1;
  std::size_t done = 0;
  bool broken = false;
  while (done < script.size()) {
    const ssize_t n = ::write(pipe_fds[1], script.data() + done, script.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0 && errno == EPIPE) broken = true;
    if (n <= 0) break;
    done += static_cast<std::size_t>(n);
  }
  ::close(pipe_fds[1]);
  if (broken && !already_pending) {
    const timespec now{0, 0};
    while (::sigtimedwait(&pipe_signal, nullptr, &now) < 0 && errno == EINTR) {
    }
  }
  ::pthread_sigmask(SIG_SETMASK, &old_mask, nullptr);
  int status = 0;
  while (::waitpid(pid, &status, 0) < 0 && errno == EINTR) {
  }
  if (WIFEXITED(status) && WEXITSTATUS(status) == 127) return Run::missing;
  return WIFEXITED(status) && WEXITSTATUS(status) == 0 && done == script.size() ? Run::done : Run::failed;
}

}  // namespace

std::string gnuplot_string(std::string_view text) {
  std::string out = "\"";
  for (const char ch : text) {
    const auto c = static_cast<unsigned char>(ch);
    if (plain_byte(c)) {
      out += ch;
    } else {
      out += '\\';
      out += static_cast<char>('0' + ((c >> 6) & 7));
      out += static_cast<char>('0' + ((c >> 3) & 7));
      out += static_cast<char>('0' + (c & 7));
    }
  }
  out += '"';
  return out;
}

std::string plot_with_gnuplot(const GnuplotFiles& files,
                              const std::function<std::string(const PlotFileName&)>& script) {
  OutputBatch batch;
  const std::string folder = folder_of(files.script_path);
  std::map<std::string, std::string> staged;  // path -> temporary file name in folder
  const auto plain_name = [](const std::string& path) { return std::filesystem::path(path).filename().string(); };
  for (const auto& [path, text] : files.data) {
    if (folder_of(path) != folder) throw_usage(path + ": a plot's files must share one folder");
    AtomicFile file(path);
    file.write(text);
    file.commit();
    staged[path] = plain_name(file.staging_path());
  }
  for (const std::string& png : files.pngs) {
    if (folder_of(png) != folder) throw_usage(png + ": a plot's files must share one folder");
    staged[png] = plain_name(batch.reserve(png));
  }
  write_text_file(files.script_path, script([](const std::string& path) { return gnuplot_string(path); }));
  const std::string run_script = script([&](const std::string& path) {
    const auto it = staged.find(path);
    if (it == staged.end()) throw std::logic_error("plot file not declared: " + path);
    return gnuplot_string(it->second);
  });
  std::string note;
  switch (run_gnuplot(folder, run_script)) {
    case Run::done:
      break;
    case Run::missing:
      note = "gnuplot is not installed: wrote the plot data and " + files.script_path +
             " (run it with gnuplot to make the PNGs; scripts/install-deps installs gnuplot)";
      break;
    case Run::failed:
      note = "gnuplot failed on " + files.script_path + "; the plot data files are written";
      break;
  }
  if (!note.empty())
    for (const std::string& png : files.pngs) batch.drop(png);
  batch.commit();
  return note;
}

}  // namespace gyrocal
