#include <cmath>
#include <fmt/format.h>

#include "common.hpp"
#include "gyrocal/noise/allan.hpp"
#include "gyrocal/report/allan_plot.hpp"
#include "gyrocal/core/error.hpp"
#include "gyrocal/core/files.hpp"
#include "progress.hpp"

namespace gyrocal::cli {

void add_allan(CLI::App& app) {
  struct Flags {
    std::string log, taus = "octave", json, plot, kalibr, topic = "/imu0";
    double lsb_per_dps = 0, confidence = 0.683;
    bool plain = false, modified = false;
  };
  auto f = std::make_shared<Flags>();
  CLI::App* cmd = app.add_subcommand(
      "allan", "Allan deviation of a static log and the noise terms (IEEE Std 952) of each gyro axis, and of ax,ay,az "
               "(m/s^2) when the log has them");
  cmd->add_option("--log", f->log, "Static log (CSV with t and gx,gy,gz in deg/s; ax,ay,az in m/s^2 optional)")->required();
  cmd->add_option("--taus", f->taus, "Cluster times: octave, decade, all, or a number of taus per decade")
      ->default_val("octave");
  cmd->add_option("--json", f->json, "Write the curves and noise terms as JSON, keyed by column (gx, gy, gz, ...)");
  cmd->add_option("--plot", f->plot, "Write the log-log plot with intervals and the fitted model (PNG, through gnuplot)");
  cmd->add_option("--kalibr", f->kalibr, "Write the noise file camera-IMU calibration tools read (imu.yaml)");
  cmd->add_option("--topic", f->topic, "The IMU topic named in the noise file")->default_val("/imu0");
  auto* plain = cmd->add_flag("--plain", f->plain, "Also the plain (non-overlapping) Allan deviation");
  auto* modified = cmd->add_flag("--modified", f->modified, "Also the modified Allan deviation");
  plain->excludes(modified);
  cmd->add_option("--confidence", f->confidence, "Confidence of the intervals (0.683: 1 sigma)")
      ->default_val(0.683)->check(CLI::Range(0.5, 0.999));
  cmd->add_option("--lsb-per-dps", f->lsb_per_dps, "Read gx,gy,gz as raw counts with this sensitivity, LSB/(deg/s)");
  cmd->callback([f] {
    allan_clusters(1000, f->taus);  // a bad --taus is a usage error before the log is read
    LogReadOptions read;
    read.gyro_lsb_per_dps = f->lsb_per_dps;
    LogReader reader(f->log, read);
    std::vector<std::string> names = {"gx", "gy", "gz"};
    for (const char* a : {"ax", "ay", "az"})
      if (std::find(reader.names().begin(), reader.names().end(), a) != reader.names().end()) names.push_back(a);
    // One pass over the file: each column integrated as it streams by; the time step checked.
    std::vector<PhaseSeries> series;
    RateLog block;
    double dt = 0, last_t = NAN;
    std::size_t rows = 0;
    Progress progress("read " + f->log);
    while (reader.next(block)) {
      const std::vector<double>& t = block.t_s();
      if (series.empty()) {
        if (t.size() < 2) throw_at(f->log, block.line_of(0), "need two or more samples to tell the sample rate");
        dt = t[1] - t[0];
        for (std::size_t i = 0; i < names.size(); ++i) series.emplace_back(dt);
        const double expected_rows = static_cast<double>(reader.file_size()) /
                                     (static_cast<double>(reader.bytes_read()) / static_cast<double>(t.size()));
        for (PhaseSeries& s : series) s.reserve(static_cast<std::size_t>(expected_rows));  // grows by remapping
      }
      for (std::size_t r = 0; r < t.size(); ++r) {
        const double step = r > 0 ? t[r] - t[r - 1] : (std::isnan(last_t) ? dt : t[r] - last_t);
        if (std::abs(step - dt) > 0.01 * dt)
          throw_at(f->log, block.line_of(r),
                   fmt::format("samples are not evenly spaced: the time step is {:g} s here, {:g} s at the start; "
                               "an Allan deviation needs an unbroken log at one rate",
                               step, dt));
      }
      last_t = t.back();
      for (std::size_t i = 0; i < names.size(); ++i) {
        const std::vector<double>& y = block.column(names[i]);
        series[i].append(y.data(), y.size());
      }
      rows += t.size();
      if (reader.file_size() > 0)
        progress.update(static_cast<double>(reader.bytes_read()) / static_cast<double>(reader.file_size()));
    }
    progress.finish();
    if (rows == 0) throw_at(f->log, 0, "no data rows after the header");
    const std::vector<std::size_t> clusters = allan_clusters(rows, f->taus);
    std::vector<AllanColumn> columns;
    Progress compute("allan");
    for (std::size_t i = 0; i < names.size(); ++i) {
      AllanColumn c;
      c.name = names[i];
      c.accelerometer = names[i][0] == 'a';
      c.rate_hz = 1.0 / dt;
      c.samples = rows;
      AllanOptions o;
      o.confidence = f->confidence;
      c.adev = allan_deviation(series[i], clusters, o);
      if (f->plain || f->modified) {
        o.kind = f->plain ? AllanKind::plain : AllanKind::modified;
        c.extra = allan_deviation(series[i], clusters, o);
        c.extra_kind = o.kind;
      }
      c.terms = noise_terms(c.adev);
      columns.push_back(std::move(c));
      series[i] = PhaseSeries(dt);  // its memory is no longer needed
      compute.update(static_cast<double>(i + 1) / static_cast<double>(names.size()));
    }
    compute.finish();
    // The noise file first: if the log cannot give its values, nothing is written.
    std::string yaml;
    if (!f->kalibr.empty()) yaml = kalibr_imu_yaml(columns, f->topic);
    if (!f->json.empty()) write_json_file(f->json, allan_to_json(columns));
    if (!f->kalibr.empty()) write_text_file(f->kalibr, yaml);
    if (!f->plot.empty()) {
      const std::string note = write_allan_plot(columns, f->plot);
      if (!note.empty()) warn(note);
    }
    fmt::print("{}: {} samples at {:g} Hz ({:.3g} h), {} taus\n\n{}", f->log, rows, 1.0 / dt,
               static_cast<double>(rows) * dt / 3600.0, clusters.size(), allan_table(columns));
  });
}

}  // namespace gyrocal::cli
