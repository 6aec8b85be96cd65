/*
 * sens_methods.c: sampling plans and sensitivity estimators declared in pf_sensitivity.h:
 * Saltelli plans from GSL's Sobol sequence with the Saltelli 2010 first-order and Jansen
 * total-index estimators and percentile-bootstrap intervals; Morris (1991) trajectories
 * and elementary-effect statistics; Latin hypercube, one-at-a-time and 2-D grid plans.
 *
 * Assumptions: the caller evaluates the plans itself (the model is expensive and run in
 * parallel elsewhere) and marks failed evaluations with NaN (any non-finite value).
 * Everything is deterministic: the Sobol sequence is fixed, the Latin hypercube is the
 * project's one sampler (pf_lhs_unit, status/pf_random.h, seeded with the caller's seed)
 * and every other random choice (Morris trajectories, bootstrap resamples) comes from a
 * gsl_rng_mt19937 seeded with the caller's seed. Arguments are validated before
 * any GSL call, because GSL's default error handler aborts and library code must not
 * change that global handler; the only remaining GSL aborts are allocation failures
 * inside gsl_qrng_alloc/gsl_rng_alloc. No global mutable state, no printing.
 */
#include "pf_sensitivity.h"
#include "pf_random.h"

#include <float.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>

#include <gsl/gsl_qrng.h>
#include <gsl/gsl_rng.h>
#include <gsl/gsl_sort.h>
#include <gsl/gsl_statistics_double.h>

/* gsl_rng_uniform_int(r, n) requires n <= range of mt19937 = 2^32 - 1 + 1. */
#define PF_RNG_MAX_INT 0xffffffffUL

/* ---------------------------------------------------------------- helpers */

static int pf_check_bounds(const char *fn, size_t k, const double *lo, const double *hi,
                           pf_error *err) {
  if (!lo || !hi) return pf_seterr(err, PF_ERR_INVALID, "%s: lo and hi must not be NULL", fn);
  for (size_t i = 0; i < k; i++) {
    if (!isfinite(lo[i]) || !isfinite(hi[i]) || !(lo[i] < hi[i]))
      return pf_seterr(err, PF_ERR_INVALID,
                       "%s: parameter %zu: bounds [%g, %g] invalid, expected finite lo < hi",
                       fn, i, lo[i], hi[i]);
  }
  return PF_OK;
}

/* a * b, or 0 on overflow (or if either is 0). */
static size_t pf_mul(size_t a, size_t b) {
  if (a == 0 || b == 0 || a > SIZE_MAX / b) return 0;
  return a * b;
}

static double pf_map(double lo, double hi, double u) { return lo + u * (hi - lo); }

/* ---------------------------------------------------------------- Saltelli plan */

size_t pf_saltelli_rows(size_t k, size_t N) {
  if (k == 0 || k > SIZE_MAX - 2) return 0;
  return pf_mul(N, k + 2);
}

pf_status pf_saltelli_plan(size_t k, size_t N, const double *lo, const double *hi, double *X,
                     pf_error *err) {
  static const char fn[] = "pf_saltelli_plan";
  if (k == 0 || k > PF_SALTELLI_MAX_K)
    return pf_seterr(err, PF_ERR_INVALID,
                     "%s: k = %zu parameters, expected 1..%d (GSL's Sobol sequence has at "
                     "most %d dimensions and the plan needs 2k)",
                     fn, k, PF_SALTELLI_MAX_K, PF_SOBOL_MAX_DIM);
  if (N == 0 || N > PF_SALTELLI_MAX_N)
    return pf_seterr(err, PF_ERR_INVALID, "%s: N = %zu base rows, expected 1..%zu", fn, N,
                     PF_SALTELLI_MAX_N);
  int st = pf_check_bounds(fn, k, lo, hi, err);
  if (st) return st;
  if (!X) return pf_seterr(err, PF_ERR_INVALID, "%s: X must not be NULL", fn);
  if (pf_mul(pf_saltelli_rows(k, N), k) == 0)
    return pf_seterr(err, PF_ERR_INVALID, "%s: N = %zu, k = %zu: plan size overflows", fn, N, k);

  gsl_qrng *q = gsl_qrng_alloc(gsl_qrng_sobol, (unsigned int)(2 * k));
  if (!q) return pf_seterr(err, PF_ERR_NOMEM, "%s: cannot allocate the Sobol generator", fn);
  double u[PF_SOBOL_MAX_DIM];
  /* GSL's Sobol generator already omits the origin (its first point is (1/2, ..., 1/2)),
   * so every point is used: no corner of the box is sampled. */
  for (size_t r = 0; r < N; r++) {
    if (gsl_qrng_get(q, u) != 0) {
      gsl_qrng_free(q);
      return pf_seterr(err, PF_ERR_INTERNAL, "%s: Sobol generator failed at point %zu", fn, r);
    }
    double *a = X + r * k;
    double *b = X + (N + r) * k;
    for (size_t i = 0; i < k; i++) {
      a[i] = pf_map(lo[i], hi[i], u[i]);
      b[i] = pf_map(lo[i], hi[i], u[k + i]);
    }
    for (size_t j = 0; j < k; j++) {
      double *ab = X + ((2 + j) * N + r) * k;
      for (size_t i = 0; i < k; i++) ab[i] = (i == j) ? b[i] : a[i];
    }
  }
  gsl_qrng_free(q);
  return PF_OK;
}

/* ---------------------------------------------------------------- Sobol indices */

void pf_sobol_default_options(pf_sobol_options *o) {
  o->n_boot = 1000;
  o->conf = 0.95;
  o->seed = 1;
}

/* Point estimates of S1 and ST (k values each) of metric j over the base rows idx[0..n),
 * which may repeat (bootstrap). Returns V (NaN, with NaN indices, if n < 2 or V == 0). */
static double pf_sobol_estimate(size_t k, size_t N, size_t m, size_t j, const double *Y,
                                const size_t *idx, size_t n, double *S1, double *ST) {
  double s1[PF_SALTELLI_MAX_K], st[PF_SALTELLI_MAX_K];
  if (n < 2) {
    for (size_t i = 0; i < k; i++) S1[i] = ST[i] = NAN;
    return NAN;
  }
  double sum = 0.0;
  for (size_t t = 0; t < n; t++) {
    size_t r = idx[t];
    sum += Y[r * m + j] + Y[(N + r) * m + j];
  }
  const double f0 = sum / (2.0 * (double)n);
  double ss = 0.0;
  for (size_t i = 0; i < k; i++) s1[i] = st[i] = 0.0;
  for (size_t t = 0; t < n; t++) {
    size_t r = idx[t];
    const double fa = Y[r * m + j] - f0;
    const double fb = Y[(N + r) * m + j] - f0;
    ss += fa * fa + fb * fb;
    for (size_t i = 0; i < k; i++) {
      const double fab = Y[((2 + i) * N + r) * m + j] - f0;
      s1[i] += fb * (fab - fa);
      st[i] += (fa - fab) * (fa - fab);
    }
  }
  const double V = ss / (2.0 * (double)n);
  if (!(V > 0.0)) {
    for (size_t i = 0; i < k; i++) S1[i] = ST[i] = NAN;
    return V;
  }
  for (size_t i = 0; i < k; i++) {
    S1[i] = s1[i] / (double)n / V;
    ST[i] = st[i] / (2.0 * (double)n) / V;
  }
  return V;
}

/* Percentile interval of the finite values among v[0..n) (v is reordered). */
static void pf_percentile(double *v, size_t n, double conf, double *lo, double *hi) {
  size_t nf = 0;
  for (size_t t = 0; t < n; t++)
    if (isfinite(v[t])) v[nf++] = v[t];
  if (nf == 0) {
    *lo = *hi = NAN;
    return;
  }
  gsl_sort(v, 1, nf);
  *lo = gsl_stats_quantile_from_sorted_data(v, 1, nf, 0.5 * (1.0 - conf));
  *hi = gsl_stats_quantile_from_sorted_data(v, 1, nf, 0.5 * (1.0 + conf));
}

pf_status pf_sobol_indices(size_t k, size_t N, size_t m, const double *Y,
                     const pf_sobol_options *opt, pf_sobol_index *out, size_t *n_used,
                     double *var, pf_error *err) {
  static const char fn[] = "pf_sobol_indices";
  pf_sobol_options o;
  if (opt) {
    o = *opt;
  } else {
    pf_sobol_default_options(&o);
  }
  if (k == 0 || k > PF_SALTELLI_MAX_K)
    return pf_seterr(err, PF_ERR_INVALID, "%s: k = %zu parameters, expected 1..%d", fn, k,
                     PF_SALTELLI_MAX_K);
  if (N == 0 || N > PF_SALTELLI_MAX_N)
    return pf_seterr(err, PF_ERR_INVALID, "%s: N = %zu base rows, expected 1..%zu", fn, N,
                     PF_SALTELLI_MAX_N);
  if (m == 0) return pf_seterr(err, PF_ERR_INVALID, "%s: m = 0 metrics, expected >= 1", fn);
  if (!Y || !out) return pf_seterr(err, PF_ERR_INVALID, "%s: Y and out must not be NULL", fn);
  if (pf_mul(pf_saltelli_rows(k, N), m) == 0)
    return pf_seterr(err, PF_ERR_INVALID, "%s: N = %zu, k = %zu, m = %zu: size overflows", fn,
                     N, k, m);
  if (!(o.conf > 0.0 && o.conf < 1.0))
    return pf_seterr(err, PF_ERR_INVALID, "%s: conf = %g, expected in (0, 1)", fn, o.conf);
  if (o.n_boot > 0 && pf_mul(o.n_boot, 2 * k) == 0)
    return pf_seterr(err, PF_ERR_INVALID, "%s: n_boot = %zu too large", fn, o.n_boot);

  size_t *use = malloc(N * sizeof *use);
  size_t *idx = o.n_boot ? malloc(N * sizeof *idx) : NULL;
  double *bs = o.n_boot ? malloc(2 * k * o.n_boot * sizeof *bs) : NULL;
  gsl_rng *rng = o.n_boot ? gsl_rng_alloc(gsl_rng_mt19937) : NULL;
  if (!use || (o.n_boot && (!idx || !bs || !rng))) {
    free(use);
    free(idx);
    free(bs);
    if (rng) gsl_rng_free(rng);
    return pf_seterr(err, PF_ERR_NOMEM, "%s: cannot allocate bootstrap buffers", fn);
  }

  for (size_t j = 0; j < m; j++) {
    /* used base rows: all k+2 values of metric j finite */
    size_t n = 0;
    for (size_t r = 0; r < N; r++) {
      int ok = 1;
      for (size_t blk = 0; blk < k + 2 && ok; blk++) ok = isfinite(Y[(blk * N + r) * m + j]);
      if (ok) use[n++] = r;
    }
    double S1[PF_SALTELLI_MAX_K], ST[PF_SALTELLI_MAX_K];
    double V = pf_sobol_estimate(k, N, m, j, Y, use, n, S1, ST);
    if (n_used) n_used[j] = n;
    if (var) var[j] = n >= 2 ? V : NAN;
    pf_sobol_index *oj = out + j * k;
    for (size_t i = 0; i < k; i++) {
      oj[i].S1 = S1[i];
      oj[i].ST = ST[i];
      oj[i].S1_lo = oj[i].S1_hi = oj[i].ST_lo = oj[i].ST_hi = NAN;
    }
    if (o.n_boot == 0 || n < 2 || !(V > 0.0)) continue;

    gsl_rng_set(rng, o.seed); /* afresh per metric: metric j independent of the others */
    double *b1 = bs, *bt = bs + k * o.n_boot; /* b1[i*n_boot + b], bt likewise */
    for (size_t b = 0; b < o.n_boot; b++) {
      for (size_t t = 0; t < n; t++) idx[t] = use[gsl_rng_uniform_int(rng, (unsigned long)n)];
      (void)pf_sobol_estimate(k, N, m, j, Y, idx, n, S1, ST);
      for (size_t i = 0; i < k; i++) {
        b1[i * o.n_boot + b] = S1[i];
        bt[i * o.n_boot + b] = ST[i];
      }
    }
    for (size_t i = 0; i < k; i++) {
      pf_percentile(b1 + i * o.n_boot, o.n_boot, o.conf, &oj[i].S1_lo, &oj[i].S1_hi);
      pf_percentile(bt + i * o.n_boot, o.n_boot, o.conf, &oj[i].ST_lo, &oj[i].ST_hi);
    }
  }

  free(use);
  free(idx);
  free(bs);
  if (rng) gsl_rng_free(rng);
  return PF_OK;
}

int pf_sobol_range_flag(double S, double lo, double hi, size_t N, double tol, size_t *N_rec) {
  if (!isfinite(S) || !(tol > 0) || (S >= -tol && S <= 1.0 + tol)) return 0;
  const int beyond = S > 1.0 ? lo > 1.0 : hi < 0.0; /* NaN bounds: not beyond */
  if (N_rec) {
    const double w = 0.5 * (hi - lo);
    double want = 4.0 * (double)N;
    if (isfinite(w) && w > 0) want = fmax(want, (double)N * (w / tol) * (w / tol));
    size_t n = 1;
    while ((double)n < want && n < PF_SALTELLI_MAX_N) n <<= 1;
    *N_rec = n;
  }
  return beyond ? 2 : 1;
}

/* ---------------------------------------------------------------- Morris */

size_t pf_morris_rows(size_t k, size_t r) {
  if (k == 0 || k == SIZE_MAX) return 0;
  return pf_mul(r, k + 1);
}

pf_status pf_morris_plan(size_t k, size_t r, int p, unsigned long seed, const double *lo,
                   const double *hi, double *X, pf_error *err) {
  static const char fn[] = "pf_morris_plan";
  if (k == 0 || k > PF_RNG_MAX_INT)
    return pf_seterr(err, PF_ERR_INVALID, "%s: k = %zu parameters, expected >= 1", fn, k);
  if (r == 0)
    return pf_seterr(err, PF_ERR_INVALID, "%s: r = 0 trajectories, expected >= 1", fn);
  if (p < 2 || p % 2 != 0)
    return pf_seterr(err, PF_ERR_INVALID,
                     "%s: p = %d levels, expected an even number >= 2 (delta = p/(2(p-1)) "
                     "must be a whole number of grid steps)",
                     fn, p);
  int st = pf_check_bounds(fn, k, lo, hi, err);
  if (st) return st;
  if (!X) return pf_seterr(err, PF_ERR_INVALID, "%s: X must not be NULL", fn);
  if (pf_mul(pf_morris_rows(k, r), k) == 0)
    return pf_seterr(err, PF_ERR_INVALID, "%s: r = %zu, k = %zu: plan size overflows", fn, r, k);

  long *level = malloc(k * sizeof *level); /* current grid level 0..p-1 of each parameter */
  int *dir = malloc(k * sizeof *dir);
  size_t *order = malloc(k * sizeof *order);
  gsl_rng *rng = gsl_rng_alloc(gsl_rng_mt19937);
  if (!level || !dir || !order || !rng) {
    free(level);
    free(dir);
    free(order);
    if (rng) gsl_rng_free(rng);
    return pf_seterr(err, PF_ERR_NOMEM, "%s: cannot allocate workspace", fn);
  }
  gsl_rng_set(rng, seed);
  const long half = p / 2;          /* delta in grid steps */
  const double step = 1.0 / (p - 1); /* grid spacing of the normalised box */

  for (size_t t = 0; t < r; t++) {
    /* base point x* on {0, .., 1 - delta}: levels 0..half-1; directions +-1 */
    for (size_t i = 0; i < k; i++) {
      long base = (long)gsl_rng_uniform_int(rng, (unsigned long)half);
      dir[i] = gsl_rng_uniform_int(rng, 2) ? 1 : -1;
      level[i] = base + (dir[i] < 0 ? half : 0);
    }
    /* random parameter order (Fisher-Yates) */
    for (size_t i = 0; i < k; i++) order[i] = i;
    for (size_t i = k - 1; i > 0; i--) {
      size_t s = (size_t)gsl_rng_uniform_int(rng, (unsigned long)(i + 1));
      size_t tmp = order[i];
      order[i] = order[s];
      order[s] = tmp;
    }
    double *row = X + t * (k + 1) * k;
    for (size_t i = 0; i < k; i++) row[i] = pf_map(lo[i], hi[i], (double)level[i] * step);
    for (size_t s = 1; s <= k; s++) {
      double *prev = row;
      row += k;
      for (size_t i = 0; i < k; i++) row[i] = prev[i];
      size_t q = order[s - 1];
      level[q] += dir[q] * half;
      row[q] = pf_map(lo[q], hi[q], (double)level[q] * step);
    }
  }
  free(level);
  free(dir);
  free(order);
  gsl_rng_free(rng);
  return PF_OK;
}

pf_status pf_morris_effects(size_t k, size_t r, size_t m, const double *X, const double *lo,
                      const double *hi, const double *Y, pf_morris_effect *out,
                      size_t *r_used, pf_error *err) {
  static const char fn[] = "pf_morris_effects";
  if (k == 0) return pf_seterr(err, PF_ERR_INVALID, "%s: k = 0 parameters, expected >= 1", fn);
  if (r == 0) return pf_seterr(err, PF_ERR_INVALID, "%s: r = 0 trajectories, expected >= 1", fn);
  if (m == 0) return pf_seterr(err, PF_ERR_INVALID, "%s: m = 0 metrics, expected >= 1", fn);
  int st = pf_check_bounds(fn, k, lo, hi, err);
  if (st) return st;
  if (!X || !Y || !out)
    return pf_seterr(err, PF_ERR_INVALID, "%s: X, Y and out must not be NULL", fn);
  if (pf_mul(pf_morris_rows(k, r), k) == 0 || pf_mul(pf_morris_rows(k, r), m) == 0)
    return pf_seterr(err, PF_ERR_INVALID, "%s: r = %zu, k = %zu: size overflows", fn, r, k);

  /* changed parameter of every step, validated once for all metrics */
  size_t *chg = malloc(r * k * sizeof *chg);
  unsigned char *seen = malloc(k);
  if (!chg || !seen) {
    free(chg);
    free(seen);
    return pf_seterr(err, PF_ERR_NOMEM, "%s: cannot allocate workspace", fn);
  }
  for (size_t t = 0; t < r; t++) {
    for (size_t i = 0; i < k; i++) seen[i] = 0;
    for (size_t s = 1; s <= k; s++) {
      const double *a = X + (t * (k + 1) + s - 1) * k, *b = a + k;
      size_t ndiff = 0, q = 0;
      for (size_t i = 0; i < k; i++) {
        if (a[i] != b[i]) {
          ndiff++;
          q = i;
        }
      }
      if (ndiff != 1 || seen[q]) {
        free(chg);
        free(seen);
        return pf_seterr(err, PF_ERR_INVALID,
                         "%s: trajectory %zu, row %zu: %zu parameters changed%s, expected "
                         "exactly one not yet changed in this trajectory",
                         fn, t, t * (k + 1) + s, ndiff, ndiff == 1 ? " (again)" : "");
      }
      seen[q] = 1;
      chg[t * k + s - 1] = q;
    }
  }
  free(seen);

  for (size_t j = 0; j < m; j++) {
    pf_morris_effect *oj = out + j * k;
    /* accumulate in place: mu = running mean, mu_star = sum |EE|, sigma = Welford M2 */
    for (size_t i = 0; i < k; i++) oj[i].mu = oj[i].mu_star = oj[i].sigma = 0.0;
    size_t n = 0;
    for (size_t t = 0; t < r; t++) {
      const double *yt = Y + t * (k + 1) * m + j;
      int ok = 1;
      for (size_t s = 0; s <= k && ok; s++) ok = isfinite(yt[s * m]);
      if (!ok) continue;
      n++;
      for (size_t s = 1; s <= k; s++) {
        size_t q = chg[t * k + s - 1];
        const double *xa = X + (t * (k + 1) + s - 1) * k, *xb = xa + k;
        const double du = (xb[q] - xa[q]) / (hi[q] - lo[q]);
        const double ee = (yt[s * m] - yt[(s - 1) * m]) / du;
        const double d = ee - oj[q].mu;
        oj[q].mu += d / (double)n;
        oj[q].sigma += d * (ee - oj[q].mu);
        oj[q].mu_star += fabs(ee);
      }
    }
    if (r_used) r_used[j] = n;
    for (size_t i = 0; i < k; i++) {
      if (n == 0) {
        oj[i].mu = oj[i].mu_star = oj[i].sigma = NAN;
      } else {
        oj[i].mu_star /= (double)n;
        oj[i].sigma = n >= 2 ? sqrt(oj[i].sigma / (double)(n - 1)) : NAN;
      }
    }
  }
  free(chg);
  return PF_OK;
}

/* ---------------------------------------------------------------- LHS */

pf_status pf_lhs(size_t n, size_t k, const double *lo, const double *hi, unsigned long seed,
           double *X, pf_error *err) {
  static const char fn[] = "pf_lhs";
  if (n == 0 || (double)n > 9007199254740992.0)
    return pf_seterr(err, PF_ERR_INVALID, "%s: n = %zu points, expected 1..2^53", fn, n);
  if (k == 0) return pf_seterr(err, PF_ERR_INVALID, "%s: k = 0 parameters, expected >= 1", fn);
  int st = pf_check_bounds(fn, k, lo, hi, err);
  if (st) return st;
  if (!X) return pf_seterr(err, PF_ERR_INVALID, "%s: X must not be NULL", fn);
  if (pf_mul(n, k) == 0) return pf_seterr(err, PF_ERR_INVALID, "%s: n k overflows", fn);
  pf_rng rng;
  pf_rng_seed(&rng, seed, 0);
  st = pf_lhs_unit(&rng, n, k, X, err); /* the project's one sampler, then mapped */
  if (st) return st;
  for (size_t s = 0; s < n; s++)
    for (size_t i = 0; i < k; i++) X[s * k + i] = pf_map(lo[i], hi[i], X[s * k + i]);
  return PF_OK;
}

/* ---------------------------------------------------------------- sweeps and grids */

static int pf_check_sweep(const char *fn, const char *what, size_t n, double lo, double hi,
                          pf_spacing sp, pf_error *err) {
  if (n == 0) return pf_seterr(err, PF_ERR_INVALID, "%s: %s: n = 0 values, expected >= 1", fn, what);
  if (sp != PF_SPACING_LINEAR && sp != PF_SPACING_LOG)
    return pf_seterr(err, PF_ERR_INVALID, "%s: %s: unknown spacing %d", fn, what, (int)sp);
  if (!isfinite(lo) || !isfinite(hi) || (n >= 2 && !(lo < hi)))
    return pf_seterr(err, PF_ERR_INVALID,
                     "%s: %s: range [%g, %g] invalid, expected finite lo < hi", fn, what, lo, hi);
  if (sp == PF_SPACING_LOG && !(lo > 0.0))
    return pf_seterr(err, PF_ERR_INVALID,
                     "%s: %s: log spacing needs lo > 0, got lo = %g", fn, what, lo);
  return PF_OK;
}

/* v snapped to the decimal it stands for: the double nearest the shortest decimal of at
 * most 15 digits (or 0)
 * where that lies within 8 ulps of the scale (the span for linear spacing, |v| times the
 * logarithms' magnitude for log spacing), so
 * that 1.2:1.9:8 runs and prints 1.8, not 1.7999999999999998, and 1e-9:1e-6:4 gives 1e-08.
 * Only where the step is a million times that distance, so the values stay distinct and
 * in order. */
static double pf_sweep_snap(double v, double step, double scale) {
  const double tol = 8.0 * DBL_EPSILON * scale;
  if (!(step > 1e6 * tol)) return v;
  if (fabs(v) <= tol) return 0.0;
  for (int digits = 1; digits <= 15; digits++) { /* the shortest decimal that is close */
    char buf[32];
    snprintf(buf, sizeof buf, "%.*g", digits, v);
    const double d = strtod(buf, NULL);
    if (fabs(d - v) <= tol) return d;
  }
  return v;
}

/* Value s of n of a validated sweep; the end points are exact, the others snapped to the
 * decimal they stand for (pf_sweep_snap). */
static double pf_sweep_value(size_t s, size_t n, double lo, double hi, pf_spacing sp) {
  if (s == 0 || n == 1) return lo;
  if (s == n - 1) return hi;
  const double f = (double)s / (double)(n - 1);
  if (sp == PF_SPACING_LOG) {
    const double v = exp(log(lo) + f * (log(hi) - log(lo)));
    /* exp's argument carries the rounding of log(lo) and log(hi): |log| ulps relative */
    const double amp = fmax(1.0, fmax(fabs(log(lo)), fabs(log(hi))));
    return pf_sweep_snap(v, v * expm1((log(hi) - log(lo)) / (double)(n - 1)), amp * fabs(v));
  }
  const double v = lo + f * (hi - lo);
  return pf_sweep_snap(v, (hi - lo) / (double)(n - 1), fmax(fabs(v), hi - lo));
}

pf_status pf_sweep_values(size_t n, double lo, double hi, pf_spacing spacing, double *v,
                    pf_error *err) {
  int st = pf_check_sweep("pf_sweep_values", "range", n, lo, hi, spacing, err);
  if (st) return st;
  if (!v) return pf_seterr(err, PF_ERR_INVALID, "pf_sweep_values: v must not be NULL");
  for (size_t s = 0; s < n; s++) v[s] = pf_sweep_value(s, n, lo, hi, spacing);
  return PF_OK;
}

size_t pf_oat_rows(size_t k, size_t n, const size_t *n_each) {
  size_t rows = 0;
  for (size_t i = 0; i < k; i++) {
    const size_t ni = n_each ? n_each[i] : n;
    if (ni == 0 || rows > SIZE_MAX - ni) return 0;
    rows += ni;
  }
  return rows;
}

pf_status pf_oat_plan(size_t k, size_t n, const size_t *n_each, const double *x0,
                      const double *lo, const double *hi, const pf_spacing *spacing, double *X,
                      pf_error *err) {
  static const char fn[] = "pf_oat_plan";
  if (k == 0) return pf_seterr(err, PF_ERR_INVALID, "%s: k = 0 parameters, expected >= 1", fn);
  int st = pf_check_bounds(fn, k, lo, hi, err);
  if (st) return st;
  if (!X) return pf_seterr(err, PF_ERR_INVALID, "%s: X must not be NULL", fn);
  for (size_t i = 0; i < k; i++) {
    pf_spacing sp = spacing ? spacing[i] : PF_SPACING_LINEAR;
    char what[48];
    snprintf(what, sizeof what, "parameter %zu", i);
    st = pf_check_sweep(fn, what, n_each ? n_each[i] : n, lo[i], hi[i], sp, err);
    if (st) return st;
    if (x0 && !isfinite(x0[i]))
      return pf_seterr(err, PF_ERR_INVALID, "%s: parameter %zu: base value %g not finite", fn,
                       i, x0[i]);
  }
  if (pf_mul(pf_oat_rows(k, n, n_each), k) == 0)
    return pf_seterr(err, PF_ERR_INVALID, "%s: k = %zu: the plan's size overflows", fn, k);
  double *row = X;
  for (size_t i = 0; i < k; i++) {
    const size_t ni = n_each ? n_each[i] : n;
    for (size_t s = 0; s < ni; s++, row += k) {
      for (size_t c = 0; c < k; c++) {
        pf_spacing spc = spacing ? spacing[c] : PF_SPACING_LINEAR;
        row[c] = x0 ? x0[c]
                    : (spc == PF_SPACING_LOG ? sqrt(lo[c] * hi[c]) : 0.5 * (lo[c] + hi[c]));
      }
      row[i] = pf_sweep_value(s, ni, lo[i], hi[i], spacing ? spacing[i] : PF_SPACING_LINEAR);
    }
  }
  return PF_OK;
}

pf_status pf_grid2_plan(size_t k, const double *x0, size_t a, size_t na, double lo_a, double hi_a,
                  pf_spacing spacing_a, size_t b, size_t nb, double lo_b, double hi_b,
                  pf_spacing spacing_b, double *X, pf_error *err) {
  static const char fn[] = "pf_grid2_plan";
  if (k < 2) return pf_seterr(err, PF_ERR_INVALID, "%s: k = %zu parameters, expected >= 2", fn, k);
  if (a >= k || b >= k || a == b)
    return pf_seterr(err, PF_ERR_INVALID,
                     "%s: grid parameters a = %zu, b = %zu, expected distinct and < k = %zu",
                     fn, a, b, k);
  int st = pf_check_sweep(fn, "parameter a", na, lo_a, hi_a, spacing_a, err);
  if (st) return st;
  st = pf_check_sweep(fn, "parameter b", nb, lo_b, hi_b, spacing_b, err);
  if (st) return st;
  if (!x0 || !X) return pf_seterr(err, PF_ERR_INVALID, "%s: x0 and X must not be NULL", fn);
  for (size_t c = 0; c < k; c++)
    if (c != a && c != b && !isfinite(x0[c]))
      return pf_seterr(err, PF_ERR_INVALID, "%s: parameter %zu: base value %g not finite", fn,
                       c, x0[c]);
  if (pf_mul(pf_mul(na, nb), k) == 0)
    return pf_seterr(err, PF_ERR_INVALID, "%s: na = %zu, nb = %zu: size overflows", fn, na, nb);
  for (size_t s = 0; s < na; s++) {
    const double va = pf_sweep_value(s, na, lo_a, hi_a, spacing_a);
    for (size_t t = 0; t < nb; t++) {
      double *row = X + (s * nb + t) * k;
      for (size_t c = 0; c < k; c++) row[c] = x0[c];
      row[a] = va;
      row[b] = pf_sweep_value(t, nb, lo_b, hi_b, spacing_b);
    }
  }
  return PF_OK;
}
