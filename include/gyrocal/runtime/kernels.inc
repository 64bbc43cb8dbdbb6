/* gyrocal compensation kernels: the one definition of how every model type turns a raw gyro
 * output into a rate, shared by the C++ runtime (gyrocal/runtime/runtime.hpp) and by every C
 * header that `gyrocal export --format c` writes, which carries this text with its names filled in.
 *
 * The text is C99 and C++ at once: static inline functions, static const data, no heap, no
 * recursion, no variable-length arrays, nothing from the C library but <stdint.h>. Its names are
 * written with markers, which the C++ runtime defines as macros and the exporter replaces:
 *   GR_REAL       the floating-point type (float or double)
 *   GR_FN(name)   a name of this numeric form: NAME_name in a header, name in a runtime namespace
 *   GR_C(value)   a constant of type GR_REAL (2.0f for float), so that float code stays in float
 *   GR_EXP_TERMS  the degree of the exponential's polynomial: 13 for double, 7 for float
 *   GR_OUT_OF_RANGE  the flag of an input this form cannot evaluate (bit 3, 8)
 *   GR_NULL       a null pointer (0 in C, nullptr in the runtime)
 * Sections start with a line "gyrocal-kernel: NAME" in a comment, NAME the kernel's own name; the
 * exporter copies the common and real sections and the model type's kernel (linear, asym, poly,
 * table, nn), or for --numeric q31 the common, fixed and q_KERNEL sections (and q_thermal for a
 * thermal model). This file holds the
 * floating-point sections, compiled by the runtime for double and for float; kernels_common.inc
 * the section both share, and kernels_fixed.inc the fixed-point ones, compiled once
 * (runtime::q31).
 *
 * Rates are deg/s. Every function takes the raw output on the sensor axes (x, y, z), writes the
 * compensated rate, and returns flags: bit i (GR blind bit) when axis i lay in the model's blind
 * zone and was mapped to 0, and bit 3 when the model could not be evaluated for this input (the
 * iteration of poly did not converge, or a fixed-point form left the range it holds); the rate is
 * then the linear inverse. rate_dps may be raw_dps. */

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

/* gyrocal-kernel: asym */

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

