#include "gyrocal/core/json.hpp"

#include <algorithm>
#include <cctype>
#include <climits>
#include <cmath>
#include <fmt/format.h>
#include <limits>
#include <set>
#include <utility>
#include <vector>

#include "gyrocal/core/error.hpp"
#include "gyrocal/core/files.hpp"
#include "gyrocal/core/text.hpp"

namespace gyrocal {

namespace {

// nlohmann's message without its "[json.exception.KIND.N] " prefix.
std::string without_exception_id(const Json::exception& e) {
  const std::string what = e.what();
  const auto bracket = what.find("] ");
  return bracket == std::string::npos ? what : what.substr(bracket + 2);
}

// A key given twice in one object: the JSON grammar (RFC 8259, section 4) leaves what it means
// to the reader, and a reader that kept one of the two would take a value the user may not have
// meant. Refused, naming the key.
struct RepeatedKey {
  std::string key;
};

// Parses text, refusing a key repeated in any one object.
Json parse_unique_keys(const std::string& text) {
  std::vector<std::set<std::string>> open;  // the keys seen in each object being read, innermost last
  return Json::parse(text, [&](int, Json::parse_event_t event, Json& parsed) {
    switch (event) {
      case Json::parse_event_t::object_start:
        open.emplace_back();
        break;
      case Json::parse_event_t::object_end:
        if (!open.empty()) open.pop_back();
        break;
      case Json::parse_event_t::key:
        if (!open.empty()) {
          std::string key = parsed.get<std::string>();
          if (!open.back().insert(key).second) throw RepeatedKey{std::move(key)};
        }
        break;
      default:
        break;
    }
    return true;
  });
}

}  // namespace

Json parse_json(const std::string& text, const std::string& source) {
  try {
    return parse_unique_keys(text);
  } catch (const RepeatedKey& r) {
    throw_at(source, 0,
             fmt::format("invalid JSON: the key \"{}\" appears twice in one object: expected each key once",
                         clipped(r.key)));
  } catch (const Json::parse_error& e) {
    const std::size_t byte = std::min<std::size_t>(e.byte, text.size());
    const std::size_t line = 1 + static_cast<std::size_t>(std::count(text.begin(), text.begin() + byte, '\n'));
    // After the prefix, "parse error at line L, column C: " repeats the position the message gives.
    std::string what = without_exception_id(e);
    if (const auto column = what.find("column "); column != std::string::npos)
      if (const auto colon = what.find(": ", column); colon != std::string::npos) what = what.substr(colon + 2);
    const std::size_t first = text.find_first_not_of(" \t\r\n\xef\xbb\xbf");
    const bool looks_csv =
        first != std::string::npos && (text[first] == '#' || std::isalpha(static_cast<unsigned char>(text[first])));
    throw_at(
        source, line,
        "invalid JSON: " + what + (looks_csv ? " (expected a JSON file; this looks like a CSV or text file)" : ""));
  } catch (const Json::exception& e) {
    // Numbers out of range (1e400) and other value errors: no position is known.
    throw_at(source, 0, "invalid JSON: " + without_exception_id(e));
  }
}

void throw_json_error(const std::string& source, const Json::exception& e) {
  throw_at(source, 0, "unexpected JSON content: " + without_exception_id(e));
}

Json read_json_file(const std::string& path) { return parse_json(read_text_file(path), path); }

void write_json_file(const std::string& path, const Json& value) { write_text_file(path, value.dump(2) + "\n"); }

std::string format_tag(const std::string& kind, int version) {
  return "gyrocal." + kind + "/" + std::to_string(version);
}

void check_format(const Json& doc, const std::string& kind, int version, const std::string& source) {
  const std::string expected = format_tag(kind, version);
  if (!doc.is_object()) throw_at(source, 0, "expected a JSON object with \"format\": \"" + expected + "\"");
  auto it = doc.find("format");
  if (it == doc.end() || !it->is_string()) throw_at(source, 0, "missing \"format\": expected \"" + expected + "\"");
  if (it->get<std::string>() != expected)
    throw_at(source, 0, "\"format\" is \"" + it->get<std::string>() + "\", expected \"" + expected + "\"");
}

JsonObject::JsonObject(const Json& value, std::string source, std::string path)
    : value_(value), source_(std::move(source)), path_(std::move(path)) {
  if (!value_.is_object())
    throw_at(source_, 0, (path_.empty() ? std::string("document") : path_) + ": expected an object");
}

std::string JsonObject::where(const std::string& key) const { return path_.empty() ? key : path_ + "." + key; }

void JsonObject::fail(const std::string& key, const std::string& expected) const {
  throw_at(source_, 0, where(key) + ": expected " + expected);
}

// A key given as null is there: null is no number, and is refused rather than read as a default.
bool JsonObject::has(const std::string& key) const { return value_.contains(key); }

const Json& JsonObject::at(const std::string& key) const {
  auto it = value_.find(key);
  if (it == value_.end()) throw_at(source_, 0, where(key) + ": missing");
  return *it;
}

JsonObject JsonObject::object(const std::string& key) const {
  const Json& v = at(key);
  if (!v.is_object()) fail(key, "an object");
  return JsonObject(v, source_, where(key));
}

double JsonObject::number(const std::string& key) const {
  const Json& v = at(key);
  if (!v.is_number()) fail(key, "a number");
  const double x = v.get<double>();
  if (!std::isfinite(x)) fail(key, "a finite number");
  return x;
}

double JsonObject::number_or(const std::string& key, double fallback) const {
  return has(key) ? number(key) : fallback;
}

double JsonObject::positive(const std::string& key) const {
  const double x = number(key);
  if (!(x > 0)) fail(key, "a number > 0");
  return x;
}

double JsonObject::non_negative_or(const std::string& key, double fallback) const {
  if (!has(key)) return fallback;
  const double x = number(key);
  if (x < 0) fail(key, "a number >= 0");
  return x;
}

int JsonObject::integer(const std::string& key) const {
  return static_cast<int>(integer_in(key, std::numeric_limits<int>::min(), std::numeric_limits<int>::max()));
}

long long JsonObject::integer_in(const std::string& key, long long lo, long long hi) const {
  const Json& v = at(key);
  if (!v.is_number_integer()) fail(key, "an integer");
  // An unsigned value beyond long long is out of every range asked for.
  const bool representable = !v.is_number_unsigned() || v.get<unsigned long long>() <= LLONG_MAX;
  const long long x = representable ? v.get<long long>() : 0;
  if (!representable || x < lo || x > hi) fail(key, fmt::format("an integer from {} to {}", lo, hi));
  return x;
}

std::size_t JsonObject::count(const std::string& key, std::size_t limit) const {
  return static_cast<std::size_t>(integer_in(key, 0, static_cast<long long>(limit)));
}

std::string JsonObject::string(const std::string& key) const {
  const Json& v = at(key);
  if (!v.is_string()) fail(key, "a string");
  return v.get<std::string>();
}

std::string JsonObject::string_or(const std::string& key, const std::string& fallback) const {
  return has(key) ? string(key) : fallback;
}

namespace {

bool is_finite_number(const Json& v) { return v.is_number() && std::isfinite(v.get<double>()); }

}  // namespace

Eigen::Vector3d JsonObject::vector3(const std::string& key) const {
  const Json& v = at(key);
  if (!v.is_array() || v.size() != 3 || !std::all_of(v.begin(), v.end(), is_finite_number))
    fail(key, "an array of 3 numbers");
  return {v[0].get<double>(), v[1].get<double>(), v[2].get<double>()};
}

Eigen::Vector3d JsonObject::vector3_or(const std::string& key, const Eigen::Vector3d& fallback) const {
  return has(key) ? vector3(key) : fallback;
}

Eigen::Matrix3d JsonObject::matrix3(const std::string& key) const {
  const Json& v = at(key);
  Eigen::Matrix3d m;
  if (!v.is_array() || v.size() != 3) fail(key, "3 rows of 3 numbers");
  for (int r = 0; r < 3; ++r) {
    const Json& row = v[static_cast<std::size_t>(r)];
    if (!row.is_array() || row.size() != 3 || !std::all_of(row.begin(), row.end(), is_finite_number))
      fail(key, "3 rows of 3 numbers");
    for (int c = 0; c < 3; ++c) m(r, c) = row[static_cast<std::size_t>(c)].get<double>();
  }
  return m;
}

std::vector<double> JsonObject::numbers(const std::string& key, std::optional<std::size_t> size) const {
  const Json& v = array(key);
  if (size && v.size() != *size) fail(key, fmt::format("an array of {} numbers", *size));
  std::vector<double> out;
  out.reserve(v.size());
  for (const Json& x : v) {
    if (!is_finite_number(x)) fail(key, "finite numbers");
    out.push_back(x.get<double>());
  }
  return out;
}

Eigen::MatrixXd JsonObject::matrix(const std::string& key, Eigen::Index rows, Eigen::Index cols) const {
  const Json& v = at(key);
  const std::string shape = fmt::format("{} rows of {} numbers", rows, cols);
  if (!v.is_array() || v.size() != static_cast<std::size_t>(rows)) fail(key, shape);
  for (const Json& row : v)  // the shape is checked before the matrix is allocated
    if (!row.is_array() || row.size() != static_cast<std::size_t>(cols)) fail(key, shape);
  Eigen::MatrixXd m(rows, cols);
  for (Eigen::Index r = 0; r < rows; ++r) {
    const Json& row = v[static_cast<std::size_t>(r)];
    if (!row.is_array() || row.size() != static_cast<std::size_t>(cols)) fail(key, shape);
    for (Eigen::Index c = 0; c < cols; ++c) {
      const Json& x = row[static_cast<std::size_t>(c)];
      if (!is_finite_number(x)) fail(key, "finite numbers");
      m(r, c) = x.get<double>();
    }
  }
  return m;
}

const Json& JsonObject::array(const std::string& key) const {
  const Json& v = at(key);
  if (!v.is_array()) fail(key, "an array");
  return v;
}

Json to_json(const Eigen::Vector3d& v) { return Json::array({v[0], v[1], v[2]}); }

Json to_json(const Eigen::Matrix3d& m) {
  Json rows = Json::array();
  for (int r = 0; r < 3; ++r) rows.push_back(Json::array({m(r, 0), m(r, 1), m(r, 2)}));
  return rows;
}

Json to_json(const Eigen::MatrixXd& m) {
  Json rows = Json::array();
  for (Eigen::Index r = 0; r < m.rows(); ++r) {
    Json row = Json::array();
    for (Eigen::Index c = 0; c < m.cols(); ++c) row.push_back(m(r, c));
    rows.push_back(row);
  }
  return rows;
}

}  // namespace gyrocal
