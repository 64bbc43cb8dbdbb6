#include "gyrocal/allan.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <boost/math/distributions/chi_squared.hpp>
#include <charconv>
#include <cmath>
#include <cstring>
#include <fmt/format.h>
#include <thread>

#include "gyrocal/error.hpp"
#include "gyrocal/io.hpp"
#include "gyrocal/plot.hpp"
#include "gyrocal/threads.hpp"

namespace gyrocal {

namespace {

constexpr double kFlickerFloor = 0.66435;  // sqrt(2 ln 2 / pi): ADEV floor per unit B (IEEE Std 952)
constexpr double kDegToRad = 3.14159265358979323846 / 180.0;
constexpr double kStandardGravity = 9.80665;  // m/s^2 per g (ISO 80000-3)

// Runs body(first, last) over [0, n) split into one chunk per thread (one chunk when small).
template <class Body>
void parallel_chunks(std::size_t n, unsigned threads, Body body) {
  const std::size_t chunks = n < (std::size_t(1) << 18) ? 1 : std::min<std::size_t>(threads, n);
  if (chunks <= 1) {
    body(0, n, 0);
    return;
  }
  std::vector<std::thread> pool;
  for (std::size_t c = 0; c < chunks; ++c)
    pool.emplace_back([&, c] { body(n * c / chunks, n * (c + 1) / chunks, c); });
  for (std::thread& t : pool) t.join();
}

// Sum of squared second differences x[k+2m] - 2 x[k+m] + x[k] for k = first, first + step, ... < last.
// Eight independent lanes in two four-double vectors (the same sum whatever the vector width);
// built for AVX-512, AVX2 and plain x86-64, the best the processor has chosen at load time.
#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__) && !defined(__SANITIZE_ADDRESS__)
__attribute__((target_clones("avx512f", "avx2", "default")))
#endif
double second_difference_sum(const double* x, std::size_t m, std::size_t first, std::size_t last, std::size_t step) {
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
std::vector<double> overlapping_sums(const double* x, std::size_t N, const std::vector<std::size_t>& m,
                                     unsigned threads) {
  constexpr std::size_t block = 4096;
  const std::size_t K = N - 2 * m.front();  // the longest k range (smallest m)
  const std::size_t chunks = K < (std::size_t(1) << 18) ? 1 : threads;
  std::vector<std::vector<double>> partial(chunks, std::vector<double>(m.size(), 0.0));
  auto sweep = [&](std::size_t c) {
    const std::size_t a0 = K * c / chunks, a1 = K * (c + 1) / chunks;
    for (std::size_t a = a0; a < a1; a += block) {
      const std::size_t b = std::min(a + block, a1);
      for (std::size_t i = 0; i < m.size(); ++i) {
        const std::size_t limit = N - 2 * m[i];
        if (a >= limit) break;  // m ascending: larger ones end earlier
        partial[c][i] += second_difference_sum(x, m[i], a, std::min(b, limit), 1);
      }
    }
  };
  if (chunks == 1) {
    sweep(0);
  } else {
    std::vector<std::thread> pool;
    for (std::size_t c = 0; c < chunks; ++c) pool.emplace_back(sweep, c);
    for (std::thread& t : pool) t.join();
  }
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
      throw_usage("--taus: expected octave, decade, all or a number of taus per decade (1 to 1000), found '" +
                  spacing + "'");
    for (double e = 0;; e += 1.0 / static_cast<double>(per_decade)) {
      const auto v = static_cast<std::size_t>(std::llround(std::pow(10.0, e)));
      if (v > largest) break;
      if (m.empty() || v != m.back()) m.push_back(v);
    }
  }
  return m;
}

PhaseSeries::PhaseSeries(double tau0_s) : tau0_s_(tau0_s) {
  if (!(tau0_s > 0) || !std::isfinite(tau0_s)) throw Error("the sample interval must be > 0 s");
  reserve(0);
  size_ = 1;  // x[0] = 0
}

void PhaseSeries::reserve(std::size_t samples) {
  const std::size_t want = samples + 1;
  if (data_.data() && data_.size() >= want) return;
  if (!data_.data()) data_ = DoubleBuffer(want);
  else data_.grow(want);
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
  const std::size_t T = n >= (std::size_t(1) << 20) ? std::min(8u, thread_count(0)) : 1;
  Running end;
  if (T == 1) {
    end = prefix_sum(y, n, offset_, tau0_s_, {sum_, carry_}, out);
  } else {
    // A large block on all cores: each chunk's running sum from zero, then the chunks before it
    // added (one rounding more per sample, far below the compensated sum's own error).
    std::vector<Running> local(T);
    std::vector<std::thread> pool;
    for (std::size_t c = 0; c < T; ++c)
      pool.emplace_back([&, c] {
        const std::size_t a = n * c / T, b = n * (c + 1) / T;
        local[c] = prefix_sum(y + a, b - a, offset_, tau0_s_, c == 0 ? Running{sum_, carry_} : Running{}, out + a);
      });
    for (std::thread& t : pool) t.join();
    pool.clear();
    std::vector<double> base(T, 0.0);
    for (std::size_t c = 1; c < T; ++c) base[c] = base[c - 1] + (local[c - 1].sum + local[c - 1].carry);
    for (std::size_t c = 1; c < T; ++c)
      pool.emplace_back([&, c] {
        const std::size_t a = n * c / T, b = n * (c + 1) / T;
        const double shift = base[c] * tau0_s_;
        for (std::size_t i = a; i < b; ++i) out[i] += shift;
      });
    for (std::thread& t : pool) t.join();
    end = {base[T - 1] + local[T - 1].sum, local[T - 1].carry};
  }
  size_ += n;
  sum_ = end.sum;
  carry_ = end.carry;
}

double allan_edf(int alpha, double m, double N) {
  double edf = 0;
  switch (alpha) {
    case 2: edf = (N + 1) * (N - 2 * m) / (2 * (N - m)); break;
    case 1: {
      const double a = std::log((N - 1) / (2 * m)), b = std::log((2 * m + 1) * (N - 1) / 4);
      edf = a > 0 && b > 0 ? std::exp(std::sqrt(a * b)) : 1.0;
      break;
    }
    case 0: edf = (3 * (N - 1) / (2 * m) - 2 * (N - 2) / N) * 4 * m * m / (4 * m * m + 5); break;
    case -1:
      edf = m == 1 ? 2 * (N - 2) * (N - 2) / (2.3 * N - 4.9) : 5 * N * N / (4 * m * (N + 3 * m));
      break;
    default: edf = (N - 2) / (m * (N - 3) * (N - 3)) * ((N - 1) * (N - 1) - 3 * m * (N - 1) + 4 * m * m); break;
  }
  return std::isfinite(edf) ? std::max(edf, 1.0) : 1.0;
}

std::vector<AllanPoint> allan_deviation(const PhaseSeries& series, const std::vector<std::size_t>& clusters,
                                        const AllanOptions& o) {
  if (!(o.confidence > 0 && o.confidence < 1)) throw_usage("the confidence must be between 0 and 1");
  const double* x = series.phase();
  const std::size_t N = series.size();  // phase points
  const unsigned threads = thread_count(o.threads);
  std::vector<AllanPoint> out;
  std::optional<int> last_alpha;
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
    const std::size_t span = o.kind == AllanKind::modified ? 3 * m : 2 * m;
    if (span + 1 > N) continue;  // fewer than two clusters: no estimate
    AllanPoint p;
    p.m = m;
    p.tau_s = static_cast<double>(m) * series.tau0_s();
    const double tau2 = p.tau_s * p.tau_s;
    double var = 0;
    if (o.kind == AllanKind::overlapping) {
      const std::size_t terms = N - 2 * m;
      var = sums[static_cast<std::size_t>(std::lower_bound(sorted.begin(), sorted.end(), m) - sorted.begin())];
      p.terms = terms;
      var /= 2 * tau2 * static_cast<double>(terms);
    } else if (o.kind == AllanKind::plain) {
      const std::size_t terms = (N - 1) / m - 1;
      var = second_difference_sum(x, m, 0, terms * m, m);
      p.terms = terms;
      var /= 2 * tau2 * static_cast<double>(terms);
    } else {
      const std::size_t terms = N - 3 * m + 1;
      std::vector<double> partial(threads, 0.0);
      parallel_chunks(terms, threads, [&](std::size_t a, std::size_t b, std::size_t c) {
        partial[c] = modified_sum(x, m, a, b);
      });
      for (double v : partial) var += v;
      p.terms = terms;
      var /= 2 * static_cast<double>(m) * static_cast<double>(m) * tau2 * static_cast<double>(terms);
    }
    p.dev = std::sqrt(var);
    // Noise type (the previous tau's when too few points remain), degrees of freedom, interval.
    if (const auto a = noise_alpha(x, N, m, scratch)) last_alpha = a;
    p.alpha = last_alpha.value_or(0);
    p.edf = o.kind == AllanKind::plain
                ? allan_edf(p.alpha, 1.0, static_cast<double>((N - 1) / m + 1))
                : allan_edf(p.alpha, static_cast<double>(m), static_cast<double>(N));
    const boost::math::chi_squared chi(p.edf);
    const double lo = boost::math::quantile(chi, 0.5 * (1 - o.confidence));
    const double hi = boost::math::quantile(chi, 0.5 * (1 + o.confidence));
    p.dev_low = std::sqrt(var * p.edf / hi);
    p.dev_high = std::sqrt(var * p.edf / lo);
    out.push_back(p);
  }
  return out;
}

double NoiseTerms::model_dev(double tau) const {
  const double v = 3 * fit_quantization * fit_quantization / (tau * tau) + fit_white * fit_white / tau +
                   kFlickerFloor * kFlickerFloor * fit_bias_instability * fit_bias_instability +
                   fit_random_walk * fit_random_walk * tau / 3 + fit_ramp * fit_ramp * tau * tau / 2;
  return std::sqrt(v);
}

namespace {

// The stretch of the curve (consecutive segments whose log-log slope is within 1/4 of slope)
// with the most degrees of freedom, and the line of that slope through it, read at tau_ref.
NoiseReading line_reading(const std::vector<AllanPoint>& c, std::size_t lo, std::size_t hi, double slope,
                          double tau_ref, double factor, const std::string& what) {
  NoiseReading r;
  r.tau_s = tau_ref;
  std::size_t best_first = 0, best_last = 0;
  double best_weight = 0;
  for (std::size_t i = lo; i + 1 <= hi && i + 1 < c.size();) {
    auto ok = [&](std::size_t k) {
      const double s = std::log(c[k + 1].dev / c[k].dev) / std::log(c[k + 1].tau_s / c[k].tau_s);
      return std::abs(s - slope) <= 0.25 && std::min(c[k].edf, c[k + 1].edf) >= 3;
    };
    if (!ok(i)) {
      ++i;
      continue;
    }
    std::size_t j = i;
    while (j + 1 <= hi && j + 1 < c.size() && ok(j)) ++j;  // segments i .. j-1, points i .. j
    double w = 0;
    for (std::size_t k = i; k <= j; ++k) w += c[k].edf;
    if (w > best_weight) best_weight = w, best_first = i, best_last = j;
    i = j;
  }
  if (best_weight == 0) {
    r.note = fmt::format("no stretch of the curve has the {} slope {:+g}", what, slope);
    return r;
  }
  // The line through the (up to) three points of the stretch nearest tau_ref, weighted by edf:
  // a reading at tau_ref where the stretch covers it, the stretch's end extended where not.
  std::vector<std::size_t> pts;
  for (std::size_t k = best_first; k <= best_last; ++k) pts.push_back(k);
  std::sort(pts.begin(), pts.end(), [&](std::size_t a, std::size_t b) {
    return std::abs(std::log(c[a].tau_s / tau_ref)) < std::abs(std::log(c[b].tau_s / tau_ref));
  });
  pts.resize(std::min<std::size_t>(pts.size(), 3));
  double sw = 0, s = 0;
  for (std::size_t k : pts) {
    s += c[k].edf * (std::log(c[k].dev) - slope * std::log(c[k].tau_s));
    sw += c[k].edf;
  }
  r.points = pts.size();
  r.from_tau_s = c[best_first].tau_s;
  r.to_tau_s = c[best_last].tau_s;
  r.value = std::exp(s / sw) * std::pow(tau_ref, slope) * factor;
  return r;
}

}  // namespace

NoiseTerms noise_terms(const std::vector<AllanPoint>& c) {
  NoiseTerms t;
  if (c.size() < 2) {
    const std::string note = "the log is too short: fewer than two taus";
    for (NoiseReading* r : {&t.quantization, &t.white, &t.bias_instability, &t.random_walk, &t.ramp}) r->note = note;
    return t;
  }
  // A sensor's low-pass filter makes the curve rise over the shortest taus before the white noise
  // takes over: points before a first peak at tau <= 1 s are left out of readings and fit.
  std::size_t s0 = 0;
  if (c.size() > 2 && c[1].dev > c[0].dev) {
    std::size_t p = 1;
    while (p + 1 < c.size() && c[p + 1].dev > c[p].dev) ++p;
    if (p + 1 < c.size() && c[p].tau_s <= 1.0) s0 = p;
  }
  // Bias instability: the minimum, among the points with 3 or more degrees of freedom (the last
  // one or two taus of a log rest on a handful of clusters).
  std::size_t eligible = c.size();
  while (eligible > s0 + 1 && c[eligible - 1].edf < 3) --eligible;
  std::size_t k = s0;
  for (std::size_t i = s0 + 1; i < eligible; ++i)
    if (c[i].dev < c[k].dev) k = i;
  NoiseReading& b = t.bias_instability;
  b.value = c[k].dev / kFlickerFloor;
  b.tau_s = c[k].tau_s;
  b.points = 1;
  if (k + 1 == eligible) {
    b.upper_bound = true;
    b.note = fmt::format("the curve still falls at the longest tau ({:g} s): the bias instability is below this value; "
                         "a longer log shows the minimum",
                         c[k].tau_s);
  } else if (k == s0) {
    b.note = "the curve is lowest at the shortest tau: it rises from there, so the flicker floor is not resolved";
  }
  // The terms in the order IEEE Std 952 draws them: quantisation and white noise before the
  // minimum, random walk and ramp after it.
  t.quantization = line_reading(c, s0, k, -1.0, std::sqrt(3.0), 1.0, "quantisation");
  t.white = line_reading(c, s0, k, -0.5, 1.0, 1.0, "white-noise (random walk of the integral)");
  t.random_walk = line_reading(c, k, c.size() - 1, 0.5, 3.0, 1.0, "random-walk");
  t.ramp = line_reading(c, k, c.size() - 1, 1.0, std::sqrt(2.0), 1.0, "ramp");
  // The weighted non-negative fit of the whole model (from f0 on): every subset of the five
  // terms, the feasible one with the least weighted residual.
  std::size_t f0 = s0;
  if (const NoiseReading* first = t.quantization.value ? &t.quantization : t.white.value ? &t.white : nullptr)
    while (f0 < c.size() && c[f0].tau_s < first->from_tau_s) ++f0;
  const long P = static_cast<long>(c.size() - f0);
  Eigen::MatrixXd A(P, 5);
  Eigen::VectorXd y(P);
  for (long i = 0; i < P; ++i) {
    const AllanPoint& q = c[f0 + static_cast<std::size_t>(i)];
    const double tau = q.tau_s, v = q.dev;
    // Relative sd of the AVAR estimate, sqrt(2 / edf), and 10 % for what the model leaves out.
    const double w = 1.0 / (v * v * std::sqrt(2.0 / q.edf + 0.01));
    A.row(i) << 3 / (tau * tau), 1 / tau, kFlickerFloor * kFlickerFloor, tau / 3, tau * tau / 2;
    A.row(i) *= w;
    y[i] = v * v * w;
  }
  double best = INFINITY;
  Eigen::VectorXd coef = Eigen::VectorXd::Zero(5);
  for (unsigned mask = 1; mask < 32; ++mask) {
    std::vector<long> cols;
    for (long j = 0; j < 5; ++j)
      if (mask & (1u << j)) cols.push_back(j);
    if (static_cast<long>(cols.size()) > P) continue;
    Eigen::MatrixXd As(P, static_cast<long>(cols.size()));
    Eigen::VectorXd scale(static_cast<long>(cols.size()));
    for (std::size_t j = 0; j < cols.size(); ++j) {
      scale[static_cast<long>(j)] = A.col(cols[j]).norm();
      As.col(static_cast<long>(j)) = A.col(cols[j]) / scale[static_cast<long>(j)];
    }
    Eigen::ColPivHouseholderQR<Eigen::MatrixXd> qr(As);
    if (qr.rank() < As.cols()) continue;
    const Eigen::VectorXd s = qr.solve(y);
    if ((s.array() < 0).any()) continue;
    const double res = (As * s - y).squaredNorm();
    if (res < best) {
      best = res;
      coef.setZero();
      for (std::size_t j = 0; j < cols.size(); ++j) coef[cols[j]] = s[static_cast<long>(j)] / scale[static_cast<long>(j)];
    }
  }
  t.fit_quantization = std::sqrt(coef[0]);
  t.fit_white = std::sqrt(coef[1]);
  t.fit_bias_instability = std::sqrt(coef[2]);
  t.fit_random_walk = std::sqrt(coef[3]);
  t.fit_ramp = std::sqrt(coef[4]);
  return t;
}

namespace {

// Units of one sensor: names for keys and for people, and the conversions the field uses.
struct Units {
  std::string rate, key;  // "deg/s", "dps"
  bool gyro;
};
Units units_of(const AllanColumn& c) {
  return c.accelerometer ? Units{"m/s^2", "mps2", false} : Units{"deg/s", "dps", true};
}

Json opt(const std::optional<double>& v, double scale = 1.0) { return v ? Json(*v * scale) : Json(nullptr); }

}  // namespace

Json allan_to_json(const std::vector<AllanColumn>& columns) {
  Json out = Json::object();
  for (const AllanColumn& c : columns) {
    const Units u = units_of(c);
    Json j = {{"unit", u.rate}, {"rate_hz", c.rate_hz}, {"samples", c.samples}, {"kind", "overlapping"}};
    auto curve = [&](const std::vector<AllanPoint>& pts, const std::string& prefix, const std::string& dev_name) {
      Json tau = Json::array(), dev = Json::array(), lo = Json::array(), hi = Json::array(), edf = Json::array(),
           alpha = Json::array();
      for (const AllanPoint& p : pts) {
        tau.push_back(p.tau_s);
        dev.push_back(p.dev);
        lo.push_back(p.dev_low);
        hi.push_back(p.dev_high);
        edf.push_back(p.edf);
        alpha.push_back(p.alpha);
      }
      j[prefix + "tau_s"] = tau;
      j[dev_name] = dev;
      j[dev_name + "_low"] = lo;
      j[dev_name + "_high"] = hi;
      j[prefix + "edf"] = edf;
      j[prefix + "noise_alpha"] = alpha;
    };
    curve(c.adev, "", "adev");
    if (c.extra_kind == AllanKind::plain) curve(c.extra, "plain_", "plain_adev");
    if (c.extra_kind == AllanKind::modified) curve(c.extra, "modified_", "mdev");
    const NoiseTerms& t = c.terms;
    Json notes = Json::array();
    auto note = [&](const char* term, const NoiseReading& r) {
      if (!r.note.empty()) notes.push_back(std::string(term) + ": " + r.note);
    };
    note("quantisation", t.quantization);
    note("white noise", t.white);
    note("bias instability", t.bias_instability);
    note("random walk", t.random_walk);
    note("ramp", t.ramp);
    if (u.gyro) {
      j["quantization_deg"] = opt(t.quantization.value);
      j["noise_density_dps_rthz"] = opt(t.white.value);
      j["noise_density_rad_s_rthz"] = opt(t.white.value, kDegToRad);
      j["angle_random_walk_deg_rth"] = opt(t.white.value, 60.0);
      j["bias_instability_dps"] = opt(t.bias_instability.value);
      j["bias_instability_dph"] = opt(t.bias_instability.value, 3600.0);
      j["rate_random_walk_dps_rts"] = opt(t.random_walk.value);
      j["rate_random_walk_dph_rth"] = opt(t.random_walk.value, 3600.0 * 60.0);
      j["rate_random_walk_rad_s2_rthz"] = opt(t.random_walk.value, kDegToRad);
      j["rate_ramp_dps2"] = opt(t.ramp.value);
      j["rate_ramp_dph2"] = opt(t.ramp.value, 3600.0 * 3600.0);
      j["fit"] = {{"quantization_deg", t.fit_quantization},
                  {"noise_density_dps_rthz", t.fit_white},
                  {"bias_instability_dph", t.fit_bias_instability * 3600.0},
                  {"rate_random_walk_dps_rts", t.fit_random_walk},
                  {"rate_ramp_dps2", t.fit_ramp}};
    } else {
      j["quantization_mps"] = opt(t.quantization.value);
      j["noise_density_mps2_rthz"] = opt(t.white.value);
      j["velocity_random_walk_mps_rth"] = opt(t.white.value, 60.0);
      j["bias_instability_mps2"] = opt(t.bias_instability.value);
      j["bias_instability_ug"] = opt(t.bias_instability.value, 1e6 / kStandardGravity);
      j["random_walk_mps3_rthz"] = opt(t.random_walk.value);
      j["ramp_mps3"] = opt(t.ramp.value);
      j["fit"] = {{"quantization_mps", t.fit_quantization},
                  {"noise_density_mps2_rthz", t.fit_white},
                  {"bias_instability_mps2", t.fit_bias_instability},
                  {"random_walk_mps3_rthz", t.fit_random_walk},
                  {"ramp_mps3", t.fit_ramp}};
    }
    j["bias_instability_tau_s"] = t.bias_instability.value ? Json(t.bias_instability.tau_s) : Json(nullptr);
    j["bias_instability_upper_bound"] = t.bias_instability.upper_bound;
    j["notes"] = notes;
    out[c.name] = j;
  }
  return out;
}

std::string allan_table(const std::vector<AllanColumn>& columns) {
  if (columns.empty()) return "";
  std::string s = "Overlapping Allan deviation (1 sigma interval from the equivalent degrees of freedom)\n";
  s += fmt::format("  {:>12}", "tau_s");
  for (const AllanColumn& c : columns)
    s += fmt::format(" {:>34}", fmt::format("{} ({})", c.name, units_of(c).rate));
  s += "\n";
  std::vector<double> taus;
  for (const AllanColumn& c : columns)
    for (const AllanPoint& p : c.adev) taus.push_back(p.tau_s);
  std::sort(taus.begin(), taus.end());
  taus.erase(std::unique(taus.begin(), taus.end()), taus.end());
  for (double tau : taus) {
    s += fmt::format("  {:>12.6g}", tau);
    for (const AllanColumn& c : columns) {
      const auto it = std::find_if(c.adev.begin(), c.adev.end(), [&](const AllanPoint& p) { return p.tau_s == tau; });
      s += it == c.adev.end() ? fmt::format(" {:>34}", "-")
                              : fmt::format(" {:>34}", fmt::format("{:.4e} [{:.3e}, {:.3e}]", it->dev, it->dev_low,
                                                                   it->dev_high));
    }
    s += "\n";
  }
  auto value = [](const NoiseReading& r, double scale, const char* spec) {
    return r.value ? fmt::format(fmt::runtime(spec), *r.value * scale) : std::string("-");
  };
  s += "\nNoise terms (IEEE Std 952), read off the curve; the weighted fit of the whole model in brackets\n";
  for (const AllanColumn& c : columns) {
    const NoiseTerms& t = c.terms;
    s += fmt::format("  {} ({} samples at {:g} Hz, {:.3g} h):\n", c.name, c.samples, c.rate_hz,
                     static_cast<double>(c.samples) / c.rate_hz / 3600.0);
    if (!c.accelerometer) {
      s += fmt::format("    noise density        {} deg/s/sqrt(Hz) = {} rad/s/sqrt(Hz); angle random walk {} deg/sqrt(h)  [{:.4g} deg/s/sqrt(Hz)]\n",
                       value(t.white, 1, "{:.4g}"), value(t.white, kDegToRad, "{:.4g}"), value(t.white, 60, "{:.4g}"),
                       t.fit_white);
      s += fmt::format("    bias instability     {}{} deg/h at tau {:g} s  [{:.4g} deg/h]\n",
                       t.bias_instability.upper_bound ? "< " : "", value(t.bias_instability, 3600, "{:.4g}"),
                       t.bias_instability.tau_s, t.fit_bias_instability * 3600);
      s += fmt::format("    rate random walk     {} deg/s/sqrt(s) = {} deg/h/sqrt(h)  [{:.4g} deg/s/sqrt(s)]\n",
                       value(t.random_walk, 1, "{:.4g}"), value(t.random_walk, 216000, "{:.4g}"), t.fit_random_walk);
      s += fmt::format("    quantisation         {} deg  [{:.4g} deg]; rate ramp {} deg/s^2  [{:.4g} deg/s^2]\n",
                       value(t.quantization, 1, "{:.4g}"), t.fit_quantization, value(t.ramp, 1, "{:.4g}"), t.fit_ramp);
    } else {
      s += fmt::format("    noise density        {} m/s^2/sqrt(Hz); velocity random walk {} m/s/sqrt(h)  [{:.4g} m/s^2/sqrt(Hz)]\n",
                       value(t.white, 1, "{:.4g}"), value(t.white, 60, "{:.4g}"), t.fit_white);
      s += fmt::format("    bias instability     {}{} m/s^2 = {} ug at tau {:g} s  [{:.4g} m/s^2]\n",
                       t.bias_instability.upper_bound ? "< " : "", value(t.bias_instability, 1, "{:.4g}"),
                       value(t.bias_instability, 1e6 / kStandardGravity, "{:.4g}"), t.bias_instability.tau_s,
                       t.fit_bias_instability);
      s += fmt::format("    random walk          {} m/s^3/sqrt(Hz)  [{:.4g}]\n", value(t.random_walk, 1, "{:.4g}"),
                       t.fit_random_walk);
      s += fmt::format("    quantisation         {} m/s  [{:.4g} m/s]; ramp {} m/s^3  [{:.4g} m/s^3]\n",
                       value(t.quantization, 1, "{:.4g}"), t.fit_quantization, value(t.ramp, 1, "{:.4g}"), t.fit_ramp);
    }
    for (const auto& [term, r] : {std::pair<const char*, const NoiseReading*>{"white noise", &t.white},
                                  {"bias instability", &t.bias_instability},
                                  {"random walk", &t.random_walk},
                                  {"quantisation", &t.quantization},
                                  {"ramp", &t.ramp}})
      if (!r->note.empty()) s += fmt::format("    note, {}: {}\n", term, r->note);
  }
  return s;
}

std::string kalibr_imu_yaml(const std::vector<AllanColumn>& columns, const std::string& topic) {
  struct Sensor {
    bool accel;
    const char* density_key;
    const char* walk_key;
    const char* density_unit;
    const char* walk_unit;
    double scale;
  };
  std::string s = "# IMU noise parameters for camera-IMU calibration, written by gyrocal allan from the Allan\n"
                  "# deviation of a static log: the largest value over the axes; continuous-time densities.\n";
  double rate_hz = 0;
  for (const Sensor& sensor : {Sensor{true, "accelerometer_noise_density", "accelerometer_random_walk", "m/s^2/sqrt(Hz)",
                                      "m/s^3/sqrt(Hz)", 1.0},
                               Sensor{false, "gyroscope_noise_density", "gyroscope_random_walk", "rad/s/sqrt(Hz)",
                                      "rad/s^2/sqrt(Hz)", kDegToRad}}) {
    double density = 0, walk = 0;
    std::string axes;
    bool any = false;
    for (const AllanColumn& c : columns) {
      if (c.accelerometer != sensor.accel) continue;
      any = true;
      rate_hz = c.rate_hz;
      const double n = c.terms.white.value ? *c.terms.white.value : c.terms.fit_white;
      const double k = c.terms.random_walk.value ? *c.terms.random_walk.value : c.terms.fit_random_walk;
      if (!(n > 0))
        throw Error(c.name + ": the log shows no white-noise stretch and the fit gives it no weight; cannot write the "
                             "noise density");
      if (!(k > 0))
        throw Error(c.name + ": the log is too short to show the random walk (no +1/2 slope, none in the fit); record "
                             "a longer static log for the noise file");
      density = std::max(density, n * sensor.scale);
      walk = std::max(walk, k * sensor.scale);
      axes += fmt::format("#   {}: density {:.4e}, random walk {:.4e}{}\n", c.name, n * sensor.scale, k * sensor.scale,
                          c.terms.random_walk.value ? "" : " (random walk from the model fit)");
    }
    if (!any) continue;
    s += fmt::format("{}{}: {:.6e}   # {}\n{}: {:.6e}   # {}\n", axes, sensor.density_key, density, sensor.density_unit,
                     sensor.walk_key, walk, sensor.walk_unit);
  }
  s += fmt::format("rostopic: {}\nupdate_rate: {:g}   # Hz\n", topic, rate_hz);
  return s;
}

std::string write_allan_plot(const std::vector<AllanColumn>& columns, const std::string& png) {
  std::string base = png;
  if (base.size() > 4 && base.substr(base.size() - 4) == ".png") base.resize(base.size() - 4);
  std::string dat;
  for (const AllanColumn& c : columns) {
    dat += "# " + c.name + ": tau_s adev adev_low adev_high model\n";
    for (const AllanPoint& p : c.adev)
      dat += fmt::format("{:.9g} {:.9g} {:.9g} {:.9g} {:.9g}\n", p.tau_s, p.dev, p.dev_low, p.dev_high,
                         c.terms.model_dev(p.tau_s));
    dat += "\n\n";
  }
  write_text_file(base + ".dat", dat);
  const bool mixed = std::any_of(columns.begin(), columns.end(), [](const AllanColumn& c) { return c.accelerometer; }) &&
                     std::any_of(columns.begin(), columns.end(), [](const AllanColumn& c) { return !c.accelerometer; });
  std::string gp = fmt::format(
      "# gnuplot script written by gyrocal allan\nset terminal pngcairo size 1000,750\nset output '{}'\n"
      "set logscale xy\nset format y '10^{{%L}}'\nset format x '10^{{%L}}'\nset grid xtics ytics mxtics mytics\n"
      "set xlabel 'cluster time tau (s)'\nset ylabel 'overlapping Allan deviation ({})'\nset key bottom left\n"
      "set title 'Allan deviation: points with 1 sigma intervals, lines the fitted noise model'\n",
      png, mixed ? "deg/s for g*, m/s^2 for a*" : (columns.front().accelerometer ? "m/s^2" : "deg/s"));
  const char* colours[] = {"#0072bd", "#d95319", "#77ac30", "#7e2f8e", "#edb120", "#4dbeee"};
  gp += "plot ";
  for (std::size_t i = 0; i < columns.size(); ++i) {
    const char* colour = colours[i % 6];
    gp += fmt::format("{}'{}.dat' index {} using 1:2:3:4 with yerrorbars pt 7 ps 0.8 lc rgb '{}' title '{}', "
                      "'' index {} using 1:5 with lines dt 2 lw 2 lc rgb '{}' notitle",
                      i ? ", " : "", base, i, colour, columns[i].name, i, colour);
  }
  gp += "\n";
  write_text_file(base + ".gp", gp);
  return run_gnuplot(base + ".gp");
}

}  // namespace gyrocal
