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

/* The same map of the counts less o, o in 2^-16 counts (a thermal offset; none when o is GR_NULL):
 * A (c - o) = A c - A o. |a| < 2^30 and |o| < 2^30 (16384 counts) keep each product below 2^60. */
static inline void GR_FN(q_apply_less)(const GR_FN(q_affine) * m, const int16_t c[3], const int64_t* o, int64_t out[3]) {
  unsigned i;
  for (i = 0; i < 3u; ++i) {
    int64_t s = (int64_t)m->a[3u * i] * c[0] + (int64_t)m->a[3u * i + 1u] * c[1] + (int64_t)m->a[3u * i + 2u] * c[2];
    if (o)
      s -= GR_FN(q_shift)((int64_t)m->a[3u * i] * o[0] + (int64_t)m->a[3u * i + 1u] * o[1] + (int64_t)m->a[3u * i + 2u] * o[2],
                          16u);
    out[i] = GR_FN(q_shift)(s - m->offset[i], m->shift);
  }
}

static inline void GR_FN(q_apply)(const GR_FN(q_affine) * m, const int16_t c[3], int64_t out[3]) {
  GR_FN(q_apply_less)(m, c, GR_NULL, out);
}

/* Each kernel K has its K_less(m, raw_counts, o, rate): the model of the counts less o (2^-16
 * counts, the thermal part's offset), o taken inside the model's first maps; K is K_less with no o. */

/* gyrocal-kernel: q_linear */

typedef struct {
  GR_FN(q_affine) map; /* counts -> rate in 2^-16 deg/s */
} GR_FN(q_linear_model);

static inline unsigned GR_FN(q_linear_less)(const GR_FN(q_linear_model) * m, const int16_t raw_counts[3], const int64_t* o,
                                            int32_t rate[3]) {
  int64_t w[3];
  GR_FN(q_apply_less)(&m->map, raw_counts, o, w);
  rate[0] = GR_FN(q_saturate)(w[0]);
  rate[1] = GR_FN(q_saturate)(w[1]);
  rate[2] = GR_FN(q_saturate)(w[2]);
  return 0u;
}

static inline unsigned GR_FN(q_linear)(const GR_FN(q_linear_model) * m, const int16_t raw_counts[3], int32_t rate[3]) {
  return GR_FN(q_linear_less)(m, raw_counts, GR_NULL, rate);
}

/* gyrocal-kernel: q_asym */

typedef struct {
  GR_FN(q_affine) mean;      /* counts -> rate in 2^-16 deg/s, mean scale factors */
  GR_FN(q_affine) octant[8]; /* as the float form's octant_inv */
} GR_FN(q_asym_model);

static inline unsigned GR_FN(q_signs)(const int64_t w[3]) {
  return (w[0] >= 0 ? 1u : 0u) | (w[1] >= 0 ? 2u : 0u) | (w[2] >= 0 ? 4u : 0u);
}

static inline unsigned GR_FN(q_asym_less)(const GR_FN(q_asym_model) * m, const int16_t raw_counts[3], const int64_t* o,
                                          int32_t rate[3]) {
  int64_t w[3];
  unsigned s, pass;
  GR_FN(q_apply_less)(&m->mean, raw_counts, o, w);
  s = GR_FN(q_signs)(w);
  for (pass = 0; pass < 4u; ++pass) {
    unsigned next;
    GR_FN(q_apply_less)(&m->octant[s], raw_counts, o, w);
    next = GR_FN(q_signs)(w);
    if (next == s) break;
    s = next;
  }
  rate[0] = GR_FN(q_saturate)(w[0]);
  rate[1] = GR_FN(q_saturate)(w[1]);
  rate[2] = GR_FN(q_saturate)(w[2]);
  return 0u;
}

static inline unsigned GR_FN(q_asym)(const GR_FN(q_asym_model) * m, const int16_t raw_counts[3], int32_t rate[3]) {
  return GR_FN(q_asym_less)(m, raw_counts, GR_NULL, rate);
}

/* gyrocal-kernel: q_poly */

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

static inline unsigned GR_FN(q_poly_less)(const GR_FN(q_poly_model) * m, const int16_t raw_counts[3], const int64_t* o,
                                          int32_t rate[3]) {
  int64_t lin[3], w[3];
  unsigned iteration, i;
  GR_FN(q_apply_less)(&m->linear, raw_counts, o, lin);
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

static inline unsigned GR_FN(q_poly)(const GR_FN(q_poly_model) * m, const int16_t raw_counts[3], int32_t rate[3]) {
  return GR_FN(q_poly_less)(m, raw_counts, GR_NULL, rate);
}

/* gyrocal-kernel: q_table */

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

static inline unsigned GR_FN(q_table_less)(const GR_FN(q_table_model) * m, const int16_t raw_counts[3], const int64_t* o,
                                           int32_t rate[3]) {
  int64_t raw[3], w[3], next[3];
  unsigned pass, i, blind = 0u;
  GR_FN(q_apply_less)(&m->raw, raw_counts, o, raw);
  GR_FN(q_apply_less)(&m->linear, raw_counts, o, w);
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

static inline unsigned GR_FN(q_table)(const GR_FN(q_table_model) * m, const int16_t raw_counts[3], int32_t rate[3]) {
  return GR_FN(q_table_less)(m, raw_counts, GR_NULL, rate);
}

/* gyrocal-kernel: q_nn */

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

static inline unsigned GR_FN(q_nn_less)(const GR_FN(q_nn_model) * m, const int16_t raw_counts[3], const int64_t* o,
                                        int32_t rate[3]) {
  int64_t a[GR_FN(nn_max_units)], z[GR_FN(nn_max_units)];
  const int32_t* p = m->weights;
  const int64_t* b = m->biases;
  unsigned l, i, j, n_in, flags = 0u;
  const int64_t two = (int64_t)2 << 31;
  for (i = 0; i < 3u; ++i) {
    a[i] = GR_FN(q_shift)((int64_t)raw_counts[i] * m->input_gain[i], m->input_shift) - m->input_offset[i];
    if (o) a[i] -= GR_FN(q_shift)(o[i] * m->input_gain[i], m->input_shift + 16u);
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

static inline unsigned GR_FN(q_nn)(const GR_FN(q_nn_model) * m, const int16_t raw_counts[3], int32_t rate[3]) {
  return GR_FN(q_nn_less)(m, raw_counts, GR_NULL, rate);
}

/* gyrocal-kernel: q_thermal */

/* The thermal part in fixed point. Temperatures are int32 in 2^-16 deg C (Q16.16), held to
 * tmin..tmax; u = (T - tref) / 2^u_bits is Q24 with |u| <= 1 over the range. The offset removed
 * from the counts is per axis sum_k coef[k] u^k, coef in 2^-20 counts; the exporter checks that no
 * partial sum can reach 2^14 counts. With a scale part (scale_terms > 0) the model is
 * K(T)^-1 (raw - p(T)) and has no base: K(T)'s entries are polynomials in u like the offset's, in
 * Q30, and the rate is solved by the chord method with K(tref)^-1, K(T) being close to it. */
typedef struct {
  int32_t tmin, tmax, tref; /* 2^-16 deg C */
  unsigned u_bits;
  unsigned terms;
  const int64_t* coef; /* 3 x terms */
  unsigned scale_terms;
  const int64_t* scale_coef; /* 9 x scale_terms, K(i, j) at 3 i + j; 0 without a scale part */
  int32_t k_ref_inv[9];      /* K(tref)^-1 in Q28 */
  GR_FN(q_affine) raw;       /* counts -> the raw output in 2^-20 deg/s: a diagonal map */
  int64_t w_limit;           /* the largest rate the scale part solves for, 2^-20 deg/s */
  int64_t lag_us;            /* the lag's time constant, microseconds; 0 without one */
} GR_FN(q_thermal_model);

static inline int64_t GR_FN(q_thermal_u)(const GR_FN(q_thermal_model) * m, int32_t temp) {
  const int64_t t = temp < m->tmin ? m->tmin : temp > m->tmax ? m->tmax : temp;
  const int64_t x = (t - m->tref) * 256; /* Q24 deg C */
  return m->u_bits == 0u ? x : GR_FN(q_shift)(x, m->u_bits);
}

/* sum_k c[k] u^k by Horner's rule, u in Q24, in the units of c. */
static inline int64_t GR_FN(q_thermal_poly)(const int64_t* c, unsigned terms, int64_t u) {
  int64_t acc = c[terms - 1u];
  unsigned k;
  for (k = terms - 1u; k > 0u; --k) acc = c[k - 1u] + GR_FN(q_shift)(acc * u, 24u);
  return acc;
}

/* The offset at temperature temp, in 2^-16 counts: what is taken from the counts. */
static inline void GR_FN(q_thermal_offset)(const GR_FN(q_thermal_model) * m, int32_t temp, int64_t o[3]) {
  const int64_t u = GR_FN(q_thermal_u)(m, temp);
  unsigned i;
  for (i = 0; i < 3u; ++i) o[i] = GR_FN(q_shift)(GR_FN(q_thermal_poly)(m->coef + i * m->terms, m->terms, u), 4u);
}

/* The model with a scale part: rate = K(T)^-1 (raw - p(T)), in 2^-16 deg/s. */
static inline unsigned GR_FN(q_thermal_scale)(const GR_FN(q_thermal_model) * m, const int16_t raw_counts[3], int32_t temp,
                                              int32_t rate[3]) {
  int64_t o[3], d[3], w[3], k[9];
  const int64_t u = GR_FN(q_thermal_u)(m, temp);
  unsigned i, iteration;
  GR_FN(q_thermal_offset)(m, temp, o);
  GR_FN(q_apply_less)(&m->raw, raw_counts, o, d); /* raw - p(T), 2^-20 deg/s */
  for (i = 0; i < 9u; ++i) k[i] = GR_FN(q_thermal_poly)(m->scale_coef + i * m->scale_terms, m->scale_terms, u);
  for (i = 0; i < 3u; ++i)
    w[i] = GR_FN(q_shift)((int64_t)m->k_ref_inv[3u * i] * d[0] + (int64_t)m->k_ref_inv[3u * i + 1u] * d[1] +
                              (int64_t)m->k_ref_inv[3u * i + 2u] * d[2],
                          28u);
  for (iteration = 0; iteration < 40u; ++iteration) {
    int64_t r[3], change = 0;
    for (i = 0; i < 3u; ++i) {
      if (w[i] > m->w_limit || w[i] < -m->w_limit) goto out_of_range;
      r[i] = d[i] - GR_FN(q_shift)(k[3u * i] * w[0] + k[3u * i + 1u] * w[1] + k[3u * i + 2u] * w[2], 30u);
    }
    for (i = 0; i < 3u; ++i) {
      int64_t delta = GR_FN(q_shift)((int64_t)m->k_ref_inv[3u * i] * r[0] + (int64_t)m->k_ref_inv[3u * i + 1u] * r[1] +
                                         (int64_t)m->k_ref_inv[3u * i + 2u] * r[2],
                                     28u);
      w[i] += delta;
      if (delta < 0) delta = -delta;
      if (delta > change) change = delta;
    }
    if (change <= 1) {
      for (i = 0; i < 3u; ++i) rate[i] = GR_FN(q_saturate)(GR_FN(q_shift)(w[i], 4u));
      return 0u;
    }
  }
out_of_range:
  for (i = 0; i < 3u; ++i) rate[i] = GR_FN(q_saturate)(GR_FN(q_shift)(d[i], 4u));
  return GR_OUT_OF_RANGE;
}

/* The temperature through the model's lag, one sample after another: lagged in 2^-48 deg C, step
 * = 1 - e^(-dt / lag) in Q32. Start it at the first sample's temperature with the samples'
 * interval, dt_us microseconds. */
typedef struct {
  int64_t lagged;
  int64_t step;
} GR_FN(q_thermal_lag);

static inline int32_t GR_FN(q_thermal_hold)(int32_t temp) { /* +-8192 deg C: lagged stays below 2^62 */
  const int32_t limit = (int32_t)1 << 29;
  return temp > limit ? limit : temp < -limit ? -limit : temp;
}

static inline void GR_FN(q_thermal_lag_start)(const GR_FN(q_thermal_model) * m, GR_FN(q_thermal_lag) * s, int32_t temp,
                                              uint32_t dt_us) {
  const int64_t one = (int64_t)1 << 32;
  s->lagged = (int64_t)GR_FN(q_thermal_hold)(temp) * 4294967296; /* 2^32: Q16 -> Q48 */
  s->step = one;
  if (m->lag_us > 0) {
    uint64_t x = ((uint64_t)dt_us << 32) / (uint64_t)m->lag_us; /* dt / lag in Q32 */
    unsigned n = 0;
    if (x <= (uint64_t)40 << 32) {
      int64_t t, series;
      uint64_t e;
      while (x > ((uint64_t)1 << 28)) x = (x + 1u) >> 1, ++n; /* to 1/16 or less */
      /* 1 - e^-x = x (1 - x (1/2 - x (1/6 - x (1/24 - x / 120)))) */
      t = one / 120;
      t = one / 24 - GR_FN(q_shift)((int64_t)x * t, 32u);
      t = one / 6 - GR_FN(q_shift)((int64_t)x * t, 32u);
      t = one / 2 - GR_FN(q_shift)((int64_t)x * t, 32u);
      t = one - GR_FN(q_shift)((int64_t)x * t, 32u);
      series = GR_FN(q_shift)((int64_t)x * t, 32u);
      e = (uint64_t)(one - series); /* e^-x, below 2^32 */
      while (n-- > 0u) e = (e * e + ((uint64_t)1 << 31)) >> 32;
      s->step = one - (int64_t)e;
    }
  }
}

/* The lagged temperature after one more sample at temp, 2^-16 deg C. */
static inline int32_t GR_FN(q_thermal_lag_update)(GR_FN(q_thermal_lag) * s, int32_t temp) {
  int64_t diff = (int64_t)GR_FN(q_thermal_hold)(temp) * 128 - GR_FN(q_shift)(s->lagged, 25u); /* Q23 */
  if (diff > (int64_t)2147483647) diff = (int64_t)2147483647;
  if (diff < -(int64_t)2147483647) diff = -(int64_t)2147483647;
  s->lagged += GR_FN(q_shift)(s->step * diff, 7u);
  return (int32_t)GR_FN(q_shift)(s->lagged, 32u);
}
