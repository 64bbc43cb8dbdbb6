#include "gyrocal/core/signals.hpp"

#include <atomic>
#include <csignal>
#include <cstdint>
#include <cstring>
#include <mutex>
#include <unistd.h>

namespace gyrocal {

namespace {

// Fixed storage, so that a handler needs nothing but unlink(), write() and _exit(), which are
// async-signal-safe.
constexpr int kSlots = 256;
constexpr std::size_t kSlotBytes = 4096;
char g_slot_path[kSlots][kSlotBytes];
std::atomic<bool> g_slot_used[kSlots];
bool g_slot_claimed[kSlots];

constexpr int kMaps = 64;
char g_map_path[kMaps][kSlotBytes];
std::atomic<std::uintptr_t> g_map_start[kMaps], g_map_end[kMaps];  // end 0: the slot is free
std::mutex g_mutex;

void remove_temporaries() {
  for (int i = 0; i < kSlots; ++i)
    if (g_slot_used[i].load()) ::unlink(g_slot_path[i]);
}

extern "C" void remove_temporaries_and_end(int sig) {
  remove_temporaries();
  ::signal(sig, SIG_DFL);
  ::raise(sig);
}

void say(const char* text) {
  const std::size_t n = std::strlen(text);
  [[maybe_unused]] const ssize_t ignored = ::write(STDERR_FILENO, text, n);
}

extern "C" void input_shrank(int sig, siginfo_t* info, void*) {
  const auto at = reinterpret_cast<std::uintptr_t>(info ? info->si_addr : nullptr);
  for (int i = 0; i < kMaps; ++i) {
    const std::uintptr_t end = g_map_end[i].load();
    if (end == 0 || at < g_map_start[i].load() || at >= end) continue;
    remove_temporaries();
    say("gyrocal: error: ");
    say(g_map_path[i]);
    say(": the file shrank while it was read (another program truncated or rewrote it): nothing written\n");
    ::_exit(1);
  }
  // Not in a mapped input: a fault of the program itself, reported as such by the default action.
  remove_temporaries();
  ::signal(sig, SIG_DFL);
  ::raise(sig);
}

int claim(const std::string& path, bool* claimed, int n) {
  if (path.size() >= kSlotBytes) return -1;
  for (int i = 0; i < n; ++i)
    if (!claimed[i]) {
      claimed[i] = true;
      return i;
    }
  return -1;
}

bool g_map_claimed[kMaps];

}  // namespace

void install_output_cleanup_on_signals() {
  for (int sig : {SIGINT, SIGTERM, SIGHUP}) {
    struct sigaction old {};
    if (::sigaction(sig, nullptr, &old) != 0 || old.sa_handler != SIG_DFL) continue;  // keep nohup's SIG_IGN
    struct sigaction action {};
    action.sa_handler = remove_temporaries_and_end;
    sigemptyset(&action.sa_mask);
    ::sigaction(sig, &action, nullptr);
  }
  struct sigaction bus {};
  bus.sa_sigaction = input_shrank;
  bus.sa_flags = SA_SIGINFO;
  sigemptyset(&bus.sa_mask);
  ::sigaction(SIGBUS, &bus, nullptr);
  ::signal(SIGXFSZ, SIG_IGN);
}

int register_temporary(const std::string& path) {
  std::lock_guard lock(g_mutex);
  const int i = claim(path, g_slot_claimed, kSlots);
  if (i < 0) return -1;
  std::memcpy(g_slot_path[i], path.c_str(), path.size() + 1);
  g_slot_used[i].store(true);
  return i;
}

void unregister_temporary(int slot) {
  if (slot < 0) return;
  std::lock_guard lock(g_mutex);
  g_slot_used[slot].store(false);
  g_slot_claimed[slot] = false;
}

int register_mapping(const void* start, std::size_t bytes, const std::string& path) {
  std::lock_guard lock(g_mutex);
  const int i = claim(path, g_map_claimed, kMaps);
  if (i < 0) return -1;
  std::memcpy(g_map_path[i], path.c_str(), path.size() + 1);
  const auto s = reinterpret_cast<std::uintptr_t>(start);
  g_map_start[i].store(s);
  g_map_end[i].store(s + bytes);
  return i;
}

void unregister_mapping(int slot) {
  if (slot < 0) return;
  std::lock_guard lock(g_mutex);
  g_map_end[slot].store(0);
  g_map_claimed[slot] = false;
}

namespace {
volatile std::sig_atomic_t stop_signal = 0;
struct sigaction stop_previous[3];
constexpr int kStopSignals[3] = {SIGINT, SIGTERM, SIGHUP};
void record_stop(int sig) {
  if (stop_signal == 0) stop_signal = sig;
}
}  // namespace

SignalStop::SignalStop() {
  stop_signal = 0;
  for (int k = 0; k < 3; ++k) {
    ::sigaction(kStopSignals[k], nullptr, &stop_previous[k]);
    if (stop_previous[k].sa_handler == SIG_IGN) continue;  // nohup's choice stays
    struct sigaction action {};
    action.sa_handler = record_stop;  // no SA_RESTART: a blocked poll returns EINTR
    sigemptyset(&action.sa_mask);
    ::sigaction(kStopSignals[k], &action, nullptr);
  }
}

SignalStop::~SignalStop() {
  for (int k = 0; k < 3; ++k) ::sigaction(kStopSignals[k], &stop_previous[k], nullptr);
}

int SignalStop::signal() const { return static_cast<int>(stop_signal); }

}  // namespace gyrocal
