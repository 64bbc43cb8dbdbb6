// The production line's batch (batch/batch.hpp).
#include "gyrocal/batch/batch.hpp"

#include <atomic>
#include <cerrno>
#include <chrono>
#include <cstring>
#include <fcntl.h>
#include <filesystem>
#include <fmt/format.h>
#include <glob.h>
#include <mutex>
#include <set>
#include <signal.h>
#include <unistd.h>

#include "gyrocal/batch/results_db.hpp"
#include "gyrocal/core/error.hpp"
#include "gyrocal/core/parallel.hpp"
#include "gyrocal/core/sha256.hpp"
#include "gyrocal/core/signals.hpp"

namespace gyrocal {

namespace fs = std::filesystem;

namespace {

constexpr const char* kStaging = ".gyrocal-staging";

std::string host_name() {
  char buf[256] = {};
  if (::gethostname(buf, sizeof buf - 1) != 0) return "localhost";
  return buf;
}

void write_synced(const fs::path& path, const std::string& text) {
  const int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0644);
  if (fd < 0) throw Error(fmt::format("{}: cannot create: {}", path.string(), std::strerror(errno)));
  std::size_t at = 0;
  while (at < text.size()) {
    const ssize_t n = ::write(fd, text.data() + at, text.size() - at);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) {
      const int e = errno;
      ::close(fd);
      throw Error(fmt::format("{}: cannot write: {}", path.string(), std::strerror(e)));
    }
    at += static_cast<std::size_t>(n);
  }
  const bool synced = ::fsync(fd) == 0;
  if (::close(fd) != 0 || !synced)
    throw Error(fmt::format("{}: cannot write: {}", path.string(), std::strerror(errno)));
}

void sync_folder(const fs::path& dir) {
  const int fd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (fd >= 0) {
    ::fsync(fd);
    ::close(fd);
  }
}

// The staging folders this host left behind (a process that was killed): removed.
void remove_stale_staging(const fs::path& staging, const std::string& host) {
  std::error_code ec;
  if (!fs::is_directory(staging, ec)) return;
  for (const auto& entry : fs::directory_iterator(staging, ec)) {
    const std::string name = entry.path().filename().string();
    if (!name.starts_with(host + "-")) continue;
    const std::size_t dash = name.find('-', host.size() + 1);
    const long pid = std::strtol(name.c_str() + host.size() + 1, nullptr, 10);
    if (dash == std::string::npos || pid <= 0) continue;
    if (::kill(static_cast<pid_t>(pid), 0) == 0 || errno == EPERM) continue;  // alive
    fs::remove_all(entry.path(), ec);
  }
}

// The record of a unit beside its outputs (unit.json), for a reader without the database.
Json unit_record(const BatchSpec& spec, const UnitResult& u, const std::string& station, const std::string& finished) {
  Json j = {{"format", "gyrocal.unit/1"},
            {"serial", u.serial},
            {"verdict", u.pass ? "pass" : "fail"},
            {"reason", u.reason},
            {"station", station},
            {"finished_utc", finished},
            {"spec_sha256", spec.sha256},
            {"log", {{"path", u.log_path}, {"sha256", u.input_sha256}, {"bytes", u.input_bytes}}},
            {"limits", Json::array()},
            {"parameters", Json::array()},
            {"warnings", u.warnings}};
  for (const LimitVerdict& v : u.verdicts) {
    Json l = {{"figure", v.figure}, {"unit", v.unit}, {"value", v.value}, {"margin", v.margin}, {"pass", v.pass}};
    if (std::isfinite(v.min)) l["min"] = v.min;
    if (std::isfinite(v.max)) l["max"] = v.max;
    if (v.standard_error) l["standard_error"] = *v.standard_error;
    if (v.margin_sigma) l["margin_sigma"] = *v.margin_sigma;
    j["limits"].push_back(l);
  }
  for (const UnitParameter& p : u.parameters) {
    Json q = {{"name", p.name}, {"value", p.value}, {"unit", p.unit}};
    if (p.standard_error) q["standard_error"] = *p.standard_error;
    j["parameters"].push_back(q);
  }
  return j;
}

// Writes the unit's folder whole, by one rename; returns it, with each output's (kind, path).
std::string write_unit_folder(
    const fs::path& out_dir, const fs::path& staging, const UnitResult& u, const std::string& record, RunRecord& run) {
  const fs::path final_dir = out_dir / u.serial / u.input_sha256.substr(0, 12);
  fs::create_directories(staging);
  for (const UnitOutput& o : u.outputs) write_synced(staging / o.file_name, o.text);
  write_synced(staging / "unit.json", record);
  sync_folder(staging);
  fs::create_directories(final_dir.parent_path());
  // A folder there already is a run killed between its rename and its commit, or another batch's
  // of the same input (two stations on a shared folder): the same input gives the same outputs.
  // It goes aside, then away; the rename is tried again while another batch does the same.
  for (int attempt = 0;; ++attempt) {
    std::error_code ec;
    fs::rename(staging, final_dir, ec);
    if (!ec) break;
    if (attempt == 20 || (ec != std::errc::directory_not_empty && ec != std::errc::file_exists))
      throw Error(fmt::format("{}: cannot move the unit's folder into place: {}", final_dir.string(), ec.message()));
    const fs::path old = fmt::format("{}.old{}", staging.string(), attempt);
    fs::rename(final_dir, old, ec);
    fs::remove_all(old, ec);
  }
  sync_folder(final_dir.parent_path());
  for (const UnitOutput& o : u.outputs) run.output_paths.emplace_back(o.kind, (final_dir / o.file_name).string());
  return final_dir.string();
}

}  // namespace

Shard parse_shard(const std::string& text) {
  const std::size_t slash = text.find('/');
  Shard s;
  char* end = nullptr;
  const long i = slash == std::string::npos ? 0 : std::strtol(text.c_str(), &end, 10);
  const bool i_ok = slash != std::string::npos && end == text.c_str() + slash;
  const long n = i_ok ? std::strtol(text.c_str() + slash + 1, &end, 10) : 0;
  if (!i_ok || *end != '\0' || n < 1 || n > 1000000 || i < 1 || i > n)
    throw Error(fmt::format("--shard takes i/n with 1 <= i <= n (share i of n), not '{}'", text), ErrorKind::usage);
  s.index = static_cast<std::size_t>(i - 1);
  s.count = static_cast<std::size_t>(n);
  return s;
}

bool in_shard(const std::string& log_path, const Shard& shard) {
  std::uint64_t h = 14695981039346656037ULL;
  for (const unsigned char c : fs::path(log_path).filename().string()) h = (h ^ c) * 1099511628211ULL;
  return h % shard.count == shard.index;
}

std::vector<std::string> expand_log_patterns(const std::vector<std::string>& patterns) {
  std::vector<std::string> out;
  std::set<std::string> seen;
  for (const std::string& p : patterns) {
    glob_t g{};
    const int rc = ::glob(p.c_str(), GLOB_ERR, nullptr, &g);
    std::vector<std::string> found;
    if (rc == 0)
      for (std::size_t k = 0; k < g.gl_pathc; ++k) found.emplace_back(g.gl_pathv[k]);
    ::globfree(&g);
    if (found.empty()) throw Error(fmt::format("--logs {}: no file matches", p), ErrorKind::usage);
    std::sort(found.begin(), found.end());
    for (std::string& f : found)
      if (seen.insert(f).second) out.push_back(std::move(f));
  }
  return out;
}

BatchSummary run_batch(const BatchSpec& spec, const BatchOptions& o) {
  const auto started = std::chrono::steady_clock::now();
  BatchSummary sum;
  sum.station = o.station.empty() ? host_name() : o.station;
  sum.logs = o.logs.size();
  ResultsDb db(o.db);
  db.prepare(spec);
  const std::set<std::string> done = db.done_inputs(spec.sha256);
  const std::string host = host_name();
  const fs::path out_dir = o.out_dir;
  const fs::path staging_root = out_dir / kStaging;
  if (!o.out_dir.empty()) {
    fs::create_directories(staging_root);
    remove_stale_staging(staging_root, host);
  }
  std::vector<std::string> todo;
  for (const std::string& log : o.logs) {
    if (!in_shard(log, o.shard)) continue;
    ++sum.in_shard;
    todo.push_back(log);
  }
  const SignalStop stop;
  std::mutex lock;
  std::atomic<std::size_t> staged{0};
  parallel_for(todo.size(), thread_count(o.jobs), [&](std::size_t k) {
    if (stop.signal() != 0) return;
    const auto [sha, bytes] = [&]() -> std::pair<std::string, std::size_t> {
      try {
        return file_digest(todo[k]);
      } catch (const Error&) {
        return {"", 0};
      }
    }();
    if (!sha.empty() && done.contains(sha)) {
      const std::lock_guard g(lock);
      ++sum.skipped;
      return;
    }
    const std::string begun = utc_now();
    UnitResult u = calibrate_unit(spec, todo[k], sha);
    if (u.input_sha256.empty()) u.input_sha256 = sha256_hex("unreadable:" + todo[k]);
    u.input_bytes = bytes;
    const std::string finished = utc_now();
    RunRecord run{&u, sum.station, begun, finished, "", {}};
    const std::string record = unit_record(spec, u, sum.station, finished).dump(2) + "\n";
    const std::lock_guard g(lock);
    const auto write_start = std::chrono::steady_clock::now();
    if (!o.out_dir.empty() && !u.serial.empty()) {
      const fs::path staging = staging_root / fmt::format("{}-{}-{}", host, ::getpid(), staged++);
      run.out_dir = write_unit_folder(out_dir, staging, u, record, run);
    }
    const bool added = db.add_run(spec, run);
    ++sum.calibrated;
    sum.unit_seconds += u.seconds;
    sum.read_s += u.read_s;
    sum.fit_s += u.fit_s;
    sum.outputs_s += u.outputs_s;
    sum.write_s += std::chrono::duration<double>(std::chrono::steady_clock::now() - write_start).count();
    if (!added)
      ++sum.already;
    else if (u.pass)
      ++sum.passed;
    else
      ++sum.failed;
    if (o.on_unit) o.on_unit(u, added);
  });
  sum.signal = stop.signal();
  sum.stopped = sum.signal != 0 && sum.skipped + sum.calibrated < sum.in_shard;
  sum.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
  return sum;
}

}  // namespace gyrocal
