// gyrocal report: one self-contained HTML page of a calibration (report/calibration_report.hpp),
// and the page the other verbs write with --report.
#include <chrono>
#include <cstdlib>
#include <ctime>
#include <fmt/format.h>

#include "gyrocal/core/error.hpp"
#include "gyrocal/core/files.hpp"
#include "gyrocal/core/json.hpp"
#include "gyrocal/core/text.hpp"
#include "gyrocal/core/version.hpp"
#include "gyrocal/log/log.hpp"
#include "gyrocal/report/calibration_report.hpp"

#include "common.hpp"

namespace gyrocal::cli {

namespace {

std::string& stored_command_line() {
  static std::string line;
  return line;
}

}  // namespace

// The page's one line that changes between runs: when it was written (SOURCE_DATE_EPOCH, the
// reproducible-builds convention, fixes it).
std::string generated_line() {
  std::time_t t = std::time(nullptr);
  if (const char* epoch = std::getenv("SOURCE_DATE_EPOCH"))
    t = static_cast<std::time_t>(std::strtoll(epoch, nullptr, 10));
  std::tm utc{};
  gmtime_r(&t, &utc);
  char text[32];
  std::strftime(text, sizeof text, "%Y-%m-%d %H:%M:%S UTC", &utc);
  return fmt::format("Written {} by gyrocal {}.", text, kVersion);
}

void set_command_line(int argc, char** argv) {
  std::string line = "gyrocal";
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    const bool plain =
        !a.empty() && a.find_first_not_of("abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789-_=.,/:+@%") ==
                          std::string::npos;
    std::string quoted = "'";
    for (char c : a) quoted += c == '\'' ? std::string("'\\''") : std::string(1, c);
    line += " " + (plain ? a : quoted + "'");
  }
  stored_command_line() = printable(line);
}

void write_report(const std::string& path, ReportInput& input, const std::vector<std::string>& input_paths) {
  input.command_line = stored_command_line();
  for (const std::string& p : input_paths)
    if (!p.empty() && p != "-") input.input_files.emplace_back(p, file_sha256(p));
  AtomicFile file(path);
  file.write(calibration_report(input, generated_line()));
  file.commit();
}

void add_report(CLI::App& app) {
  struct Flags {
    std::vector<std::string> models;
    std::string means, log, validation, compare, allan, metrics, out, title = "gyrocal calibration report";
    LogSourceFlags source;
  };
  auto f = std::make_shared<Flags>();
  CLI::App* cmd = app.add_subcommand(
      "report",
      "One self-contained HTML page of a calibration: every parameter with its standard error, every figure (inline "
      "SVG), the validation, the Allan deviation, the provenance; nothing loaded from the network");
  cmd->add_option("--model", f->models, "A model (JSON); give it again for more")->required();
  cmd->add_option("--means", f->means, "The plateau means it was fitted on (segment --out)");
  cmd->add_option("--log", f->log, "The session's log (a hand-held or thermal session, or the rate-table run)");
  cmd->add_option("--validation", f->validation, "validate --json output");
  cmd->add_option("--compare", f->compare, "compare --json output");
  cmd->add_option("--allan", f->allan, "allan --json output");
  cmd->add_option("--metrics", f->metrics, "metrics --json output (the figures of merit)");
  cmd->add_option("--title", f->title, "The page's title");
  cmd->add_option("--out", f->out, "The page to write (HTML)")->required();
  add_log_source_flags(cmd, f->source);
  cmd->callback([f] {
    std::vector<std::string> inputs = f->models;
    inputs.insert(inputs.end(), {f->means, f->log, f->validation, f->compare, f->allan, f->metrics});
    check_paths(inputs, {f->out});
    ReportInput in;
    in.title = f->title;
    for (const std::string& m : f->models) in.models.emplace_back(m, read_json_file(m));
    PlateauTable means;
    RateLog log;
    Json validation, compare, allan, metrics;
    if (!f->means.empty()) in.means = &(means = read_means(f->means));
    if (!f->log.empty()) {
      log = read_log(f->log, log_read_options(f->source));
      in.log = &log;
      in.log_name = f->log;
    }
    if (!f->validation.empty()) in.validation = &(validation = read_json_file(f->validation));
    if (!f->compare.empty()) in.compare = &(compare = read_json_file(f->compare));
    if (!f->allan.empty()) in.allan = &(allan = read_json_file(f->allan));
    if (!f->metrics.empty()) in.metrics = &(metrics = read_json_file(f->metrics));
    write_report(f->out, in, inputs);
    fmt::print(summary(), "{}: the report of {}\n", printable(f->out), f->models.front());
  });
}

}  // namespace gyrocal::cli
