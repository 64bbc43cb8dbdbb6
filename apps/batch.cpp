// gyrocal batch: a production line's units calibrated by one spec into a results database
// (batch/batch.hpp), and gyrocal batch report, the line's yield page (batch/yield_report.hpp).
#include "gyrocal/batch/batch.hpp"

#include <fmt/format.h>
#include <thread>

#include "gyrocal/batch/results_db.hpp"
#include "gyrocal/batch/spec.hpp"
#include "gyrocal/batch/yield_report.hpp"
#include "gyrocal/core/error.hpp"
#include "gyrocal/core/files.hpp"
#include "gyrocal/core/text.hpp"

#include "common.hpp"

namespace gyrocal::cli {

namespace {

struct BatchFlags {
  std::string spec, db, out_dir, shard = "1/1", station;
  std::vector<std::string> logs;
  unsigned jobs = 1;
  bool quiet = false;
};

void run_batch_verb(const BatchFlags& f) {
  if (f.spec.empty() || f.logs.empty() || f.db.empty())
    throw_usage("gyrocal batch needs --spec, --logs and --db (or: gyrocal batch report --db ... --out ...)");
  const BatchSpec spec = read_batch_spec(f.spec);
  BatchOptions o;
  o.logs = expand_log_patterns(f.logs);
  o.db = f.db;
  o.out_dir = f.out_dir;
  o.jobs = f.jobs;
  o.shard = parse_shard(f.shard);
  o.station = f.station;
  std::FILE* out = summary();
  if (!f.quiet)
    o.on_unit = [out](const UnitResult& u, bool added) {
      const std::string who = u.serial.empty() ? printable(u.log_path) : u.serial;
      if (!added)
        fmt::print(out, "{}: already in the database (another batch had it first)\n", who);
      else if (u.pass)
        fmt::print(out, "{}: pass ({:.2f} s)\n", who, u.seconds);
      else
        fmt::print(out, "{}: FAIL: {} ({})\n", who, printable(u.reason), printable(u.log_path));
      std::fflush(out);  // a line per unit as it ends, also into a pipe or a file
    };
  const BatchSummary s = run_batch(spec, o);
  fmt::print(out,
             "{}: {} logs, {} in shard {}; {} calibrated ({} pass, {} fail, {} already there), {} skipped as done; "
             "{:.1f} s, {:.3f} s a unit on {} jobs\n",
             printable(f.db), s.logs, s.in_shard, f.shard, s.calibrated, s.passed, s.failed, s.already, s.skipped,
             s.seconds, s.calibrated ? s.unit_seconds / static_cast<double>(s.calibrated) : 0.0, f.jobs);
  if (s.calibrated > 0) {
    const double n = static_cast<double>(s.calibrated);
    fmt::print(out,
               "  a unit: read {:.3f} s, fit and figures {:.3f} s, outputs {:.3f} s, folder and database {:.3f} s\n",
               s.read_s / n, s.fit_s / n, s.outputs_s / n, s.write_s / n);
  }
  if (s.stopped)
    throw Error(
        fmt::format("stopped by signal {} after {} of {} units; what was committed stays: run the same command "
                    "again to do the rest",
                    s.signal, s.calibrated + s.skipped, s.in_shard));
}

}  // namespace

void add_batch(CLI::App& app) {
  auto f = std::make_shared<BatchFlags>();
  CLI::App* cmd = app.add_subcommand(
      "batch",
      "A production line: every log calibrated by one spec (gyrocal.batch/1), judged against its limits, its outputs "
      "named by serial, each unit's run kept in a results database (SQLite or PostgreSQL)");
  cmd->add_option("--spec", f->spec, "The line's spec (JSON, docs/production.md)");
  cmd->add_option("--logs", f->logs,
                  "The logs: files or quoted glob patterns ('station3/*.ulg'); give it again for more");
  cmd->add_option("--db", f->db, "The results database: a SQLite file (created when missing) or postgresql://HOST/DB");
  cmd->add_option("--out-dir", f->out_dir,
                  "Where each unit's files go: OUT_DIR/SERIAL/INPUT12/ (none: the database only)");
  cmd->add_option("--jobs", f->jobs, "Units calibrated at once (0: every core)")->capture_default_str();
  cmd->add_option(
         "--shard", f->shard,
         "i/n: only share i of n of the logs (by a hash of the file name), for a scheduler that fans a batch out")
      ->capture_default_str();
  cmd->add_option("--station", f->station, "The station's name in each run (default: the host name)");
  cmd->add_flag("--quiet", f->quiet, "No line per unit, only the totals");

  struct ReportFlags {
    std::string db, out, spec = "";
    double near_sigma = 3;
  };
  auto r = std::make_shared<ReportFlags>();
  CLI::App* rep = cmd->add_subcommand("report", "The line's yield page (HTML) from the results database");
  rep->add_option("--db", r->db, "The results database (SQLite file or postgresql:// URL)")->required();
  rep->add_option("--out", r->out, "The page to write (HTML)")->required();
  rep->add_option("--spec-sha256", r->spec, "The spec whose runs to show (default: the newest run's; all: every spec)");
  rep->add_option("--near-sigma", r->near_sigma, "A passing unit this many standard errors from a bound is near it")
      ->capture_default_str();
  rep->callback([r] {
    if (!is_postgresql_url(r->db) && !std::filesystem::exists(r->db))
      throw Error(fmt::format("{}: no such results database", printable(r->db)));
    check_paths({is_postgresql_url(r->db) ? "" : r->db}, {r->out});
    const std::unique_ptr<SqlConnection> db = open_sql(r->db);
    YieldReportOptions o;
    o.spec_sha256 = r->spec;
    o.near_sigma = r->near_sigma;
    const YieldReport y = yield_report(*db, o, generated_line());
    AtomicFile file(r->out);
    file.write(y.html);
    file.commit();
    fmt::print(summary(), "{}: {} units, {} runs, first-pass yield {:.2f} %, {} failing, {} near a limit\n",
               printable(r->out), y.units, y.runs,
               y.runs ? 100.0 * static_cast<double>(y.passed_runs) / static_cast<double>(y.runs) : 0.0, y.failing_units,
               y.near_units);
  });
  cmd->callback([f, rep] {
    if (rep->parsed()) return;
    run_batch_verb(*f);
  });
}

}  // namespace gyrocal::cli
