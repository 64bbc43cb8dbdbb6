// A static log file to Allan deviations: read once, each column integrated as it streams by.
#include <algorithm>
#include <cmath>
#include <fmt/format.h>

#include "gyrocal/core/error.hpp"
#include "gyrocal/log/log.hpp"
#include "gyrocal/noise/allan.hpp"

namespace gyrocal {

void AllanLogOptions::validate() const {
  allan_clusters(1000, taus);  // a bad spacing throws a usage Error
  allan.validate();
}

AllanLog allan_of_log(const std::string& path, const AllanLogOptions& o) {
  o.validate();
  LogReadOptions read;
  read.gyro_lsb_per_dps = o.gyro_lsb_per_dps;
  LogReader reader(path, read);
  std::vector<std::string> names = {"gx", "gy", "gz"};
  for (const char* a : {"ax", "ay", "az"})
    if (std::find(reader.names().begin(), reader.names().end(), a) != reader.names().end()) names.push_back(a);
  // One pass over the file: each column integrated as it streams by; the time step checked.
  std::vector<PhaseSeries> series;
  RateLog block;
  double dt = 0, last_t = NAN;
  std::size_t rows = 0;
  while (reader.next(block)) {
    const std::vector<double>& t = block.t_s();
    if (series.empty()) {
      if (t.size() < 2) throw_at(path, block.line_of(0), "need two or more samples to tell the sample rate");
      dt = t[1] - t[0];
      for (std::size_t i = 0; i < names.size(); ++i) series.emplace_back(dt);
      const double expected_rows = static_cast<double>(reader.file_size()) /
                                   (static_cast<double>(reader.bytes_read()) / static_cast<double>(t.size()));
      for (PhaseSeries& s : series) s.reserve(static_cast<std::size_t>(expected_rows));  // grows by remapping
    }
    for (std::size_t r = 0; r < t.size(); ++r) {
      const double step = r > 0 ? t[r] - t[r - 1] : (std::isnan(last_t) ? dt : t[r] - last_t);
      if (std::abs(step - dt) > 0.01 * dt)
        throw_at(path, block.line_of(r),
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
    if (o.read_progress && reader.file_size() > 0)
      o.read_progress(static_cast<double>(reader.bytes_read()) / static_cast<double>(reader.file_size()));
  }
  if (rows == 0) throw_at(path, 0, "no data rows after the header");
  const std::vector<std::size_t> clusters = allan_clusters(rows, o.taus);
  AllanLog out;
  out.rows = rows;
  out.tau0_s = dt;
  out.taus = clusters.size();
  for (std::size_t i = 0; i < names.size(); ++i) {
    AllanColumn c;
    c.name = names[i];
    c.accelerometer = names[i][0] == 'a';
    c.rate_hz = 1.0 / dt;
    c.samples = rows;
    c.adev = allan_deviation(series[i], clusters, o.allan);
    if (o.extra) {
      AllanOptions extra = o.allan;
      extra.kind = *o.extra;
      c.extra = allan_deviation(series[i], clusters, extra);
      c.extra_kind = extra.kind;
    }
    c.terms = noise_terms(c.adev);
    out.columns.push_back(std::move(c));
    series[i] = PhaseSeries(dt);  // its memory is no longer needed
    if (o.compute_progress) o.compute_progress(static_cast<double>(i + 1) / static_cast<double>(names.size()));
  }
  return out;
}

}  // namespace gyrocal
