/* gyrocal compensation kernels: the one definition of how every model type turns a raw gyro
 * output into a rate, shared by the C++ runtime (gyrocal/runtime/runtime.hpp) and by every C
 * header that `gyrocal export --format c` writes, which carries this text with its names filled in.
 *
 * The text is C99 and C++ at once: static inline functions, static const data, no heap, no
 * recursion, no variable-length arrays, nothing from the C library but <stdint.h>. Its names are
 * written with four markers, which the C++ runtime defines as macros and the exporter replaces:
 *   GR_REAL       the floating-point type (float or double)
 *   GR_FN(name)   a name of this numeric form: NAME_name in a header, name in a runtime namespace
 *   GR_C(value)   a constant of type GR_REAL (2.0f for float), so that float code stays in float
 *   GR_EXP_TERMS  the degree of the exponential's polynomial: 13 for double, 7 for float
 *   GR_OUT_OF_RANGE  the flag of an input this form cannot evaluate (bit 3, 8)
 * Sections start with a line "gyrocal-kernel: NAME" in a comment; the exporter copies the common
 * and real sections and the model type's, or for --numeric q31 the common, fixed and fixed-TYPE
 * sections.
 *
 * Rates are deg/s. Every function takes the raw output on the sensor axes (x, y, z), writes the
 * compensated rate, and returns flags: bit i (GR blind bit) when axis i lay in the model's blind
 * zone and was mapped to 0, and bit 3 when the model could not be evaluated for this input (the
 * iteration of poly did not converge, or a fixed-point form left the range it holds); the rate is
 * then the linear inverse. rate_dps may be raw_dps. */

/* gyrocal-kernel: common */

/* The largest layer of a network that the kernels evaluate (their scratch lives on the stack). */
enum { GR_FN(nn_max_units) = 32 };

/* gyrocal-kernel: real */

static inline GR_REAL GR_FN(abs)(GR_REAL x) { return x < GR_C(0.0) ? -x : x; }

/* out = d + E d for a matrix E = M - I near zero: a matrix M near the identity applied with one
 * rounding of the size of d (float keeps 2e-4 deg/s up to 2048 deg/s this way): 9
 * multiplications, 9 additions. */
static inline void GR_FN(apply3_near_identity)(const GR_REAL e[9], const GR_REAL d[3], GR_REAL out[3]) {
  const GR_REAL x = d[0], y = d[1], z = d[2];
  out[0] = x + (e[0] * x + e[1] * y + e[2] * z);
  out[1] = y + (e[3] * x + e[4] * y + e[5] * z);
  out[2] = z + (e[6] * x + e[7] * y + e[8] * z);
}

/* out = M d: 9 multiplications, 6 additions. */
static inline void GR_FN(apply3)(const GR_REAL m[9], const GR_REAL d[3], GR_REAL out[3]) {
  const GR_REAL x = d[0], y = d[1], z = d[2];
  out[0] = m[0] * x + m[1] * y + m[2] * z;
  out[1] = m[3] * x + m[4] * y + m[5] * z;
  out[2] = m[6] * x + m[7] * y + m[8] * z;
}

/* tanh x = 1 - 2 / (1 + e^(2x)), with e^t = 2^k e^r, k the nearest integer to t / ln 2, |r| <=
 * ln 2 / 2, and e^r by its Taylor polynomial of degree GR_EXP_TERMS. Beyond |x| = 20 tanh is 1
 * within 1e-17. */
static inline GR_REAL GR_FN(tanh)(GR_REAL x) {
  static const GR_REAL ln2_hi = GR_C(0.693145751953125);   /* ln 2 in 16 bits: k ln2_hi is exact */
  static const GR_REAL ln2_lo = GR_C(1.4286068202862268e-06); /* ln 2 - ln2_hi */
  GR_REAL t, r, p, base, scale;
  int k, n, i;
  if (x != x) return x; /* NaN */
  if (x > GR_C(20.0)) return GR_C(1.0);
  if (x < GR_C(-20.0)) return GR_C(-1.0);
  t = x + x;
  k = (int)(t * GR_C(1.4426950408889634) + (t < GR_C(0.0) ? GR_C(-0.5) : GR_C(0.5)));
  r = (t - (GR_REAL)k * ln2_hi) - (GR_REAL)k * ln2_lo;
  p = GR_C(1.0);
  for (i = GR_EXP_TERMS; i > 0; --i) p = GR_C(1.0) + p * r / (GR_REAL)i;
  /* 2^k by squaring: every product is exact. */
  n = k < 0 ? -k : k;
  base = k < 0 ? GR_C(0.5) : GR_C(2.0);
  scale = GR_C(1.0);
  while (n > 0) {
    if (n & 1) scale *= base;
    base *= base;
    n >>= 1;
  }
  return GR_C(1.0) - GR_C(2.0) / (GR_C(1.0) + p * scale);
}

/* gyrocal-kernel: linear */

typedef struct {
  GR_REAL bias_dps[3];
  GR_REAL k_inv_minus_identity[9]; /* K^-1 - I, row-major */
} GR_FN(linear_model);

/* w = K^-1 (raw - b): 21 floating-point operations. */
static inline unsigned GR_FN(linear)(const GR_FN(linear_model) * m, const GR_REAL raw_dps[3], GR_REAL rate_dps[3]) {
  GR_REAL d[3];
  d[0] = raw_dps[0] - m->bias_dps[0];
  d[1] = raw_dps[1] - m->bias_dps[1];
  d[2] = raw_dps[2] - m->bias_dps[2];
  GR_FN(apply3_near_identity)(m->k_inv_minus_identity, d, rate_dps);
  return 0u;
}

/* The gyro's g-sensitivity G (deg/s per m/s^2, row-major) removed from a raw output before it is
 * compensated: raw_dps -= G f, f the compensated specific force (m/s^2) of the same sample. */
static inline void GR_FN(remove_g)(const GR_REAL g_sensitivity[9], const GR_REAL force_mps2[3], GR_REAL raw_dps[3]) {
  unsigned i;
  for (i = 0; i < 3u; ++i)
    raw_dps[i] -= g_sensitivity[3u * i] * force_mps2[0] + g_sensitivity[3u * i + 1u] * force_mps2[1] +
                  g_sensitivity[3u * i + 2u] * force_mps2[2];
}

/* gyrocal-kernel: linear-asym */

typedef struct {
  GR_REAL bias_dps[3];
  GR_REAL mean_inv[9];      /* inverse of K with the mean of the two scale factors on its diagonal, minus I */
  GR_REAL octant_inv[8][9]; /* [s]: inverse of K with scale_pos on axis i where bit i of s is set, minus I */
} GR_FN(asym_model);

static inline unsigned GR_FN(signs)(const GR_REAL w[3]) {
  return (w[0] >= GR_C(0.0) ? 1u : 0u) | (w[1] >= GR_C(0.0) ? 2u : 0u) | (w[2] >= GR_C(0.0) ? 4u : 0u);
}

/* Linear once the signs of the rate are known: from the mean scale factors, take the inverse of
 * the octant of the estimate until its signs stop changing (4 passes at most). */
static inline unsigned GR_FN(asym)(const GR_FN(asym_model) * m, const GR_REAL raw_dps[3], GR_REAL rate_dps[3]) {
  GR_REAL d[3], w[3];
  unsigned s, pass;
  d[0] = raw_dps[0] - m->bias_dps[0];
  d[1] = raw_dps[1] - m->bias_dps[1];
  d[2] = raw_dps[2] - m->bias_dps[2];
  GR_FN(apply3_near_identity)(m->mean_inv, d, w);
  s = GR_FN(signs)(w);
  for (pass = 0; pass < 4u; ++pass) {
    unsigned next;
    GR_FN(apply3_near_identity)(m->octant_inv[s], d, w);
    next = GR_FN(signs)(w);
    if (next == s) break;
    s = next;
  }
  rate_dps[0] = w[0];
  rate_dps[1] = w[1];
  rate_dps[2] = w[2];
  return 0u;
}

/* gyrocal-kernel: poly */

typedef struct {
  GR_REAL bias_dps[3];
  GR_REAL k[9];     /* K, row-major */
  GR_REAL k_inv[9]; /* K^-1 */
  GR_REAL rate_scale_dps;
  GR_REAL tolerance; /* Newton stops when its step is below tolerance (1 + |w|) */
  unsigned terms;    /* odd terms: u^3, u^5, ... */
  const GR_REAL* coefficients_dps; /* 3 x terms, row-major */
} GR_FN(poly_model);

/* The forward model y = b + K w + sum_k c_ik (w_i / W)^k, and the diagonal of its derivative. */
static inline void GR_FN(poly_forward)(const GR_FN(poly_model) * m, const GR_REAL w[3], GR_REAL y[3], GR_REAL dy[3]) {
  unsigned i, t;
  GR_FN(apply3)(m->k, w, y);
  for (i = 0; i < 3u; ++i) {
    const GR_REAL u = w[i] / m->rate_scale_dps;
    GR_REAL power = u * u, d = GR_C(0.0);
    y[i] += m->bias_dps[i];
    for (t = 0; t < m->terms; ++t, power *= u * u) {
      const GR_REAL c = m->coefficients_dps[i * m->terms + t];
      y[i] += c * power * u;
      d += c * (GR_REAL)(2u * t + 3u) * power / m->rate_scale_dps;
    }
    dy[i] = d;
  }
}

/* Newton's method from the linear inverse; J = K + diag(dy), solved by its adjugate. */
static inline unsigned GR_FN(poly)(const GR_FN(poly_model) * m, const GR_REAL raw_dps[3], GR_REAL rate_dps[3]) {
  GR_REAL raw[3], d[3], w[3], y[3], dy[3];
  unsigned iteration, i;
  for (i = 0; i < 3u; ++i) {
    raw[i] = raw_dps[i];
    d[i] = raw[i] - m->bias_dps[i];
  }
  GR_FN(apply3)(m->k_inv, d, w);
  for (iteration = 0; iteration < 50u; ++iteration) {
    GR_REAL j[9], e[3], step[3], det, size = GR_C(0.0), largest = GR_C(0.0);
    GR_FN(poly_forward)(m, w, y, dy);
    for (i = 0; i < 9u; ++i) j[i] = m->k[i];
    j[0] += dy[0];
    j[4] += dy[1];
    j[8] += dy[2];
    for (i = 0; i < 3u; ++i) e[i] = y[i] - raw[i];
    det = j[0] * (j[4] * j[8] - j[5] * j[7]) - j[1] * (j[3] * j[8] - j[5] * j[6]) + j[2] * (j[3] * j[7] - j[4] * j[6]);
    if (det == GR_C(0.0)) break;
    step[0] = ((j[4] * j[8] - j[5] * j[7]) * e[0] + (j[2] * j[7] - j[1] * j[8]) * e[1] + (j[1] * j[5] - j[2] * j[4]) * e[2]) / det;
    step[1] = ((j[5] * j[6] - j[3] * j[8]) * e[0] + (j[0] * j[8] - j[2] * j[6]) * e[1] + (j[2] * j[3] - j[0] * j[5]) * e[2]) / det;
    step[2] = ((j[3] * j[7] - j[4] * j[6]) * e[0] + (j[1] * j[6] - j[0] * j[7]) * e[1] + (j[0] * j[4] - j[1] * j[3]) * e[2]) / det;
    for (i = 0; i < 3u; ++i) {
      w[i] -= step[i];
      if (GR_FN(abs)(step[i]) > size) size = GR_FN(abs)(step[i]);
      if (GR_FN(abs)(w[i]) > largest) largest = GR_FN(abs)(w[i]);
    }
    if (!(size == size) || !(largest == largest)) break; /* NaN */
    if (size < m->tolerance * (GR_C(1.0) + largest)) {
      for (i = 0; i < 3u; ++i) rate_dps[i] = w[i];
      return 0u;
    }
  }
  /* Not converged: the output lies beyond where the polynomial can be inverted. */
  GR_FN(apply3)(m->k_inv, d, rate_dps);
  return GR_OUT_OF_RANGE;
}

/* gyrocal-kernel: table */

typedef struct {
  GR_REAL bias_dps[3];
  GR_REAL k[9];     /* K: its off-diagonal terms are the cross-axis terms */
  GR_REAL k_inv[9]; /* K^-1: the first estimate */
  const GR_REAL* output_dps[3]; /* knots of axis i, output strictly increasing */
  const GR_REAL* rate_dps[3];
  unsigned knots[3];
  unsigned has_blind[3]; /* 1: outputs from blind_low to blind_high map to 0 */
  GR_REAL blind_low_output_dps[3], blind_high_output_dps[3];
} GR_FN(table_model);

/* The rate of output y on axis i's table; the end segments extend beyond it. */
static inline GR_REAL GR_FN(table_invert)(const GR_FN(table_model) * m, unsigned i, GR_REAL y) {
  const GR_REAL* o = m->output_dps[i];
  const GR_REAL* r = m->rate_dps[i];
  unsigned lo = 0, hi = m->knots[i];
  while (lo < hi) { /* the first knot whose output exceeds y */
    const unsigned mid = lo + (hi - lo) / 2u;
    if (o[mid] <= y)
      lo = mid + 1u;
    else
      hi = mid;
  }
  if (lo < 1u) lo = 1u;
  if (lo > m->knots[i] - 1u) lo = m->knots[i] - 1u;
  return r[lo - 1u] + (r[lo] - r[lo - 1u]) * (y - o[lo - 1u]) / (o[lo] - o[lo - 1u]);
}

/* From the linear inverse, each axis through its table with the others' cross-axis terms removed,
 * four passes; the blind flags are those of the last pass. */
static inline unsigned GR_FN(table)(const GR_FN(table_model) * m, const GR_REAL raw_dps[3], GR_REAL rate_dps[3]) {
  GR_REAL raw[3], d[3], w[3], next[3];
  unsigned pass, i, blind = 0u;
  for (i = 0; i < 3u; ++i) {
    raw[i] = raw_dps[i];
    d[i] = raw[i] - m->bias_dps[i];
  }
  GR_FN(apply3)(m->k_inv, d, w);
  for (pass = 0; pass < 4u; ++pass) {
    for (i = 0; i < 3u; ++i) {
      GR_REAL y = raw[i];
      unsigned j;
      for (j = 0; j < 3u; ++j)
        if (j != i) y -= m->k[3u * i + j] * w[j];
      next[i] = GR_FN(table_invert)(m, i, y);
      if (pass == 3u && m->has_blind[i] && y >= m->blind_low_output_dps[i] && y <= m->blind_high_output_dps[i])
        blind |= 1u << i;
    }
    for (i = 0; i < 3u; ++i) w[i] = next[i];
  }
  for (i = 0; i < 3u; ++i) rate_dps[i] = w[i];
  return blind;
}

/* gyrocal-kernel: nn */

typedef struct {
  unsigned layers;              /* weight layers: hidden layers + 1 */
  const uint16_t* sizes;        /* layers + 1 sizes, sizes[0] = 3 = sizes[layers] */
  const GR_REAL* parameters;    /* per layer: W (outputs x inputs, row-major), then its biases */
  GR_REAL input_min_dps[3];     /* u = 2 (raw - min) / range - 1, or 0 where the range is 0 */
  GR_REAL input_range_dps[3];
  GR_REAL target_min_dps[3];    /* rate = min + (y + 1) * half */
  GR_REAL target_half_dps[3];
} GR_FN(nn_model);

/* Min-max scaling, tanh hidden layers, a linear output layer, the inverse scaling. */
static inline unsigned GR_FN(nn)(const GR_FN(nn_model) * m, const GR_REAL raw_dps[3], GR_REAL rate_dps[3]) {
  GR_REAL a[GR_FN(nn_max_units)], z[GR_FN(nn_max_units)];
  const GR_REAL* p = m->parameters;
  unsigned l, i, j, n_in;
  for (i = 0; i < 3u; ++i)
    a[i] = m->input_range_dps[i] > GR_C(0.0)
               ? GR_C(2.0) * (raw_dps[i] - m->input_min_dps[i]) / m->input_range_dps[i] - GR_C(1.0)
               : GR_C(0.0);
  n_in = 3u;
  for (l = 0; l < m->layers; ++l) {
    const unsigned n_out = m->sizes[l + 1u];
    const GR_REAL* b = p + n_out * n_in;
    for (i = 0; i < n_out; ++i) {
      GR_REAL s = GR_C(0.0);
      for (j = 0; j < n_in; ++j) s += p[i * n_in + j] * a[j];
      z[i] = s + b[i];
    }
    for (i = 0; i < n_out; ++i) a[i] = l + 1u < m->layers ? GR_FN(tanh)(z[i]) : z[i];
    p = b + n_out;
    n_in = n_out;
  }
  for (i = 0; i < 3u; ++i) rate_dps[i] = m->target_min_dps[i] + (a[i] + GR_C(1.0)) * m->target_half_dps[i];
  return 0u;
}

/* gyrocal-kernel: fixed */

/* Fixed point, for chips without a floating-point unit. Raw outputs are int16 counts; rates are
 * int32 in units of 2^-16 deg/s (Q16.16: q31 with a full scale of 32768 deg/s), rounded to
 * nearest and saturated to +-(2^31 - 1). Products are 32 x 32 -> 64 bits; shifts of negative
 * values are computed without relying on the compiler's choice. */

enum { GR_FN(q_rate_bits) = 16 };

/* round(v / 2^s), s >= 1, ties away from zero */
static inline int64_t GR_FN(q_shift)(int64_t v, unsigned s) {
  const int64_t half = (int64_t)1 << (s - 1u);
  return v >= 0 ? (v + half) >> s : -((-v + half) >> s);
}

static inline int32_t GR_FN(q_saturate)(int64_t v) {
  if (v > (int64_t)2147483647) return (int32_t)2147483647;
  if (v < -(int64_t)2147483647) return (int32_t)-2147483647;
  return (int32_t)v;
}

/* One affine map of counts: out_i = round((sum_j a_ij c_j - offset_i) / 2^shift), in the units of
 * the caller's choice. */
typedef struct {
  int32_t a[9];
  int64_t offset[3];
  unsigned shift;
} GR_FN(q_affine);

static inline void GR_FN(q_apply)(const GR_FN(q_affine) * m, const int16_t c[3], int64_t out[3]) {
  unsigned i;
  for (i = 0; i < 3u; ++i) {
    const int64_t s = (int64_t)m->a[3u * i] * c[0] + (int64_t)m->a[3u * i + 1u] * c[1] + (int64_t)m->a[3u * i + 2u] * c[2];
    out[i] = GR_FN(q_shift)(s - m->offset[i], m->shift);
  }
}

/* gyrocal-kernel: fixed-linear */

typedef struct {
  GR_FN(q_affine) map; /* counts -> rate in 2^-16 deg/s */
} GR_FN(q_linear_model);

static inline unsigned GR_FN(q_linear)(const GR_FN(q_linear_model) * m, const int16_t raw_counts[3], int32_t rate[3]) {
  int64_t w[3];
  GR_FN(q_apply)(&m->map, raw_counts, w);
  rate[0] = GR_FN(q_saturate)(w[0]);
  rate[1] = GR_FN(q_saturate)(w[1]);
  rate[2] = GR_FN(q_saturate)(w[2]);
  return 0u;
}

/* gyrocal-kernel: fixed-linear-asym */

typedef struct {
  GR_FN(q_affine) mean;      /* counts -> rate in 2^-16 deg/s, mean scale factors */
  GR_FN(q_affine) octant[8]; /* as the float form's octant_inv */
} GR_FN(q_asym_model);

static inline unsigned GR_FN(q_signs)(const int64_t w[3]) {
  return (w[0] >= 0 ? 1u : 0u) | (w[1] >= 0 ? 2u : 0u) | (w[2] >= 0 ? 4u : 0u);
}

static inline unsigned GR_FN(q_asym)(const GR_FN(q_asym_model) * m, const int16_t raw_counts[3], int32_t rate[3]) {
  int64_t w[3];
  unsigned s, pass;
  GR_FN(q_apply)(&m->mean, raw_counts, w);
  s = GR_FN(q_signs)(w);
  for (pass = 0; pass < 4u; ++pass) {
    unsigned next;
    GR_FN(q_apply)(&m->octant[s], raw_counts, w);
    next = GR_FN(q_signs)(w);
    if (next == s) break;
    s = next;
  }
  rate[0] = GR_FN(q_saturate)(w[0]);
  rate[1] = GR_FN(q_saturate)(w[1]);
  rate[2] = GR_FN(q_saturate)(w[2]);
  return 0u;
}

/* gyrocal-kernel: fixed-poly */

/* Internally rates are Q40.24 (2^-24 deg/s) and u = w / W is Q30. The odd terms are summed by
 * Horner's rule in u^2, so no power is ever formed on its own; the model is solved by the chord
 * method w = K^-1 (raw - b - p(w)), which converges to Newton's root when the odd terms are small
 * against K, as they are for a gyro. It holds for |w| <= 1.4 W; the exporter checks that no partial
 * sum can leave 64 deg/s there. */
typedef struct {
  GR_FN(q_affine) linear; /* counts -> K^-1 (raw - b) in 2^-24 deg/s */
  int32_t k_inv[9];       /* K^-1 in Q28 */
  int32_t inv_scale;      /* 2^30 / W: u_Q30 = w_Q24 * inv_scale >> 24 */
  int64_t w_limit;        /* 1.4 W in Q24 */
  unsigned terms;
  const int64_t* coefficients; /* 3 x terms, Q24 deg/s */
} GR_FN(q_poly_model);

static inline unsigned GR_FN(q_poly)(const GR_FN(q_poly_model) * m, const int16_t raw_counts[3], int32_t rate[3]) {
  int64_t lin[3], w[3];
  unsigned iteration, i;
  GR_FN(q_apply)(&m->linear, raw_counts, lin);
  for (i = 0; i < 3u; ++i) w[i] = lin[i];
  for (iteration = 0; iteration < 60u; ++iteration) {
    int64_t p[3], next[3], change = 0;
    for (i = 0; i < 3u; ++i) {
      int64_t u, u2, acc;
      unsigned t;
      if (w[i] > m->w_limit || w[i] < -m->w_limit) goto out_of_range;
      u = GR_FN(q_shift)(w[i] * m->inv_scale, 24u);
      u2 = GR_FN(q_shift)(u * u, 30u);
      acc = m->coefficients[i * m->terms + m->terms - 1u];
      for (t = m->terms - 1u; t > 0u; --t) acc = m->coefficients[i * m->terms + t - 1u] + GR_FN(q_shift)(acc * u2, 30u);
      /* p = u^3 acc = u (u^2 acc) */
      p[i] = GR_FN(q_shift)(GR_FN(q_shift)(acc * u2, 30u) * u, 30u);
    }
    for (i = 0; i < 3u; ++i) {
      const int64_t s = (int64_t)m->k_inv[3u * i] * p[0] + (int64_t)m->k_inv[3u * i + 1u] * p[1] +
                        (int64_t)m->k_inv[3u * i + 2u] * p[2];
      int64_t delta;
      next[i] = lin[i] - GR_FN(q_shift)(s, 28u);
      delta = next[i] - w[i];
      if (delta < 0) delta = -delta;
      if (delta > change) change = delta;
    }
    for (i = 0; i < 3u; ++i) w[i] = next[i];
    if (change <= 1) {
      for (i = 0; i < 3u; ++i) rate[i] = GR_FN(q_saturate)(GR_FN(q_shift)(w[i], 8u));
      return 0u;
    }
  }
out_of_range:
  for (i = 0; i < 3u; ++i) rate[i] = GR_FN(q_saturate)(GR_FN(q_shift)(lin[i], 8u));
  return GR_OUT_OF_RANGE;
}

/* gyrocal-kernel: fixed-table */

/* Knots: outputs and rates in Q24 deg/s (int64). Cross-axis terms in Q30, applied to rates in Q16. */
typedef struct {
  GR_FN(q_affine) raw;    /* counts -> raw - 0 (the raw output) in 2^-24 deg/s: a diagonal map */
  GR_FN(q_affine) linear; /* counts -> K^-1 (raw - b) in 2^-24 deg/s */
  int32_t cross[9];       /* K in Q30, its diagonal unused (|K_ij| < 1) */
  const int64_t* output[3];
  const int64_t* rate[3];
  unsigned knots[3];
  unsigned has_blind[3];
  int64_t blind_low_output[3], blind_high_output[3];
} GR_FN(q_table_model);

static inline int64_t GR_FN(q_table_invert)(const GR_FN(q_table_model) * m, unsigned i, int64_t y) {
  const int64_t* o = m->output[i];
  const int64_t* r = m->rate[i];
  unsigned lo = 0, hi = m->knots[i];
  int64_t dy, dr, num;
  while (lo < hi) {
    const unsigned mid = lo + (hi - lo) / 2u;
    if (o[mid] <= y)
      lo = mid + 1u;
    else
      hi = mid;
  }
  if (lo < 1u) lo = 1u;
  if (lo > m->knots[i] - 1u) lo = m->knots[i] - 1u;
  dy = y - o[lo - 1u];
  dr = r[lo] - r[lo - 1u];
  num = o[lo] - o[lo - 1u];
  /* dr dy / num without overflow: the whole segments of dy first, then the rest, with the
   * operands cut to 31 bits where knots lie more than 128 deg/s apart. */
  {
    const int64_t q = dy / num;
    int64_t rest = dy % num, frac;
    unsigned cut = 0, cut_r = 0;
    while ((num >> cut) >= ((int64_t)1 << 31)) ++cut;
    while ((dr >> cut_r) >= ((int64_t)1 << 31) || (dr >> cut_r) < -((int64_t)1 << 31)) ++cut_r;
    num >>= cut;
    rest = rest >= 0 ? rest >> cut : -((-rest) >> cut);
    frac = (dr >> cut_r) * rest;
    frac = frac >= 0 ? (frac + num / 2) / num : -((-frac + num / 2) / num);
    return r[lo - 1u] + dr * q + frac * ((int64_t)1 << cut_r);
  }
}

static inline unsigned GR_FN(q_table)(const GR_FN(q_table_model) * m, const int16_t raw_counts[3], int32_t rate[3]) {
  int64_t raw[3], w[3], next[3];
  unsigned pass, i, blind = 0u;
  GR_FN(q_apply)(&m->raw, raw_counts, raw);
  GR_FN(q_apply)(&m->linear, raw_counts, w);
  for (pass = 0; pass < 4u; ++pass) {
    for (i = 0; i < 3u; ++i) {
      int64_t y = raw[i];
      unsigned j;
      for (j = 0; j < 3u; ++j)
        if (j != i) y -= GR_FN(q_shift)((int64_t)m->cross[3u * i + j] * GR_FN(q_shift)(w[j], 8u), 22u);
      next[i] = GR_FN(q_table_invert)(m, i, y);
      if (pass == 3u && m->has_blind[i] && y >= m->blind_low_output[i] && y <= m->blind_high_output[i])
        blind |= 1u << i;
    }
    for (i = 0; i < 3u; ++i) w[i] = next[i];
  }
  for (i = 0; i < 3u; ++i) rate[i] = GR_FN(q_saturate)(GR_FN(q_shift)(w[i], 8u));
  return blind;
}

/* gyrocal-kernel: fixed-nn */

/* Activations are Q31 in int64 (|a| <= 1 after tanh; the scaled inputs are clamped to +-2, beyond
 * which the output is flagged), pre-activations Q32, weights int32 with a shift per layer. tanh
 * is computed from e^(-2|z|) = 2^-k e^-r with a degree-12 polynomial in Q31 and one division. */
typedef struct {
  unsigned layers;
  const uint16_t* sizes;
  const int32_t* weights;    /* per layer: W (outputs x inputs, row-major), scaled by 2^shift[l] < 2^30 / max|W| */
  const int64_t* biases;     /* per layer, Q32 */
  const uint8_t* shift;      /* 8 or more */
  int32_t input_gain[3];     /* u_Q31 = round(counts input_gain / 2^input_shift) - input_offset */
  int64_t input_offset[3];
  unsigned input_shift;
  int64_t target_min[3];     /* rate_Q16 = round((target_min + (y + 1)_Q28 target_half) / 2^target_shift) */
  int32_t target_half[3];
  unsigned target_shift;
} GR_FN(q_nn_model);

/* tanh of z (Q32) in Q31. */
static inline int64_t GR_FN(q_tanh)(int64_t z) {
  /* (-1)^n / n! in Q31 for n = 0 .. 12 */
  static const int64_t c[13] = {2147483648, -2147483648, 1073741824, -357913941, 89478485, -17895697, 2982616,
                                -426088,    53261,       -5918,      592,        -54,       4};
  const int64_t ln2_q58 = (int64_t)199786072581291495; /* ln 2 in Q58 */
  int64_t t, r, e, p;
  unsigned k;
  int n, negative = z < 0;
  if (negative) z = -z;
  if (z >= (int64_t)11 << 32) return negative ? -(int64_t)2147483647 : (int64_t)2147483647;
  t = z << 27; /* 2|z| in Q58: below 22 * 2^58 < 2^63 */
  k = (unsigned)(t / ln2_q58);
  r = GR_FN(q_shift)(t - (int64_t)k * ln2_q58, 27u); /* r in Q31, 0 <= r < ln 2 */
  p = c[12];
  for (n = 11; n >= 0; --n) p = c[n] + GR_FN(q_shift)(p * r, 31u);
  e = k == 0u ? p : k >= 63u ? 0 : GR_FN(q_shift)(p, k); /* e^-2|z| in Q31 */
  {
    const int64_t one = (int64_t)1 << 31;
    const int64_t num = (one - e) << 31, den = one + e;
    const int64_t th = (num + den / 2) / den;
    return negative ? -th : th;
  }
}

static inline unsigned GR_FN(q_nn)(const GR_FN(q_nn_model) * m, const int16_t raw_counts[3], int32_t rate[3]) {
  int64_t a[GR_FN(nn_max_units)], z[GR_FN(nn_max_units)];
  const int32_t* p = m->weights;
  const int64_t* b = m->biases;
  unsigned l, i, j, n_in, flags = 0u;
  const int64_t two = (int64_t)2 << 31;
  for (i = 0; i < 3u; ++i) {
    a[i] = GR_FN(q_shift)((int64_t)raw_counts[i] * m->input_gain[i], m->input_shift) - m->input_offset[i];
    if (a[i] > two || a[i] < -two) {
      a[i] = a[i] > 0 ? two : -two;
      flags = GR_OUT_OF_RANGE;
    }
  }
  n_in = 3u;
  for (l = 0; l < m->layers; ++l) {
    const unsigned n_out = m->sizes[l + 1u];
    const unsigned s = m->shift[l];
    for (i = 0; i < n_out; ++i) {
      int64_t sum = 0;
      for (j = 0; j < n_in; ++j) sum += GR_FN(q_shift)((int64_t)p[i * n_in + j] * a[j], 6u);
      z[i] = GR_FN(q_shift)(sum, s - 7u) + b[i]; /* sum is Q(shift + 25) */
    }
    for (i = 0; i < n_out; ++i) a[i] = l + 1u < m->layers ? GR_FN(q_tanh)(z[i]) : z[i];
    p += n_out * n_in;
    b += n_out;
    n_in = n_out;
  }
  for (i = 0; i < 3u; ++i) {
    int64_t y1 = GR_FN(q_shift)(a[i] + ((int64_t)1 << 32), 4u); /* (y + 1) in Q28 */
    if (y1 > ((int64_t)1 << 32) || y1 < -((int64_t)1 << 32)) { /* |y + 1| > 16: far outside the targets */
      y1 = y1 > 0 ? (int64_t)1 << 32 : -((int64_t)1 << 32);
      flags = GR_OUT_OF_RANGE;
    }
    rate[i] = GR_FN(q_saturate)(GR_FN(q_shift)(m->target_min[i] + y1 * m->target_half[i], m->target_shift));
  }
  return flags;
}
