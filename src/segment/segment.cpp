#include "gyrocal/segment/segment.hpp"

#include <algorithm>
#include <cmath>
#include <fmt/format.h>
#include <memory>
#include <utility>

#include "gyrocal/core/axis.hpp"
#include "gyrocal/core/error.hpp"
#include "gyrocal/core/stats.hpp"
#include "gyrocal/log/timing.hpp"

#include "plan_alignment.hpp"

namespace gyrocal {

namespace {

std::string describe(std::size_t index, int axis, double rate_dps, double t0, double t1) {
  return fmt::format("plateau {} ({} axis, {:+g} deg/s, t = {:.2f} to {:.2f} s)", index + 1, axis_letter(axis),
                     rate_dps, t0, t1);
}

// Where the rows of a log come from, block by block: the log in memory (one block), or a file
// read in blocks. rewind() starts again at the first row.
class Blocks {
 public:
  virtual ~Blocks() = default;
  virtual const RateLog* next() = 0;  // nullptr after the last block
  virtual void rewind() = 0;
  virtual const std::string& source() const = 0;
  virtual bool has_true_rate() const = 0;
};

class MemoryBlocks final : public Blocks {
 public:
  explicit MemoryBlocks(const RateLog& log) : log_(log) {}
  const RateLog* next() override { return std::exchange(done_, true) ? nullptr : &log_; }
  void rewind() override { done_ = false; }
  const std::string& source() const override { return log_.source; }
  bool has_true_rate() const override { return log_.has_true_rate(); }

 private:
  const RateLog& log_;
  bool done_ = false;
};

// Progress, when read.progress is set, is over every pass the segmentation makes: `passes` full
// reads of the file (a pass that stops early, to find the sample rate, is not counted).
class FileBlocks final : public Blocks {
 public:
  FileBlocks(std::string path, LogReadOptions options)
      : path_(std::move(path)), options_(std::move(options)), reader_(std::make_unique<LogReader>(path_, options_)) {
    RateLog header;
    header.names = reader_->names();
    true_rate_ = header.has_true_rate();
  }
  void set_passes(int passes) { passes_ = passes; }
  const RateLog* next() override {
    if (!reader_->next(block_)) {
      done_ = std::min(done_ + 1, passes_);
      return nullptr;
    }
    if (options_.progress && reader_->file_size() > 0)
      options_.progress((static_cast<double>(done_) +
                         static_cast<double>(reader_->bytes_read()) / static_cast<double>(reader_->file_size())) /
                        passes_);
    return &block_;
  }
  void rewind() override { reader_ = std::make_unique<LogReader>(path_, options_); }
  const std::string& source() const override { return path_; }
  bool has_true_rate() const override { return true_rate_; }

 private:
  std::string path_;
  LogReadOptions options_;
  std::unique_ptr<LogReader> reader_;
  RateLog block_;
  int passes_ = 1, done_ = 0;
  bool true_rate_ = false;
};

// The sample rate from the median interval of the first 2001 rows; throws for fewer than 2 rows.
double sample_rate_hz(Blocks& blocks) {
  std::vector<double> t;
  blocks.rewind();
  while (t.size() < 2001)
    if (const RateLog* b = blocks.next()) {
      const auto& bt = b->t_s();
      t.insert(t.end(), bt.begin(), bt.begin() + static_cast<long>(std::min(bt.size(), 2001 - t.size())));
    } else {
      break;
    }
  blocks.rewind();
  if (t.size() < 2) throw_at(blocks.source(), 0, "the log has fewer than 2 rows");
  const double d = median_interval_s(t);  // the one estimator of the log stage, as static detection and allan
  if (!(d > 0)) throw_at(blocks.source(), 0, "cannot tell the sample rate from column 't'");
  return 1.0 / d;
}

// The mean and spread of one plateau's samples, leaving out saturated ones, added in row order.
struct Accumulated {
  std::array<RunningStats, 3> g{}, w{};
  std::size_t saturated = 0;
  double first_s = NAN, last_s = NAN;  // first and last sample in the window, saturated or not
  std::size_t line = 0;                // of the first sample at or after the window's start
  bool has_line = false;

  void add(double t, const double g3[3], const double* w3, double limit) {
    if (std::isnan(first_s)) first_s = t;
    last_s = t;
    if (std::abs(g3[0]) >= limit || std::abs(g3[1]) >= limit || std::abs(g3[2]) >= limit) {
      ++saturated;
      return;
    }
    for (std::size_t i = 0; i < 3; ++i) g[i].add(g3[i]);
    if (w3)
      for (std::size_t i = 0; i < 3; ++i) w[i].add(w3[i]);
  }
  void mark_line(std::size_t l) {
    if (!has_line) line = l, has_line = true;
  }
  Plateau plateau() const {
    Plateau p;
    p.n = g[0].n;
    for (int i = 0; i < 3; ++i) {
      p.raw_dps[i] = g[static_cast<std::size_t>(i)].mean;
      p.raw_sd_dps[i] = g[static_cast<std::size_t>(i)].sd();
      p.true_dps[i] = w[static_cast<std::size_t>(i)].mean;
    }
    if (!std::isnan(first_s)) {
      p.t_start_s = first_s;
      p.t_end_s = last_s;
    }
    return p;
  }
};

double saturation_limit(const SegmentOptions& o) { return o.full_scale_dps * (1 - 1e-9) - 1e-6; }

using internal::Hold;

// Turns holds and their windows' sums into plateau rows: saturation, sample count.
void collect(const std::string& source,
             const std::vector<Hold>& holds,
             const std::vector<Accumulated>& sums,
             const SegmentOptions& o,
             bool from_plan,
             SegmentResult& result) {
  for (std::size_t k = 0; k < holds.size(); ++k) {
    const Hold& h = holds[k];
    const Accumulated& acc = sums[k];
    const double t0 = h.begin_s + o.settle_s, t1 = h.end_s - o.settle_s;
    Plateau p = acc.plateau();
    const std::string label = describe(k, h.axis, h.rate_dps, t0, t1);
    if (acc.saturated > 0) {
      if (p.n < o.min_samples) {
        result.warnings.push_back(fmt::format("{}: {} of {} samples saturated at +-{:g} deg/s; plateau left out", label,
                                              acc.saturated, acc.saturated + p.n, o.full_scale_dps));
        continue;
      }
      result.warnings.push_back(fmt::format("{}: {} saturated samples (|output| >= {:g} deg/s) left out of the mean",
                                            label, acc.saturated, o.full_scale_dps));
    }
    if (p.n < o.min_samples)
      throw_at(source, acc.line,
               fmt::format("{} has {} samples after dropping {:g} s at each end: expected at least {}", label, p.n,
                           o.settle_s, o.min_samples));
    p.axis = h.axis;
    p.rate_dps = h.rate_dps;
    if (from_plan) {
      p.true_dps = Eigen::Vector3d::Zero();
      p.true_dps[h.axis] = h.rate_dps;
    }
    result.table.rows.push_back(p);
  }
}

// Holds from runs of constant true rate, and the sums of their windows, in one pass. A sample is
// in its run's window when it is settle_s or more after the run's first sample and settle_s or
// more before its last: it waits in `pending` until a later sample of the run (or the run's end)
// shows which, so the memory held is settle_s of samples, whatever the log's length.
std::vector<Hold> holds_from_true_rate(Blocks& blocks,
                                       double sample_rate_hz,
                                       const RatePlan* plan,
                                       const SegmentOptions& o,
                                       std::vector<Accumulated>& sums,
                                       SegmentResult& result) {
  const double dt = 1.0 / sample_rate_hz;
  double min_hold = o.min_hold_s;
  if (plan) {
    double shortest = plan->steps.front().hold_s;
    for (const PlanStep& s : plan->steps) shortest = std::min(shortest, s.hold_s);
    min_hold = std::min(min_hold, 0.5 * shortest);
  }
  const double limit = saturation_limit(o);
  struct Pending {
    double t, g[3], w[3];
  };
  // A queue in one vector: taken from `head`, compacted when half of it is taken.
  std::vector<Pending> pending;
  std::size_t head = 0;
  std::vector<Hold> holds;
  bool in_run = false;
  double run_w[3] = {0, 0, 0}, run_begin = 0, run_last = 0;
  Accumulated acc;
  auto close_run = [&](std::size_t next_line) {
    const double t1 = run_last - o.settle_s;
    for (std::size_t k = head; k < pending.size(); ++k)
      if (pending[k].t <= t1) acc.add(pending[k].t, pending[k].g, pending[k].w, limit);
    pending.clear();
    head = 0;
    if (run_last - run_begin + dt >= min_hold) {
      int axis = 0;
      double largest = 0;
      for (int i = 0; i < 3; ++i)
        if (std::abs(run_w[i]) > largest) largest = std::abs(run_w[i]), axis = i;
      const bool zero = largest <= o.rate_tolerance_dps;
      acc.mark_line(next_line);  // no sample reached the window: the next one's line
      holds.push_back({zero ? -1 : axis, zero ? 0.0 : run_w[axis], run_begin, run_last});
      sums.push_back(acc);
    }
    acc = Accumulated{};
  };
  while (const RateLog* b = blocks.next()) {
    const auto& t = b->t_s();
    const std::vector<double>* g[3] = {&b->raw_dps(0), &b->raw_dps(1), &b->raw_dps(2)};
    const std::vector<double>* w[3] = {&b->true_dps(0), &b->true_dps(1), &b->true_dps(2)};
    for (std::size_t r = 0; r < t.size(); ++r) {
      const double wr[3] = {(*w[0])[r], (*w[1])[r], (*w[2])[r]};
      bool same = in_run;
      for (int i = 0; i < 3 && same; ++i) same = std::abs(wr[i] - run_w[i]) <= o.rate_tolerance_dps;
      if (!same) {
        if (in_run) close_run(b->line_of(r));
        in_run = true;
        std::copy(wr, wr + 3, run_w);
        run_begin = t[r];
      }
      run_last = t[r];
      if (t[r] >= run_begin + o.settle_s) {
        if (!acc.has_line) acc.mark_line(b->line_of(r));
        pending.push_back({t[r], {(*g[0])[r], (*g[1])[r], (*g[2])[r]}, {wr[0], wr[1], wr[2]}});
      }
      // Samples settle_s or more before this one, of the same run, are in the window.
      const double ready = t[r] - o.settle_s;
      for (; head < pending.size() && pending[head].t <= ready; ++head)
        acc.add(pending[head].t, pending[head].g, pending[head].w, limit);
      if (head > 4096 && 2 * head > pending.size()) {
        pending.erase(pending.begin(), pending.begin() + static_cast<long>(head));
        head = 0;
      }
    }
  }
  if (in_run) close_run(0);
  if (holds.empty())
    throw_at(blocks.source(), 0,
             fmt::format("no constant-rate run of at least {:g} s in columns wx, wy, wz", min_hold));
  if (plan) {
    if (holds.size() == plan->steps.size()) {
      for (std::size_t k = 0; k < holds.size(); ++k) {
        holds[k].axis = axis_index(plan->steps[k].frame);
        holds[k].rate_dps = plan->steps[k].rate_dps;
      }
    } else {
      result.warnings.push_back(
          fmt::format("the log has {} constant-rate runs but the plan {} steps; plateaus labelled "
                      "from the true-rate columns",
                      holds.size(), plan->steps.size()));
    }
  }
  // A zero-rate plateau belongs to the series of the next rotating frame (else the previous).
  for (std::size_t k = 0; k < holds.size(); ++k) {
    if (holds[k].axis >= 0) continue;
    int axis = -1;
    for (std::size_t j = k + 1; j < holds.size() && axis < 0; ++j) axis = holds[j].axis;
    for (std::size_t j = k; j-- > 0 && axis < 0;) axis = holds[j].axis;
    holds[k].axis = axis < 0 ? 0 : axis;
  }
  return holds;
}

// The sums of the holds' windows [begin + settle, end - settle], in one pass over the log; the
// holds are in time order. Each block gives each window it overlaps a range of its rows.
std::vector<Accumulated> sums_of_holds(Blocks& blocks, const std::vector<Hold>& holds, const SegmentOptions& o) {
  std::vector<Accumulated> sums(holds.size());
  std::vector<double> t0(holds.size()), t1(holds.size());
  for (std::size_t j = 0; j < holds.size(); ++j) {
    t0[j] = holds[j].begin_s + o.settle_s;
    t1[j] = holds[j].end_s - o.settle_s;
  }
  const double limit = saturation_limit(o);
  std::size_t k = 0;  // the first window that may still get rows
  blocks.rewind();
  while (const RateLog* b = blocks.next()) {
    const auto& t = b->t_s();
    if (t.empty()) continue;
    const std::vector<double>* g[3] = {&b->raw_dps(0), &b->raw_dps(1), &b->raw_dps(2)};
    for (std::size_t j = k; j < holds.size() && t0[j] <= t.back(); ++j) {
      const auto first = static_cast<std::size_t>(std::lower_bound(t.begin(), t.end(), t0[j]) - t.begin());
      const auto last = static_cast<std::size_t>(std::upper_bound(t.begin(), t.end(), t1[j]) - t.begin());
      if (!sums[j].has_line) sums[j].mark_line(b->line_of(first));  // the first row at or after t0
      for (std::size_t r = first; r < last; ++r) {
        const double g3[3] = {(*g[0])[r], (*g[1])[r], (*g[2])[r]};
        sums[j].add(t[r], g3, nullptr, limit);
      }
    }
    while (k < holds.size() && t1[k] <= t.back()) ++k;
  }
  return sums;
}

// The plan placed in the log by the rate changes of one pass over it; refused where the log ends
// before a hold's window.
std::vector<Hold> holds_from_plan(
    Blocks& log, double sample_rate_hz, const RatePlan& plan, const SegmentOptions& options, SegmentResult& result) {
  internal::ChangeDetector detector(sample_rate_hz);
  while (const RateLog* b = log.next()) detector.add(*b);
  std::vector<Hold> holds = internal::align_plan(plan, detector, options, log.source(), result);
  for (std::size_t k = 0; k < holds.size(); ++k) {
    const Hold& h = holds[k];
    const double t0 = h.begin_s + options.settle_s, t1 = h.end_s - options.settle_s;
    if (t1 > detector.end_s)
      throw_at(
          log.source(), 0,
          fmt::format("the log ends at t = {:.2f} s but {} needs data until {:.2f} s: the log is shorter than the plan",
                      detector.end_s, describe(k, h.axis, h.rate_dps, t0, t1), t1));
  }
  return holds;
}

}  // namespace

std::string to_string(SegmentMethod method) {
  return method == SegmentMethod::true_rate ? "true-rate columns" : "plan timing matched to the gyro signal";
}

void SegmentOptions::validate() const {
  if (!(settle_s >= 0 && std::isfinite(settle_s))) throw_usage("the settle margin must be >= 0 s");
  if (!(min_hold_s >= 0 && std::isfinite(min_hold_s))) throw_usage("the shortest plateau must be >= 0 s");
  if (!(rate_tolerance_dps > 0 && std::isfinite(rate_tolerance_dps)))
    throw_usage("the true-rate tolerance must be > 0 deg/s");
  if (min_samples < 2) throw_usage("a plateau needs at least 2 samples");
  if (!(full_scale_dps > 0 && std::isfinite(full_scale_dps))) throw_usage("the full scale must be > 0 deg/s");
}

namespace {

SegmentResult segment_blocks(Blocks& blocks, const RatePlan* plan, const SegmentOptions& o) {
  o.validate();
  // Found once, from the first rows (which leaves the blocks at the start): a log of fewer than
  // 2 rows, or without a sample rate, is refused before anything else.
  const double fs = sample_rate_hz(blocks);
  SegmentResult result;
  result.table.source = blocks.source();
  std::vector<Accumulated> sums;
  if (blocks.has_true_rate()) {
    result.method = SegmentMethod::true_rate;
    const std::vector<Hold> holds = holds_from_true_rate(blocks, fs, plan, o, sums, result);
    collect(blocks.source(), holds, sums, o, false, result);
  } else {
    if (!plan)
      throw_at(blocks.source(), 0, "the log has no true-rate columns (wx, wy, wz): give the plan it was recorded with");
    result.method = SegmentMethod::plan_timing;
    const std::vector<Hold> holds = holds_from_plan(blocks, fs, *plan, o, result);
    collect(blocks.source(), holds, sums_of_holds(blocks, holds, o), o, true, result);
  }
  if (result.table.rows.empty()) throw_at(blocks.source(), 0, "no plateau left after segmenting");
  return result;
}

}  // namespace

SegmentResult segment(const RateLog& log, const RatePlan* plan, const SegmentOptions& o) {
  MemoryBlocks blocks(log);
  return segment_blocks(blocks, plan, o);
}

SegmentResult segment_file(const std::string& path,
                           const LogReadOptions& read,
                           const RatePlan* plan,
                           const SegmentOptions& o) {
  o.validate();
  FileBlocks blocks(path, read);
  // With true-rate columns one pass; by plan timing two (the block means, then the plateaus).
  blocks.set_passes(blocks.has_true_rate() ? 1 : 2);
  return segment_blocks(blocks, plan, o);
}

}  // namespace gyrocal
