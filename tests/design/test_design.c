/*
 * test_design.c: tests of the experiment design (identify/design.c, pf_identify.h):
 *   - the information matrix (from the model's forward sensitivities) against one assembled
 *     here from central differences of the simulated force with a different step (no
 *     encoder error: M = S^T S / sigma^2), and against the library's own differences;
 *   - an identity: doubling the force noise divides M by 4 (log det by n log 4);
 *   - the held-angle offset: on a fixed-angle experiment the predicted covariance is
 *     inv(A) B_w inv(A) + sigma_a^2 inv(A) m m^T inv(A) (A = S^T W S, B_w = S^T W^2 S
 *     sigma_F^2, m = S^T W dF/dalpha, W the effective-variance weights), with dF/dalpha
 *     taken here from whole simulations at a shifted angle (not the static formula);
 *   - a small design: every rig limit holds on an independent simulation of it, it beats
 *     the staircase and the shipped experiments on the criterion, it is bit-identical
 *     with 1 and 2 threads;
 *   - verification: the errors of a fit of a simulated noisy recording at parameters other
 *     than the base lie within 4 predicted standard errors;
 *   - the staircase: ascending, |corr(C, b)| > 0.999 by the forward sensitivities,
 *     by tight differences, by identify's pf_id_fisher and by an actual fit; descending or
 *     alternating, the same levels separate C from b;
 *   - --robust-cov: identify's FITTED.ini header read back, errors for files without it,
 *     robust points on the base for a tiny covariance and off it for a wide one.
 * Kept short (a 2-4 s experiment, a few dozen evaluations) so it runs in seconds; the
 * scratch file lives in a private mkdtemp directory under TMPDIR.
 */
#define _POSIX_C_SOURCE 200809L
#include "pf_identify.h"
#include "pf_math.h"
#include "pf_test.h"

#include <gsl/gsl_errno.h>
#include <gsl/gsl_randist.h>
#include <gsl/gsl_rng.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>


/* Simulated force of exp at p (rtol 1e-10), n values into F. */
static int sim_force(const pf_params *p0, const pf_run_data *e, double *F) {
  pf_params p = *p0;
  p.solver.rtol = p.solver.atol = 1e-10;
  pf_model *m = pf_model_create(&p, NULL);
  pf_sim *s = pf_sim_create(e->n, NULL);
  int st = (m && s) ? pf_sim_set_input(s, e->n, e->time_s, e->alpha1_rad, e->vref_V, NULL) : PF_ERR_NOMEM;
  if (!st) st = pf_simulate(m, s, NULL);
  if (!st) memcpy(F, pf_sim_trace(s)->F_N, e->n * sizeof *F);
  pf_sim_destroy(s);
  pf_model_destroy(m);
  return st;
}

/* S (n x np, d F / d log p) by central differences with step h. */
static void fd_sens(const pf_params *p, const pf_id_spec *sp, const pf_run_data *e, double h, double *S) {
  double *Fp = malloc(e->n * sizeof *Fp), *Fm = malloc(e->n * sizeof *Fm);
  for (int j = 0; j < sp->n; j++) {
    pf_params q = *p;
    const double v = pf_param_get(p, sp->idx[j]);
    pf_param_set(&q, sp->idx[j], v * exp(h), NULL);
    CHECK(sim_force(&q, e, Fp) == 0);
    pf_param_set(&q, sp->idx[j], v * exp(-h), NULL);
    CHECK(sim_force(&q, e, Fm) == 0);
    for (size_t i = 0; i < e->n; i++) S[i * sp->n + j] = (Fp[i] - Fm[i]) / (2 * h);
  }
  free(Fp);
  free(Fm);
}

/* Inverse of a small SPD matrix by Gauss-Jordan (n <= 16). */
static void invert(const double *M, int n, double *X) {
  double a[16 * 32];
  for (int i = 0; i < n; i++)
    for (int j = 0; j < 2 * n; j++) a[i * 2 * n + j] = j < n ? M[i * n + j] : (j - n == i);
  for (int c = 0; c < n; c++) {
    const double piv = a[c * 2 * n + c];
    for (int j = 0; j < 2 * n; j++) a[c * 2 * n + j] /= piv;
    for (int r = 0; r < n; r++)
      if (r != c) {
        const double f = a[r * 2 * n + c];
        for (int j = 0; j < 2 * n; j++) a[r * 2 * n + j] -= f * a[c * 2 * n + j];
      }
  }
  for (int i = 0; i < n; i++)
    for (int j = 0; j < n; j++) X[i * n + j] = a[i * 2 * n + n + j];
}

/* A staircase at 30 deg evaluated with force noise only (no encoder): e, o, ev filled; S
 * (n x np) and M = S^T S / sigma_F^2 from central differences with step h at rtol 1e-10. */
static void staircase_fd(const pf_params *p, const pf_id_spec *sp, int levels, double hold_s, double h,
                         pf_run_data *e, pf_design_options *o, pf_design_eval *ev, double *S, double *M) {
  CHECK(pf_design_staircase(levels, 0.0, 4.0, hold_s, 30 * PF_PI / 180, 1000, e, NULL) == 0);
  pf_design_default_options(o);
  o->noise.sigma_alpha1_rad = 0;
  CHECK(pf_design_evaluate(p, sp, e, o, ev, NULL, NULL, NULL) == 0);
  const int n = sp->n;
  fd_sens(p, sp, e, h, S);
  memset(M, 0, sizeof(double) * (size_t)n * (size_t)n);
  for (size_t i = 0; i < e->n; i++)
    for (int j = 0; j < n; j++)
      for (int k = 0; k < n; k++) M[j * n + k] += S[i * n + j] * S[i * n + k] / (0.05 * 0.05);
}

static void test_fim_vs_fd(const pf_params *p, const pf_id_spec *sp) {
  pf_run_data e;
  pf_design_options o;
  pf_design_eval ev;
  const int n = sp->n;
  double *S = malloc((size_t)(6 * 250 + 1) * (size_t)n * sizeof *S), M[PF_ID_MAXP * PF_ID_MAXP];
  staircase_fd(p, sp, 6, 0.25, 1e-3, &e, &o, &ev, S, M);
  for (int j = 0; j < n; j++)
    for (int k = 0; k < n; k++) {
      const double sc = sqrt(M[j * n + j] * M[k * n + k]);
      CHECK_NEAR(ev.fim[j * n + k] / sc, M[j * n + k] / sc, 2e-3);
    }
  /* the same from differences of whole simulations inside the library */
  pf_design_eval ed;
  o.differences = 1;
  CHECK(pf_design_evaluate(p, sp, &e, &o, &ed, NULL, NULL, NULL) == 0);
  o.differences = 0;
  for (int j = 0; j < n * n; j++)
    CHECK_NEAR(ed.fim[j] / sqrt(ed.fim[(j / n) * (n + 1)] * ed.fim[(j % n) * (n + 1)]),
               ev.fim[j] / sqrt(ev.fim[(j / n) * (n + 1)] * ev.fim[(j % n) * (n + 1)]), 2e-3);
  /* identity: twice the force noise gives a quarter of the information */
  pf_design_eval e2;
  o.noise.sigma_force_N = 0.1;
  CHECK(pf_design_evaluate(p, sp, &e, &o, &e2, NULL, NULL, NULL) == 0);
  CHECK_NEAR(e2.logdet, ev.logdet - n * log(4.0), 1e-9 * fabs(ev.logdet));
  for (int j = 0; j < n; j++) CHECK_NEAR(e2.rse[j], 2 * ev.rse[j], 1e-9 * ev.rse[j]);

  /* held-angle offset: covariance inv(A) + sa^2 inv(A) m m^T inv(A) */
  const double sa = 0.03 * PF_PI / 180, da = 1e-4;
  o.noise.sigma_force_N = 0.05;
  o.noise.sigma_alpha1_rad = sa;
  pf_design_eval e3;
  CHECK(pf_design_evaluate(p, sp, &e, &o, &e3, NULL, NULL, NULL) == 0);
  double *Fp = malloc(e.n * sizeof *Fp), *Fm = malloc(e.n * sizeof *Fm);
  for (size_t i = 0; i < e.n; i++) e.alpha1_rad[i] += da;
  CHECK(sim_force(p, &e, Fp) == 0);
  for (size_t i = 0; i < e.n; i++) e.alpha1_rad[i] -= 2 * da;
  CHECK(sim_force(p, &e, Fm) == 0);
  for (size_t i = 0; i < e.n; i++) e.alpha1_rad[i] += da;
  /* the fit weights w = 1 / (sigma_F^2 + (dF/da sa)^2); the white part of the error is the
   * force noise only, the offset is one constant for the held angle */
  double A[PF_ID_MAXP * PF_ID_MAXP] = {0}, Bw[PF_ID_MAXP * PF_ID_MAXP] = {0}, mv[PF_ID_MAXP] = {0};
  double Ai[PF_ID_MAXP * PF_ID_MAXP];
  for (size_t i = 0; i < e.n; i++) {
    const double d = (Fp[i] - Fm[i]) / (2 * da), w = 1 / (0.05 * 0.05 + d * d * sa * sa);
    for (int j = 0; j < n; j++) {
      mv[j] += w * d * S[i * n + j];
      for (int k = 0; k < n; k++) {
        A[j * n + k] += w * S[i * n + j] * S[i * n + k];
        Bw[j * n + k] += w * w * 0.05 * 0.05 * S[i * n + j] * S[i * n + k];
      }
    }
  }
  invert(A, n, Ai);
  for (int j = 0; j < n; j++) {
    double g = 0, cw = 0;
    for (int k = 0; k < n; k++) {
      g += Ai[j * n + k] * mv[k];
      for (int l = 0; l < n; l++) cw += Ai[j * n + k] * Bw[k * n + l] * Ai[l * n + j];
    }
    const double rse = sqrt(cw + sa * sa * g * g);
    CHECK_NEAR(e3.rse[j], rse, 0.02 * rse);
  }
  CHECK(e3.rse[0] > ev.rse[0]); /* the offset costs E information */
  free(Fp);
  free(Fm);
  free(S);
  pf_run_free(&e);
}

static void test_robust_cov(const pf_params *p, const pf_id_spec *sp, const pf_id_result *fit,
                            const pf_run_data *exp);

/* Shortest run of equal consecutive values of x over [0, n), counting the last run only if
 * it is not the tail. */
static long shortest_hold(const double *x, size_t n) {
  long best = (long)n, run = 1;
  for (size_t i = 1; i < n; i++) {
    if (x[i] == x[i - 1]) run++;
    else {
      if (run < best) best = run;
      run = 1;
    }
  }
  return best;
}

/* Defaults with a short experiment and a small budget. */
static void small_options(pf_design_options *o, double duration_s, int levels, int ge, int le) {
  pf_design_default_options(o);
  o->duration_s = duration_s;
  o->levels = levels;
  o->global_evals = ge;
  o->local_evals = le;
}

static void test_design_small(const pf_params *p, const pf_id_spec *sp) {
  pf_design_options o;
  small_options(&o, 4, 8, 16, 24);
  o.max_force_N = 50; /* active: the staircase start already exceeds it */
  o.alpha1_lo_rad = 25 * PF_PI / 180;
  o.alpha1_hi_rad = 40 * PF_PI / 180;
  o.setpoints = 2;
  pf_design_result r1, r2;
  pf_error err;
  CHECK(pf_design_optimize(p, sp, &o, &r1, &err) == 0);
  CHECK(r1.feasible);
  /* limits on an independent simulation of the written input */
  const pf_run_data *e = &r1.exp;
  double *F = malloc(e->n * sizeof *F);
  pf_params q = *p;
  q.solver.rtol = q.solver.atol = 1e-8;
  pf_model *m = pf_model_create(&q, NULL);
  pf_sim *s = pf_sim_create(e->n, NULL);
  CHECK(pf_sim_set_input(s, e->n, e->time_s, e->alpha1_rad, e->vref_V, NULL) == 0);
  CHECK(pf_simulate(m, s, NULL) == 0);
  const pf_trace *tr = pf_sim_trace(s);
  double mf = 0, mp = 0;
  for (size_t i = 0; i < e->n; i++) {
    mf = fmax(mf, fabs(tr->F_N[i]));
    mp = fmax(mp, tr->pmu_Pa[i]);
    CHECK(e->vref_V[i] >= p->valve.V_min && e->vref_V[i] <= p->valve.V_max);
    CHECK(e->alpha1_rad[i] >= o.alpha1_lo_rad - 1e-12 && e->alpha1_rad[i] <= o.alpha1_hi_rad + 1e-12);
  }
  CHECK(mf < o.max_force_N);
  CHECK(mp < o.max_pressure_Pa);
  CHECK(shortest_hold(e->vref_V, e->n) >= (long)llround(o.min_hold_s * o.rate_Hz));
  CHECK_NEAR(e->time_s[e->n - 1], o.duration_s, 1e-12);
  pf_sim_destroy(s);
  pf_model_destroy(m);
  free(F);
  CHECK(r1.ev.logdet > r1.start_crit);
  /* the staircase of the same length (8 x 0.5 s, 0-4 V, 30 deg) and the shipped runs */
  pf_run_data st;
  pf_design_eval es;
  CHECK(pf_design_staircase(8, 0.0, 4.0, 0.5, 30 * PF_PI / 180, 1000, &st, NULL) == 0);
  CHECK(pf_design_evaluate(p, sp, &st, &o, &es, NULL, NULL, NULL) == 0);
  CHECK(r1.ev.logdet > es.logdet);
  pf_run_free(&st);
  const char *runs[2] = {PF_SOURCE_DIR "/datasets/steps.csv", PF_SOURCE_DIR "/datasets/paper_free_motion.csv"};
  for (int k = 0; k < 2; k++) {
    pf_run_data rd;
    CHECK(pf_run_read(runs[k], &rd, NULL) == 0);
    free(rd.vref_V);
    rd.vref_V = NULL;
    pf_params pc = *p;
    pc.object.alpha_contact = 20 * PF_PI / 180;
    pf_design_eval ec;
    CHECK(pf_design_evaluate(&pc, sp, &rd, &o, &ec, NULL, NULL, NULL) == 0);
    CHECK(r1.ev.logdet > ec.logdet); /* 4 s designed against 8 s shipped */
    pf_run_free(&rd);
  }
  /* thread count does not change anything */
  o.nthreads = 2;
  CHECK(pf_design_optimize(p, sp, &o, &r2, &err) == 0);
  CHECK(r2.exp.n == r1.exp.n && r2.evals == r1.evals);
  CHECK(memcmp(r2.exp.vref_V, r1.exp.vref_V, r1.exp.n * sizeof(double)) == 0);
  CHECK(memcmp(r2.exp.alpha1_rad, r1.exp.alpha1_rad, r1.exp.n * sizeof(double)) == 0);
  CHECK(r2.ev.logdet == r1.ev.logdet);

  /* verification at the synthetic truth (not the base the design assumed) */
  pf_params truth = *p;
  truth.muscle.E = 1.10e6, truth.muscle.n_i = 1.48, truth.valve.zeta = 1.5, truth.valve.omega_n = 120;
  truth.flow.C = 4.5e-9, truth.flow.b = 0.33;
  pf_params start = truth;
  for (int j = 0; j < sp->n; j++)
    pf_param_set(&start, sp->idx[j], pf_param_get(&truth, sp->idx[j]) * (j % 2 ? 0.9 : 1.1), NULL);
  static pf_design_verify v;
  o.nthreads = 1;
  CHECK(pf_design_run_verify(&truth, &start, sp, &r1.exp, &o, 7, &v, &err) == 0);
  for (int j = 0; j < sp->n; j++) {
    CHECK(fabs(v.rel_err[j]) < 4 * v.pred_rse[j]);
    /* identify's own s.e. (robust: stationary HAC and angle-error draws) near the prediction */
    if (!(v.fit.rse[j] < 1.6 * v.pred_rse[j])) fprintf(stderr, "%d: fit %g pred %g\n", j, v.fit.rse[j], v.pred_rse[j]);
    CHECK(v.fit.rse[j] < 1.6 * v.pred_rse[j] && v.fit.rse[j] > v.pred_rse[j] / 1.6);
  }
  if (!(v.fit.s2 > 0.5 && v.fit.s2 < 1.1)) fprintf(stderr, "s2 = %g\n", v.fit.s2);
  CHECK(v.fit.s2 > 0.5 && v.fit.s2 < 1.1);
  test_robust_cov(p, sp, &v.fit, &r1.exp);
  pf_design_result_free(&r1);
  pf_design_result_free(&r2);
}

/* rse and correlations of an information matrix M (n x n). */
static void cov_of(const double *M, int n, double *rse, double *corr) {
  double X[PF_ID_MAXP * PF_ID_MAXP];
  invert(M, n, X);
  for (int j = 0; j < n; j++) rse[j] = sqrt(X[j * n + j]);
  for (int j = 0; j < n; j++)
    for (int k = 0; k < n; k++) corr[j * n + k] = X[j * n + k] / (rse[j] * rse[k]);
}

/* The staircase (16 x 0.5 s, 0-4 V, 30 deg): ascending, C and b are one
 * combination (every step is small, the pressure ratio stays near 1); the information from
 * the model's forward sensitivities equals the one from tight central differences
 * assembled here, identify's pf_id_fisher on the same run, and an actual fit of a noisy
 * recording. The same levels in another order (large jumps: choked, then subsonic flow)
 * separate C from b. Force noise only (no encoder) so that every route sees the same
 * noise model. */
static void test_staircase(const pf_params *p, const pf_id_spec *sp) {
  const int n = sp->n;
  pf_run_data e;
  pf_design_options o;
  pf_design_eval ev;
  /* independent: differences of simulations at rtol 1e-10 */
  double *S = malloc((size_t)(16 * 500 + 1) * (size_t)n * sizeof *S), M[PF_ID_MAXP * PF_ID_MAXP];
  double rse[PF_ID_MAXP], corr[PF_ID_MAXP * PF_ID_MAXP];
  staircase_fd(p, sp, 16, 0.5, 1e-4, &e, &o, &ev, S, M);
  CHECK(fabs(ev.corr[4 * n + 5]) > 0.999); /* C, b */
  CHECK(ev.rse[4] > 0.1 && ev.rse[5] > 0.3);
  cov_of(M, n, rse, corr);
  for (int j = 0; j < n; j++) CHECK_NEAR(ev.rse[j], rse[j], 0.01 * rse[j]);
  CHECK_NEAR(ev.corr[4 * n + 5], corr[4 * n + 5], 1e-5);
  /* identify's information on the same run (force column = the simulation) */
  pf_run_data rec = e;
  double *F = malloc(e.n * sizeof *F);
  CHECK(sim_force(p, &e, F) == 0);
  rec.force_N = F;
  pf_id_run run = {&rec, *p, 1};
  pf_id_options io;
  pf_id_default_options(&io);
  io.sigma_alpha1_rad = 0;
  io.alpha1_step_rad = 0;
  pf_id_fim fim;
  CHECK(pf_id_fisher(&run, 1, sp, &io, &fim, NULL, NULL) == 0);
  for (int j = 0; j < n; j++) CHECK_NEAR(fim.rse[j], ev.rse[j], 0.01 * ev.rse[j]);
  /* an actual fit of a noisy recording from a start 3 % off: its covariance */
  gsl_rng *rng = gsl_rng_alloc(gsl_rng_mt19937);
  gsl_rng_set(rng, 100);
  for (size_t i = 0; i < e.n; i++) F[i] += gsl_ran_gaussian(rng, 0.05);
  gsl_rng_free(rng);
  for (int j = 0; j < n; j++)
    pf_param_set(&run.params, sp->idx[j], pf_param_get(p, sp->idx[j]) * (j % 2 ? 0.97 : 1.03), NULL);
  static pf_id_result res;
  CHECK(pf_identify(&run, 1, sp, &io, &res, NULL) == 0);
  CHECK(res.cov_ok);
  /* the determined four as predicted; C and b undetermined there too (where along their
   * valley the noise puts the estimate moves their linearised s.e. by factors) */
  for (int j = 0; j < 4; j++) CHECK_NEAR(res.rse[j], ev.rse[j], 0.15 * ev.rse[j]);
  CHECK(res.rse[4] > 0.1 && res.rse[5] > 0.3);
  CHECK(fabs(res.corr[4 * n + 5]) > 0.99);
  /* the same levels from the top down, and alternating low/high: C and b separate */
  for (int order = 0; order < 2; order++) {
    for (size_t i = 0; i < e.n; i++) {
      long k = (long)i / 500;
      if (k > 15) k = 15;
      const long lv = order == 0 ? 15 - k : (k % 2 ? 15 - k / 2 : k / 2);
      e.vref_V[i] = 4.0 * (double)lv / 15.0;
    }
    pf_design_eval eo;
    CHECK(pf_design_evaluate(p, sp, &e, &o, &eo, NULL, NULL, NULL) == 0);
    CHECK(fabs(eo.corr[4 * n + 5]) < 0.85);
    CHECK(eo.rse[4] < 0.001 && eo.rse[5] < 0.004);
    CHECK(eo.logdet > ev.logdet + 15);
  }
  free(F);
  free(S);
  pf_run_free(&e);
}

/* --robust-cov: the covariance identify stores in FITTED.ini's header is read back (to its
 * print precision), for a subset too; a file without it or a parameter not fitted there is
 * an error; robust points drawn from a tiny covariance sit on the base (the averaged
 * criterion equals the base's), from a wide one they do not; a covariance that is not
 * positive definite is refused. */
static void test_robust_cov(const pf_params *p, const pf_id_spec *sp, const pf_id_result *fit,
                            const pf_run_data *exp) {
  const int n = sp->n;
  char dir[4096], path[4200];
  if (!pf_test_scratch_dir("test_design", dir, sizeof dir)) return;
  snprintf(path, sizeof path, "%s/fitted.ini", dir);
  static char text[32768];
  pf_id_run run = {exp, *p, 1};
  pf_id_summary_text(fit, &run, 1, text, sizeof text);
  CHECK(pf_params_save(path, p, text, NULL) == 0);
  double C[PF_ID_MAXP * PF_ID_MAXP];
  pf_error err;
  CHECK(pf_id_read_covariance(path, sp, C, &err) == 0);
  for (int j = 0; j < n; j++) {
    CHECK_NEAR(sqrt(C[j * n + j]), fit->rse[j], 0.006 * fit->rse[j]); /* %.3g */
    for (int k = 0; k < n; k++)
      CHECK_NEAR(C[j * n + k] / sqrt(C[j * n + j] * C[k * n + k]), fit->corr[j * n + k], 6e-5);
  }
  pf_id_spec sub;
  CHECK(pf_id_spec_init(&sub, "b,C", p, NULL) == 0);
  double C2[4];
  CHECK(pf_id_read_covariance(path, &sub, C2, &err) == 0);
  CHECK_NEAR(C2[0], C[5 * n + 5], 1e-12 * C2[0]);
  CHECK_NEAR(C2[1], C[5 * n + 4], 1e-12 * fabs(C2[1]));
  CHECK(pf_id_spec_init(&sub, "E,K_V", p, NULL) == 0);
  CHECK(pf_id_read_covariance(path, &sub, C2, &err) == PF_ERR_INVALID);
  CHECK_STR_CONTAINS(err.msg, "valve.K_V was not fitted there");
  CHECK(pf_params_save(path, p, "no table here", NULL) == 0);
  CHECK(pf_id_read_covariance(path, sp, C2, &err) == PF_ERR_PARSE);
  CHECK_STR_CONTAINS(err.msg, "no parameter table");
  /* numbers in the table are decimal only: a hexadecimal value is not a table row */
  for (int hex = 0; hex < 2; hex++) {
    FILE *h = fopen(path, "w");
    CHECK(h != NULL);
    fprintf(h, "# parameter value std_error ci95_low ci95_high rel_se_%% se/clas. angle_%% unit\n"
               "# muscle.E %s 0.01 0.9 1.1 1 1 0 MPa\n[muscle]\n", hex ? "0x1" : "1.05");
    fclose(h);
    const pf_status want = hex ? PF_ERR_PARSE : PF_ERR_INVALID; /* decimal: read, then E alone was fitted */
    CHECK(pf_id_read_covariance(path, sp, C2, &err) == want);
    CHECK_STR_CONTAINS(err.msg, hex ? "no parameter table" : "was not fitted there");
  }
  remove(path);
  CHECK(pf_id_read_covariance(path, sp, C2, &err) == PF_ERR_IO);
  pf_test_rm_rf(dir);

  pf_design_options o;
  small_options(&o, 2, 4, 4, 4);
  o.robust = 3;
  o.robust_cov = 1;
  o.max_corr = 1;
  o.max_force_N = 150; /* the points, not the limits, are tested here */
  memset(o.robust_logcov, 0, sizeof o.robust_logcov);
  for (int j = 0; j < n; j++) o.robust_logcov[j * n + j] = 1e-14;
  pf_design_result r;
  int st = pf_design_optimize(p, sp, &o, &r, &err);
  CHECK(st == 0);
  CHECK_NEAR(r.robust_crit, r.ev.crit, 1e-5 * fabs(r.ev.crit));
  pf_design_result_free(&r);
  for (int j = 0; j < n; j++) o.robust_logcov[j * n + j] = 0.05 * 0.05;
  st = pf_design_optimize(p, sp, &o, &r, &err);
  if (st) fprintf(stderr, "robust-cov design: %s\n", err.msg);
  CHECK(st == 0);
  CHECK(fabs(r.robust_crit - r.ev.crit) > 1e-3);
  pf_design_result_free(&r);
  o.robust_logcov[1] = o.robust_logcov[n] = 0.005; /* corr 2 */
  CHECK(pf_design_optimize(p, sp, &o, &r, &err) == PF_ERR_INVALID);
  CHECK_STR_CONTAINS(err.msg, "not positive definite");
}

static void test_options(const pf_params *p) {
  pf_design_options o;
  pf_design_default_options(&o);
  pf_error err;
  CHECK(pf_design_check_options(&o, p, &err) == 0);
  o.levels = 100;
  CHECK(pf_design_check_options(&o, p, &err) == PF_ERR_INVALID);
  CHECK_STR_CONTAINS(err.msg, "levels");
  pf_design_default_options(&o);
  o.levels = 64, o.min_hold_s = 0.2;
  CHECK(pf_design_check_options(&o, p, &err) == PF_ERR_INVALID);
  CHECK_STR_CONTAINS(err.msg, "do not fit");
  pf_design_default_options(&o);
  o.alpha1_lo_rad = o.alpha1_hi_rad = 60 * PF_PI / 180;
  CHECK(pf_design_check_options(&o, p, &err) == PF_ERR_INVALID);
  CHECK_STR_CONTAINS(err.msg, "working range");
}

/* Cancels the design at its third criterion evaluation. */
static int cancel_at_3(int evals, int budget, double best, void *user) {
  (void)budget, (void)best;
  ++*(int *)user;
  return evals >= 3;
}

/* A cancel stops the running optimiser at once, in either phase (it ran the whole budget
 * when the stop was not sent to the optimiser's own handle). */
static void test_design_cancel(const pf_params *p, const pf_id_spec *sp) {
  for (int phase = 0; phase < 2; phase++) {
    pf_design_options o;
    small_options(&o, 4, 8, phase == 0 ? 40 : 0, 40);
    int calls = 0;
    o.progress = cancel_at_3;
    o.progress_user = &calls;
    pf_design_result r;
    pf_error err;
    CHECK(pf_design_optimize(p, sp, &o, &r, &err) == PF_ERR_CANCELLED);
    CHECK_STR_CONTAINS(err.msg, "cancelled");
    if (!(r.evals <= 4)) fprintf(stderr, "phase %d: %d evaluations after the cancel at 3\n", phase, r.evals);
    CHECK(r.evals <= 4 && calls <= 4);
    pf_design_result_free(&r);
  }
}

int main(void) {
  gsl_set_error_handler_off();
  pf_params p;
  pf_default_params(&p);
  pf_id_spec sp;
  CHECK(pf_id_spec_init(&sp, NULL, &p, NULL) == 0);
  test_options(&p);
  test_fim_vs_fd(&p, &sp);
  test_staircase(&p, &sp);
  test_design_cancel(&p, &sp);
  test_design_small(&p, &sp);
  PF_TEST_END();
}
