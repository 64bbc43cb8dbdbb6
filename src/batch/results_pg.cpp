// The results database on PostgreSQL, through libpq (batch/results_db.hpp).
#include <fmt/format.h>
#include <libpq-fe.h>
#include <memory>

#include "gyrocal/batch/results_db.hpp"
#include "gyrocal/core/error.hpp"

namespace gyrocal {

std::unique_ptr<SqlConnection> open_postgresql(const std::string& url);

namespace {

// The URL without its password, for messages.
std::string redacted(const std::string& url) {
  const std::size_t scheme = url.find("://");
  const std::size_t at = url.find('@');
  if (scheme == std::string::npos || at == std::string::npos) return url;
  const std::size_t colon = url.find(':', scheme + 3);
  if (colon == std::string::npos || colon > at) return url;
  return url.substr(0, colon) + ":***" + url.substr(at);
}

class PgConnection final : public SqlConnection {
 public:
  explicit PgConnection(const std::string& url) : name_(redacted(url)), conn_(PQconnectdb(url.c_str())) {
    if (!conn_ || PQstatus(conn_) != CONNECTION_OK) {
      const std::string why = conn_ ? PQerrorMessage(conn_) : "out of memory";
      PQfinish(conn_);
      conn_ = nullptr;
      throw Error(fmt::format("{}: cannot connect to the results database: {}", name_, trim(why)));
    }
    query("SET client_min_messages = warning", {});
  }
  ~PgConnection() override { PQfinish(conn_); }
  PgConnection(const PgConnection&) = delete;
  PgConnection& operator=(const PgConnection&) = delete;

  std::vector<SqlRow> query(const std::string& sql, const std::vector<SqlValue>& params) override {
    std::vector<const char*> values;
    for (const SqlValue& p : params) values.push_back(p ? p->c_str() : nullptr);
    std::unique_ptr<PGresult, decltype(&PQclear)> res(
        PQexecParams(conn_, sql.c_str(), static_cast<int>(values.size()), nullptr, values.data(), nullptr, nullptr, 0),
        &PQclear);
    const ExecStatusType status = res ? PQresultStatus(res.get()) : PGRES_FATAL_ERROR;
    if (status != PGRES_COMMAND_OK && status != PGRES_TUPLES_OK)
      throw Error(fmt::format("{}: the results database: {}", name_, trim(PQerrorMessage(conn_))));
    std::vector<SqlRow> rows;
    for (int r = 0; r < PQntuples(res.get()); ++r) {
      SqlRow row;
      for (int c = 0; c < PQnfields(res.get()); ++c)
        row.push_back(PQgetisnull(res.get(), r, c)
                          ? std::nullopt
                          : SqlValue(std::string(PQgetvalue(res.get(), r, c),
                                                 static_cast<std::size_t>(PQgetlength(res.get(), r, c)))));
      rows.push_back(std::move(row));
    }
    return rows;
  }
  void begin() override { query("BEGIN", {}); }
  void commit() override { query("COMMIT", {}); }
  void rollback() override {
    PGresult* r = PQexec(conn_, "ROLLBACK");
    PQclear(r);
  }
  std::string id_column() const override { return "BIGSERIAL PRIMARY KEY"; }
  std::string kind() const override { return "postgresql"; }
  // One creator of the schema at a time: CREATE TABLE IF NOT EXISTS races between sessions.
  void lock_schema() override {
    begin();
    query("SELECT pg_advisory_xact_lock(7214823051)", {});
  }
  void unlock_schema() override { commit(); }

 private:
  static std::string trim(std::string s) {
    while (!s.empty() && (s.back() == '\n' || s.back() == ' ')) s.pop_back();
    return s;
  }
  std::string name_;
  PGconn* conn_ = nullptr;
};

}  // namespace

std::unique_ptr<SqlConnection> open_postgresql(const std::string& url) { return std::make_unique<PgConnection>(url); }

}  // namespace gyrocal
