// The results database of a production line (schema gyrocal.results/1, docs/production.md).
//
// SQLite (a file path) is the embedded default; PostgreSQL (a postgresql:// or postgres:// URL,
// through libpq) serves several stations writing at once. Both hold one schema:
//   schema_info  key, value: the schema's name and version
//   specs        spec_sha256, name, text, first_used_utc: every spec a run was made under
//   limits       spec_sha256, figure, unit, min_value, max_value
//   units        serial, first_run_utc
//   runs         run_id, serial, spec_sha256, input_sha256, log_path, station, started_utc,
//                finished_utc, seconds, gyrocal_version, verdict (pass/fail), reason, out_dir,
//                model_json; one run per (spec_sha256, input_sha256)
//   parameters   run_id, name, value, standard_error, unit
//   verdicts     run_id, figure, value, standard_error, unit, min_value, max_value, margin,
//                margin_sigma, pass
//   input_files  run_id, role, path, sha256, bytes
//   outputs      run_id, kind, path, sha256, bytes
// A run and its rows go in one transaction: a process killed at any point leaves each unit's run
// whole or absent. A second writer of the same (spec, input) finds the run there and adds nothing.
#pragma once

#include <memory>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "gyrocal/batch/spec.hpp"
#include "gyrocal/batch/unit.hpp"

namespace gyrocal {

inline constexpr const char* kResultsSchema = "gyrocal.results/1";

using SqlValue = std::optional<std::string>;  // text in, text out; nullopt is NULL
using SqlRow = std::vector<SqlValue>;

// One connection: statements with $1, $2, ... parameters, in both dialects.
class SqlConnection {
 public:
  virtual ~SqlConnection() = default;
  virtual std::vector<SqlRow> query(const std::string& sql, const std::vector<SqlValue>& params = {}) = 0;
  // BEGIN that takes the write lock at once (SQLite's IMMEDIATE), COMMIT, ROLLBACK.
  virtual void begin() = 0;
  virtual void commit() = 0;
  virtual void rollback() = 0;
  virtual std::string id_column() const = 0;  // an auto-increment primary key's declaration
  virtual std::string kind() const = 0;       // sqlite, postgresql
  // Serialises the schema's creation between processes (PostgreSQL: an advisory lock).
  virtual void lock_schema() = 0;
  virtual void unlock_schema() = 0;
};

// A SQLite file (created when missing) or a PostgreSQL URL.
std::unique_ptr<SqlConnection> open_sql(const std::string& target);
bool is_postgresql_url(const std::string& target);

// The time now, UTC, ISO 8601 to the millisecond: 2026-12-24T13:40:00.123Z.
std::string utc_now();

// A number as SQL text: the shortest form that reads back to the same double; NULL when not finite.
SqlValue sql_number(double v);

struct RunRecord {
  const UnitResult* unit = nullptr;
  std::string station, started_utc, finished_utc, out_dir;
  std::vector<std::pair<std::string, std::string>> output_paths;  // (kind, path) as written
};

class ResultsDb {
 public:
  explicit ResultsDb(const std::string& target);
  // Creates the schema when missing; refuses a database of another schema or version.
  void prepare(const BatchSpec& spec);
  // The inputs already done under this spec.
  std::set<std::string> done_inputs(const std::string& spec_sha256);
  // Inserts the run and its rows in one transaction; false when that (spec, input) has a run already.
  bool add_run(const BatchSpec& spec, const RunRecord& run);
  SqlConnection& sql() { return *db_; }
  std::string kind() const { return db_->kind(); }

 private:
  std::unique_ptr<SqlConnection> db_;
};

}  // namespace gyrocal
