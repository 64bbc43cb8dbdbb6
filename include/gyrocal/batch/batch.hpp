// A production line's batch: every log of a station calibrated by one spec, in parallel, each
// unit's outputs and record kept, nothing lost (docs/production.md).
//
// Per unit (calibrate_unit on a worker thread):
// - a unit whose input (SHA-256 of the log) has a run under this spec in the database is skipped;
// - the outputs are written to a staging folder, each file synced, and the folder moved in one
//   rename to OUT_DIR/SERIAL/INPUT12 (the log's SHA-256, first 12 hex digits): a unit's folder is
//   whole or absent; a changed log of the same serial is a new folder and a new run, never an
//   overwrite;
// - then the run and its rows are committed in one transaction.
// A process killed at any point (SIGKILL included) leaves committed runs as they are and, at
// most, a staging folder that the next run on this host removes; rerun, it does what is missing.
// SIGINT, SIGTERM and SIGHUP finish the units under way and start no other.
#pragma once

#include <cstddef>
#include <functional>
#include <string>
#include <vector>

#include "gyrocal/batch/spec.hpp"
#include "gyrocal/batch/unit.hpp"

namespace gyrocal {

struct Shard {
  std::size_t index = 0, count = 1;  // share index of count (0-based)
};
// "i/n" with 1 <= i <= n (as a Slurm array task or GNU parallel's slot counts): share i - 1 of n.
Shard parse_shard(const std::string& text);
// Whether a log belongs to a shard: by a hash (FNV-1a, 64 bits) of its file name, so that a share
// does not change when other logs are added or the folder is mounted elsewhere.
bool in_shard(const std::string& log_path, const Shard& shard);

// The logs the patterns name (glob(3), each sorted; a pattern without wildcards is a file), in
// order, each once. Throws a usage Error for a pattern that matches nothing.
std::vector<std::string> expand_log_patterns(const std::vector<std::string>& patterns);

struct BatchOptions {
  std::vector<std::string> logs;  // the logs, expanded
  std::string db;                 // SQLite path or PostgreSQL URL
  std::string out_dir;            // empty: no files, the database only
  unsigned jobs = 1;              // worker threads (0: every core)
  Shard shard;
  std::string station;  // written with each run; empty: the host name
  // Called as each unit ends, one call at a time (added false: another process had it first).
  std::function<void(const UnitResult& unit, bool added)> on_unit;
};

struct BatchSummary {
  std::size_t logs = 0, in_shard = 0, skipped = 0, calibrated = 0, passed = 0, failed = 0, already = 0;
  bool stopped = false;  // by a signal, before every unit was done
  int signal = 0;
  double seconds = 0, unit_seconds = 0;  // wall time; the units' own times summed, of which:
  double read_s = 0, fit_s = 0, outputs_s = 0;
  double write_s = 0;  // the units' folders written and synced, and their runs committed
  std::string station;
};

BatchSummary run_batch(const BatchSpec& spec, const BatchOptions& options);

}  // namespace gyrocal
