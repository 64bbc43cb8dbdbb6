// rosbag2: its sqlite3 storage (the schema of ros2/rosbag2's rosbag2_storage_sqlite3: tables
// topics(id, name, type, serialization_format, ...) and messages(id, topic_id, timestamp, data)),
// opened read-only and immutable so that nothing is created beside it (a bag whose -wal holds
// messages is read from a private copy of the two), with a hostile schema's views, triggers and
// huge values refused; and a bag's folder, whose
// storage files (.db3 or .mcap, told by their first bytes) are read one after another.
#include <algorithm>
#include <cstdlib>
#include <cstring>
#include <dirent.h>
#include <filesystem>
#include <fmt/format.h>
#include <fmt/ranges.h>
#include <sqlite3.h>
#include <sys/stat.h>
#include <unistd.h>

#include "gyrocal/core/error.hpp"
#include "gyrocal/core/files.hpp"
#include "gyrocal/core/parallel.hpp"
#include "gyrocal/core/signals.hpp"
#include "gyrocal/core/text.hpp"

#include "binary_internal.hpp"

namespace gyrocal::internal {

namespace {

// An RFC 3986 file: URI for the path, so that '?', '#' and '%' in a name stay part of it.
std::string file_uri(const std::string& path) {
  std::string uri = "file:";
  for (unsigned char c : path) {
    if (std::isalnum(c) || c == '/' || c == '-' || c == '_' || c == '.' || c == '~')
      uri += static_cast<char>(c);
    else
      uri += fmt::format("%{:02X}", c);
  }
  return uri;
}

struct CloseDb {
  void operator()(sqlite3* db) const { sqlite3_close(db); }
};
using Db = std::unique_ptr<sqlite3, CloseDb>;

// The longest value a connection reads: a sensor_msgs/msg/Imu message is a few hundred bytes, so a
// blob of gigabytes (a view of zeroblobs) is refused before it is allocated.
constexpr int kMaxValueBytes = 1 << 20;

// A connection to the bag's database: read-only; immutable (nothing written beside it) unless it is
// a private copy; without sqlite's mutexes (each connection is used by one thread at a time); and
// defensive: views, triggers and the schema's own functions are off, so that a hostile schema
// cannot make a read run for ever, and no value may be longer than kMaxValueBytes.
Db open_db(const std::string& path, bool immutable = true) {
  sqlite3* raw = nullptr;
  const std::string uri = immutable ? file_uri(path) + "?immutable=1" : file_uri(path);
  const int rc = sqlite3_open_v2(
      uri.c_str(), &raw,
      (immutable ? SQLITE_OPEN_READONLY : SQLITE_OPEN_READWRITE) | SQLITE_OPEN_URI | SQLITE_OPEN_NOMUTEX, nullptr);
  Db db(raw);  // closed by its owner, also when this throws
  if (rc != SQLITE_OK) throw Error(fmt::format("{}: sqlite: {}", path, raw ? sqlite3_errmsg(raw) : "out of memory"));
  sqlite3_db_config(raw, SQLITE_DBCONFIG_DEFENSIVE, 1, nullptr);
  sqlite3_db_config(raw, SQLITE_DBCONFIG_TRUSTED_SCHEMA, 0, nullptr);
  sqlite3_db_config(raw, SQLITE_DBCONFIG_ENABLE_VIEW, 0, nullptr);
  sqlite3_db_config(raw, SQLITE_DBCONFIG_ENABLE_TRIGGER, 0, nullptr);
  sqlite3_db_config(raw, SQLITE_DBCONFIG_ENABLE_LOAD_EXTENSION, 0, nullptr);
  sqlite3_limit(raw, SQLITE_LIMIT_LENGTH, kMaxValueBytes);
  return db;
}

// A bag whose -wal file holds messages not yet in the database (a recorder that did not close):
// the two files copied into a private folder, where sqlite reads them as it would after recovery,
// without creating anything beside the user's files. Removed again at the end (and on a signal).
class WalCopy {
 public:
  WalCopy(const std::string& path, const std::string& wal) {
    const char* env = std::getenv("TMPDIR");
    std::string pattern = std::string(env && *env ? env : "/tmp") + "/.gyrocal-bag-XXXXXX";
    if (!::mkdtemp(pattern.data()))
      throw_at(path, 0,
               std::string("cannot make a folder for a copy of the bag and its -wal: ") + std::strerror(errno));
    folder_ = pattern;
    db_ = folder_ + "/bag.db3";
    copy(path, db_);
    copy(wal, db_ + "-wal");
  }
  ~WalCopy() {
    for (const std::string& f : {db_ + "-shm", db_ + "-wal", db_}) ::unlink(f.c_str());
    for (int slot : slots_) unregister_temporary(slot);
    ::rmdir(folder_.c_str());
  }
  WalCopy(const WalCopy&) = delete;
  WalCopy& operator=(const WalCopy&) = delete;
  const std::string& path() const { return db_; }

 private:
  std::string folder_, db_;
  std::vector<int> slots_;

  void copy(const std::string& from, const std::string& to) {
    slots_.push_back(register_temporary(to));
    if (to.ends_with("-wal")) slots_.push_back(register_temporary(db_ + "-shm"));
    std::error_code e;
    if (!std::filesystem::copy_file(from, to, e))
      throw_at(from, 0, fmt::format("cannot copy it to {} to read its -wal: {}", to, e.message()));
  }
};

class Statement {
 public:
  Statement(sqlite3* db, const char* sql, const std::string& path) {
    if (sqlite3_prepare_v2(db, sql, -1, &stmt_, nullptr) != SQLITE_OK)
      throw Error(
          fmt::format("{}: sqlite: {} (in \"{}\"): expected a rosbag2 sqlite3 bag", path, sqlite3_errmsg(db), sql));
  }
  ~Statement() { sqlite3_finalize(stmt_); }
  Statement(const Statement&) = delete;
  Statement& operator=(const Statement&) = delete;
  sqlite3_stmt* get() const { return stmt_; }

 private:
  sqlite3_stmt* stmt_ = nullptr;
};

class SqliteStream final : public SinkStream {
 public:
  SqliteStream(const std::string& path, const LogReadOptions& options)
      : SinkStream(path, options, {true, false}, {"bag", "record", "the bag"}) {
    struct stat st {};
    if (::stat(path.c_str(), &st) != 0) throw_at(path, 0, "cannot open for reading: no such file");
    if (!S_ISREG(st.st_mode))
      throw_at(path, 0,
               "a rosbag2 sqlite3 database from a pipe or device: sqlite reads the file itself; save the stream to a "
               "file first");
    size_ = static_cast<std::size_t>(st.st_size);
    note_input(path);
    struct stat wal {};
    if (::stat((path + "-wal").c_str(), &wal) == 0 && S_ISREG(wal.st_mode) && wal.st_size > 0) {
      note_input(path + "-wal");
      copy_ = std::make_unique<WalCopy>(path, path + "-wal");
      notify(options, fmt::format("{}: its -wal file holds {} bytes not yet in the database (a recorder that did not "
                                  "close): both read from a copy in a private temporary folder",
                                  path, wal.st_size));
    }
    db_ = open_db(db_path(), !copy_);
    check_schema();
    std::vector<TopicChoice> topics;
    std::vector<std::pair<std::int64_t, std::string>> ids;  // id, serialization_format
    {
      Statement s(db_.get(), "SELECT id, name, type, serialization_format FROM topics ORDER BY id", path);
      int rc;
      while ((rc = sqlite3_step(s.get())) == SQLITE_ROW) {
        auto text = [&](int col) {
          const unsigned char* v = sqlite3_column_text(s.get(), col);
          return v ? std::string(reinterpret_cast<const char*>(v)) : std::string();
        };
        topics.push_back({text(1), text(2), 0});
        ids.emplace_back(sqlite3_column_int64(s.get(), 0), text(3));
      }
      if (rc != SQLITE_DONE)
        throw Error(fmt::format("{}: sqlite: {} (reading topics)", path, sqlite3_errmsg(db_.get())));
    }
    const std::size_t k = choose_imu_topic(topics, options.topic, "sensor_msgs/msg/Imu", path, options);
    set_topic(topics[k].name, true);
    for (std::size_t i = 0; i < topics.size(); ++i)
      if (i != k && topics[i].name == topics[k].name)
        throw Error(
            fmt::format("{}: topic {} appears twice in the topics table (ids {} and {}): expected one row "
                        "per topic",
                        path, clipped(topics[k].name, 200), ids[k].first, ids[i].first));
    if (ids[k].second != "cdr")
      throw Error(fmt::format("{}: topic {}: serialization_format '{}', expected cdr", path,
                              clipped(topics[k].name, 200), clipped(ids[k].second)));
    topic_id_ = ids[k].first;
    // The ends of the id range, each from the rowid tree (one aggregate at a time: sqlite's min/max
    // optimisation; together they would scan an index).
    auto end_id = [&](const char* sql, std::int64_t& id) {
      Statement q(db_.get(), sql, path);
      if (sqlite3_step(q.get()) != SQLITE_ROW || sqlite3_column_type(q.get(), 0) == SQLITE_NULL) return false;
      id = sqlite3_column_int64(q.get(), 0);
      return true;
    };
    if (end_id("SELECT min(id) FROM messages", first_id_) && end_id("SELECT max(id) FROM messages", last_id_))
      next_id_ = first_id_;
    else
      ids_done_ = true;
  }

  std::size_t bytes_read() const override {
    if (ids_done_ || last_id_ <= first_id_) return ids_done_ ? size_ : 0;
    const double done = (static_cast<double>(next_id_) - static_cast<double>(first_id_)) /
                        (static_cast<double>(last_id_) - static_cast<double>(first_id_));
    return static_cast<std::size_t>(done * static_cast<double>(size_));
  }
  std::size_t file_size() const override { return size_; }

 private:
  // One message into the block, or the next batch of id ranges read; false after the last.
  bool step() override {
    while (true) {
      if (job_ < jobs_.size()) {
        Job& j = jobs_[job_];
        if (row_ < j.rows.size()) {
          add(j.rows[row_++]);
          return true;
        }
        if (!j.error.empty()) throw Error(fmt::format("{}: {}", path(), j.error));
        ++job_;
        row_ = 0;
        continue;
      }
      if (ids_done_) return false;
      run_batch();
    }
  }

  // The messages of a range of ids, read and decoded on its own connection.
  struct Row {
    std::int64_t id = 0, receive_ns = 0;
    ImuMessage m;
  };
  struct Job {
    std::int64_t from = 0, last = 0;  // ids [from, last]
    std::vector<Row> rows;
    std::string error;  // after the rows: the first message that could not be read
  };
  struct Reader {
    Db db;
    std::unique_ptr<Statement> query;
  };
  static constexpr std::int64_t kIdsPerJob = 32768;

  void run_batch() {
    // The batch starts at the next id there is, so that sparse ids (a gap of any size) cost one
    // lookup in the rowid tree, not a walk through empty ranges.
    if (!next_id_query_)
      next_id_query_ = std::make_unique<Statement>(db_.get(), "SELECT min(id) FROM messages WHERE id >= ?", path());
    sqlite3_stmt* q = next_id_query_->get();
    sqlite3_reset(q);
    sqlite3_bind_int64(q, 1, next_id_);
    jobs_.clear();
    job_ = row_ = 0;
    if (sqlite3_step(q) != SQLITE_ROW || sqlite3_column_type(q, 0) == SQLITE_NULL) {
      ids_done_ = true;
      return;
    }
    const std::int64_t id = sqlite3_column_int64(q, 0);
    if (sqlite3_column_type(q, 0) != SQLITE_INTEGER || id < next_id_)
      throw Error(
          fmt::format("{}: messages.id does not go on from {}: expected integer ids in order", path(), next_id_));
    next_id_ = id;
    const std::size_t count = 2 * std::size_t(thread_count(options().threads));
    jobs_.assign(count, {});
    std::size_t used = 0;
    for (Job& j : jobs_) {
      if (ids_done_) break;
      j.from = next_id_;
      // Inclusive ends, counted unsigned: ids anywhere in the int64 range, no overflow.
      const bool reaches_end =
          static_cast<std::uint64_t>(last_id_) - static_cast<std::uint64_t>(next_id_) < std::uint64_t(kIdsPerJob);
      j.last = reaches_end ? last_id_ : next_id_ + (kIdsPerJob - 1);
      if (reaches_end)
        ids_done_ = true;
      else
        next_id_ = j.last + 1;
      ++used;
    }
    jobs_.resize(used);
    while (readers_.size() < used) readers_.emplace_back(open_reader());
    parallel_for(used, options().threads, [&](std::size_t k) { read_job(*readers_[k], jobs_[k], topic_id_); });
    job_ = row_ = 0;
  }

  std::unique_ptr<Reader> open_reader() {
    auto r = std::make_unique<Reader>();
    r->db = open_db(db_path(), !copy_);
    r->query = std::make_unique<Statement>(
        r->db.get(), "SELECT id, timestamp, data FROM messages WHERE id >= ? AND id <= ? AND topic_id = ? ORDER BY id",
        path());
    return r;
  }

  static void read_job(Reader& r, Job& j, std::int64_t topic) {
    sqlite3_stmt* s = r.query->get();
    sqlite3_reset(s);
    sqlite3_bind_int64(s, 1, j.from);
    sqlite3_bind_int64(s, 2, j.last);
    sqlite3_bind_int64(s, 3, topic);
    int rc;
    while ((rc = sqlite3_step(s)) == SQLITE_ROW) {
      Row row;
      row.id = sqlite3_column_int64(s, 0);
      row.receive_ns = sqlite3_column_int64(s, 1);
      const auto* data = static_cast<const std::uint8_t*>(sqlite3_column_blob(s, 2));
      const std::size_t n = static_cast<std::size_t>(sqlite3_column_bytes(s, 2));
      std::string error;
      if (!data || !decode_cdr_imu(data, n, row.m, error)) {
        j.error = fmt::format("messages.id {}: {}", row.id, data ? error : std::string("an empty message"));
        return;
      }
      j.rows.push_back(row);
    }
    if (rc != SQLITE_DONE)
      j.error =
          fmt::format("sqlite: {} (reading messages {} to {})", sqlite3_errmsg(sqlite3_db_handle(s)), j.from, j.last);
  }

  void add(const Row& r) {
    clock_.add(sink(), r.m, r.receive_ns, options(), [&] { return fmt::format("messages.id {}", r.id); });
  }

  const std::string& db_path() const { return copy_ ? copy_->path() : path(); }

  // rosbag2's schema (rosbag2_storage_sqlite3): topics and messages are tables, and messages.id is
  // the INTEGER PRIMARY KEY (so every id is an integer, walked in order through the rowid tree).
  void check_schema() {
    for (const char* table : {"topics", "messages"}) {
      Statement q(db_.get(), "SELECT type FROM sqlite_master WHERE name = ?", path());
      sqlite3_bind_text(q.get(), 1, table, -1, SQLITE_STATIC);
      const bool found = sqlite3_step(q.get()) == SQLITE_ROW;
      const auto* type = found ? sqlite3_column_text(q.get(), 0) : nullptr;
      if (!type || std::string_view(reinterpret_cast<const char*>(type)) != "table")
        throw_at(path(), 0,
                 fmt::format("{} is {}: expected the table of a rosbag2 sqlite3 bag", table,
                             type ? "a " + clipped(reinterpret_cast<const char*>(type)) : "missing"));
    }
    Statement pk(db_.get(), "SELECT upper(type), pk FROM pragma_table_info('messages') WHERE name = 'id'", path());
    const bool found = sqlite3_step(pk.get()) == SQLITE_ROW;
    const auto* type = found ? sqlite3_column_text(pk.get(), 0) : nullptr;
    if (!type || std::string_view(reinterpret_cast<const char*>(type)) != "INTEGER" ||
        sqlite3_column_int(pk.get(), 1) != 1)
      throw_at(path(), 0, "messages.id is not its INTEGER PRIMARY KEY: expected the table of a rosbag2 sqlite3 bag");
  }

 private:
  std::unique_ptr<WalCopy> copy_;  // before db_: removed after every connection to it is closed
  Db db_;
  std::unique_ptr<Statement> next_id_query_;  // after db_: finalised before it is closed
  std::int64_t topic_id_ = 0, first_id_ = 0, next_id_ = 0, last_id_ = 0;
  bool ids_done_ = false;                         // every id range has been handed out
  std::vector<std::unique_ptr<Reader>> readers_;  // one connection per job of a batch
  std::vector<Job> jobs_;
  std::size_t job_ = 0, row_ = 0;
  std::size_t size_ = 0;
  ImuClock clock_{path(), "the bag's timestamp"};
};

// A bag's folder: its storage files in the order of their split index (name_0, name_1, ...).
class FolderStream final : public ImuStream {
 public:
  FolderStream(const std::string& path, const LogReadOptions& options) : path_(path), options_(options) {
    DIR* dir = ::opendir(path.c_str());
    if (!dir) throw_at(path, 0, "cannot open the folder");
    std::vector<std::string> unreadable;
    while (const dirent* e = ::readdir(dir)) {
      const std::string name = e->d_name;
      if (name == "." || name == "..") continue;
      const std::string file = path + "/" + name;
      struct stat st {};
      if (::stat(file.c_str(), &st) != 0 || !S_ISREG(st.st_mode)) continue;
      // A file that cannot be read may be a storage file: refused when named as one, else named.
      const bool storage_name = name.ends_with(".db3") || name.ends_with(".mcap");
      if (::access(file.c_str(), R_OK) != 0) {
        if (storage_name) {
          ::closedir(dir);
          throw_at(file, 0,
                   std::string("cannot open for reading: ") + std::strerror(errno) +
                       ": a storage file of the bag, whose messages would be missing");
        }
        unreadable.push_back(clipped(name, 200));
        continue;
      }
      const LogFormat f = detect_log_format(file);
      if (f == LogFormat::rosbag2_sqlite3 || f == LogFormat::mcap) files_.push_back(file);
    }
    ::closedir(dir);
    if (!unreadable.empty())
      notify(options_, fmt::format("{}: warning: skipped {} file(s) that cannot be read: {}", path, unreadable.size(),
                                   fmt::join(unreadable, ", ")));
    // Natural order: the split index after the last '_' counts as a number.
    auto index = [](const std::string& f) {
      const std::size_t dot = f.rfind('.'), us = f.rfind('_', dot);
      long long v = -1;
      if (us != std::string::npos && dot != std::string::npos && dot > us + 1) {
        v = 0;
        for (std::size_t i = us + 1; i < dot; ++i) {
          if (f[i] < '0' || f[i] > '9') return -1LL;
          v = v * 10 + (f[i] - '0');
        }
      }
      return v;
    };
    std::sort(files_.begin(), files_.end(), [&](const std::string& a, const std::string& b) {
      const long long ia = index(a), ib = index(b);
      return ia != ib ? ia < ib : a < b;
    });
    if (files_.empty())
      throw_at(path, 0, "a folder without a rosbag2 storage file (.db3 or .mcap): expected a bag's folder");
    notify(options_, fmt::format("{}: rosbag2 folder: {} storage file{}", path, files_.size(),
                                 files_.size() == 1 ? "" : "s, read in order"));
    open(0);
  }

  const std::vector<std::string>& names() const override { return current_->names(); }
  bool append_rows() override { return false; }  // each file's first rows are checked against the last's
  std::size_t bytes_read() const override { return done_bytes_ + current_->bytes_read(); }
  std::size_t file_size() const override { return total_bytes_; }

  bool next(RateLog& block) override {
    while (true) {
      if (current_->next(block)) {
        check_time(block);
        return true;
      }
      if (index_ + 1 >= files_.size()) return false;
      done_bytes_ += current_->file_size();
      open(index_ + 1);
    }
  }

 private:
  std::string path_;
  LogReadOptions options_;
  std::vector<std::string> files_;
  std::size_t index_ = 0;
  std::unique_ptr<ImuStream> current_;
  std::size_t done_bytes_ = 0, total_bytes_ = 0;
  double last_t_ = -1e300;

  void open(std::size_t k) {
    index_ = k;
    const std::vector<std::string> names = current_ ? current_->names() : std::vector<std::string>{};
    current_ = open_imu_stream(files_[k], detect_log_format(files_[k]), options_);
    set_topic(current_->topic(), current_->ros_topic());
    if (k == 0) {
      for (const std::string& f : files_) {
        struct stat st {};
        if (::stat(f.c_str(), &st) == 0) total_bytes_ += static_cast<std::size_t>(st.st_size);
      }
    } else if (current_->names() != names) {
      throw_at(files_[k], 0, "its columns differ from the bag's first storage file's");
    }
  }

  // Time must go on increasing from one storage file into the next.
  void check_time(const RateLog& block) {
    const std::vector<double>& t = block.t_s();
    if (!t.empty() && !(t.front() > last_t_))
      throw_at(files_[index_], 0,
               fmt::format("its first time {:.9f} s does not follow the previous file's last, {:.9f} s", t.front(),
                           last_t_));
    if (!t.empty()) last_t_ = t.back();
  }
};

}  // namespace

std::unique_ptr<ImuStream> open_rosbag2(const std::string& path, const LogReadOptions& options) {
  struct stat st {};
  if (::stat(path.c_str(), &st) == 0 && S_ISDIR(st.st_mode)) return std::make_unique<FolderStream>(path, options);
  return std::make_unique<SqliteStream>(path, options);
}

}  // namespace gyrocal::internal
