// Reading and writing gyrocal's JSON files (plans, models, device profiles, results).
//
// Every file carries "format": "gyrocal.KIND/VERSION". Numbers are written in the shortest form
// that reads back to the same double, so a file written and read again gives identical values.
// Reading errors name the file and the line (syntax) or the JSON path (content) and what was
// expected there.
#pragma once

#include <Eigen/Core>
#include <exception>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "gyrocal/core/error.hpp"

namespace gyrocal {

using Json = nlohmann::json;

// Parses text; on a syntax error throws Error "source:LINE: invalid JSON: ...".
Json parse_json(const std::string& text, const std::string& source);
Json read_json_file(const std::string& path);
void write_json_file(const std::string& path, const Json& value);

// Checks doc["format"] == "gyrocal.<kind>/<version>".
void check_format(const Json& doc, const std::string& kind, int version, const std::string& source);
std::string format_tag(const std::string& kind, int version);

// Runs read(), turning a JSON library error (a value of the wrong type deep in a document) into
// an Error naming source: readers check what they expect, and this catches what they do not.
[[noreturn]] void throw_json_error(const std::string& source, const Json::exception& e);
template <class Read>
auto with_json_errors(const std::string& source, Read read) -> decltype(read()) {
  try {
    return read();
  } catch (const Json::exception& e) {
    throw_json_error(source, e);
  }
}

// A view of one JSON object that reports what is missing or of the wrong type, with its path.
class JsonObject {
 public:
  JsonObject(const Json& value, std::string source, std::string path = "");

  bool has(const std::string& key) const;
  JsonObject object(const std::string& key) const;
  double number(const std::string& key) const;
  double number_or(const std::string& key, double fallback) const;
  double positive(const std::string& key) const;  // > 0
  double non_negative_or(const std::string& key, double fallback) const;
  int integer(const std::string& key) const;  // within the range of int
  long long integer_in(const std::string& key, long long lo, long long hi) const;
  // A count or size, 0 to limit: checked before anything is allocated for it.
  std::size_t count(const std::string& key, std::size_t limit) const;
  std::string string(const std::string& key) const;
  std::string string_or(const std::string& key, const std::string& fallback) const;
  Eigen::Vector3d vector3(const std::string& key) const;
  Eigen::Vector3d vector3_or(const std::string& key, const Eigen::Vector3d& fallback) const;
  Eigen::Matrix3d matrix3(const std::string& key) const;  // three rows of three
  // An array of finite numbers: "an array of N numbers" when size is given and differs, "finite
  // numbers" when one is not.
  std::vector<double> numbers(const std::string& key, std::optional<std::size_t> size = std::nullopt) const;
  // rows arrays of cols finite numbers each ("R rows of C numbers", "finite numbers").
  Eigen::MatrixXd matrix(const std::string& key, Eigen::Index rows, Eigen::Index cols) const;
  const Json& array(const std::string& key) const;
  const Json& raw() const { return value_; }
  [[noreturn]] void fail(const std::string& key, const std::string& expected) const;
  std::string where(const std::string& key) const;
  const std::string& source() const { return source_; }

 private:
  const Json& at(const std::string& key) const;
  const Json& value_;
  std::string source_;
  std::string path_;
};

Json to_json(const Eigen::Vector3d& v);
Json to_json(const Eigen::Matrix3d& m);  // rows
Json to_json(const Eigen::MatrixXd& m);  // rows

}  // namespace gyrocal
