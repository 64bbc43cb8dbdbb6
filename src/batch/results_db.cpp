// The results database: its schema, and the SQLite connection (batch/results_db.hpp).
#include "gyrocal/batch/results_db.hpp"

#include <charconv>
#include <chrono>
#include <cmath>
#include <ctime>
#include <fmt/format.h>
#include <sqlite3.h>

#include "gyrocal/core/error.hpp"
#include "gyrocal/core/sha256.hpp"
#include "gyrocal/core/version.hpp"

namespace gyrocal {

std::unique_ptr<SqlConnection> open_postgresql(const std::string& url);  // results_pg.cpp

namespace {

// $1, $2, ... as SQLite's ?1, ?2, ... (gyrocal's statements hold no '$' elsewhere).
std::string sqlite_params(const std::string& sql) {
  std::string out = sql;
  for (char& c : out)
    if (c == '$') c = '?';
  return out;
}

class SqliteConnection final : public SqlConnection {
 public:
  explicit SqliteConnection(const std::string& path) : path_(path) {
    if (sqlite3_open_v2(path.c_str(), &db_, SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE | SQLITE_OPEN_NOMUTEX,
                        nullptr) != SQLITE_OK) {
      const std::string why = db_ ? sqlite3_errmsg(db_) : "out of memory";
      sqlite3_close(db_);
      throw Error(fmt::format("{}: cannot open the results database: {}", path, why));
    }
    sqlite3_busy_timeout(db_, 120000);
    // Write-ahead logging: readers do not block the writer, and a commit is one append; FULL makes
    // each commit durable on the disk before the next unit starts.
    try {
      query("PRAGMA journal_mode=WAL", {});
      query("PRAGMA synchronous=FULL", {});
      query("PRAGMA foreign_keys=ON", {});
    } catch (...) {  // a file that is no database: refused, the connection closed
      sqlite3_close(db_);
      throw;
    }
  }
  ~SqliteConnection() override { sqlite3_close(db_); }
  SqliteConnection(const SqliteConnection&) = delete;
  SqliteConnection& operator=(const SqliteConnection&) = delete;

  std::vector<SqlRow> query(const std::string& sql, const std::vector<SqlValue>& params) override {
    sqlite3_stmt* st = nullptr;
    if (sqlite3_prepare_v2(db_, sqlite_params(sql).c_str(), -1, &st, nullptr) != SQLITE_OK) fail("prepare");
    struct Finalize {
      sqlite3_stmt* s;
      ~Finalize() { sqlite3_finalize(s); }
    } finalize{st};
    for (std::size_t i = 0; i < params.size(); ++i) {
      const int k = static_cast<int>(i + 1);
      const int rc = params[i] ? sqlite3_bind_text(st, k, params[i]->c_str(), static_cast<int>(params[i]->size()),
                                                   SQLITE_TRANSIENT)
                               : sqlite3_bind_null(st, k);
      if (rc != SQLITE_OK) fail("bind");
    }
    std::vector<SqlRow> rows;
    for (;;) {
      const int rc = sqlite3_step(st);
      if (rc == SQLITE_DONE) break;
      if (rc != SQLITE_ROW) fail("run");
      SqlRow row;
      for (int c = 0; c < sqlite3_column_count(st); ++c) {
        const auto* text = reinterpret_cast<const char*>(sqlite3_column_text(st, c));
        row.push_back(text ? SqlValue(std::string(text, static_cast<std::size_t>(sqlite3_column_bytes(st, c))))
                           : std::nullopt);
      }
      rows.push_back(std::move(row));
    }
    return rows;
  }
  void begin() override { query("BEGIN IMMEDIATE", {}); }
  void commit() override { query("COMMIT", {}); }
  void rollback() override { sqlite3_exec(db_, "ROLLBACK", nullptr, nullptr, nullptr); }
  std::string id_column() const override { return "INTEGER PRIMARY KEY AUTOINCREMENT"; }
  std::string kind() const override { return "sqlite"; }
  void lock_schema() override { begin(); }
  void unlock_schema() override { commit(); }

 private:
  [[noreturn]] void fail(const char* what) const {
    throw Error(fmt::format("{}: the results database: {} failed: {}", path_, what, sqlite3_errmsg(db_)));
  }
  std::string path_;
  sqlite3* db_ = nullptr;
};

std::string schema_sql(const SqlConnection& c) {
  return fmt::format(R"(CREATE TABLE IF NOT EXISTS schema_info (key TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS specs (spec_sha256 TEXT PRIMARY KEY, name TEXT NOT NULL, text TEXT NOT NULL,
  first_used_utc TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS limits (spec_sha256 TEXT NOT NULL REFERENCES specs (spec_sha256), figure TEXT NOT NULL,
  unit TEXT NOT NULL, min_value DOUBLE PRECISION, max_value DOUBLE PRECISION, PRIMARY KEY (spec_sha256, figure));
CREATE TABLE IF NOT EXISTS units (serial TEXT PRIMARY KEY, first_run_utc TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS runs (run_id {}, serial TEXT, spec_sha256 TEXT NOT NULL REFERENCES specs (spec_sha256),
  input_sha256 TEXT NOT NULL, log_path TEXT NOT NULL, station TEXT NOT NULL, started_utc TEXT NOT NULL,
  finished_utc TEXT NOT NULL, seconds DOUBLE PRECISION, gyrocal_version TEXT NOT NULL,
  verdict TEXT NOT NULL CHECK (verdict IN ('pass', 'fail')), reason TEXT NOT NULL, out_dir TEXT, model_json TEXT,
  UNIQUE (spec_sha256, input_sha256));
CREATE INDEX IF NOT EXISTS runs_serial ON runs (serial);
CREATE TABLE IF NOT EXISTS parameters (run_id BIGINT NOT NULL REFERENCES runs (run_id), name TEXT NOT NULL,
  value DOUBLE PRECISION, standard_error DOUBLE PRECISION, unit TEXT NOT NULL, PRIMARY KEY (run_id, name));
CREATE TABLE IF NOT EXISTS verdicts (run_id BIGINT NOT NULL REFERENCES runs (run_id), figure TEXT NOT NULL,
  value DOUBLE PRECISION, standard_error DOUBLE PRECISION, unit TEXT NOT NULL, min_value DOUBLE PRECISION,
  max_value DOUBLE PRECISION, margin DOUBLE PRECISION, margin_sigma DOUBLE PRECISION, pass INTEGER NOT NULL,
  PRIMARY KEY (run_id, figure));
CREATE TABLE IF NOT EXISTS input_files (run_id BIGINT NOT NULL REFERENCES runs (run_id), role TEXT NOT NULL,
  path TEXT NOT NULL, sha256 TEXT NOT NULL, bytes BIGINT NOT NULL, PRIMARY KEY (run_id, role));
CREATE TABLE IF NOT EXISTS outputs (run_id BIGINT NOT NULL REFERENCES runs (run_id), kind TEXT NOT NULL,
  path TEXT NOT NULL, sha256 TEXT NOT NULL, bytes BIGINT NOT NULL, PRIMARY KEY (run_id, kind)))",
                     c.id_column());
}

// Each statement of a script of ';'-ended statements (none holds a ';' of its own).
void run_script(SqlConnection& c, const std::string& script) {
  std::size_t at = 0;
  while (at < script.size()) {
    std::size_t end = script.find(';', at);
    if (end == std::string::npos) end = script.size();
    const std::string statement = script.substr(at, end - at);
    if (statement.find_first_not_of(" \n") != std::string::npos) c.query(statement);
    at = end + 1;
  }
}

// INSERT of many rows in one statement: "INSERT INTO t (cols) VALUES ($1, $2), ($3, $4)".
void insert_rows(SqlConnection& c, const std::string& head, std::size_t columns, const std::vector<SqlValue>& values) {
  if (values.empty()) return;
  std::string sql = head + " VALUES ";
  const std::size_t rows = values.size() / columns;
  for (std::size_t r = 0; r < rows; ++r) {
    sql += r ? ", (" : "(";
    for (std::size_t k = 0; k < columns; ++k) sql += fmt::format("{}${}", k ? ", " : "", r * columns + k + 1);
    sql += ")";
  }
  c.query(sql, values);
}

SqlValue text(const std::string& s) { return s; }

}  // namespace

std::string utc_now() {
  const auto now = std::chrono::system_clock::now();
  const std::time_t t = std::chrono::system_clock::to_time_t(now);
  const auto ms = std::chrono::duration_cast<std::chrono::milliseconds>(now.time_since_epoch()).count() % 1000;
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buf[40];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%S", &tm);
  return fmt::format("{}.{:03d}Z", buf, static_cast<int>(ms));
}

bool is_postgresql_url(const std::string& target) {
  return target.starts_with("postgresql://") || target.starts_with("postgres://");
}

std::unique_ptr<SqlConnection> open_sql(const std::string& target) {
  if (is_postgresql_url(target)) return open_postgresql(target);
  return std::make_unique<SqliteConnection>(target);
}

SqlValue sql_number(double v) {
  if (!std::isfinite(v)) return std::nullopt;
  char buf[32];
  const auto r = std::to_chars(buf, buf + sizeof buf, v);
  return std::string(buf, r.ptr);
}

ResultsDb::ResultsDb(const std::string& target) : db_(open_sql(target)) {}

void ResultsDb::prepare(const BatchSpec& spec) {
  db_->lock_schema();
  try {
    run_script(*db_, schema_sql(*db_));
    const auto rows = db_->query("SELECT value FROM schema_info WHERE key = 'schema'");
    if (rows.empty()) {
      db_->query("INSERT INTO schema_info (key, value) VALUES ('schema', $1)", {text(kResultsSchema)});
    } else if (rows[0][0] != std::string(kResultsSchema)) {
      throw Error(fmt::format("the results database holds schema {}, not {}: give another --db",
                              rows[0][0].value_or("?"), kResultsSchema));
    }
    db_->query(
        "INSERT INTO specs (spec_sha256, name, text, first_used_utc) VALUES ($1, $2, $3, $4) "
        "ON CONFLICT (spec_sha256) DO NOTHING",
        {text(spec.sha256), text(spec.name), text(spec.text), text(utc_now())});
    for (const LimitSpec& l : spec.limits)
      db_->query(
          "INSERT INTO limits (spec_sha256, figure, unit, min_value, max_value) VALUES ($1, $2, $3, $4, $5) "
          "ON CONFLICT (spec_sha256, figure) DO NOTHING",
          {text(spec.sha256), text(l.figure), text(find_figure(l.figure)->unit), sql_number(l.min), sql_number(l.max)});
    db_->unlock_schema();
  } catch (...) {
    db_->rollback();
    throw;
  }
}

std::set<std::string> ResultsDb::done_inputs(const std::string& spec_sha256) {
  std::set<std::string> done;
  for (const SqlRow& r : db_->query("SELECT input_sha256 FROM runs WHERE spec_sha256 = $1", {text(spec_sha256)}))
    if (r[0]) done.insert(*r[0]);
  return done;
}

bool ResultsDb::add_run(const BatchSpec& spec, const RunRecord& run) {
  const UnitResult& u = *run.unit;
  db_->begin();
  try {
    if (!u.serial.empty())
      db_->query("INSERT INTO units (serial, first_run_utc) VALUES ($1, $2) ON CONFLICT (serial) DO NOTHING",
                 {text(u.serial), text(run.finished_utc)});
    const auto id = db_->query(
        "INSERT INTO runs (serial, spec_sha256, input_sha256, log_path, station, started_utc, finished_utc, seconds, "
        "gyrocal_version, verdict, reason, out_dir, model_json) VALUES ($1, $2, $3, $4, $5, $6, $7, $8, $9, $10, $11, "
        "$12, $13) ON CONFLICT (spec_sha256, input_sha256) DO NOTHING RETURNING run_id",
        {u.serial.empty() ? SqlValue() : text(u.serial), text(spec.sha256), text(u.input_sha256), text(u.log_path),
         text(run.station), text(run.started_utc), text(run.finished_utc), sql_number(u.seconds), text(kVersion),
         text(u.pass ? "pass" : "fail"), text(u.reason), run.out_dir.empty() ? SqlValue() : text(run.out_dir),
         u.model.is_null() ? SqlValue() : text(u.model.dump())});
    if (id.empty() || !id[0][0]) {
      db_->rollback();
      return false;
    }
    const std::string run_id = *id[0][0];
    std::vector<SqlValue> v;
    for (const UnitParameter& p : u.parameters) {
      v.insert(v.end(), {run_id, p.name, sql_number(p.value),
                         p.standard_error ? sql_number(*p.standard_error) : SqlValue(), p.unit});
      if (v.size() >= 5 * 200)
        insert_rows(*db_, "INSERT INTO parameters (run_id, name, value, standard_error, unit)", 5, v), v.clear();
    }
    insert_rows(*db_, "INSERT INTO parameters (run_id, name, value, standard_error, unit)", 5, v);
    v.clear();
    for (const LimitVerdict& d : u.verdicts)
      v.insert(v.end(),
               {run_id, d.figure, sql_number(d.value), d.standard_error ? sql_number(*d.standard_error) : SqlValue(),
                d.unit, sql_number(d.min), sql_number(d.max), sql_number(d.margin),
                d.margin_sigma ? sql_number(*d.margin_sigma) : SqlValue(), text(d.pass ? "1" : "0")});
    insert_rows(*db_,
                "INSERT INTO verdicts (run_id, figure, value, standard_error, unit, min_value, max_value, margin, "
                "margin_sigma, pass)",
                10, v);
    db_->query("INSERT INTO input_files (run_id, role, path, sha256, bytes) VALUES ($1, 'log', $2, $3, $4)",
               {run_id, text(u.log_path), text(u.input_sha256), text(std::to_string(u.input_bytes))});
    v.clear();
    for (std::size_t k = 0; k < run.output_paths.size() && k < u.outputs.size(); ++k)
      v.insert(v.end(), {run_id, text(run.output_paths[k].first), text(run.output_paths[k].second),
                         text(sha256_hex(u.outputs[k].text)), text(std::to_string(u.outputs[k].text.size()))});
    insert_rows(*db_, "INSERT INTO outputs (run_id, kind, path, sha256, bytes)", 5, v);
    db_->commit();
    return true;
  } catch (...) {
    db_->rollback();
    throw;
  }
}

}  // namespace gyrocal
