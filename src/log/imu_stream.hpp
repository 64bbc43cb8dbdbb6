// The one interface every log reader streams through, and the factories of the readers.
#pragma once

#include <cstddef>
#include <memory>
#include <string>
#include <vector>

#include "gyrocal/core/input_file.hpp"
#include "gyrocal/log/log.hpp"

namespace gyrocal::internal {

// One reader of one log: the columns it yields, then blocks of rows until the end. Every format
// has one (CSV too); LogReader and read_log stand on it.
class ImuStream {
 public:
  virtual ~ImuStream() = default;
  virtual const std::vector<std::string>& names() const = 0;
  // The next rows into block (in place of its rows, or after them once append_rows() was called);
  // false at the end.
  virtual bool next(RateLog& block) = 0;
  virtual std::size_t bytes_read() const = 0;
  virtual std::size_t file_size() const = 0;
  // The stream read: a ULog topic, a DataFlash message, a bag's topic (a ROS topic name).
  const std::string& topic() const { return topic_; }
  bool ros_topic() const { return ros_; }
  // What a text log can do besides (LogReader's own, which say what each does): false, or nothing
  // done, for a stream that cannot.
  virtual bool skip_rows(std::size_t /*n*/, std::size_t& skipped) {
    skipped = 0;
    return false;
  }
  virtual bool mark(LogReader::Mark& /*m*/) const { return false; }
  virtual bool seek(const LogReader::Mark& /*m*/) { return false; }
  virtual void set_block_bytes(std::size_t /*bytes*/) {}
  // From now on next() appends to the block it is given (a whole read, without copies); false
  // when this stream cannot.
  virtual bool append_rows() {
    append_mode = true;
    return true;
  }

 protected:
  bool append_mode = false;
  void set_topic(std::string topic, bool ros) {
    topic_ = std::move(topic);
    ros_ = ros;
  }

 private:
  std::string topic_;
  bool ros_ = false;
};

std::unique_ptr<ImuStream> open_ulog(const std::string& path, const LogReadOptions& options);
std::unique_ptr<ImuStream> open_dataflash(const std::string& path, const LogReadOptions& options);
std::unique_ptr<ImuStream> open_rosbag1(const std::string& path, const LogReadOptions& options);
std::unique_ptr<ImuStream> open_rosbag2(const std::string& path, const LogReadOptions& options);  // .db3 or folder
std::unique_ptr<ImuStream> open_mcap(const std::string& path, const LogReadOptions& options);
// The reader of a binary `format` (refusing counts' sensitivities, which only a CSV log can take).
std::unique_ptr<ImuStream> open_imu_stream(const std::string& path, LogFormat format, const LogReadOptions& options);
// A CSV log's reader, on the file whose format was told from its first bytes (a pipe's are kept).
std::unique_ptr<ImuStream> open_csv(std::unique_ptr<InputFile> file, const LogReadOptions& options);

}  // namespace gyrocal::internal
