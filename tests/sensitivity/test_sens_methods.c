/*
 * test_sens_methods.c: the sampling plans and sensitivity estimators of
 * optimize/sens_methods.c (pf_optimize.h).
 *   - Saltelli/Sobol on the Ishigami function (a = 7, b = 0.1, x in [-pi, pi]^3) against
 *     its analytic indices at N = 8192, with bootstrap intervals that contain them and are
 *     narrower than 0.1; a second metric 2 f + 100 must give the same indices (offset and
 *     scale invariance, multi-metric layout);
 *   - determinism: same seed -> bit-identical plan and results, another seed -> other
 *     intervals;
 *   - failed rows: NaN/Inf markers drop whole base rows, n_used counts them, and the
 *     result is bit-identical to the plan with those rows physically removed;
 *   - Morris: linear f gives mu = c, mu* = |c|, sigma = 0 (in normalised units, also on a
 *     non-unit box), an interaction gives sigma > 0, an inert parameter mu* = 0; failed
 *     trajectories are dropped and counted; plan structure (grid, step delta);
 *   - LHS stratification, sweeps (linear/log), OAT and 2-D grid layouts;
 *   - bad inputs return PF_ERR_INVALID with a message.
 */
#include "../pf_test.h"
#include "pf_math.h"
#include "pf_sensitivity.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>


static double ishigami(const double *x) {
  const double a = 7.0, b = 0.1;
  double s2 = sin(x[1]);
  return sin(x[0]) + a * s2 * s2 + b * pow(x[2], 4) * sin(x[0]);
}

static int is_invalid(int st, const pf_error *e) {
  return st == PF_ERR_INVALID && e->status == PF_ERR_INVALID && e->msg[0] != '\0';
}

/* ------------------------------------------------------------------ Sobol */

static void test_sobol(void) {
  enum { K = 3, N = 8192, M = 2 };
  const double lo[K] = {-PF_PI, -PF_PI, -PF_PI}, hi[K] = {PF_PI, PF_PI, PF_PI};
  const double S1_ref[K] = {0.3139, 0.4424, 0.0};
  const double ST_ref[K] = {0.5576, 0.4424, 0.2437};
  const double a = 7.0, b = 0.1;
  const double V_ref = a * a / 8.0 + b * pow(PF_PI, 4) / 5.0 + b * b * pow(PF_PI, 8) / 18.0 + 0.5;

  size_t rows = pf_saltelli_rows(K, N);
  CHECK(rows == (size_t)N * (K + 2));
  double *X = malloc(rows * K * sizeof *X), *X2 = malloc(rows * K * sizeof *X2);
  double *Y = malloc(rows * M * sizeof *Y), *Yf = malloc(rows * M * sizeof *Yf);
  pf_error e;
  pf_clearerr(&e);
  CHECK(pf_saltelli_plan(K, N, lo, hi, X, &e) == PF_OK);
  CHECK(pf_saltelli_plan(K, N, lo, hi, X2, NULL) == PF_OK);
  CHECK(memcmp(X, X2, rows * K * sizeof *X) == 0);

  /* plan structure: bounds, A_B^(i) = A with column i from B, origin skipped */
  int in_box = 1, ab_ok = 1;
  for (size_t r = 0; r < rows * K; r++)
    if (!(X[r] >= -PF_PI && X[r] <= PF_PI)) in_box = 0;
  for (size_t r = 0; r < N; r++)
    for (size_t i = 0; i < K; i++)
      for (size_t c = 0; c < K; c++) {
        double want = (c == i) ? X[(N + r) * K + c] : X[r * K + c];
        if (X[((2 + i) * N + r) * K + c] != want) ab_ok = 0;
      }
  CHECK(in_box);
  CHECK(ab_ok);
  /* GSL's first Sobol point is the centre (1/2, ...): no origin to skip */
  CHECK(X[0] == 0.0 && X[1] == 0.0 && X[2] == 0.0 && X[N * K] == 0.0);

  for (size_t r = 0; r < rows; r++) {
    double f = ishigami(X + r * K);
    Y[r * M + 0] = f;
    Y[r * M + 1] = 2.0 * f + 100.0;
  }

  pf_sobol_options o;
  pf_sobol_default_options(&o);
  CHECK(o.n_boot == 1000 && o.conf == 0.95);
  o.seed = 42;
  pf_sobol_index out[M * K];
  size_t nu[M];
  double var[M];
  CHECK(pf_sobol_indices(K, N, M, Y, &o, out, nu, var, &e) == PF_OK);
  CHECK(nu[0] == N && nu[1] == N);
  CHECK_NEAR(var[0], V_ref, 0.02 * V_ref);
  CHECK_NEAR(var[1], 4.0 * var[0], 1e-9 * var[1]);
  for (size_t i = 0; i < K; i++) {
    const pf_sobol_index *s = &out[i];
    printf("Ishigami x%zu: S1 = %.4f [%.4f, %.4f] (ref %.4f)  ST = %.4f [%.4f, %.4f] (ref %.4f)\n",
           i + 1, s->S1, s->S1_lo, s->S1_hi, S1_ref[i], s->ST, s->ST_lo, s->ST_hi, ST_ref[i]);
    CHECK_NEAR(s->S1, S1_ref[i], 0.02);
    CHECK_NEAR(s->ST, ST_ref[i], 0.02);
    CHECK(s->S1_lo <= S1_ref[i] && S1_ref[i] <= s->S1_hi);
    CHECK(s->ST_lo <= ST_ref[i] && ST_ref[i] <= s->ST_hi);
    CHECK(s->S1_lo <= s->S1 && s->S1 <= s->S1_hi);
    CHECK(s->ST_lo <= s->ST && s->ST <= s->ST_hi);
    CHECK(s->S1_hi - s->S1_lo < 0.1 && s->S1_hi - s->S1_lo > 0.0);
    CHECK(s->ST_hi - s->ST_lo < 0.1 && s->ST_hi - s->ST_lo > 0.0);
    /* metric 1 = 2 f + 100: the same indices (the offset is removed by f0) */
    CHECK_NEAR(out[K + i].S1, s->S1, 1e-9);
    CHECK_NEAR(out[K + i].ST, s->ST, 1e-9);
  }

  /* determinism and seed dependence (fewer replicates to stay fast) */
  o.n_boot = 200;
  pf_sobol_index r1[M * K], r2[M * K], r3[M * K];
  CHECK(pf_sobol_indices(K, N, M, Y, &o, r1, NULL, NULL, NULL) == PF_OK);
  CHECK(pf_sobol_indices(K, N, M, Y, &o, r2, NULL, NULL, NULL) == PF_OK);
  CHECK(memcmp(r1, r2, sizeof r1) == 0);
  o.seed = 43;
  CHECK(pf_sobol_indices(K, N, M, Y, &o, r3, NULL, NULL, NULL) == PF_OK);
  int differ = 0;
  for (size_t i = 0; i < M * K; i++) {
    CHECK(r3[i].S1 == r1[i].S1 && r3[i].ST == r1[i].ST); /* point estimates: no RNG */
    if (r3[i].S1_lo != r1[i].S1_lo || r3[i].S1_hi != r1[i].S1_hi || r3[i].ST_lo != r1[i].ST_lo ||
        r3[i].ST_hi != r1[i].ST_hi)
      differ++;
  }
  CHECK(differ >= M * K - 1);

  /* no bootstrap: NaN intervals, same point estimates */
  o.n_boot = 0;
  CHECK(pf_sobol_indices(K, N, M, Y, &o, r3, NULL, NULL, NULL) == PF_OK);
  CHECK(r3[0].S1 == out[0].S1 && isnan(r3[0].S1_lo) && isnan(r3[0].ST_hi));

  /* failed rows: metric 0 only; base rows 5, 17, 100 (twice), 4000, 6000 */
  memcpy(Yf, Y, rows * M * sizeof *Y);
  const size_t bad[] = {5, 17, 100, 4000, 6000};
  Yf[(0 * N + 5) * M] = NAN;        /* A */
  Yf[(1 * N + 17) * M] = NAN;       /* B */
  Yf[(2 * N + 100) * M] = NAN;      /* A_B^(0) */
  Yf[(4 * N + 100) * M] = NAN;      /* A_B^(2), same base row */
  Yf[(3 * N + 4000) * M] = NAN;     /* A_B^(1) */
  Yf[(0 * N + 6000) * M] = INFINITY;
  o.n_boot = 200;
  o.seed = 42;
  pf_sobol_index rf[M * K];
  CHECK(pf_sobol_indices(K, N, M, Yf, &o, rf, nu, var, &e) == PF_OK);
  CHECK(nu[0] == N - 5);
  CHECK(nu[1] == N);
  for (size_t i = 0; i < K; i++) {
    CHECK(isfinite(rf[i].S1) && isfinite(rf[i].ST) && isfinite(rf[i].S1_lo));
    CHECK_NEAR(rf[i].S1, out[i].S1, 0.005);
    CHECK_NEAR(rf[i].ST, out[i].ST, 0.005);
    CHECK(memcmp(&rf[K + i], &r1[K + i], sizeof rf[0]) == 0); /* metric 1 untouched */
  }
  /* ... and bit-identical to the plan with those base rows removed */
  {
    const size_t Nr = N - 5;
    double *Yr = malloc(Nr * (K + 2) * sizeof *Yr);
    for (size_t blk = 0; blk < K + 2; blk++) {
      size_t t = 0, bi = 0;
      for (size_t r = 0; r < N; r++) {
        if (bi < 5 && r == bad[bi]) {
          bi++;
          continue;
        }
        Yr[blk * Nr + t++] = Y[(blk * N + r) * M];
      }
    }
    pf_sobol_index rr[K];
    size_t nr;
    CHECK(pf_sobol_indices(K, Nr, 1, Yr, &o, rr, &nr, NULL, NULL) == PF_OK);
    CHECK(nr == Nr);
    CHECK(memcmp(rr, rf, sizeof rr) == 0);
    free(Yr);
  }
  /* every row of a metric failed: NaN indices, count 0, still PF_OK */
  for (size_t r = 0; r < rows; r++) Yf[r * M + 1] = NAN;
  CHECK(pf_sobol_indices(K, N, M, Yf, &o, rf, nu, var, &e) == PF_OK);
  CHECK(nu[1] == 0 && isnan(rf[K].S1) && isnan(rf[K].ST) && isnan(var[1]));
  CHECK(nu[0] == N - 5 && isfinite(rf[0].S1));
  /* a constant metric: V = 0, indices undefined (NaN), still PF_OK */
  for (size_t r = 0; r < rows; r++) Yf[r * M + 1] = 5.0;
  CHECK(pf_sobol_indices(K, N, M, Yf, &o, rf, nu, var, &e) == PF_OK);
  CHECK(nu[1] == N && var[1] == 0.0 && isnan(rf[K].S1) && isnan(rf[K + 2].ST_lo));


  free(X);
  free(X2);
  free(Y);
  free(Yf);
}

/* Invalid arguments of the Saltelli plan and of the index estimator: PF_ERR_INVALID with a
 * message, before any array is touched. */
static void test_sobol_bad_inputs(void) {
  enum { K = 3, N = 8192, M = 2 };
  const double lo[K] = {-PF_PI, -PF_PI, -PF_PI}, hi[K] = {PF_PI, PF_PI, PF_PI};
  const size_t rows = pf_saltelli_rows(K, N);
  double *X = malloc(rows * K * sizeof *X), *Y = calloc(rows * M, sizeof *Y);
  CHECK(X && Y);
  pf_sobol_index out[M * K];
  pf_sobol_options o;
  pf_sobol_default_options(&o);
  pf_error e;
  double x1[4 * 2];
  const double lo_bad[2] = {0.0, 1.0}, hi_bad[2] = {1.0, 1.0};
  pf_clearerr(&e);
  CHECK(is_invalid(pf_saltelli_plan(0, 16, lo, hi, X, &e), &e));
  pf_clearerr(&e);
  CHECK(is_invalid(pf_saltelli_plan(K, 0, lo, hi, X, &e), &e));
  pf_clearerr(&e);
  CHECK(is_invalid(pf_saltelli_plan(2, 1, lo_bad, hi_bad, x1, &e), &e));
  CHECK_STR_CONTAINS(e.msg, "parameter 1");
  pf_clearerr(&e);
  CHECK(is_invalid(pf_saltelli_plan(K, 16, hi, lo, X, &e), &e)); /* lo > hi */
  {
    double lo21[21], hi21[21];
    for (int i = 0; i < 21; i++) lo21[i] = 0.0, hi21[i] = 1.0;
    pf_clearerr(&e);
    CHECK(is_invalid(pf_saltelli_plan(21, 4, lo21, hi21, X, &e), &e));
    CHECK_STR_CONTAINS(e.msg, "Sobol");
    double *X20 = malloc(pf_saltelli_rows(20, 4) * 20 * sizeof *X20);
    CHECK(pf_saltelli_plan(20, 4, lo21, hi21, X20, &e) == PF_OK); /* the limit itself */
    free(X20);
  }
  CHECK(pf_saltelli_plan(K, 16, lo, hi, NULL, NULL) == PF_ERR_INVALID);
  CHECK(pf_saltelli_plan(K, 16, NULL, hi, X, NULL) == PF_ERR_INVALID);
  pf_clearerr(&e);
  CHECK(is_invalid(pf_sobol_indices(0, N, M, Y, NULL, out, NULL, NULL, &e), &e));
  pf_clearerr(&e);
  CHECK(is_invalid(pf_sobol_indices(K, 0, M, Y, NULL, out, NULL, NULL, &e), &e));
  pf_clearerr(&e);
  CHECK(is_invalid(pf_sobol_indices(K, N, 0, Y, NULL, out, NULL, NULL, &e), &e));
  pf_clearerr(&e);
  CHECK(is_invalid(pf_sobol_indices(21, N, M, Y, NULL, out, NULL, NULL, &e), &e));
  o.conf = 1.0;
  pf_clearerr(&e);
  CHECK(is_invalid(pf_sobol_indices(K, N, M, Y, &o, out, NULL, NULL, &e), &e));
  CHECK(pf_sobol_indices(K, N, M, NULL, NULL, out, NULL, NULL, NULL) == PF_ERR_INVALID);
  CHECK(pf_saltelli_rows(0, 5) == 0 && pf_saltelli_rows(3, 0) == 0);
  free(X);
  free(Y);
}

/* ------------------------------------------------------------------ Morris */

static void eval_rows(size_t rows, size_t k, const double *X, double *Y,
                      double (*f)(const double *, size_t)) {
  for (size_t r = 0; r < rows; r++) Y[r] = f(X + r * k, k);
}

static const double CLIN[5] = {1.0, -2.0, 0.5, 0.0, 3.0};
static double f_lin(const double *x, size_t k) {
  double s = 0.0;
  for (size_t i = 0; i < k; i++) s += CLIN[i] * x[i];
  return s;
}
static double f_inter(const double *x, size_t k) {
  (void)k;
  return x[0] + 2.0 * x[1] * x[2] + 0.0 * x[3];
}

static void test_morris(void) {
  enum { K = 5, R = 12, P = 4 };
  const double lo[K] = {0, 0, 0, 0, 0}, hi[K] = {1, 1, 1, 1, 1};
  const size_t rows = pf_morris_rows(K, R);
  CHECK(rows == R * (K + 1));
  double X[R * (K + 1) * K], X2[R * (K + 1) * K], Y[R * (K + 1)];
  pf_error e;
  pf_clearerr(&e);
  CHECK(pf_morris_plan(K, R, P, 7, lo, hi, X, &e) == PF_OK);
  CHECK(pf_morris_plan(K, R, P, 7, lo, hi, X2, &e) == PF_OK);
  CHECK(memcmp(X, X2, sizeof X) == 0);
  CHECK(pf_morris_plan(K, R, P, 8, lo, hi, X2, &e) == PF_OK);
  CHECK(memcmp(X, X2, sizeof X) != 0);

  /* structure: grid values, one coordinate changes by +-delta per step */
  const double delta = P / (2.0 * (P - 1));
  int grid_ok = 1, step_ok = 1;
  for (size_t r = 0; r < rows; r++)
    for (size_t i = 0; i < K; i++) {
      double l = X[r * K + i] * (P - 1);
      if (fabs(l - round(l)) > 1e-12 || X[r * K + i] < 0.0 || X[r * K + i] > 1.0) grid_ok = 0;
    }
  for (size_t t = 0; t < R; t++)
    for (size_t s = 1; s <= K; s++) {
      const double *a = X + (t * (K + 1) + s - 1) * K, *b = a + K;
      int nd = 0;
      for (size_t i = 0; i < K; i++)
        if (a[i] != b[i]) {
          nd++;
          if (fabs(fabs(b[i] - a[i]) - delta) > 1e-12) step_ok = 0;
        }
      if (nd != 1) step_ok = 0;
    }
  CHECK(grid_ok);
  CHECK(step_ok);

  /* linear: mu = c, mu* = |c|, sigma = 0 */
  eval_rows(rows, K, X, Y, f_lin);
  pf_morris_effect me[K];
  size_t ru = 0;
  CHECK(pf_morris_effects(K, R, 1, X, lo, hi, Y, me, &ru, &e) == PF_OK);
  CHECK(ru == R);
  for (size_t i = 0; i < K; i++) {
    CHECK_NEAR(me[i].mu, CLIN[i], 1e-12);
    CHECK_NEAR(me[i].mu_star, fabs(CLIN[i]), 1e-12);
    CHECK_NEAR(me[i].sigma, 0.0, 1e-12);
  }
  CHECK(me[3].mu_star == 0.0 && me[3].sigma == 0.0);

  /* failed trajectories: drop 2 of them whole */
  Y[0 * (K + 1) + 3] = NAN;
  Y[5 * (K + 1) + 0] = INFINITY;
  CHECK(pf_morris_effects(K, R, 1, X, lo, hi, Y, me, &ru, &e) == PF_OK);
  CHECK(ru == R - 2);
  for (size_t i = 0; i < K; i++) CHECK_NEAR(me[i].mu_star, fabs(CLIN[i]), 1e-12);
  for (size_t r = 0; r < rows; r++) Y[r] = NAN;
  CHECK(pf_morris_effects(K, R, 1, X, lo, hi, Y, me, &ru, &e) == PF_OK);
  CHECK(ru == 0 && isnan(me[0].mu_star));

  /* physical box [10, 20] x ...: EE per unit of the normalised range = c (hi - lo) */
  {
    const double plo[K] = {10, -1, 0, 5, 100}, phi[K] = {20, 1, 4, 6, 101};
    CHECK(pf_morris_plan(K, R, P, 7, plo, phi, X2, &e) == PF_OK);
    eval_rows(rows, K, X2, Y, f_lin);
    CHECK(pf_morris_effects(K, R, 1, X2, plo, phi, Y, me, NULL, &e) == PF_OK);
    for (size_t i = 0; i < K; i++) {
      double w = phi[i] - plo[i];
      CHECK_NEAR(me[i].mu_star, fabs(CLIN[i]) * w, 1e-9 * (1.0 + fabs(CLIN[i]) * w));
      CHECK_NEAR(me[i].sigma, 0.0, 1e-9);
    }
  }

  /* interaction x1 x2: sigma > 0 for both, x0 linear (sigma 0), x3 inert (mu* 0);
   * two metrics at once (metric 1 = linear) */
  {
    enum { K4 = 4, R4 = 20 };
    const double l4[K4] = {0, 0, 0, 0}, h4[K4] = {1, 1, 1, 1};
    double X4[R4 * (K4 + 1) * K4], Y4[R4 * (K4 + 1) * 2];
    CHECK(pf_morris_plan(K4, R4, P, 3, l4, h4, X4, &e) == PF_OK);
    for (size_t r = 0; r < R4 * (K4 + 1); r++) {
      Y4[2 * r] = f_inter(X4 + r * K4, K4);
      Y4[2 * r + 1] = f_lin(X4 + r * K4, K4);
    }
    pf_morris_effect m4[2 * K4];
    size_t ru4[2];
    CHECK(pf_morris_effects(K4, R4, 2, X4, l4, h4, Y4, m4, ru4, &e) == PF_OK);
    CHECK(ru4[0] == R4 && ru4[1] == R4);
    CHECK_NEAR(m4[0].mu_star, 1.0, 1e-12);
    CHECK_NEAR(m4[0].sigma, 0.0, 1e-12);
    CHECK(m4[1].sigma > 0.1 && m4[2].sigma > 0.1);
    CHECK(m4[1].mu_star > 0.1 && m4[2].mu_star > 0.1);
    CHECK(m4[3].mu_star == 0.0 && m4[3].sigma == 0.0);
    for (size_t i = 0; i < K4; i++) CHECK_NEAR(m4[K4 + i].mu, CLIN[i], 1e-12);
  }

  /* not a trajectory: two coordinates changed in a step */
  memcpy(X2, X, sizeof X);
  X2[1 * K + 0] += 0.125;
  X2[1 * K + 1] += 0.125;
  eval_rows(rows, K, X2, Y, f_lin);
  pf_clearerr(&e);
  CHECK(is_invalid(pf_morris_effects(K, R, 1, X2, lo, hi, Y, me, NULL, &e), &e));
  CHECK_STR_CONTAINS(e.msg, "trajectory 0");

  /* bad inputs */
  pf_clearerr(&e);
  CHECK(is_invalid(pf_morris_plan(0, R, P, 1, lo, hi, X, &e), &e));
  pf_clearerr(&e);
  CHECK(is_invalid(pf_morris_plan(K, 0, P, 1, lo, hi, X, &e), &e));
  pf_clearerr(&e);
  CHECK(is_invalid(pf_morris_plan(K, R, 5, 1, lo, hi, X, &e), &e));
  pf_clearerr(&e);
  CHECK(is_invalid(pf_morris_plan(K, R, P, 1, hi, lo, X, &e), &e));
  pf_clearerr(&e);
  CHECK(is_invalid(pf_morris_effects(K, R, 0, X, lo, hi, Y, me, NULL, &e), &e));
  /* p = 2: delta = 1, corners only */
  CHECK(pf_morris_plan(K, R, 2, 1, lo, hi, X, &e) == PF_OK);
  int corners = 1;
  for (size_t r = 0; r < rows * K; r++)
    if (X[r] != 0.0 && X[r] != 1.0) corners = 0;
  CHECK(corners);
}

/* ------------------------------------------------------------------ other plans */

static void test_plans(void) {
  pf_error e;
  /* LHS: one point per stratum in every column, deterministic */
  enum { NL = 50, KL = 3 };
  const double lo[KL] = {0.0, -5.0, 1e3}, hi[KL] = {1.0, 5.0, 2e3};
  double L[NL * KL], L2[NL * KL];
  CHECK(pf_lhs(NL, KL, lo, hi, 11, L, &e) == PF_OK);
  CHECK(pf_lhs(NL, KL, lo, hi, 11, L2, &e) == PF_OK);
  CHECK(memcmp(L, L2, sizeof L) == 0);
  CHECK(pf_lhs(NL, KL, lo, hi, 12, L2, &e) == PF_OK);
  CHECK(memcmp(L, L2, sizeof L) != 0);
  for (size_t i = 0; i < KL; i++) {
    int count[NL] = {0};
    int ok = 1;
    for (size_t s = 0; s < NL; s++) {
      double u = (L[s * KL + i] - lo[i]) / (hi[i] - lo[i]);
      if (!(u >= 0.0 && u < 1.0)) ok = 0;
      int st = (int)floor(u * NL);
      if (st >= 0 && st < NL) count[st]++;
    }
    for (size_t s = 0; s < NL; s++)
      if (count[s] != 1) ok = 0;
    CHECK(ok);
  }
  pf_clearerr(&e);
  CHECK(is_invalid(pf_lhs(0, KL, lo, hi, 1, L, &e), &e));
  pf_clearerr(&e);
  CHECK(is_invalid(pf_lhs(NL, 0, lo, hi, 1, L, &e), &e));
  pf_clearerr(&e);
  CHECK(is_invalid(pf_lhs(NL, KL, hi, lo, 1, L, &e), &e));

  /* sweeps */
  double v[5];
  CHECK(pf_sweep_values(5, 1.0, 3.0, PF_SPACING_LINEAR, v, &e) == PF_OK);
  CHECK(v[0] == 1.0 && v[2] == 2.0 && v[4] == 3.0 && v[1] == 1.5);
  CHECK(pf_sweep_values(5, 1e-3, 10.0, PF_SPACING_LOG, v, &e) == PF_OK);
  CHECK(v[0] == 1e-3 && v[4] == 10.0);
  for (int s = 1; s < 5; s++) CHECK_NEAR(v[s] / v[s - 1], 10.0, 1e-12);
  CHECK(pf_sweep_values(1, 2.0, 2.0, PF_SPACING_LINEAR, v, &e) == PF_OK && v[0] == 2.0);
  { /* inner values are the decimals they stand for, as a user types them */
    double w[8];
    CHECK(pf_sweep_values(8, 1.2, 1.9, PF_SPACING_LINEAR, w, &e) == PF_OK);
    CHECK(w[5] == 1.7 && w[6] == 1.8 && w[4] == 1.6); /* 1.2 + (6/7) 0.7 = 1.7999999999999998 */
    CHECK(pf_sweep_values(7, -0.3, 0.3, PF_SPACING_LINEAR, w, &e) == PF_OK);
    CHECK(w[1] == -0.2 && w[3] == 0.0 && w[5] == 0.2);
    CHECK(pf_sweep_values(4, 1e-9, 1e-6, PF_SPACING_LOG, w, &e) == PF_OK);
    CHECK(w[1] == 1e-8 && w[2] == 1e-7);
    CHECK(pf_sweep_values(3, 1.0, 1.0 + 1e-14, PF_SPACING_LINEAR, w, &e) == PF_OK); /* too fine to snap */
    CHECK(w[0] < w[1] && w[1] < w[2] && w[1] == 1.0 + 0.5 * ((1.0 + 1e-14) - 1.0));
    CHECK(pf_sweep_values(5, 0.1, 0.7, PF_SPACING_LINEAR, w, &e) == PF_OK);
    for (int s = 1; s < 5; s++) CHECK(w[s] > w[s - 1]);
    CHECK(w[2] == 0.4 && w[3] == 0.55);
  }
  pf_clearerr(&e);
  CHECK(is_invalid(pf_sweep_values(5, 0.0, 1.0, PF_SPACING_LOG, v, &e), &e));
  pf_clearerr(&e);
  CHECK(is_invalid(pf_sweep_values(5, 1.0, 1.0, PF_SPACING_LINEAR, v, &e), &e));
  pf_clearerr(&e);
  CHECK(is_invalid(pf_sweep_values(0, 0.0, 1.0, PF_SPACING_LINEAR, v, &e), &e));

  /* OAT: rows i*n + s */
  {
    enum { K = 3, NS = 4 };
    const double olo[K] = {0.0, 1.0, -1.0}, ohi[K] = {3.0, 100.0, 1.0};
    const pf_spacing sp[K] = {PF_SPACING_LINEAR, PF_SPACING_LOG, PF_SPACING_LINEAR};
    const double x0[K] = {1.0, 10.0, 0.25};
    double O[K * NS * K];
    CHECK(pf_oat_rows(K, NS, NULL) == K * NS);
    CHECK(pf_oat_plan(K, NS, NULL, x0, olo, ohi, sp, O, &e) == PF_OK);
    int ok = 1;
    for (size_t i = 0; i < K; i++) {
      double w[NS];
      pf_sweep_values(NS, olo[i], ohi[i], sp[i], w, NULL);
      for (size_t s = 0; s < NS; s++)
        for (size_t c = 0; c < K; c++)
          if (O[(i * NS + s) * K + c] != (c == i ? w[s] : x0[c])) ok = 0;
    }
    CHECK(ok);
    CHECK(pf_oat_plan(K, NS, NULL, NULL, olo, ohi, sp, O, &e) == PF_OK);
    CHECK(O[0 * K + 1] == sqrt(1.0 * 100.0) && O[0 * K + 2] == 0.0); /* centre */
    CHECK(O[(1 * NS) * K + 0] == 1.5);
    pf_clearerr(&e);
    const double blo[K] = {0.0, 0.0, -1.0};
    CHECK(is_invalid(pf_oat_plan(K, NS, NULL, x0, blo, ohi, sp, O, &e), &e)); /* log, lo = 0 */
    CHECK_STR_CONTAINS(e.msg, "parameter 1");
    /* per-parameter counts (the sensitivity sweep's --vary K=lo:hi:n): parameter i's
     * block starts after the blocks of the parameters before it */
    const size_t ne[K] = {2, 5, 3};
    CHECK(pf_oat_rows(K, 0, ne) == 10);
    double P[10 * K];
    CHECK(pf_oat_plan(K, 0, ne, x0, olo, ohi, sp, P, &e) == PF_OK);
    ok = 1;
    for (size_t i = 0, off = 0; i < K; off += ne[i], i++) {
      double w[5];
      pf_sweep_values(ne[i], olo[i], ohi[i], sp[i], w, NULL);
      for (size_t s = 0; s < ne[i]; s++)
        for (size_t c = 0; c < K; c++)
          if (P[(off + s) * K + c] != (c == i ? w[s] : x0[c])) ok = 0;
    }
    CHECK(ok);
    const size_t ne0[K] = {2, 0, 3};
    CHECK(pf_oat_rows(K, 0, ne0) == 0);
    pf_clearerr(&e);
    CHECK(is_invalid(pf_oat_plan(K, 0, ne0, x0, olo, ohi, sp, P, &e), &e));
    CHECK_STR_CONTAINS(e.msg, "parameter 1: n = 0");
  }

  /* 2-D grid: row s*nb + t */
  {
    enum { K = 3, NA = 3, NB = 4 };
    const double x0[K] = {7.0, 8.0, 9.0};
    double G[NA * NB * K];
    CHECK(pf_grid2_plan(K, x0, 2, NA, 0.0, 1.0, PF_SPACING_LINEAR, 0, NB, 1.0, 1000.0,
                        PF_SPACING_LOG, G, &e) == PF_OK);
    int ok = 1;
    double va[NA], vb[NB];
    pf_sweep_values(NA, 0.0, 1.0, PF_SPACING_LINEAR, va, NULL);
    pf_sweep_values(NB, 1.0, 1000.0, PF_SPACING_LOG, vb, NULL);
    for (size_t s = 0; s < NA; s++)
      for (size_t t = 0; t < NB; t++) {
        const double *row = G + (s * NB + t) * K;
        if (row[2] != va[s] || row[0] != vb[t] || row[1] != 8.0) ok = 0;
      }
    CHECK(ok);
    pf_clearerr(&e);
    CHECK(is_invalid(pf_grid2_plan(K, x0, 1, NA, 0.0, 1.0, PF_SPACING_LINEAR, 1, NB, 0.0, 1.0,
                                   PF_SPACING_LINEAR, G, &e),
                     &e));
    pf_clearerr(&e);
    CHECK(is_invalid(pf_grid2_plan(K, x0, 0, NA, 0.0, 1.0, PF_SPACING_LINEAR, 3, NB, 0.0, 1.0,
                                   PF_SPACING_LINEAR, G, &e),
                     &e));
  }
}

/* Out-of-range Sobol estimates are flagged, with a power-of-two N that would shrink the
 * interval to the tolerance. */
static void test_sobol_range(void) {
  size_t N = 0;
  CHECK(pf_sobol_range_flag(0.5, 0.3, 0.7, 256, 0.05, &N) == 0);
  CHECK(pf_sobol_range_flag(1.04, 0.9, 1.2, 256, 0.05, &N) == 0);  /* within the tolerance */
  CHECK(pf_sobol_range_flag(-0.04, -0.1, 0.02, 256, 0.05, &N) == 0);
  CHECK(pf_sobol_range_flag(NAN, NAN, NAN, 256, 0.05, &N) == 0);
  N = 0;
  CHECK(pf_sobol_range_flag(1.14, 0.88, 1.47, 256, 0.05, &N) == 1); /* interval reaches 1 */
  /* half-width 0.295: N (0.295/0.05)^2 = 8911 -> 16384 */
  CHECK(N == 16384);
  CHECK(pf_sobol_range_flag(1.3, 1.2, 1.4, 256, 0.05, &N) == 2); /* beyond its interval */
  CHECK(N == 1024); /* half-width 0.1: 4 N already suffices */
  CHECK(pf_sobol_range_flag(-0.2, -0.3, -0.1, 1024, 0.05, &N) == 2 && N == 4096);
  CHECK(pf_sobol_range_flag(-0.2, NAN, NAN, 64, 0.05, &N) == 1 && N == 256); /* no interval: 4 N */
  CHECK(pf_sobol_range_flag(2.0, 0.0, 4.0, PF_SALTELLI_MAX_N, 0.05, &N) == 1 && N == PF_SALTELLI_MAX_N);
  CHECK(pf_sobol_range_flag(2.0, 0.0, 4.0, 16, 0.0, NULL) == 0); /* tol must be > 0 */
}

int main(void) {
  test_sobol_range();
  test_sobol();
  test_sobol_bad_inputs();
  test_morris();
  test_plans();
  PF_TEST_END();
}
