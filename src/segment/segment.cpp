#include "gyrocal/segment/segment.hpp"

#include <algorithm>
#include <cmath>
#include <fmt/format.h>
#include <functional>
#include <memory>
#include <utility>

#include "gyrocal/core/axis.hpp"
#include "gyrocal/core/enum_table.hpp"
#include "gyrocal/core/error.hpp"
#include "gyrocal/core/parallel.hpp"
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
  // f(block, r0, r1): rows [r0, r1) of a block.
  using RowsFn = std::function<void(const RateLog&, std::size_t, std::size_t)>;
  virtual ~Blocks() = default;
  virtual const RateLog* next() = 0;  // nullptr after the last block
  virtual void rewind() = 0;
  // Rows [first, first + count) of the log (counted from its first row), given to f in order;
  // fewer where the log ends. After rewind(), each call asks for rows after those of the one
  // before; the rows between are passed over without being read where the source allows.
  virtual void visit_rows(std::size_t first, std::size_t count, const RowsFn& f) = 0;
  virtual const std::string& source() const = 0;
  virtual bool has_true_rate() const = 0;
  virtual unsigned threads() const = 0;  // the cores a pass may use (0: all)
};

class MemoryBlocks final : public Blocks {
 public:
  explicit MemoryBlocks(const RateLog& log) : log_(log) {}
  const RateLog* next() override { return std::exchange(done_, true) ? nullptr : &log_; }
  void rewind() override { done_ = false; }
  void visit_rows(std::size_t first, std::size_t count, const RowsFn& f) override {
    const std::size_t rows = log_.rows();
    if (first < rows) f(log_, first, std::min(rows, first + count));
  }
  const std::string& source() const override { return log_.source; }
  bool has_true_rate() const override { return log_.has_true_rate(); }
  unsigned threads() const override { return 0; }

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
      noticed_ = true;  // the reader that reached the end has passed on its warnings
      have_ = false;
      return nullptr;
    }
    if (options_.progress && reader_->file_size() > 0)
      options_.progress((static_cast<double>(done_) +
                         static_cast<double>(reader_->bytes_read()) / static_cast<double>(reader_->file_size())) /
                        passes_);
    first_row_ = end_row_;
    end_row_ += block_.rows();
    have_ = true;
    LogReader::Mark m;
    if ((marks_.empty() || marks_.back().first < end_row_) && reader_->mark(m)) marks_.emplace_back(end_row_, m);
    return &block_;
  }
  void rewind() override {
    // Every reader checks the rows it reads; only the first to read them all says what it found.
    LogReadOptions o = options_;
    if (o.notice)
      o.notice = [this, notice = options_.notice](const std::string& w) {
        if (!noticed_) notice(w);
      };
    // Made before the last one goes: a pipe's bytes are kept while a reader of it is open.
    reader_ = std::make_unique<LogReader>(path_, o);
    first_row_ = end_row_ = 0;
    have_ = false;
  }
  void visit_rows(std::size_t first, std::size_t count, const RowsFn& f) override {
    reader_->set_block_bytes(kVisitBytes);
    const std::size_t last = first + count;
    while (true) {
      if (have_ && first < end_row_ && last > first_row_) {
        f(block_, std::max(first, first_row_) - first_row_, std::min(last, end_row_) - first_row_);
        if (last <= end_row_) return;
      }
      // From the last place a block began before `first`, where the reader is behind it.
      const auto after = std::upper_bound(marks_.begin(), marks_.end(), first,
                                          [](std::size_t row, const auto& m) { return row < m.first; });
      if (after != marks_.begin() && std::prev(after)->first > end_row_ && reader_->seek(std::prev(after)->second)) {
        end_row_ = std::prev(after)->first;
        have_ = false;
      }
      std::size_t skipped = 0;
      if (first > end_row_ && reader_->skip_rows(first - end_row_, skipped)) {
        end_row_ += skipped;
        have_ = false;
        if (end_row_ < first) return;  // the log ends before
      }
      if (!next()) return;
    }
  }
  const std::string& source() const override { return path_; }
  bool has_true_rate() const override { return true_rate_; }
  unsigned threads() const override { return options_.threads; }

 private:
  static constexpr std::size_t kVisitBytes = std::size_t{64} << 10;  // blocks of a few rows' visits
  std::string path_;
  LogReadOptions options_;
  std::unique_ptr<LogReader> reader_;
  RateLog block_;
  std::vector<std::pair<std::size_t, LogReader::Mark>> marks_;  // where the blocks read so far ended
  std::size_t first_row_ = 0, end_row_ = 0;                     // of block_ in the log, when have_
  bool have_ = false;
  int passes_ = 1, done_ = 0;
  bool true_rate_ = false;
  bool noticed_ = false;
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
// A sample at or beyond the limit on any axis: saturated, left out of the means.
bool saturated_sample(double x, double y, double z, double limit) {
  return std::abs(x) >= limit || std::abs(y) >= limit || std::abs(z) >= limit;
}

struct Accumulated {
  std::array<RunningStats, 3> g{}, w{};
  std::size_t saturated = 0;
  double first_s = NAN, last_s = NAN;  // first and last sample in the window, saturated or not
  std::size_t line = 0;                // of the first sample at or after the window's start
  bool has_line = false;

  void add(double t, const double g3[3], const double* w3, double limit) {
    if (std::isnan(first_s)) first_s = t;
    last_s = t;
    if (saturated_sample(g3[0], g3[1], g3[2], limit)) {
      ++saturated;
      return;
    }
    for (std::size_t i = 0; i < 3; ++i) g[i].add(g3[i]);
    if (w3)
      for (std::size_t i = 0; i < 3; ++i) w[i].add(w3[i]);
  }
  // The samples of a later stretch of the window, after this one's.
  void append(const Accumulated& later) {
    if (!std::isnan(later.first_s)) {
      if (std::isnan(first_s)) first_s = later.first_s;
      last_s = later.last_s;
    }
    if (later.has_line) mark_line(later.line);
    saturated += later.saturated;
    for (std::size_t i = 0; i < 3; ++i) {
      g[i].merge(later.g[i]);
      w[i].merge(later.w[i]);
    }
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

// The log's sums in blocks of `rows_per_block` consecutive rows from its first, kept as the log
// streams by: a window's sums are those of the blocks it holds
// whole and of the samples of the one or two blocks its edges cut, which alone a second pass
// reads. Each block sums its unsaturated samples about its first one, so that no division is
// made per sample and no large mean cancels.
class BlockSums {
 public:
  struct Block {
    double first_t = 0, last_t = 0;
    std::size_t line = 0;       // of the first row
    std::size_t saturated = 0;  // samples at or beyond the limit, left out of g
    std::array<RunningStats, 3> g{};
    // The block as the sums of a stretch of a window that holds it whole.
    Accumulated sums() const {
      Accumulated a;
      a.g = g;
      a.saturated = saturated;
      a.first_s = first_t;
      a.last_s = last_t;
      a.mark_line(line);
      return a;
    }
  };

  BlockSums(double sample_rate_hz, double limit)
      : rows_(std::max(kMinRows, static_cast<std::size_t>(std::lround(kBlockS * sample_rate_hz)))), limit_(limit) {}

  void add(const RateLog& b) {
    const auto& t = b.t_s();
    const double* g[3] = {b.raw_dps(0).data(), b.raw_dps(1).data(), b.raw_dps(2).data()};
    const std::size_t rows = t.size();
    for (std::size_t r = 0; r < rows;) {
      if (count_ == 0) {
        blocks_.push_back({t[r], t[r], b.line_of(r), 0, {}});
        ref_ = {g[0][r], g[1][r], g[2][r]};
        n_ = 0;
        s1_ = s2_ = {0, 0, 0};
      }
      // The rows of this block that this part of the log holds, summed in registers.
      const std::size_t end = r + std::min(rows - r, rows_ - count_);
      double s1[3] = {s1_[0], s1_[1], s1_[2]}, s2[3] = {s2_[0], s2_[1], s2_[2]};
      const double ref[3] = {ref_[0], ref_[1], ref_[2]};
      std::size_t n = n_, saturated = 0;
      for (std::size_t k = r; k < end; ++k) {
        const double x = g[0][k], y = g[1][k], z = g[2][k];
        if (saturated_sample(x, y, z, limit_)) {
          ++saturated;
          continue;
        }
        ++n;
        const double d[3] = {x - ref[0], y - ref[1], z - ref[2]};
        for (std::size_t i = 0; i < 3; ++i) {
          s1[i] += d[i];
          s2[i] += d[i] * d[i];
        }
      }
      s1_ = {s1[0], s1[1], s1[2]};
      s2_ = {s2[0], s2[1], s2[2]};
      n_ = n;
      blocks_.back().saturated += saturated;
      blocks_.back().last_t = t[end - 1];
      count_ += end - r;
      r = end;
      if (count_ == rows_) close();
    }
  }
  void finish() {
    if (count_ > 0) close();
  }
  std::size_t rows_per_block() const { return rows_; }
  const std::vector<Block>& blocks() const { return blocks_; }

 private:
  // A block is a second of log, or 1024 rows where that is longer: at most about 100 bytes a
  // second (9 MB a day), and a cut block is quick to read again.
  static constexpr double kBlockS = 1.0;
  static constexpr std::size_t kMinRows = 1024;
  void close() {
    Block& b = blocks_.back();
    for (std::size_t i = 0; i < 3; ++i) {
      RunningStats& st = b.g[i];
      st.n = n_;
      if (n_ == 0) continue;
      const double n = static_cast<double>(n_), m = s1_[i] / n;
      st.mean = ref_[i] + m;
      st.m2 = std::max(0.0, s2_[i] - s1_[i] * m);
    }
    count_ = 0;
  }
  std::size_t rows_;
  double limit_;
  std::vector<Block> blocks_;
  std::size_t count_ = 0, n_ = 0;
  std::array<double, 3> ref_{}, s1_{}, s2_{};
};

// The sums of the holds' windows [begin + settle, end - settle] from the log's block sums: the
// blocks a window holds whole are merged; the samples of the blocks its edges cut come from one
// more pass, which reads only those blocks' rows (the holds are in time order). Each window
// takes, in row order, its first cut block's samples, its whole blocks, its last cut block's.
std::vector<Accumulated> sums_of_holds(Blocks& log,
                                       const BlockSums& block_sums,
                                       const std::vector<Hold>& holds,
                                       const SegmentOptions& o) {
  const std::vector<BlockSums::Block>& blocks = block_sums.blocks();
  const std::size_t nb = blocks.size(), per = block_sums.rows_per_block();
  const double limit = saturation_limit(o);
  struct Window {
    double t0, t1;
    std::size_t whole0, whole1;  // blocks [whole0, whole1) lie in the window whole
    Accumulated head, tail;      // the samples of the cut blocks before and after them
  };
  std::vector<Window> w(holds.size());
  std::vector<std::size_t> cut;  // the blocks an edge cuts, ascending
  for (std::size_t j = 0; j < holds.size(); ++j) {
    Window& x = w[j];
    x.t0 = holds[j].begin_s + o.settle_s;
    x.t1 = holds[j].end_s - o.settle_s;
    x.whole0 = static_cast<std::size_t>(
        std::partition_point(blocks.begin(), blocks.end(), [&](const auto& b) { return b.first_t < x.t0; }) -
        blocks.begin());
    x.whole1 = static_cast<std::size_t>(
        std::partition_point(blocks.begin(), blocks.end(), [&](const auto& b) { return b.last_t <= x.t1; }) -
        blocks.begin());
    if (x.whole0 > 0 && blocks[x.whole0 - 1].last_t >= x.t0) cut.push_back(x.whole0 - 1);
    if (x.whole1 < nb && blocks[x.whole1].first_t <= x.t1) cut.push_back(x.whole1);
  }
  std::sort(cut.begin(), cut.end());
  cut.erase(std::unique(cut.begin(), cut.end()), cut.end());
  // The cut blocks' samples, to the windows that hold them: before the whole blocks or after.
  log.rewind();
  std::size_t first_window = 0;
  for (const std::size_t c : cut) {
    while (first_window < w.size() && w[first_window].t1 < blocks[c].first_t) ++first_window;
    log.visit_rows(c * per, per, [&](const RateLog& b, std::size_t r0, std::size_t r1) {
      const auto& t = b.t_s();
      const std::vector<double>* g[3] = {&b.raw_dps(0), &b.raw_dps(1), &b.raw_dps(2)};
      for (std::size_t j = first_window; j < w.size() && w[j].t0 <= blocks[c].last_t; ++j) {
        Window& x = w[j];
        if (c >= x.whole0 && c < x.whole1) continue;  // a block a window holds whole is merged below
        Accumulated& acc = c < x.whole0 ? x.head : x.tail;
        for (std::size_t r = r0; r < r1; ++r) {
          if (t[r] < x.t0) continue;
          acc.mark_line(b.line_of(r));  // the first row at or after t0
          if (t[r] > x.t1) break;
          const double g3[3] = {(*g[0])[r], (*g[1])[r], (*g[2])[r]};
          acc.add(t[r], g3, nullptr, limit);
        }
      }
    });
  }
  std::vector<Accumulated> sums(holds.size());
  for (std::size_t j = 0; j < holds.size(); ++j) {
    const Window& x = w[j];
    Accumulated& acc = sums[j];
    acc = x.head;
    for (std::size_t k = x.whole0; k < x.whole1; ++k) acc.append(blocks[k].sums());
    acc.append(x.tail);
    // No row in the window: the line of the first row after its start, as a whole block gives it.
    if (!acc.has_line && x.whole0 < nb) acc.mark_line(blocks[x.whole0].line);
  }
  return sums;
}

// The plan placed in the log by the rate changes of one pass over it; refused where the log ends
// before a hold's window.
// block_sums: the log's, from the same pass.
std::vector<Hold> holds_from_plan(Blocks& log,
                                  double sample_rate_hz,
                                  const RatePlan& plan,
                                  const SegmentOptions& options,
                                  BlockSums& block_sums,
                                  SegmentResult& result) {
  internal::ChangeDetector detector(sample_rate_hz);
  // The two take each block together, on two cores where there are (each adds in row order).
  while (const RateLog* b = log.next())
    parallel_for(2, log.threads(), [&](std::size_t k) { k == 0 ? detector.add(*b) : block_sums.add(*b); });
  block_sums.finish();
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

namespace {

constexpr EnumTable<SegmentMethod, 2> kSegmentMethods{
    "segmentation method",
    {{{SegmentMethod::true_rate, "true-rate columns"},
      {SegmentMethod::plan_timing, "plan timing matched to the gyro signal"}}}};

}  // namespace

std::string to_string(SegmentMethod method) { return std::string(kSegmentMethods.name(method)); }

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
    BlockSums block_sums(fs, saturation_limit(o));
    const std::vector<Hold> holds = holds_from_plan(blocks, fs, *plan, o, block_sums, result);
    collect(blocks.source(), holds, sums_of_holds(blocks, block_sums, holds, o), o, true, result);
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
