/*
 * id_stats.c: the statistics of an identification: the angle-error model of each run
 * (options, else the run's '# alpha1_step = ...' / '# alpha1_sigma = ...' header, else
 * unknown), the effective-variance weights it implies, the covariance at the estimate
 * (classic s^2 (J^T J)^-1 and the robust sandwich: the long-run variance of the scores
 * for stationary residuals plus the angle error propagated through the model by
 * simulated encoder-error realisations, which also say what a right model's residuals
 * look like for the misfit tests), and pf_id_fisher (weighted Jacobian / Fisher information at given
 * values, shared with experiment design).
 *
 * Assumptions: J and r are the weighted Jacobian (d r / d x, scaled variables) and
 * residuals at the estimate; the angle-error draws use their own pf_sim per worker and
 * per-draw GSL seeds, so the result does not depend on the thread count. Nothing prints.
 */
#include "id_internal.h"
#include "pf_math.h"

#include <gsl/gsl_cdf.h>
#include <gsl/gsl_eigen.h>
#include <gsl/gsl_randist.h>
#include <gsl/gsl_rng.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>


/* ---------------------------------------------------------------- angle error */

/* The angle >= 0 of the run's header comment `key` ("0.09 deg", "0.0016 rad", a bare
 * number = rad) into *v, through the model's one unit parser (the units and messages of
 * every angle parameter); PF_ERR_PARSE naming the file, the comment and an example. */
static pf_status parse_angle(const pf_run_data *d, const char *key, const char *text,
                             const char *example, double *v, pf_error *err) {
  pf_error e;
  pf_clearerr(&e);
  pf_status st = pf_param_parse_quantity(pf_param_index("linkage.alpha_min"), key, text, v,
                                         NULL, &e);
  if (st == PF_OK && *v < 0) st = pf_seterr(&e, PF_ERR_PARSE, "%s is negative", key);
  if (st == PF_OK) return PF_OK;
  return pf_seterr(err, st == PF_ERR_NOMEM ? st : PF_ERR_PARSE,
                   "%s: header comment '%s = %s': %s; expected an angle >= 0 such as '%s'",
                   d->path, key, text, e.msg, example);
}

pf_status id_angle_errors(const pf_id_run *runs, int nruns, const pf_id_options *o,
                    pf_id_result *res, pf_error *err) {
  res->angle_unknown = 0;
  for (int k = 0; k < nruns; k++) {
    pf_id_angle_error *a = &res->angle[k];
    const pf_run_data *d = runs[k].data;
    const char *hs = pf_run_meta(d, "alpha1_step"), *hn = pf_run_meta(d, "alpha1_sigma");
    double step = o->alpha1_step_rad, noise = o->sigma_alpha1_rad;
    const char *src = "options";
    if (isnan(step) && hs) {
      const pf_status st = parse_angle(d, "alpha1_step", hs, "0.09 deg", &step, err);
      if (st) return st;
      src = "header";
    }
    if (isnan(noise) && hn) {
      const pf_status st = parse_angle(d, "alpha1_sigma", hn, "0.02 deg", &noise, err);
      if (st) return st;
      if (isnan(step)) src = "header";
    }
    const int known = !isnan(step) || !isnan(noise);
    a->step_rad = isnan(step) ? (known ? 0 : NAN) : step;
    a->noise_rad = isnan(noise) ? 0 : noise;
    a->sigma_rad = known ? sqrt(a->step_rad * a->step_rad / 12 + a->noise_rad * a->noise_rad) : 0;
    snprintf(a->source, sizeof a->source, "%s", known ? src : "unknown");
    if (!known) res->angle_unknown = 1;
  }
  return PF_OK;
}

/* dF/dalpha1 at fixed muscle pressure pg (gauge) and angle a: the instantaneous
 * sensitivity of the measured force to the measured angle (pf_static_force's analytic
 * derivative of the static chain, docs/model.md sections 1-4; 0 where the pose or the
 * muscle length is invalid). */
static double dF_da(const pf_model *m, double a, double pg) {
  pf_static_out so;
  return pf_static_force(pf_model_params(m), a, pg, &so, NULL, NULL) == PF_OK ? so.dF_da : 0.0;
}

pf_status id_weights(id_prob *P, const id_lane *L, const pf_id_result *res, pf_error *err) {
  for (int k = 0; k < P->nruns; k++) {
    const double sa = res->angle[k].sigma_rad;
    if (!(sa > 0)) continue;
    pf_params p = P->base[k];
    for (int j = 0; j < P->n; j++) {
      int st = pf_param_set(&p, P->idx[j], res->start[j], err);
      if (st) return st;
    }
    pf_model *m = pf_model_create(&p, err);
    if (!m) return err ? err->status : PF_ERR_INVALID;
    const pf_trace *tr = id_lane_trace(L, 0, k);
    const double sF = P->o->sigma_force_N;
    double *w = P->w + P->off[k];
    for (size_t i = 0; i < tr->n; i++) {
      const double g = dF_da(m, tr->alpha1_rad[i], tr->pmu_Pa[i]) * sa;
      w[i] = 1.0 / sqrt(sF * sF + g * g);
    }
    pf_model_destroy(m);
  }
  return PF_OK;
}

/* ---------------------------------------------------------------- linear algebra */

/* Inverse of the symmetric positive semi-definite n x n matrix A by eigen-decomposition;
 * returns its reciprocal condition number (lambda_min / lambda_max), -1 on failure. */
static double sym_inverse(const double *A, int n, double *Ainv) {
  for (int i = 0; i < n * n; i++) /* GSL's eigensolver returns garbage for NaN, no error */
    if (!isfinite(A[i])) return -1;
  gsl_matrix *M = gsl_matrix_alloc((size_t)n, (size_t)n), *V = gsl_matrix_alloc((size_t)n, (size_t)n);
  gsl_vector *e = gsl_vector_alloc((size_t)n);
  gsl_eigen_symmv_workspace *ws = gsl_eigen_symmv_alloc((size_t)n);
  double rc = -1;
  if (M && V && e && ws) {
    for (int i = 0; i < n; i++)
      for (int j = 0; j < n; j++) gsl_matrix_set(M, (size_t)i, (size_t)j, A[i * n + j]);
    if (gsl_eigen_symmv(M, e, V, ws) == 0) {
      double lmin = INFINITY, lmax = 0;
      for (int i = 0; i < n; i++) {
        lmin = fmin(lmin, gsl_vector_get(e, (size_t)i));
        lmax = fmax(lmax, gsl_vector_get(e, (size_t)i));
      }
      rc = lmax > 0 ? lmin / lmax : 0;
      if (rc > 0)
        for (int i = 0; i < n; i++)
          for (int j = 0; j < n; j++) {
            double s = 0;
            for (int k = 0; k < n; k++)
              s += gsl_matrix_get(V, (size_t)i, (size_t)k) * gsl_matrix_get(V, (size_t)j, (size_t)k) /
                   gsl_vector_get(e, (size_t)k);
            Ainv[i * n + j] = s;
          }
    }
  }
  gsl_eigen_symmv_free(ws);
  gsl_vector_free(e);
  gsl_matrix_free(V);
  gsl_matrix_free(M);
  return rc;
}

/* C = A B A (all n x n). */
static void sandwich(const double *A, const double *B, int n, double *C) {
  double T[PF_ID_MAXP * PF_ID_MAXP];
  id_matmul(A, B, n, T);
  id_matmul(T, A, n, C);
}

static void gram(const double *J, long m, int n, double *A) {
  memset(A, 0, (size_t)n * (size_t)n * sizeof *A);
  for (long i = 0; i < m; i++) {
    const double *row = J + i * n;
    for (int a = 0; a < n; a++)
      for (int b = a; b < n; b++) A[a * n + b] += row[a] * row[b];
  }
  for (int a = 0; a < n; a++)
    for (int b = 0; b < a; b++) A[a * n + b] = A[b * n + a];
}

/* ---------------------------------------------------------------- long-run variance (HAC) */

double id_lag1(const double *x, long T) {
  double mean = 0, c0 = 0, c1 = 0;
  for (long i = 0; i < T; i++) mean += x[i];
  mean /= (double)T;
  for (long i = 0; i < T; i++) {
    c0 += (x[i] - mean) * (x[i] - mean);
    if (i > 0) c1 += (x[i] - mean) * (x[i - 1] - mean);
  }
  return c0 > 0 ? c1 / c0 : 0;
}

int id_lag1_fires(double lag1, double expected, double limit) {
  return fabs(lag1 - expected) > limit;
}

double id_lag1_limit(const pf_id_options *o, double sd, long T) {
  const double z = gsl_cdf_ugaussian_Qinv(o->misfit_alpha / 2);
  return fmax(o->autocorr_limit, z * sqrt(sd * sd + 1.0 / (double)T));
}

/* Channels per run the draws' autocovariances are kept for (force, pmu, p1). */
#define ID_NCH 3

/* What the angle-error draws say about the residuals of a right model (docs/identify.md,
 * misfit tests): the mean and the variance over the draws of the part of the cost they
 * leave, and per run and channel the lagged products sum_i u_i u_{i+l}, l = 0..lmax, of
 * that part of each draw. */
typedef struct angle_stats {
  double usq_mean, usq_var;
  double *acov; /* ndraws * nruns * ID_NCH * (lmax + 1), owned by the caller (free) */
  int lmax, ndraws;
} angle_stats;

static double *acov_slot(double *acov, int lmax, int nruns, int d, int k, int c) {
  return acov + (((size_t)d * (size_t)nruns + (size_t)k) * ID_NCH + (size_t)c) * (size_t)(lmax + 1);
}

/* The draws' mean of sum_i u_i u_{i+l} / T over channel c of run k (0 beyond lmax). */
static double angle_acov(const angle_stats *as, int nruns, int k, int c, long l) {
  if (l > as->lmax || as->ndraws < 1) return 0;
  double s = 0;
  for (int d = 0; d < as->ndraws; d++) s += acov_slot(as->acov, as->lmax, nruns, d, k, c)[l];
  return s / as->ndraws;
}

/* Newey-West's lag rule 4 (T/100)^(2/9) (options.hac_lag if set), below T. */
static long nw_lag(const pf_id_options *o, long T) {
  const long nw = o->hac_lag > 0 ? o->hac_lag : (long)floor(4.0 * pow((double)T / 100.0, 2.0 / 9.0));
  return nw < T ? nw : T - 1;
}

/* The Bartlett lag of one channel's residuals rc[0..T-1]: options.hac_lag if set, else
 * 4 (T/100)^(2/9) (Newey-West's rule); if `lengthen` (the run's force residuals are
 * serially correlated beyond what the angle error explains: the serial-correlation
 * misfit test fires) lengthened to 3 x the first lag at which the residuals'
 * autocorrelation falls inside its white-noise band 2/sqrt(T) when that is longer
 * (coloured noise: AR(1) force noise of correlation time tau crosses the band near 2-3
 * tau, and the Bartlett weights need a lag several times the correlation time to keep
 * most of it), at most hac_lag_max_frac x T (*capped = 1 where the residuals are still
 * correlated at a third of that: the lag cannot cover their correlation). Not without
 * the test: the encoder's held offsets correlate the residuals of a right model too, and
 * B_angle already counts them. */
static long hac_lag_of(const pf_id_options *o, const double *rc, long T, int lengthen, int *capped) {
  const long nw = nw_lag(o, T), cap = (long)floor(o->hac_lag_max_frac * (double)T);
  if (capped) *capped = 0;
  if (o->hac_lag > 0 || !lengthen) return nw;
  double g0 = 0;
  for (long i = 0; i < T; i++) g0 += rc[i] * rc[i];
  const double band = 2.0 / sqrt((double)T);
  long l0 = 1;
  int crossed = !(g0 > 0);
  for (; !crossed && l0 <= cap / 3; l0++) {
    double g = 0;
    for (long i = 0; i + l0 < T; i++) g += rc[i] * rc[i + l0];
    if (fabs(g / g0) < band) crossed = 1;
    if (crossed) break;
  }
  if (!crossed && capped) *capped = 1;
  const long L = 3 * l0 > nw ? 3 * l0 : nw;
  return L < cap ? L : (cap > nw ? cap : nw);
}

/* The longest lag hac_lag_of can give any channel of any run of r (whether or not the
 * run's misfit test fires): the lags the angle-error draws keep, so that their
 * autocovariances come off the residuals' at every lag the HAC uses. */
static int hac_lag_bound(const id_prob *P, const double *r) {
  long lmax = 1;
  for (int k = 0; k < P->nruns; k++) {
    const long T = (long)P->runs[k].data->n;
    for (int c = 0; c < 1 + P->use_pmu[k] + P->use_p1[k]; c++) {
      const long L = hac_lag_of(P->o, r + P->off[k] + c * T, T, 1, NULL);
      if (L > lmax) lmax = L;
    }
  }
  return (int)lmax;
}

/* B += the long-run covariance of the scores J^T r for residuals that are a stationary
 * process in each channel of each run (Bartlett kernel, lag hac_lag_of): the channel's
 * residual autocovariances gamma(l) = (1/T) sum_i r_i r_{i+l}, estimated from all its
 * samples, times the lagged products of its Jacobian rows, sum_i J_i J_{i+l}^T
 * (+ transpose). With white residuals this is s^2 J^T J up to the noise of the gamma's.
 * Why not the Newey-West form sum_i g_i g_{i+l}^T of the per-sample scores g_i = J_i r_i:
 * that weights each squared residual by J_i^2, so where the information on a parameter
 * comes from a few samples (a fast valve's transients after each step) it averages only
 * those few residuals, and the variance it gives scatters by +-30-40 % from one recording
 * to the next and is 10 % low on average (omega_n = 250 rad/s, docs/identify.md); gamma
 * averages all T. Channels are independent sensors: no cross-channel terms. *lag_out:
 * the longest lag used; res->mf: the lag-1 test's expectation and limit per run. as (may
 * be NULL): the angle-error draws, whose mean autocovariances (up to as->lmax) are taken
 * off the residuals' since B_angle counts the angle error (the encoder's offset held over
 * a stretch of constant angle correlates the residuals of a right model, most in open
 * loop: counted twice, the replayed designs' zeta and omega_n s.e. came out 10-17 %
 * larger). */
static void stationary_hac(const id_prob *P, const double *J, const double *r, pf_id_result *res,
                           const angle_stats *as, double *B) {
  const int n = P->n;
  res->hac_lag = 0;
  res->hac_capped = 0;
  res->hac_edf = INFINITY;
  for (int k = 0; k < P->nruns; k++) {
    const long T = (long)P->runs[k].data->n;
    const int nch = 1 + P->use_pmu[k] + P->use_p1[k];
    const pf_id_misfit *mf = &res->mf[k];
    const int coloured = id_lag1_fires(id_lag1(r + P->off[k], T), mf->lag1_expected,
                                       id_lag1_limit(P->o, mf->lag1_sd, T));
    for (int c = 0; c < nch; c++) {
      const double *rc = r + P->off[k] + c * T, *Jc = J + (P->off[k] + c * T) * n;
      int capped = 0;
      const long L = hac_lag_of(P->o, rc, T, coloured, &capped);
      if (L > res->hac_lag) res->hac_lag = (int)L;
      if (capped && !res->hac_capped) res->hac_capped = k + 1;
      /* equivalent degrees of freedom of a Bartlett lag-window estimate at frequency 0 */
      if (L > 0) res->hac_edf = fmin(res->hac_edf, 1.5 * (double)T / (double)L);
      for (long l = 0; l <= L && l < T; l++) {
        double g = 0, S[PF_ID_MAXP * PF_ID_MAXP] = {0};
        for (long i = 0; i + l < T; i++) g += rc[i] * rc[i + l];
        g -= as ? angle_acov(as, P->nruns, k, c, l) : 0; /* B_angle counts that part */
        /* Bartlett weight, 1/2 at lag 0 (which appears once: S + S^T below) */
        const double wl = (l == 0 ? 0.5 : 1.0 - (double)l / (double)(L + 1)) * g / (double)T;
        for (long i = 0; i + l < T; i++) {
          const double *ji = Jc + i * n, *jl = Jc + (i + l) * n;
          for (int a = 0; a < n; a++)
            for (int b = 0; b < n; b++) S[a * n + b] += ji[a] * jl[b];
        }
        for (int a = 0; a < n; a++)
          for (int b = 0; b < n; b++) B[a * n + b] += wl * (S[a * n + b] + S[b * n + a]);
      }
    }
  }
}

/* ---------------------------------------------------------------- angle-error draws */

typedef struct draw_ctx {
  const id_prob *P;
  const double *x;    /* estimate */
  const double *J;    /* m x n */
  const double *r0;   /* residuals at the estimate */
  const pf_id_result *res;
  pf_sim **sims;      /* nthreads * nruns */
  double **abuf;      /* nthreads: perturbed angles (longest run) */
  double **rbuf;      /* nthreads: m residuals */
  const double *Ai;   /* (J^T J)^-1 */
  double *g;          /* ndraws * n: J^T u per draw */
  double *usq;        /* ndraws: |(I - H) u|^2, the part of the cost the fit leaves */
  double *acov;       /* ndraws * nruns * ID_NCH * (lmax + 1): that part's lagged products
                         per run and channel (angle_stats) */
  int lmax;
  int *st;            /* ndraws */
  pf_sim *const *ref; /* nruns: simulated with the recorded angles (their geometry cache) */
  const pf_guard_pin *pin; /* nruns: the accuracy guard's decision of the run behind r0,
                              which every draw of that run repeats (pf_sim_pin_guard): u is
                              a difference, and a draw refined where r0 was not (or the
                              reverse) would carry the refinement's change of F, not the
                              angle error's */
  pf_model *const *model;  /* nruns: the model at the estimate, shared by the draws
                              (read-only); NULL where it cannot be made, with mst[k] why */
  const int *mst;
} draw_ctx;

/* One realisation of the angle error of run k: one uniform error per stretch of constant
 * recorded angle (the encoder's cell is unknown inside the stretch) plus white noise. */
static void angle_draw_rng(const pf_run_data *d, const pf_id_angle_error *ae, gsl_rng *rng,
                           double *a) {
  double u = 0;
  for (size_t i = 0; i < d->n; i++) {
    if (i == 0 || d->alpha1_rad[i] != d->alpha1_rad[i - 1])
      u = ae->step_rad > 0 ? ae->step_rad * (gsl_rng_uniform(rng) - 0.5) : 0;
    a[i] = d->alpha1_rad[i] - u - (ae->noise_rad > 0 ? gsl_ran_gaussian(rng, ae->noise_rad) : 0);
  }
}

/* Draw dr's generator: its own GSL stream of options.seed, so that a draw is the same for
 * any thread count. NULL when out of memory. */
static gsl_rng *draw_rng(const id_prob *P, size_t dr) {
  gsl_rng *rng = gsl_rng_alloc(gsl_rng_mt19937);
  if (rng) gsl_rng_set(rng, P->o->seed + 7919UL * (dr + 1));
  return rng;
}

pf_status id_angle_draw(const id_prob *P, const pf_id_result *res, size_t dr, int k, double *a) {
  gsl_rng *rng = draw_rng(P, dr);
  if (!rng) return PF_ERR_NOMEM;
  for (int q = 0; q <= k; q++) /* the runs before k take their part of the stream first */
    if (res->angle[q].sigma_rad > 0) angle_draw_rng(P->runs[q].data, &res->angle[q], rng, a);
  gsl_rng_free(rng);
  return PF_OK;
}

static int draw_task(size_t dr, int thread, void *user) {
  draw_ctx *c = user;
  const id_prob *P = c->P;
  const int n = P->n;
  gsl_rng *rng = draw_rng(P, dr);
  if (!rng) return c->st[dr] = PF_ERR_NOMEM, 0;
  double *r = c->rbuf[thread];
  memcpy(r, c->r0, (size_t)P->m * sizeof *r);
  int st = PF_OK;
  for (int k = 0; k < P->nruns && !st; k++) {
    const pf_run_data *d = P->runs[k].data;
    if (!(c->res->angle[k].sigma_rad > 0)) continue;
    angle_draw_rng(d, &c->res->angle[k], rng, c->abuf[thread]);
    pf_sim *s = c->sims[thread * P->nruns + k];
    pf_sim_pin_guard(s, c->pin[k], NULL);
    const pf_model *m = c->model[k];
    st = m ? (int)pf_sim_set_input_near(s, c->ref[k], c->abuf[thread], PF_NEAR_MAX_DA, NULL) : c->mst[k];
    if (!st) st = pf_simulate(m, s, NULL);
    /* residuals with the perturbed input, then u = r_pert - r0 over this run's rows */
    if (!st) id_residuals_of(P, k, pf_sim_trace(s), r);
  }
  gsl_rng_free(rng);
  c->st[dr] = st;
  if (st) return 0;
  /* u = r_pert - r0; the fit absorbs its part in the span of J (a smooth error moves the
   * estimate), so what stays in the residuals is (I - H) u = u - J A^-1 J^T u */
  double *g = c->g + dr * (size_t)n, s2 = 0, d[PF_ID_MAXP];
  for (int a = 0; a < n; a++) g[a] = 0;
  for (long i = 0; i < P->m; i++) {
    r[i] -= c->r0[i];
    for (int a = 0; a < n; a++) g[a] += P->w[i] > 0 ? c->J[i * n + a] * r[i] : 0;
  }
  for (int a = 0; a < n; a++) {
    d[a] = 0;
    for (int b = 0; b < n; b++) d[a] += c->Ai[a * n + b] * g[b];
  }
  for (long i = 0; i < P->m; i++) {
    for (int a = 0; a < n; a++) r[i] -= c->J[i * n + a] * d[a];
    s2 += r[i] * r[i];
  }
  c->usq[dr] = s2;
  for (int k = 0; k < P->nruns; k++) {
    const long T = (long)P->runs[k].data->n;
    for (int ch = 0; ch < 1 + P->use_pmu[k] + P->use_p1[k]; ch++) {
      const double *u = r + P->off[k] + ch * T;
      double *a = acov_slot(c->acov, c->lmax, P->nruns, (int)dr, k, ch);
      for (long l = 0; l <= c->lmax && l < T; l++) {
        double v = 0;
        for (long i = 0; i + l < T; i++) v += u[i] * u[i + l];
        a[l] = v / (double)T;
      }
    }
  }
  return 0;
}

/* The draws' model of each run with an angle error (the estimate x, at coarse_rtol when
 * set) into model[k], or NULL and the status into mst[k] (out of memory is not "a draw
 * the model cannot simulate"). */
static void draw_models(const id_prob *P, const double *x, const pf_id_result *res, pf_model **model, int *mst) {
  for (int k = 0; k < P->nruns; k++) {
    model[k] = NULL;
    mst[k] = PF_OK;
    if (!(res->angle[k].sigma_rad > 0)) continue;
    pf_params p = P->base[k];
    if (P->coarse_rtol > 0) p.solver.rtol = p.solver.atol = P->coarse_rtol;
    for (int j = 0; j < P->n && !mst[k]; j++) mst[k] = pf_param_set(&p, P->idx[j], id_to_phys(P, j, x[j]), NULL);
    pf_error e2;
    if (!mst[k] && !(model[k] = pf_model_create(&p, &e2))) mst[k] = e2.status;
  }
}

/* *out (allocated, m): the residuals at x with the simulations at coarse_rtol in the rows
 * of the runs with an angle error, r elsewhere, simulated on sims (nruns: the lane's
 * worker 0, which holds the recorded inputs and their geometry), and each run's guard
 * decision there into pin. A run that fails there keeps its rows of r (its draws fail
 * alike and are left out; its pin is PF_GUARD_PIN_NONE). PF_OK or PF_ERR_NOMEM. */
static int coarse_residuals(const id_prob *P, const double *x, const double *r, pf_sim *const *sims,
                            pf_guard_pin *pin, double **out) {
  double *rc = malloc((size_t)P->m * sizeof *rc);
  if (!rc) return PF_ERR_NOMEM;
  memcpy(rc, r, (size_t)P->m * sizeof *rc);
  for (int k = 0; k < P->nruns; k++) {
    double t = 0;
    int ns = 0;
    pf_error e2;
    const int st = id_sim_run(P, sims[k], k, x, P->coarse_rtol, &t, &ns, &e2);
    if (st == PF_ERR_NOMEM) {
      free(rc);
      return st;
    }
    pin[k] = st ? PF_GUARD_PIN_NONE : pf_guard_decision(pf_sim_get_stats(sims[k]));
    if (!st) id_residuals_of(P, k, pf_sim_trace(sims[k]), rc);
  }
  *out = rc;
  return PF_OK;
}

/* B_in = mean over draws of g g^T; *usq_mean = mean sum u^2. Returns PF_OK or NOMEM. */
static int angle_meat(const id_prob *P, const id_lane *L, const double *x, const double *J,
                      const double *r, const double *Ai, const pf_id_result *res, double *B,
                      angle_stats *as, double *g_out) {
  const int K = P->o->input_draws, n = P->n;
  int nthr = P->o->nthreads <= 0 ? pf_ncores() : P->o->nthreads;
  if (nthr > K) nthr = K;
  size_t nmax = 0;
  for (int k = 0; k < P->nruns; k++)
    if (P->runs[k].data->n > nmax) nmax = P->runs[k].data->n;
  draw_ctx c = {P, x, J, r, res, calloc((size_t)(nthr * P->nruns), sizeof(pf_sim *)),
                calloc((size_t)nthr, sizeof(double *)), calloc((size_t)nthr, sizeof(double *)), Ai,
                malloc((size_t)K * (size_t)n * sizeof(double)), malloc((size_t)K * sizeof(double)),
                NULL, as->lmax, calloc((size_t)K, sizeof(int)), L->sims, NULL, NULL, NULL};
  pf_guard_pin pin[PF_ID_MAXRUNS]; /* without a coarse tolerance r0 = r, from the Jacobian's runs */
  for (int k = 0; k < P->nruns; k++) pin[k] = L->jac_pin[k];
  c.pin = pin;
  pf_model *model[PF_ID_MAXRUNS];
  int mst[PF_ID_MAXRUNS];
  draw_models(P, x, res, model, mst);
  c.model = model;
  c.mst = mst;
  c.acov = calloc((size_t)K * (size_t)P->nruns * ID_NCH * (size_t)(as->lmax + 1), sizeof(double));
  int st = (c.sims && c.abuf && c.rbuf && c.g && c.usq && c.acov && c.st) ? PF_OK : PF_ERR_NOMEM;
  for (int t = 0; !st && t < nthr; t++) {
    c.abuf[t] = malloc(nmax * sizeof(double));
    c.rbuf[t] = malloc((size_t)P->m * sizeof(double));
    if (!c.abuf[t] || !c.rbuf[t]) st = PF_ERR_NOMEM;
    for (int k = 0; !st && k < P->nruns; k++)
      if (!(c.sims[t * P->nruns + k] = pf_sim_create(P->runs[k].data->n, NULL))) st = PF_ERR_NOMEM;
  }
  /* Draws at the coarse tolerance: u must compare like with like, so r0 is simulated at
   * that tolerance too (else the integration difference would enter every draw). */
  double *r0c = NULL;
  if (!st && P->coarse_rtol > 0) st = coarse_residuals(P, x, r, L->sims, pin, &r0c);
  if (r0c) c.r0 = r0c;
  if (!st) st = pf_parallel_for((size_t)K, nthr, draw_task, &c, NULL, NULL);
  if (!st && g_out) memcpy(g_out, c.g, (size_t)K * (size_t)n * sizeof *g_out);
  for (int k = 0; k < P->nruns; k++) pf_model_destroy(model[k]);
  free(r0c);
  int used = 0;
  double us = 0, us2 = 0;
  memset(B, 0, (size_t)n * (size_t)n * sizeof *B);
  for (int d = 0; !st && d < K; d++) {
    if (c.st[d] == PF_ERR_NOMEM) st = PF_ERR_NOMEM;
    if (c.st[d]) continue; /* a draw the model cannot simulate is left out */
    if (used != d) /* compact the used draws' lagged products to the front */
      memmove(acov_slot(c.acov, c.lmax, P->nruns, used, 0, 0), acov_slot(c.acov, c.lmax, P->nruns, d, 0, 0),
              (size_t)P->nruns * ID_NCH * (size_t)(c.lmax + 1) * sizeof(double));
    used++;
    us += c.usq[d], us2 += c.usq[d] * c.usq[d];
    for (int a = 0; a < n; a++)
      for (int b = 0; b < n; b++) B[a * n + b] += c.g[d * n + a] * c.g[d * n + b];
  }
  if (used > 0)
    for (int i = 0; i < n * n; i++) B[i] /= used;
  as->usq_mean = used > 0 ? us / used : 0;
  as->usq_var = used > 1 ? fmax(us2 - us * us / used, 0) / (used - 1) : 0;
  as->ndraws = used;
  as->acov = c.acov;
  for (int t = 0; c.sims && t < nthr * P->nruns; t++) pf_sim_destroy(c.sims[t]);
  for (int t = 0; t < nthr; t++) {
    if (c.abuf) free(c.abuf[t]);
    if (c.rbuf) free(c.rbuf[t]);
  }
  free(c.sims), free(c.abuf), free(c.rbuf), free(c.g), free(c.usq), free(c.st);
  return st;
}

pf_status id_angle_draws(const id_prob *P, const id_lane *L, const double *x, const double *J,
                         const double *r, const pf_id_result *res, double *g) {
  const int n = P->n;
  double A[PF_ID_MAXP * PF_ID_MAXP], Ai[PF_ID_MAXP * PF_ID_MAXP], B[PF_ID_MAXP * PF_ID_MAXP];
  gram(J, P->m, n, A);
  if (!(sym_inverse(A, n, Ai) >= 1e-14)) return PF_ERR_INVALID;
  angle_stats as = {0};
  as.lmax = hac_lag_bound(P, r);
  const int st = angle_meat(P, L, x, J, r, Ai, res, B, &as, g);
  free(as.acov);
  return st;
}

/* The lag-1 autocorrelation of run k's force residuals that the angle error explains (the
 * draws' mean lag-1 products over the sensor noise plus their mean sum of squares), and
 * the spread of that correlation over the draws (sd), into res->mf[k]. sensor: the
 * expected sum of squares of the weighted sensor noise over those rows. */
static void angle_lag1(const angle_stats *as, int nruns, int k, long T, double sensor, pf_id_misfit *mf) {
  double l0 = 0, l1 = 0, rho = 0, rho2 = 0;
  for (int d = 0; d < as->ndraws; d++) {
    const double *a = acov_slot(as->acov, as->lmax, nruns, d, k, 0);
    const double a0 = a[0] * (double)T, a1 = a[1] * (double)T;
    l0 += a0, l1 += a1;
    const double rd = a1 / (sensor + a0);
    rho += rd, rho2 += rd * rd;
  }
  const int K = as->ndraws;
  mf->lag1_expected = K > 0 ? (l1 / K) / (sensor + l0 / K) : 0;
  mf->lag1_sd = K > 1 ? sqrt(fmax(rho2 - rho * rho / K, 0) / (K - 1)) : 0;
}

/* ---------------------------------------------------------------- covariance */

/* SI covariance, se, intervals and correlations from the scaled-variable covariance. */
static void to_si(const id_prob *P, const double *x, const double *covx, pf_id_result *res) {
  const int n = P->n;
  for (int i = 0; i < n; i++)
    for (int j = 0; j < n; j++)
      res->cov[i * n + j] = covx[i * n + j] * id_dpdx(P, i, x[i]) * id_dpdx(P, j, x[j]);
  for (int j = 0; j < n; j++) {
    res->se[j] = sqrt(fmax(res->cov[j * n + j], 0));
    res->ci_lo[j] = res->value[j] - res->tcrit * res->se[j];
    res->ci_hi[j] = res->value[j] + res->tcrit * res->se[j];
    res->rse[j] = res->value[j] != 0 ? res->se[j] / fabs(res->value[j]) : INFINITY;
  }
  for (int i = 0; i < n; i++)
    for (int j = 0; j < n; j++) {
      const double d = res->se[i] * res->se[j];
      res->corr[i * n + j] = i == j ? 1.0 : (d > 0 ? res->cov[i * n + j] / d : NAN);
    }
  res->cov_ok = 1;
}

pf_status id_covariance(const id_prob *P, id_lane *L, const double *x, const double *J,
                  const double *r, pf_id_result *res, double *Ai_out, pf_error *err) {
  const int n = P->n;
  const long m = P->m;
  double A[PF_ID_MAXP * PF_ID_MAXP], Ai[PF_ID_MAXP * PF_ID_MAXP], C[PF_ID_MAXP * PF_ID_MAXP];
  double B[PF_ID_MAXP * PF_ID_MAXP] = {0}, Cin[PF_ID_MAXP * PF_ID_MAXP] = {0};
  gram(J, m, n, A);
  const double rc = sym_inverse(A, n, Ai);
  res->cov_method = P->o->cov_method;
  /* expected s^2 of a right model: sensor noise (reduced by the effective-variance
   * weights) plus, below, the propagated angle error */
  double sn = 0, snF[PF_ID_MAXRUNS];
  for (int k = 0; k < P->nruns; k++) {
    const long T = (long)P->runs[k].data->n;
    snF[k] = 0;
    for (long i = 0; i < T; i++) {
      const double w = P->w[P->off[k] + i] * P->o->sigma_force_N;
      snF[k] += w * w;
    }
    sn += snF[k] + (double)T * (P->use_pmu[k] + P->use_p1[k]);
    res->mf[k].lag1_expected = res->mf[k].lag1_sd = 0;
  }
  res->s2_expected = sn / (double)m;
  res->s2_angle_var = 0;
  if (!(rc >= 1e-14)) {
    int len = snprintf(res->cov_msg, sizeof res->cov_msg,
                       "the Jacobian is rank deficient (reciprocal condition number of J^T J "
                       "%.3g < 1e-14)", rc);
    for (int j = 0; j < n && len > 0 && (size_t)len < sizeof res->cov_msg; j++)
      if (A[j * n + j] == 0) /* name who has no effect at all: the usual cause */
        len += snprintf(res->cov_msg + len, sizeof res->cov_msg - (size_t)len,
                        "; %s has no effect on any residual of these runs (its Jacobian column "
                        "is zero): leave it out of --fit", pf_param_info(P->idx[j])->name);
    return PF_OK;
  }
  if (Ai_out) memcpy(Ai_out, Ai, (size_t)n * (size_t)n * sizeof *Ai_out);
  for (int i = 0; i < n * n; i++) C[i] = res->s2 * Ai[i];
  for (int j = 0; j < n; j++)
    res->se_classic[j] = sqrt(C[j * n + j]) * fabs(id_dpdx(P, j, x[j]));
  if (P->o->cov_method == PF_ID_COV_ROBUST) {
    /* the angle error first: its draws say how serially correlated a right model's
     * residuals are, which decides the HAC lag */
    int any = 0;
    for (int k = 0; k < P->nruns; k++) any |= res->angle[k].sigma_rad > 0;
    angle_stats as = {0};
    int have_as = 0;
    as.lmax = hac_lag_bound(P, r);
    if (any && P->o->input_draws > 0) {
      double Bin[PF_ID_MAXP * PF_ID_MAXP];
      const int sa = angle_meat(P, L, x, J, r, Ai, res, Bin, &as, NULL);
      res->input_draws = as.ndraws;
      if (sa == PF_OK) {
        have_as = as.ndraws > 0;
        sandwich(Ai, Bin, n, Cin);
        /* the cost's angle part: its mean, and its spread over realisations plus the cross
         * term with the sensor noise (variance 4 x its mean in weighted units) and the
         * uncertainty of the mean from the draws, which widen the s^2 band */
        const double nu = (double)(m - n), K = as.ndraws > 0 ? as.ndraws : 1;
        res->s2_expected += as.usq_mean / nu;
        res->s2_angle_var = (as.usq_var * (1 + 1 / K) + 4 * as.usq_mean * sn / (double)m) / (nu * nu);
        for (int k = 0; k < P->nruns; k++)
          angle_lag1(&as, P->nruns, k, (long)P->runs[k].data->n, snF[k], &res->mf[k]);
      } else {
        free(as.acov);
        return pf_seterr(err, PF_ERR_NOMEM, "out of memory for the angle-error draws");
      }
    }
    stationary_hac(P, J, r, res, have_as ? &as : NULL, B);
    double Bc[PF_ID_MAXP * PF_ID_MAXP];
    memcpy(Bc, B, sizeof Bc);
    if (have_as && id_chol(Bc, n) != 0) { /* the draws explain more than the residuals hold */
      memset(B, 0, sizeof B);
      stationary_hac(P, J, r, res, NULL, B);
    }
    free(as.acov);
    for (int i = 0; i < n * n; i++) B[i] *= (double)m / (double)(m - n);
    sandwich(Ai, B, n, C);
    for (int i = 0; i < n * n; i++) C[i] += Cin[i];
    for (int j = 0; j < n; j++) res->input_var_share[j] = C[j * n + j] > 0 ? Cin[j * n + j] / C[j * n + j] : 0;
    /* B_HAC is an estimate with hac_edf degrees of freedom (a long lag averages few
     * independent stretches): the intervals take t at those, not at m - n */
    if (res->hac_edf < (double)res->dof) res->tcrit = gsl_cdf_tdist_Pinv(0.975, res->hac_edf);
  }
  to_si(P, x, C, res);
  return PF_OK;
}

/* ---------------------------------------------------------------- SVD diagnostic */

void id_sv_diagnostic(const double *J, long m, int n, pf_id_result *res) {
  res->sv_ratio = NAN;
  for (int j = 0; j < n; j++) res->sv_min_dir[j] = NAN;
  double norm[PF_ID_MAXP], A[PF_ID_MAXP * PF_ID_MAXP];
  gram(J, m, n, A);
  for (int j = 0; j < n; j++) {
    norm[j] = sqrt(A[j * n + j]);
    if (!(norm[j] > 0) || !isfinite(norm[j])) {
      res->sv_ratio = 0;
      return;
    }
  }
  /* singular values of the column-normalised J = sqrt of the eigenvalues of its Gram */
  gsl_matrix *M = gsl_matrix_alloc((size_t)n, (size_t)n), *V = gsl_matrix_alloc((size_t)n, (size_t)n);
  gsl_vector *e = gsl_vector_alloc((size_t)n);
  gsl_eigen_symmv_workspace *ws = gsl_eigen_symmv_alloc((size_t)n);
  if (M && V && e && ws) {
    for (int i = 0; i < n; i++)
      for (int j = 0; j < n; j++) gsl_matrix_set(M, (size_t)i, (size_t)j, A[i * n + j] / (norm[i] * norm[j]));
    if (gsl_eigen_symmv(M, e, V, ws) == 0) {
      gsl_eigen_symmv_sort(e, V, GSL_EIGEN_SORT_VAL_DESC);
      const double smax = sqrt(fmax(gsl_vector_get(e, 0), 0));
      const double smin = sqrt(fmax(gsl_vector_get(e, (size_t)n - 1), 0));
      res->sv_ratio = smax > 0 ? smin / smax : NAN;
      for (int j = 0; j < n; j++) res->sv_min_dir[j] = gsl_matrix_get(V, (size_t)j, (size_t)n - 1);
    }
  }
  gsl_eigen_symmv_free(ws);
  gsl_vector_free(e);
  gsl_matrix_free(V);
  gsl_matrix_free(M);
}

/* ---------------------------------------------------------------- Fisher information */

static int fisher_fill(const id_prob *P, id_lane *L, const double *x, double *r, double *Jx,
                       pf_id_fim *out, double *Jout) {
  const int n = P->n;
  const long m = P->m;
  if (id_jac_cb(x, r, Jx, L) != 0) return PF_ERR_INTEGRATOR;
  /* columns with respect to log p (or p / |p| where p may be <= 0) */
  for (int j = 0; j < n; j++) {
    const double p = id_to_phys(P, j, x[j]);
    out->value[j] = p;
    const double f = P->logv[j] ? 1.0 : (p != 0 ? fabs(p) / id_dpdx(P, j, x[j]) : 1.0);
    for (long i = 0; i < m; i++) Jx[i * n + j] *= f;
  }
  if (Jout) memcpy(Jout, Jx, (size_t)m * (size_t)n * sizeof *Jout);
  gram(Jx, m, n, out->fim);
  double Fi[PF_ID_MAXP * PF_ID_MAXP];
  out->rcond = sym_inverse(out->fim, n, Fi);
  out->ok = out->rcond >= 1e-14;
  for (int j = 0; j < n; j++) out->se[j] = out->rse[j] = NAN;
  if (!out->ok) return PF_OK;
  for (int i = 0; i < n; i++)
    for (int j = 0; j < n; j++) {
      const double si = out->value[i] != 0 ? fabs(out->value[i]) : 1, sj = out->value[j] != 0 ? fabs(out->value[j]) : 1;
      out->cov[i * n + j] = Fi[i * n + j] * si * sj;
    }
  for (int j = 0; j < n; j++) {
    out->se[j] = sqrt(fmax(out->cov[j * n + j], 0));
    out->rse[j] = out->value[j] != 0 ? out->se[j] / fabs(out->value[j]) : INFINITY;
  }
  for (int i = 0; i < n; i++)
    for (int j = 0; j < n; j++)
      out->corr[i * n + j] = i == j ? 1 : out->cov[i * n + j] / (out->se[i] * out->se[j]);
  return PF_OK;
}

pf_status pf_id_fisher(const pf_id_run *runs, int nruns, const pf_id_spec *spec,
                 const pf_id_options *oin, pf_id_fim *out, double *J, pf_error *err) {
  if (!runs || !spec || !out || nruns < 1 || nruns > PF_ID_MAXRUNS)
    return pf_seterr(err, PF_ERR_INVALID, "pf_id_fisher: NULL argument or bad run count");
  memset(out, 0, sizeof *out);
  pf_id_options o;
  if (oin) o = *oin; else pf_id_default_options(&o);
  for (int k = 0; k < nruns; k++)
    if (!runs[k].data || !runs[k].data->force_N)
      return pf_seterr(err, PF_ERR_INVALID, "pf_id_fisher: run %d has no force_N", k);
  int st = pf_id_spec_check(spec, &runs[0].params, err);
  if (st) return st;
  pf_id_result *res = calloc(1, sizeof *res);
  if (!res) return pf_seterr(err, PF_ERR_NOMEM, "out of memory");
  id_prob P;
  if ((st = id_prob_init(&P, runs, nruns, spec, &o, res, err))) {
    free(res);
    return st;
  }
  out->n = P.n;
  out->m = P.m;
  id_lane L;
  double x[PF_ID_MAXP];
  for (int j = 0; j < P.n; j++) x[j] = id_to_x(&P, j, res->start[j]);
  double *r = malloc((size_t)P.m * sizeof *r), *Jx = malloc((size_t)P.m * (size_t)P.n * sizeof *Jx);
  int lane_ok = 0;
  if (!r || !Jx) st = pf_seterr(err, PF_ERR_NOMEM, "out of memory");
  if (!st) st = id_lane_init(&L, &P, o.nthreads <= 0 ? pf_ncores() : o.nthreads, err);
  if (!st) lane_ok = 1;
  if (!st) st = id_angle_errors(runs, nruns, &o, res, err);
  if (!st) st = id_eval(&L, 0, x, r, err);
  if (!st) st = id_weights(&P, &L, res, err);
  if (!st && fisher_fill(&P, &L, x, r, Jx, out, J) != PF_OK)
    st = pf_seterr(err, PF_ERR_INTEGRATOR, "pf_id_fisher: the Jacobian cannot be evaluated (a "
                                           "perturbed simulation failed)");
  if (lane_ok) id_lane_free(&L);
  free(r);
  free(Jx);
  free(res);
  id_prob_free(&P);
  return st;
}
