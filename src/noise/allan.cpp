#include "gyrocal/noise/allan.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <boost/math/distributions/chi_squared.hpp>
#include <charconv>
#include <cmath>
#include <cstring>
#include <fmt/format.h>

#include "gyrocal/core/buffer.hpp"
#include "gyrocal/core/error.hpp"
#include "gyrocal/core/files.hpp"
#include "gyrocal/core/parallel.hpp"

namespace gyrocal {

namespace {

// Long sums are cut into a fixed number of chunks whatever the thread count, each summed on its
// own and the partial sums added in order: the same bits on one core or many.
constexpr std::size_t kChunks = 8;
constexpr std::size_t kParallelFrom = std::size_t(1) << 18;  // terms; shorter sums stay in one piece

// Sum of squared second differences x[k+2m] - 2 x[k+m] + x[k] for k = first, first + step, ... < last.
// Eight independent lanes in two four-double vectors (the same sum whatever the vector width);
// built for AVX-512, AVX2 and plain x86-64, the best the processor has chosen at load time.
#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__) && !defined(__SANITIZE_ADDRESS__)
__attribute__((target_clones("avx512f", "avx2", "default")))
#endif
double
second_difference_sum(const double* x, std::size_t m, std::size_t first, std::size_t last, std::size_t step) {
  // GCC/Clang vector extension: four doubles, as many registers as the target has.
  typedef double v4d __attribute__((vector_size(32)));
  v4d acc0 = {0, 0, 0, 0}, acc1 = {0, 0, 0, 0};
  std::size_t k = first;
  if (step == 1) {
    const double* a = x;
    const double* b = x + m;
    const double* c = x + 2 * m;
    for (; k + 8 <= last; k += 8) {
      v4d a0, a1, b0, b1, c0, c1;  // unaligned loads
      std::memcpy(&a0, a + k, sizeof a0);
      std::memcpy(&a1, a + k + 4, sizeof a1);
      std::memcpy(&b0, b + k, sizeof b0);
      std::memcpy(&b1, b + k + 4, sizeof b1);
      std::memcpy(&c0, c + k, sizeof c0);
      std::memcpy(&c1, c + k + 4, sizeof c1);
      const v4d d0 = c0 - 2 * b0 + a0;
      const v4d d1 = c1 - 2 * b1 + a1;
      acc0 += d0 * d0;
      acc1 += d1 * d1;
    }
  }
  const double acc[8] = {acc0[0], acc0[1], acc0[2], acc0[3], acc1[0], acc1[1], acc1[2], acc1[3]};
  double tail = 0;
  for (; k < last; k += step) {
    const double d = x[k + 2 * m] - 2 * x[k + m] + x[k];
    tail += d * d;
  }
  return ((acc[0] + acc[1]) + (acc[2] + acc[3])) + ((acc[4] + acc[5]) + (acc[6] + acc[7])) + tail;
}

// The overlapping sums of every cluster size in one sweep over x: blocks of k in the outer loop,
// cluster sizes inside, so that x[k .. k + block) stays in cache for all of them and each
// cluster size adds only its two shifted blocks. sums[i] is the sum over k < N - 2 m[i].
std::vector<double> overlapping_sums(const double* x,
                                     std::size_t N,
                                     const std::vector<std::size_t>& m,
                                     unsigned threads) {
  constexpr std::size_t block = 4096;
  const std::size_t K = N - 2 * m.front();  // the longest k range (smallest m)
  const std::size_t chunks = K < kParallelFrom ? 1 : kChunks;
  std::vector<std::vector<double>> partial(chunks, std::vector<double>(m.size(), 0.0));
  auto sweep = [&](std::size_t c) {
    const auto [a0, a1] = chunk_bounds(K, chunks, c);
    for (std::size_t a = a0; a < a1; a += block) {
      const std::size_t b = std::min(a + block, a1);
      for (std::size_t i = 0; i < m.size(); ++i) {
        const std::size_t limit = N - 2 * m[i];
        if (a >= limit) break;  // m ascending: larger ones end earlier
        partial[c][i] += second_difference_sum(x, m[i], a, std::min(b, limit), 1);
      }
    }
  };
  parallel_for(chunks, threads, sweep);
  std::vector<double> sums(m.size(), 0.0);
  for (const auto& p : partial)
    for (std::size_t i = 0; i < m.size(); ++i) sums[i] += p[i];
  return sums;
}

// Sum over j in [first, last) of (sum_{i=j}^{j+m-1} d_i)^2, d_i the second difference at lag m.
double modified_sum(const double* x, std::size_t m, std::size_t first, std::size_t last) {
  auto d = [&](std::size_t i) { return x[i + 2 * m] - 2 * x[i + m] + x[i]; };
  double inner = 0;
  for (std::size_t i = first; i < first + m; ++i) inner += d(i);
  double s = 0;
  for (std::size_t j = first; j < last; ++j) {
    s += inner * inner;
    if (j + 1 < last) inner += d(j + m) - d(j);
  }
  return s;
}

// Lag-1 autocorrelation noise identification (Riley and Greenhall 2004) on phase data decimated
// to cluster size m: at most the first 65536 decimated points (the autocorrelation is then known
// to about 0.004, plenty to tell the power laws apart). z is scratch space.
std::optional<int> noise_alpha(const double* x, std::size_t N, std::size_t m, std::vector<double>& z) {
  z.clear();
  for (std::size_t j = 0; j < N && z.size() < 65536; j += m) z.push_back(x[j]);
  if (z.size() < 32) return std::nullopt;
  for (int d = 0;; ++d) {
    double mean = 0;
    for (double v : z) mean += v;
    mean /= static_cast<double>(z.size());
    double num = 0, den = 0;
    for (std::size_t i = 0; i < z.size(); ++i) {
      den += (z[i] - mean) * (z[i] - mean);
      if (i + 1 < z.size()) num += (z[i] - mean) * (z[i + 1] - mean);
    }
    const double r1 = den > 0 ? num / den : 0;
    const double delta = r1 / (1 + r1);
    if (delta < 0.25 || d >= 2) {
      const double p = -2 * (delta + d);
      return std::clamp(static_cast<int>(std::lround(p)) + 2, -2, 2);
    }
    for (std::size_t i = 0; i + 1 < z.size(); ++i) z[i] = z[i + 1] - z[i];
    z.pop_back();
  }
}

}  // namespace

std::vector<std::size_t> allan_clusters(std::size_t n, const std::string& spacing) {
  std::vector<std::size_t> m;
  if (n < 3) throw Error(fmt::format("an Allan deviation needs 3 or more samples, the log has {}", n));
  const std::size_t largest = (n - 1) / 2;
  if (spacing == "octave") {
    for (std::size_t v = 1; v <= largest; v *= 2) m.push_back(v);
  } else if (spacing == "decade") {
    for (std::size_t p = 1; p <= largest; p *= 10)
      for (std::size_t f : {1, 2, 5})
        if (f * p <= largest) m.push_back(f * p);
  } else if (spacing == "all") {
    for (std::size_t v = 1; v <= largest; ++v) m.push_back(v);
  } else {
    std::size_t per_decade = 0;
    const auto r = std::from_chars(spacing.data(), spacing.data() + spacing.size(), per_decade);
    if (r.ec != std::errc() || r.ptr != spacing.data() + spacing.size() || per_decade < 1 || per_decade > 1000)
      throw_usage("--taus: expected octave, decade, all or a number of taus per decade (1 to 1000), found '" + spacing +
                  "'");
    for (double e = 0;; e += 1.0 / static_cast<double>(per_decade)) {
      const auto v = static_cast<std::size_t>(std::llround(std::pow(10.0, e)));
      if (v > largest) break;
      if (m.empty() || v != m.back()) m.push_back(v);
    }
  }
  return m;
}

PhaseSeries::PhaseSeries(double tau0_s, unsigned threads) : tau0_s_(tau0_s), threads_(threads) {
  if (!(tau0_s > 0) || !std::isfinite(tau0_s)) throw Error("the sample interval must be > 0 s");
  reserve(0);
  size_ = 1;  // x[0] = 0
}

void PhaseSeries::reserve(std::size_t samples) {
  const std::size_t want = samples + 1;
  if (data_.data() && data_.size() >= want) return;
  if (!data_.data())
    data_ = DoubleBuffer(want);
  else
    data_.grow(want);
}

namespace {

struct Running {
  double sum = 0, carry = 0;
};

// out[i] = tau0 * (the running sum through y[i] - offset), starting from r; returns the end state.
// Neumaier-compensated: the phase stays exact to a few ulps over 10^8 samples, and the carry is
// off the sum's dependency chain (one addition per sample on it).
Running prefix_sum(const double* y, std::size_t n, double offset, double tau0, Running r, double* out) {
  double sum = r.sum, carry = r.carry;
  for (std::size_t i = 0; i < n; ++i) {
    const double v = y[i] - offset;
    const double t = sum + v;
    const double lost = std::abs(sum) >= std::abs(v) ? (sum - t) + v : (v - t) + sum;
    carry += lost;
    sum = t;
    out[i] = (sum + carry) * tau0;
  }
  return {sum, carry};
}

}  // namespace

void PhaseSeries::append(const double* y, std::size_t n) {
  if (n == 0) return;
  if (!has_offset_) {
    double s = 0;
    for (std::size_t i = 0; i < n; ++i) s += y[i];
    offset_ = s / static_cast<double>(n);
    has_offset_ = true;
  }
  if (data_.size() < size_ + n) reserve(std::max(size_ + n, data_.size() + data_.size() / 4) - 1);
  double* out = data_.data() + size_;
  const std::size_t T = n >= (std::size_t(1) << 20) ? kChunks : 1;
  Running end;
  if (T == 1) {
    end = prefix_sum(y, n, offset_, tau0_s_, {sum_, carry_}, out);
  } else {
    // A large block on all cores: each chunk's running sum from zero, then the chunks before it
    // added (one rounding more per sample, far below the compensated sum's own error).
    std::vector<Running> local(T);
    parallel_for(T, threads_, [&](std::size_t c) {
      const auto [a, b] = chunk_bounds(n, T, c);
      local[c] = prefix_sum(y + a, b - a, offset_, tau0_s_, c == 0 ? Running{sum_, carry_} : Running{}, out + a);
    });
    std::vector<double> base(T, 0.0);
    for (std::size_t c = 1; c < T; ++c) base[c] = base[c - 1] + (local[c - 1].sum + local[c - 1].carry);
    parallel_for(T - 1, threads_, [&](std::size_t k) {
      const auto [a, b] = chunk_bounds(n, T, k + 1);
      const double shift = base[k + 1] * tau0_s_;
      for (std::size_t i = a; i < b; ++i) out[i] += shift;
    });
    end = {base[T - 1] + local[T - 1].sum, local[T - 1].carry};
  }
  size_ += n;
  sum_ = end.sum;
  carry_ = end.carry;
}

double allan_edf(int alpha, double m, double N) {
  double edf = 0;
  switch (alpha) {
    case 2:
      edf = (N + 1) * (N - 2 * m) / (2 * (N - m));
      break;
    case 1: {
      const double a = std::log((N - 1) / (2 * m)), b = std::log((2 * m + 1) * (N - 1) / 4);
      edf = a > 0 && b > 0 ? std::exp(std::sqrt(a * b)) : 1.0;
      break;
    }
    case 0:
      edf = (3 * (N - 1) / (2 * m) - 2 * (N - 2) / N) * 4 * m * m / (4 * m * m + 5);
      break;
    case -1:
      edf = m == 1 ? 2 * (N - 2) * (N - 2) / (2.3 * N - 4.9) : 5 * N * N / (4 * m * (N + 3 * m));
      break;
    default:
      edf = (N - 2) / (m * (N - 3) * (N - 3)) * ((N - 1) * (N - 1) - 3 * m * (N - 1) + 4 * m * m);
      break;
  }
  return std::isfinite(edf) ? std::max(edf, 1.0) : 1.0;
}

void AllanOptions::validate() const {
  if (!(confidence > 0 && confidence < 1)) throw_usage("the confidence must be between 0 and 1");
}

namespace {

// The points of one series without their intervals: deviation, terms, noise type and degrees of
// freedom (alpha -3: too few decimated points to tell, the caller's choice).
std::vector<AllanPoint> raw_points(const PhaseSeries& series,
                                   const std::vector<std::size_t>& clusters,
                                   const AllanOptions& o,
                                   unsigned threads) {
  const double* x = series.phase();
  const std::size_t N = series.size();  // phase points
  std::vector<AllanPoint> out;
  std::vector<double> scratch;
  // The overlapping sums of all cluster sizes at once (ascending, each with two or more clusters).
  std::vector<std::size_t> sorted;
  for (std::size_t m : clusters)
    if (m > 0 && 2 * m + 1 <= N) sorted.push_back(m);
  std::sort(sorted.begin(), sorted.end());
  sorted.erase(std::unique(sorted.begin(), sorted.end()), sorted.end());
  std::vector<double> sums;
  if (o.kind == AllanKind::overlapping && !sorted.empty()) sums = overlapping_sums(x, N, sorted, threads);
  for (std::size_t m : clusters) {
    if (m == 0) throw Error("a cluster size must be >= 1");
    AllanPoint p;
    p.m = m;
    p.tau_s = static_cast<double>(m) * series.tau0_s();
    const std::size_t span = o.kind == AllanKind::modified ? 3 * m : 2 * m;
    if (span + 1 > N) {  // fewer than two clusters: no estimate from this series
      out.push_back(p);
      continue;
    }
    const double tau2 = p.tau_s * p.tau_s;
    double var = 0;
    if (o.kind == AllanKind::overlapping) {
      p.terms = N - 2 * m;
      var = sums[static_cast<std::size_t>(std::lower_bound(sorted.begin(), sorted.end(), m) - sorted.begin())];
      var /= 2 * tau2 * static_cast<double>(p.terms);
    } else if (o.kind == AllanKind::plain) {
      p.terms = (N - 1) / m - 1;
      var = second_difference_sum(x, m, 0, p.terms * m, m);
      var /= 2 * tau2 * static_cast<double>(p.terms);
    } else {
      p.terms = N - 3 * m + 1;
      const std::size_t chunks = p.terms < kParallelFrom ? 1 : kChunks;
      std::vector<double> partial(chunks, 0.0);
      parallel_for(chunks, threads, [&](std::size_t c) {
        const auto [a, b] = chunk_bounds(p.terms, chunks, c);
        partial[c] = modified_sum(x, m, a, b);
      });
      for (double v : partial) var += v;
      var /= 2 * static_cast<double>(m) * static_cast<double>(m) * tau2 * static_cast<double>(p.terms);
    }
    p.dev = std::sqrt(var);
    p.alpha = noise_alpha(x, N, m, scratch).value_or(-3);
    out.push_back(p);
  }
  return out;
}

double point_edf(const AllanPoint& p, AllanKind kind, std::size_t N) {
  return kind == AllanKind::plain ? allan_edf(p.alpha, 1.0, static_cast<double>((N - 1) / p.m + 1))
                                  : allan_edf(p.alpha, static_cast<double>(p.m), static_cast<double>(N));
}

void set_interval(AllanPoint& p, double confidence) {
  const boost::math::chi_squared chi(p.edf);
  const double lo = boost::math::quantile(chi, 0.5 * (1 - confidence));
  const double hi = boost::math::quantile(chi, 0.5 * (1 + confidence));
  const double var = p.dev * p.dev;
  p.dev_low = std::sqrt(var * p.edf / hi);
  p.dev_high = std::sqrt(var * p.edf / lo);
}

}  // namespace

std::vector<AllanPoint> allan_deviation(const PhaseSeries& series,
                                        const std::vector<std::size_t>& clusters,
                                        const AllanOptions& o) {
  return allan_deviation(std::vector<const PhaseSeries*>{&series}, clusters, o);
}

std::vector<AllanPoint> allan_deviation(const std::vector<const PhaseSeries*>& stretches,
                                        const std::vector<std::size_t>& clusters,
                                        const AllanOptions& o) {
  o.validate();
  const unsigned threads = thread_count(o.threads);
  std::vector<std::vector<AllanPoint>> each;
  for (const PhaseSeries* s : stretches) each.push_back(raw_points(*s, clusters, o, threads));
  std::vector<AllanPoint> out;
  int last_alpha = 0;
  for (std::size_t k = 0; k < clusters.size(); ++k) {
    // The stretches' squared differences pooled; their degrees of freedom added (independent
    // stretches); the noise type of the stretch with the most terms, or the previous tau's.
    AllanPoint p;
    p.m = clusters[k];
    double sum = 0;
    std::size_t most = 0;
    int alpha = -3;
    for (const std::vector<AllanPoint>& e : each)
      if (e[k].terms > 0) {
        p.tau_s = e[k].tau_s;
        sum += e[k].dev * e[k].dev * static_cast<double>(e[k].terms);
        p.terms += e[k].terms;
        if (e[k].terms > most && e[k].alpha != -3) most = e[k].terms, alpha = e[k].alpha;
      }
    if (p.terms == 0) continue;
    p.alpha = alpha != -3 ? (last_alpha = alpha) : last_alpha;
    p.dev = std::sqrt(sum / static_cast<double>(p.terms));
    for (std::size_t s = 0; s < each.size(); ++s)
      if (each[s][k].terms > 0) {
        AllanPoint q = each[s][k];
        q.alpha = p.alpha;
        p.edf += point_edf(q, o.kind, stretches[s]->size());
      }
    set_interval(p, o.confidence);
    out.push_back(p);
  }
  return out;
}

}  // namespace gyrocal
