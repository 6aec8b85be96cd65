/*
 * design.c: model-based optimal design of an identification experiment (pf_identify.h,
 * "experiment design"). For a candidate rig input it simulates the plant, differentiates
 * the outputs with respect to the log of every fitted parameter, and assembles the Fisher
 * information with identify's noise model (force sensor, encoder error as an effective
 * variance through the static force-angle sensitivity, optional pressure sensor). It
 * scores the information by the D, A or E criterion, optimises a parametrised family of
 * inputs with NLopt (seeded CRS2 on a penalised criterion, then COBYLA with the rig limits
 * as constraints), describes what each level of the result contributes, and verifies a
 * design by fitting a simulated noisy recording with pf_identify.
 *
 * Assumptions: the fitted parameters are positive (the information is relative). The
 * sensitivities are the model's forward sensitivities (one simulation per point) or, for
 * checks, differences of whole simulations (sens_fd runs either); each item writes only
 * its own slot, so results do not depend on the thread count. A held angle's encoder
 * error is one offset per distinct angle value (the quantiser's error is a function of the
 * angle). Robust points come from a box or from a previous fit's covariance. NLopt's
 * random generator is process-global and seeded here (nlopt_srand). Nothing prints.
 */
#include "pf_identify.h"
#include "id_internal.h"
#include "pf_math.h"
#include "pf_clock.h"
#include "pf_random.h"

#include <gsl/gsl_cdf.h>
#include <gsl/gsl_eigen.h>
#include <gsl/gsl_linalg.h>
#include <gsl/gsl_randist.h>
#include <gsl/gsl_rng.h>
#include <math.h>
#include <nlopt.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>


void pf_design_default_options(pf_design_options *o) {
  memset(o, 0, sizeof *o);
  o->duration_s = 8.0;
  o->rate_Hz = 1000.0;
  o->criterion = PF_DESIGN_A; /* D lets E carry the encoder offsets (docs/design.md) */
  o->closed = 0;
  o->levels = 16;
  o->min_hold_s = 0.1;
  o->ramp_s = 0.08;
  o->setpoints = 16; /* one per level: independent encoder offsets separate E from n_i */
  o->max_force_N = 80.0;
  o->max_pressure_Pa = 600e3;
  o->alpha1_lo_rad = PF_DEG2RAD(20.0);
  o->alpha1_hi_rad = PF_DEG2RAD(50.0);
  o->robust = 1;
  o->robust_factor = 1.3;
  o->max_corr = 0.8; /* a margin under the goal's 0.9: the truth is elsewhere */
  o->seed = 1;
  o->global_evals = 320;
  o->local_evals = 480;
  o->diff_step = 1e-4;
  o->differences = 0;
  o->sim_rtol = 1e-8;
  o->nthreads = 1;
  o->noise.sigma_force_N = 0.05;
  o->noise.sigma_alpha1_rad = PF_DEG2RAD(0.09) / sqrt(12.0);
  o->noise.sigma_pmu_Pa = 0.0;
}

/* Samples of an experiment of the options' duration and rate. */
static size_t n_samples(const pf_design_options *o) {
  return (size_t)llround(o->duration_s * o->rate_Hz) + 1;
}

static long hold_samples(const pf_design_options *o) {
  return (long)ceil(o->min_hold_s * o->rate_Hz - 1e-9);
}

pf_status pf_design_check_options(const pf_design_options *o, const pf_params *p, pf_error *err) {
  if (!o || !p) return pf_seterr(err, PF_ERR_INVALID, "pf_design_check_options: NULL argument");
  if (!(o->duration_s > 0 && o->duration_s <= 600))
    return pf_seterr(err, PF_ERR_INVALID, "duration %g s: expected in (0, 600] s", o->duration_s);
  if (!(o->rate_Hz >= 10 && o->rate_Hz <= 1e5))
    return pf_seterr(err, PF_ERR_INVALID, "rate %g Hz: expected in [10, 1e5] Hz", o->rate_Hz);
  if (n_samples(o) > 2000000)
    return pf_seterr(err, PF_ERR_INVALID, "duration x rate = %zu samples: at most 2e6", n_samples(o));
  if (o->criterion < PF_DESIGN_D || o->criterion > PF_DESIGN_E)
    return pf_seterr(err, PF_ERR_INVALID, "criterion %d: expected D, A or E", o->criterion);
  if (o->levels < 2 || o->levels > PF_DESIGN_MAXLEVELS)
    return pf_seterr(err, PF_ERR_INVALID, "levels = %d: expected 2..%d", o->levels, PF_DESIGN_MAXLEVELS);
  if (!(o->min_hold_s > 0))
    return pf_seterr(err, PF_ERR_INVALID, "minimum hold %g s: expected > 0", o->min_hold_s);
  /* in samples (a hold is a whole number of them): say so, or a short duration at a low
   * rate reads "0.02 s do not fit in 0.05 s" */
  if ((double)o->levels * (double)hold_samples(o) > (double)(n_samples(o) - 1))
    return pf_seterr(err, PF_ERR_INVALID,
                     "%d levels x minimum hold %g s = %g s do not fit in the duration %g s (at %g Hz: "
                     "%d x %ld samples needed, %zu sample intervals available)", o->levels, o->min_hold_s,
                     o->levels * (double)hold_samples(o) / o->rate_Hz, o->duration_s, o->rate_Hz, o->levels,
                     hold_samples(o), n_samples(o) - 1);
  if (o->setpoints < 1 || o->setpoints > PF_DESIGN_MAXLEVELS)
    return pf_seterr(err, PF_ERR_INVALID, "set-points = %d: expected 1..%d (at most one per level is used)",
                     o->setpoints, PF_DESIGN_MAXLEVELS);
  /* ramps only between alpha_1 set-points: closed loop, or replay over a range with more
   * than one set-point (one fixed alpha_1 has none) */
  const int ramps = o->closed || (o->alpha1_hi_rad > o->alpha1_lo_rad && o->setpoints > 1 && o->levels > 1);
  if (ramps && !(o->ramp_s > 0 && o->ramp_s < o->min_hold_s))
    return pf_seterr(err, PF_ERR_INVALID,
                     "minimum hold %g s: must be longer than the ramp of %g s between alpha_1 set-points "
                     "(closed loop, or replay over an alpha_1 range with more than one set-point)",
                     o->min_hold_s, o->ramp_s);
  if (!(o->max_force_N > 0) || !isfinite(o->max_force_N))
    return pf_seterr(err, PF_ERR_INVALID, "maximum force %g N: expected > 0", o->max_force_N);
  if (!(o->max_pressure_Pa > 0) || !isfinite(o->max_pressure_Pa))
    return pf_seterr(err, PF_ERR_INVALID, "maximum pressure %g Pa: expected > 0", o->max_pressure_Pa);
  const double amin = p->linkage.alpha_min, amax = p->linkage.alpha_max;
  if (!(o->alpha1_lo_rad <= o->alpha1_hi_rad) || !(o->alpha1_lo_rad >= amin - 1e-12) ||
      !(o->alpha1_hi_rad <= amax + 1e-12))
    return pf_seterr(err, PF_ERR_INVALID,
                     "alpha_1 range [%g, %g] deg: expected lo <= hi inside the working range [%g, %g] deg",
                     o->alpha1_lo_rad * 180 / PF_PI, o->alpha1_hi_rad * 180 / PF_PI, amin * 180 / PF_PI,
                     amax * 180 / PF_PI);
  if (o->closed && !(o->alpha1_hi_rad > o->alpha1_lo_rad))
    return pf_seterr(err, PF_ERR_INVALID, "closed drive: the alpha_1 levels need a range (lo < hi)");
  if (o->robust < 1 || o->robust > 256)
    return pf_seterr(err, PF_ERR_INVALID, "robust = %d points: expected 1..256", o->robust);
  if (!(o->max_corr > 0 && o->max_corr <= 1))
    return pf_seterr(err, PF_ERR_INVALID, "correlation cap %g: expected in (0, 1]", o->max_corr);
  if (!(o->robust_factor > 1 && o->robust_factor <= 10))
    return pf_seterr(err, PF_ERR_INVALID, "robust box factor %g: expected in (1, 10]", o->robust_factor);
  if (o->global_evals < 0 || o->local_evals < 0 || o->global_evals + o->local_evals > 1000000)
    return pf_seterr(err, PF_ERR_INVALID, "evaluation budgets %d + %d: expected >= 0 (total <= 1e6)",
                     o->global_evals, o->local_evals);
  if (!(o->diff_step > 0 && o->diff_step < 0.1))
    return pf_seterr(err, PF_ERR_INVALID, "difference step %g: expected in (0, 0.1)", o->diff_step);
  if (!(o->sim_rtol > 0 && o->sim_rtol < 0.1))
    return pf_seterr(err, PF_ERR_INVALID, "simulation tolerance %g: expected in (0, 0.1)", o->sim_rtol);
  if (!(o->noise.sigma_force_N > 0) || !isfinite(o->noise.sigma_force_N))
    return pf_seterr(err, PF_ERR_INVALID, "sigma force_N = %g N: expected > 0", o->noise.sigma_force_N);
  if (!(o->noise.sigma_alpha1_rad >= 0) || !isfinite(o->noise.sigma_alpha1_rad) ||
      !(o->noise.sigma_pmu_Pa >= 0) || !isfinite(o->noise.sigma_pmu_Pa))
    return pf_seterr(err, PF_ERR_INVALID, "sigma alpha1 and sigma pmu_Pa must be >= 0");
  return PF_OK;
}

/* ---------------------------------------------------------------- sensitivities */

/* Static fingertip force at angle a1 (rad) and muscle gauge pressure pmu (Pa): the part of
 * the model that depends on the measured angle at a fixed state (docs/model.md sections
 * 2-4). PF_OK or the pose error. */
static int static_force(const pf_model *m, double a1, double pmu, double *F) {
  const pf_params *p = pf_model_params(m);
  pf_pose pose;
  int st = pf_pose_eval(m, a1, &pose, NULL);
  if (st) return st;
  if (!(pose.l > 0 && pose.l < p->muscle.h)) return PF_ERR_DOMAIN;
  const double Fx0 = pf_muscle_force(m, pose.l, pmu, NULL, NULL) -
                     (p->spring.k_m * pose.C_att + p->spring.F_m0);
  const double Fx = p->linkage.tendon == PF_TENDON_UNILATERAL ? fmax(Fx0, 0) : Fx0;
  *F = pose.kF * Fx + pose.kW;
  return PF_OK;
}

/* dF/dalpha_1 at fixed muscle pressure for every sample (central difference of the static
 * force, step 1e-6 rad; consecutive equal angles reuse the value only when the pressure
 * is equal too). */
static void force_angle_sens(const pf_model *m, const double *a1, const double *pmu, size_t n,
                             double *d) {
  const double h = 1e-6;
  for (size_t i = 0; i < n; i++) {
    if (i > 0 && a1[i] == a1[i - 1] && pmu[i] == pmu[i - 1]) {
      d[i] = d[i - 1];
      continue;
    }
    double Fp, Fm;
    if (static_force(m, a1[i] + h, pmu[i], &Fp) || static_force(m, a1[i] - h, pmu[i], &Fm)) d[i] = 0;
    else d[i] = (Fp - Fm) / (2 * h);
  }
}

/* Workspace of the output sensitivities at npts parameter points: either the model's
 * forward sensitivities (one simulation per point, mode SENS_MODEL) or differences of
 * whole simulations at exp(+-h) times every fitted parameter (SENS_CENTRAL) or exp(+h)
 * (SENS_FORWARD). */
enum { SENS_FORWARD = 0, SENS_CENTRAL = 1, SENS_MODEL = 2 };

typedef struct sens_ws {
  const pf_run_data *exp;
  int replay, np, central, npts, ipp, nthreads, mode;
  int idx[PF_ID_MAXP];
  double h;
  const pf_params *pts;     /* npts points (solver tolerances already set) */
  pf_sim **sims;            /* nthreads */
  double *F, *pmu, *p1;     /* items x n */
  double *SF, *SP, *dA;     /* SENS_MODEL: np x n per point of dF/dlog p, dpmu/dlog p, and
                               n of dF/dalpha_1 at fixed state */
  int *st;                  /* items */
  pf_guard_pin *pin;        /* npts: the accuracy guard's decision of each point's nominal
                               run, which its perturbed runs repeat (pf_sim_pin_guard: a
                               difference must not mix a refined and an unrefined run) */
  double *hold_a, *hold_m;  /* distinct held angles and their offset vectors m (fim_point) */
  int hold_cap;
  pf_error err0;            /* message of the first failed nominal item */
} sens_ws;

static int sens_task(size_t item, int thread, void *user) {
  sens_ws *w = user;
  const size_t n = w->exp->n;
  const int pt = (int)(item / (size_t)w->ipp), k = (int)(item % (size_t)w->ipp);
  pf_params p = w->pts[pt];
  if (k > 0) {
    const int j = (k - 1) % w->np;
    const double sgn = (k - 1) < w->np ? 1.0 : -1.0;
    const double v = pf_param_get(&p, w->idx[j]) * exp(sgn * w->h);
    if (pf_param_set(&p, w->idx[j], v, NULL) != PF_OK) {
      w->st[item] = PF_ERR_INVALID;
      return 0;
    }
  }
  pf_error e;
  pf_model *m = pf_model_create(&p, &e);
  pf_sim *s = w->sims[thread];
  pf_sim_pin_guard(s, k > 0 ? w->pin[pt] : PF_GUARD_PIN_NONE, NULL);
  int st = m ? pf_simulate(m, s, &e) : e.status;
  pf_sim_pin_guard(s, PF_GUARD_PIN_NONE, NULL);
  pf_model_destroy(m);
  if (k == 0) w->pin[pt] = st ? PF_GUARD_PIN_NONE : pf_guard_decision(pf_sim_get_stats(s));
  w->st[item] = st;
  if (st) {
    if (item == 0) w->err0 = e;
    return 0;
  }
  const pf_trace *tr = pf_sim_trace(s);
  memcpy(w->F + item * n, tr->F_N, n * sizeof(double));
  memcpy(w->pmu + item * n, tr->pmu_Pa, n * sizeof(double));
  memcpy(w->p1 + item * n, tr->p1_Pa, n * sizeof(double));
  if (w->mode == SENS_MODEL) {
    const double *dA = pf_sim_sensitivity(s, PF_OUT_F, PF_SENS_ALPHA1);
    if (!dA) w->st[item] = PF_ERR_INTERNAL;
    else memcpy(w->dA + item * n, dA, n * sizeof(double));
    for (int j = 0; j < w->np && dA; j++) {
      const double *a = pf_sim_sensitivity(s, PF_OUT_F, j), *b = pf_sim_sensitivity(s, PF_OUT_PMU, j);
      if (!a || !b) {
        w->st[item] = PF_ERR_INTERNAL;
        break;
      }
      const double pj = pf_param_get(&p, w->idx[j]); /* d / dlog p = p d / dp */
      double *sf = w->SF + (item * (size_t)w->np + (size_t)j) * n, *sp = w->SP + (item * (size_t)w->np + (size_t)j) * n;
      for (size_t i = 0; i < n; i++) sf[i] = pj * a[i], sp[i] = pj * b[i];
    }
  }
  return 0;
}

/* Item i of the nominal runs (one per point) and of the perturbed ones (ipp - 1 per point). */
static int sens_task_nominal(size_t i, int thread, void *user) {
  const sens_ws *w = user;
  return sens_task(i * (size_t)w->ipp, thread, user);
}
static int sens_task_perturbed(size_t i, int thread, void *user) {
  const sens_ws *w = user;
  const size_t np1 = (size_t)w->ipp - 1;
  return sens_task(i / np1 * (size_t)w->ipp + 1 + i % np1, thread, user);
}

static void sens_free(sens_ws *w) {
  if (w->sims)
    for (int t = 0; t < w->nthreads; t++) pf_sim_destroy(w->sims[t]);
  free(w->sims);
  free(w->F);
  free(w->pmu);
  free(w->p1);
  free(w->SF);
  free(w->SP);
  free(w->dA);
  free(w->st);
  free(w->pin);
  free(w->hold_a);
  free(w->hold_m);
  memset(w, 0, sizeof *w);
}

/* Allocates the workspace for experiments of up to n samples. */
static int sens_init(sens_ws *w, const pf_id_spec *spec, int npts, int central, const pf_design_options *o,
                     size_t n, pf_error *err) {
  memset(w, 0, sizeof *w);
  w->np = spec->n;
  memcpy(w->idx, spec->idx, sizeof w->idx);
  w->mode = o->differences ? (central ? SENS_CENTRAL : SENS_FORWARD) : SENS_MODEL;
  w->central = w->mode == SENS_CENTRAL;
  w->npts = npts;
  w->ipp = w->mode == SENS_MODEL ? 1 : 1 + spec->n * (central ? 2 : 1);
  w->h = o->diff_step;
  const size_t items = (size_t)npts * (size_t)w->ipp;
  w->nthreads = o->nthreads <= 0 ? pf_ncores() : o->nthreads;
  if (w->nthreads > (int)items) w->nthreads = (int)items;
  w->sims = calloc((size_t)w->nthreads, sizeof *w->sims);
  w->F = malloc(items * n * sizeof(double));
  w->pmu = malloc(items * n * sizeof(double));
  w->p1 = malloc(items * n * sizeof(double));
  w->st = calloc(items, sizeof(int));
  w->pin = calloc((size_t)npts, sizeof *w->pin);
  w->hold_cap = (int)(n / 2 + 1); /* a held run has >= 2 samples */
  w->hold_a = malloc((size_t)w->hold_cap * sizeof *w->hold_a);
  w->hold_m = malloc((size_t)w->hold_cap * (size_t)w->np * sizeof *w->hold_m);
  if (w->mode == SENS_MODEL) {
    w->SF = malloc(items * (size_t)w->np * n * sizeof(double));
    w->SP = malloc(items * (size_t)w->np * n * sizeof(double));
    w->dA = malloc(items * n * sizeof(double));
  }
  if (!w->sims || !w->F || !w->pmu || !w->p1 || !w->st || !w->pin || !w->hold_a || !w->hold_m ||
      (w->mode == SENS_MODEL && (!w->SF || !w->SP || !w->dA))) {
    sens_free(w);
    return pf_seterr(err, PF_ERR_NOMEM, "out of memory for the design's sensitivities");
  }
  for (int t = 0; t < w->nthreads; t++) {
    int st = (w->sims[t] = pf_sim_create(n, err)) ? PF_OK : (err ? err->status : PF_ERR_NOMEM);
    if (!st && w->mode == SENS_MODEL) st = pf_sim_set_sensitivities(w->sims[t], w->np, w->idx, err);
    if (st) {
      sens_free(w);
      return st;
    }
  }
  return PF_OK;
}

/* Output sensitivities of the experiment at every point: runs all items. Returns PF_OK or
 * the error of a nominal simulation (a perturbed one that fails is the caller's business
 * through w->st). */
static int sens_fd(sens_ws *w, const pf_run_data *exp, const pf_params *pts, pf_error *err) {
  w->exp = exp;
  w->pts = pts;
  for (int t = 0; t < w->nthreads; t++) {
    int st = pf_sim_set_input(w->sims[t], exp->n, exp->time_s, exp->alpha1_rad, exp->vref_V, err);
    if (st) return st;
  }
  /* the nominal runs first: their guard decisions are pinned on the perturbed ones */
  const size_t np1 = (size_t)w->ipp - 1;
  int st = pf_parallel_for((size_t)w->npts, w->nthreads, sens_task_nominal, w, NULL, NULL);
  if (!st && np1 > 0)
    st = pf_parallel_for((size_t)w->npts * np1, w->nthreads, sens_task_perturbed, w, NULL, NULL);
  if (st) return pf_seterr(err, st, "cannot run the design's simulations");
  for (int pt = 0; pt < w->npts; pt++) {
    const size_t it0 = (size_t)pt * (size_t)w->ipp;
    if (w->st[it0]) {
      if (pt == 0) return pf_seterr(err, w->st[0], "experiment: %s", w->err0.msg);
      return pf_seterr(err, w->st[it0], "experiment: the simulation at robust point %d failed", pt);
    }
    for (int k = 1; k < w->ipp; k++)
      if (w->st[it0 + (size_t)k])
        return pf_seterr(err, w->st[it0 + (size_t)k],
                         "experiment: a perturbed simulation (sensitivity of parameter %d) failed",
                         (k - 1) % w->np);
  }
  return PF_OK;
}

/* ---------------------------------------------------------------- information */

/* d F_i / d log p_j (sF) and d pmu_i / d log p_j (sP) of point pt from the differences. */
static void sens_at(const sens_ws *w, int pt, size_t i, double *sF, double *sP) {
  const size_t n = w->exp->n, it0 = (size_t)pt * (size_t)w->ipp;
  if (w->mode == SENS_MODEL) {
    for (int j = 0; j < w->np; j++) {
      sF[j] = w->SF[(it0 * (size_t)w->np + (size_t)j) * n + i];
      sP[j] = w->SP[(it0 * (size_t)w->np + (size_t)j) * n + i];
    }
    return;
  }
  const double inv = w->central ? 1.0 / (2 * w->h) : 1.0 / w->h;
  for (int j = 0; j < w->np; j++) {
    const size_t ip = (it0 + 1 + (size_t)j) * n + i;
    const size_t im = (w->central ? it0 + 1 + (size_t)(w->np + j) : it0) * n + i;
    sF[j] = (w->F[ip] - w->F[im]) * inv;
    sP[j] = (w->pmu[ip] - w->pmu[im]) * inv;
  }
}

/* M += c u v^T on the lower triangle. */
static void add_outer(double *M, int n, double c, const double *u, const double *v) {
  for (int j = 0; j < n; j++)
    for (int k = 0; k <= j; k++) M[j * n + k] += c * u[j] * v[k];
}

static void symmetrise(double *M, int n) {
  for (int j = 0; j < n; j++)
    for (int k = 0; k < j; k++) M[k * n + j] = M[j * n + k];
}

/* J = A inv(B) A for symmetric positive definite B (n x n). Returns 0 or -1 (B not
 * positive definite: id_chol says so by its return value, GSL's Cholesky would call the
 * error handler). */
static int sandwich(const double *A, const double *B, int n, double *J) {
  double L[PF_ID_MAXP * PF_ID_MAXP], X[PF_ID_MAXP * PF_ID_MAXP], col[PF_ID_MAXP];
  memcpy(L, B, sizeof(double) * (size_t)n * (size_t)n);
  if (id_chol(L, n)) return -1;
  for (int j = 0; j < n; j++) { /* X = inv(B) A, column by column */
    for (int i = 0; i < n; i++) col[i] = A[i * n + j];
    id_chol_solve(L, n, col);
    for (int i = 0; i < n; i++) X[i * n + j] = col[i];
  }
  id_matmul(A, X, n, J);
  for (int i = 0; i < n; i++)
    for (int j = 0; j < i; j++) J[i * n + j] = J[j * n + i] = 0.5 * (J[i * n + j] + J[j * n + i]);
  return 0;
}

/* Effective information of point pt (log parameters): M = A inv(B) A, the inverse of the
 * covariance of the fit that weights each force sample with the effective variance
 * w_i = 1 / (sigma_F^2 + (dF_i/dalpha_i sigma_a)^2) (A = S^T W S), when the encoder error
 * is independent from sample to sample only where the angle moves: over the runs of equal
 * angle samples at one angle value (a held set-point, however often it is visited) it is
 * one constant offset, which enters B = S^T W Sigma W S as sigma_a^2 m m^T with
 * m = sum w_i dF_i/dalpha_i s_i over those samples (w's hold scratch is written).
 * Optional per-sample contributions to diag A go to diag_i (n x np, may be NULL). */
static int fim_point(const sens_ws *w, int pt, const pf_design_noise *nz, double *M, double *Aout,
                     double *diag_i, double *dFda) {
  const pf_run_data *exp = w->exp;
  const double *a1 = exp->alpha1_rad;
  const size_t n = exp->n;
  const int np = w->np;
  const size_t it0 = (size_t)pt * (size_t)w->ipp;
  if (w->mode == SENS_MODEL) {
    memcpy(dFda, w->dA + it0 * n, n * sizeof *dFda);
  } else {
    pf_model *m = pf_model_create(&w->pts[pt], NULL);
    if (!m) return PF_ERR_INVALID;
    force_angle_sens(m, a1, w->pmu + it0 * n, n, dFda);
    pf_model_destroy(m);
  }
  const double sa2 = nz->sigma_alpha1_rad * nz->sigma_alpha1_rad;
  const double vF = nz->sigma_force_N * nz->sigma_force_N;
  const double wP = nz->sigma_pmu_Pa > 0 ? 1.0 / (nz->sigma_pmu_Pa * nz->sigma_pmu_Pa) : 0.0;
  double A[PF_ID_MAXP * PF_ID_MAXP] = {0}, B[PF_ID_MAXP * PF_ID_MAXP] = {0};
  double sF[PF_ID_MAXP], sP[PF_ID_MAXP];
  /* one offset per held angle VALUE: the quantiser's error is a function of the angle, so
   * a set-point visited twice has the same error both times */
  int nh = 0;
  double *mk = NULL;
  memset(w->hold_m, 0, (size_t)w->hold_cap * (size_t)np * sizeof *w->hold_m);
  for (size_t i = 0; i < n; i++) {
    const int held = (i > 0 && a1[i] == a1[i - 1]) || (i + 1 < n && a1[i] == a1[i + 1]);
    if (held && (i == 0 || a1[i] != a1[i - 1])) { /* a held run starts: find its angle */
      int h = 0;
      while (h < nh && w->hold_a[h] != a1[i]) h++;
      if (h == nh && nh < w->hold_cap) w->hold_a[nh++] = a1[i];
      mk = h < w->hold_cap ? w->hold_m + (size_t)h * (size_t)np : NULL;
    }
    const double ve = dFda[i] * dFda[i] * sa2, wF = 1.0 / (vF + ve);
    sens_at(w, pt, i, sF, sP);
    add_outer(A, np, wF, sF, sF);
    add_outer(A, np, wP, sP, sP);
    add_outer(B, np, wF * wF * (vF + (held ? 0.0 : ve)), sF, sF);
    add_outer(B, np, wP, sP, sP);
    if (held && mk)
      for (int j = 0; j < np; j++) mk[j] += wF * dFda[i] * sF[j];
    if (diag_i)
      for (int j = 0; j < np; j++) diag_i[i * (size_t)np + (size_t)j] = wF * sF[j] * sF[j] + wP * sP[j] * sP[j];
  }
  for (int h = 0; h < nh; h++) add_outer(B, np, sa2, w->hold_m + (size_t)h * (size_t)np, w->hold_m + (size_t)h * (size_t)np);
  symmetrise(A, np);
  symmetrise(B, np);
  if (sandwich(A, B, np, M)) memcpy(M, A, sizeof(double) * (size_t)np * (size_t)np);
  if (Aout) memcpy(Aout, A, sizeof(double) * (size_t)np * (size_t)np);
  return PF_OK;
}

/* Criteria, predicted relative s.e. and correlations of an information matrix. */
static void fim_summary(const double *M, int n, int criterion, pf_design_eval *ev) {
  ev->n = n;
  memcpy(ev->fim, M, (size_t)n * (size_t)n * sizeof *M);
  ev->ok = 0;
  ev->logdet = -INFINITY;
  ev->trace_cov = INFINITY;
  ev->lambda_min = 0;
  ev->worst_corr = NAN;
  ev->worst_i = ev->worst_j = -1;
  for (int j = 0; j < n; j++) ev->rse[j] = NAN;
  int finite = 1;
  for (int i = 0; i < n * n; i++) finite = finite && isfinite(M[i]);
  gsl_matrix *E = finite ? gsl_matrix_alloc((size_t)n, (size_t)n) : NULL;
  gsl_vector *ev_v = E ? gsl_vector_alloc((size_t)n) : NULL;
  gsl_eigen_symm_workspace *ws = ev_v ? gsl_eigen_symm_alloc((size_t)n) : NULL;
  double Lc[PF_ID_MAXP * PF_ID_MAXP], Ci[PF_ID_MAXP * PF_ID_MAXP];
  if (ws) {
    for (int i = 0; i < n; i++)
      for (int j = 0; j < n; j++) gsl_matrix_set(E, (size_t)i, (size_t)j, M[i * n + j]);
    if (gsl_eigen_symm(E, ev_v, ws) == 0) ev->lambda_min = gsl_vector_min(ev_v);
    memcpy(Lc, M, sizeof(double) * (size_t)n * (size_t)n);
    if (ev->lambda_min > 0 && id_chol(Lc, n) == 0) { /* not GSL's: no error handler */
      double ld = 0;
      for (int i = 0; i < n; i++) ld += 2 * log(Lc[i * n + i]);
      id_chol_inverse(Lc, n, Ci);
      {
        ev->ok = 1;
        ev->logdet = ld;
        ev->trace_cov = 0;
        for (int i = 0; i < n; i++) {
          ev->rse[i] = sqrt(Ci[i * n + i]);
          ev->trace_cov += Ci[i * n + i];
        }
        ev->worst_corr = n > 1 ? 0 : NAN;
        for (int i = 0; i < n; i++)
          for (int j = 0; j < n; j++) {
            const double c = Ci[i * n + j] / (ev->rse[i] * ev->rse[j]);
            ev->corr[i * n + j] = i == j ? 1.0 : c;
            if (i < j && fabs(c) > ev->worst_corr) {
              ev->worst_corr = fabs(c);
              ev->worst_i = i;
              ev->worst_j = j;
            }
          }
      }
    }
  }
  gsl_matrix_free(E);
  gsl_vector_free(ev_v);
  if (ws) gsl_eigen_symm_free(ws);
  if (!ev->ok) ev->crit = -INFINITY;
  else if (criterion == PF_DESIGN_A) ev->crit = -log(ev->trace_cov);
  else if (criterion == PF_DESIGN_E) ev->crit = log(ev->lambda_min);
  else ev->crit = ev->logdet;
}

/* The worst correlation a fit that ignores the held-angle offsets reports (from inv(A)). */
static void fit_corr(const double *A, int n, pf_design_eval *ev) {
  pf_design_eval e2;
  fim_summary(A, n, PF_DESIGN_D, &e2);
  ev->worst_corr_fit = e2.worst_corr;
}

/* Limits of the nominal simulation of point pt. */
static void limits_point(const sens_ws *w, int pt, pf_design_eval *ev) {
  const size_t n = w->exp->n, it0 = (size_t)pt * (size_t)w->ipp;
  double mf = 0, mp = -INFINITY;
  for (size_t i = 0; i < n; i++) {
    mf = fmax(mf, fabs(w->F[it0 * n + i]));
    mp = fmax(mp, w->pmu[it0 * n + i]);
  }
  ev->max_abs_force_N = mf;
  ev->max_pmu_Pa = mp;
  ev->n_samples = n;
  double hmin = INFINITY;
  const pf_run_data *e = w->exp;
  if (e->vref_V) {
    size_t s0 = 0;
    for (size_t i = 1; i <= n; i++)
      if (i == n || e->vref_V[i] != e->vref_V[s0]) {
        /* a hold lasts from its first sample to the first sample of the next level */
        const double end = i < n ? e->time_s[i] : e->time_s[n - 1];
        if (i < n || s0 > 0) hmin = fmin(hmin, end - e->time_s[s0]);
        s0 = i;
      }
  }
  ev->min_hold_s = hmin;
}

/* Lower Cholesky factor L (L L^T = C) of an n x n row-major matrix; 0 or -1 if C is not
 * positive definite. */
static int chol_lower(const double *C, int n, double *L) {
  for (int j = 0; j < n; j++)
    for (int i = 0; i < n; i++) {
      double s = C[j * n + i];
      for (int k = 0; k < i; k++) s -= L[j * n + k] * L[i * n + k];
      if (i < j) L[j * n + i] = s / L[i * n + i];
      else if (i == j) {
        if (!(s > 0) || !isfinite(s)) return -1;
        L[j * n + j] = sqrt(s);
      } else L[j * n + i] = 0;
    }
  return 0;
}

/* Points of the robust average (id_internal.h): the base, then the project's one Latin
 * hypercube (pf_lhs_unit, stream 0 of o->seed: the same strata as pf_lhs and identify's
 * multi-start for that seed), log-uniform in the box [p / f, p f] of every fitted
 * parameter or, with robust_cov, mapped through the normal quantiles and the Cholesky
 * factor of robust_logcov (correlated normal log p), clipped to the bounds. Every point
 * gets the design's solver tolerance. */
pf_status id_robust_points(const pf_params *base, const pf_id_spec *spec,
                           const pf_design_options *o, pf_params *pts, pf_error *err) {
  const int N = o->robust;
  for (int k = 0; k < N; k++) {
    pts[k] = *base;
    pts[k].solver.rtol = pts[k].solver.atol = o->sim_rtol;
  }
  if (N < 2) return PF_OK;
  const int np = spec->n;
  double *u = malloc((size_t)(N - 1) * (size_t)np * sizeof *u), L[PF_ID_MAXP * PF_ID_MAXP];
  int st = u ? PF_OK : pf_seterr(err, PF_ERR_NOMEM, "out of memory (robust points)");
  if (!st && o->robust_cov && chol_lower(o->robust_logcov, np, L))
    st = pf_seterr(err, PF_ERR_INVALID, "the covariance of the robust points is not positive definite");
  pf_rng rng;
  pf_rng_seed(&rng, o->seed, 0);
  if (!st) st = pf_lhs_unit(&rng, (size_t)(N - 1), (size_t)np, u, err); /* in (0, 1) */
  if (!st) {
    const double lf = log(o->robust_factor);
    for (int k = 0; k < N - 1; k++) {
      double zq[PF_ID_MAXP];
      for (int j = 0; j < np; j++) zq[j] = o->robust_cov ? gsl_cdf_ugaussian_Pinv(u[k * np + j]) : 0;
      for (int j = 0; j < np; j++) {
        double d = lf * (2 * u[k * np + j] - 1); /* log-uniform in the box */
        if (o->robust_cov) { /* normal with the given covariance of log p */
          d = 0;
          for (int i = 0; i <= j; i++) d += L[j * np + i] * zq[i];
        }
        const double v = pf_param_get(base, spec->idx[j]) * exp(d);
        pf_param_set(&pts[k + 1], spec->idx[j], fmin(fmax(v, spec->lo[j]), spec->hi[j]), NULL);
      }
    }
  }
  free(u);
  return st;
}

static int check_spec_positive(const pf_params *p, const pf_id_spec *spec, pf_error *err) {
  for (int j = 0; j < spec->n; j++)
    if (!(pf_param_get(p, spec->idx[j]) > 0))
      return pf_seterr(err, PF_ERR_INVALID,
                       "%s = %g: the design needs positive fitted parameters (relative information)",
                       pf_param_info(spec->idx[j])->name, pf_param_get(p, spec->idx[j]));
  return PF_OK;
}

pf_status pf_design_evaluate(const pf_params *p, const pf_id_spec *spec, const pf_run_data *exp,
                       const pf_design_options *oin, pf_design_eval *ev, double *trace_F,
                       double *trace_pmu, pf_error *err) {
  if (!p || !spec || !exp || !ev || !exp->time_s || !exp->alpha1_rad || exp->n < 2)
    return pf_seterr(err, PF_ERR_INVALID, "pf_design_evaluate: NULL argument or empty experiment");
  pf_design_options o;
  if (oin) o = *oin; else pf_design_default_options(&o);
  memset(ev, 0, sizeof *ev);
  memcpy(ev->idx, spec->idx, sizeof ev->idx);
  int st = check_spec_positive(p, spec, err);
  if (st) return st;
  sens_ws w;
  if ((st = sens_init(&w, spec, 1, 1, &o, exp->n, err))) return st;
  pf_params pt = *p;
  pt.solver.rtol = pt.solver.atol = o.sim_rtol;
  double *dFda = malloc(exp->n * sizeof *dFda);
  double M[PF_ID_MAXP * PF_ID_MAXP];
  if (!dFda) st = pf_seterr(err, PF_ERR_NOMEM, "out of memory");
  if (!st) st = sens_fd(&w, exp, &pt, err);
  double A[PF_ID_MAXP * PF_ID_MAXP];
  if (!st && fim_point(&w, 0, &o.noise, M, A, NULL, dFda))
    st = pf_seterr(err, PF_ERR_INVALID, "cannot create the model");
  if (!st) {
    fim_summary(M, spec->n, o.criterion, ev);
    fit_corr(A, spec->n, ev);
    memcpy(ev->idx, spec->idx, sizeof ev->idx);
    limits_point(&w, 0, ev);
    if (trace_F) memcpy(trace_F, w.F, exp->n * sizeof *trace_F);
    if (trace_pmu) memcpy(trace_pmu, w.pmu, exp->n * sizeof *trace_pmu);
  }
  free(dFda);
  sens_free(&w);
  return st;
}

/* ---------------------------------------------------------------- experiments */

static int exp_alloc(pf_run_data *e, size_t n, int with_vref, pf_error *err) {
  memset(e, 0, sizeof *e);
  e->n = n;
  e->time_s = malloc(n * sizeof(double));
  e->alpha1_rad = malloc(n * sizeof(double));
  e->vref_V = with_vref ? malloc(n * sizeof(double)) : NULL;
  if (!e->time_s || !e->alpha1_rad || (with_vref && !e->vref_V)) {
    pf_run_free(e);
    return pf_seterr(err, PF_ERR_NOMEM, "out of memory for the experiment");
  }
  snprintf(e->path, sizeof e->path, "experiment");
  return PF_OK;
}

pf_status pf_design_staircase(int levels, double v_lo, double v_hi, double hold_s, double alpha1_rad,
                        double rate_Hz, pf_run_data *exp, pf_error *err) {
  if (!exp || levels < 1 || !(hold_s > 0) || !(rate_Hz > 0) || !isfinite(v_lo) || !isfinite(v_hi))
    return pf_seterr(err, PF_ERR_INVALID, "pf_design_staircase: bad argument");
  const long per = lround(hold_s * rate_Hz);
  const size_t n = (size_t)(per * levels) + 1;
  int st = exp_alloc(exp, n, 1, err);
  if (st) return st;
  for (size_t i = 0; i < n; i++) {
    long k = (long)i / per;
    if (k >= levels) k = levels - 1;
    exp->time_s[i] = (double)i / rate_Hz;
    exp->alpha1_rad[i] = alpha1_rad;
    exp->vref_V[i] = levels > 1 ? v_lo + (v_hi - v_lo) * (double)k / (levels - 1) : v_lo;
  }
  snprintf(exp->path, sizeof exp->path, "staircase");
  return PF_OK;
}

/* The input family. Variables z in [0, 1]: K level values, K hold weights, and the angle
 * set-point when it is free (replay with a range). */
typedef struct family {
  int K, closed, free_alpha; /* free_alpha: number of optimised set-points (0 = fixed) */
  size_t n;
  long hmin;               /* samples */
  double rate, vlo, vhi, alo, ahi, ramp_s;
  const pf_model *m;       /* the base model, for the static force cap (may be NULL) */
  double max_force;
} family;

static int imin(int a, int b) { return a < b ? a : b; }

static int fam_nvars(const family *f) { return 2 * f->K + f->free_alpha; }

/* Set-point group of level k (replay with several set-points: consecutive levels share one). */
static int fam_group(const family *f, int k) { return f->free_alpha > 1 ? k * f->free_alpha / f->K : 0; }

static void fam_init(family *f, const pf_params *p, const pf_design_options *o) {
  memset(f, 0, sizeof *f);
  f->K = o->levels;
  f->closed = o->closed;
  f->free_alpha = (!o->closed && o->alpha1_hi_rad > o->alpha1_lo_rad) ? imin(o->setpoints, o->levels) : 0;
  f->n = n_samples(o);
  f->hmin = hold_samples(o);
  f->rate = o->rate_Hz;
  f->vlo = p->valve.V_min;
  /* the valve cannot exceed the pressure limit at steady state: no level above it */
  f->vhi = fmin(p->valve.V_max, o->max_pressure_Pa / p->valve.K_V);
  if (f->vhi < f->vlo) f->vhi = f->vlo;
  f->alo = o->alpha1_lo_rad;
  f->ahi = o->alpha1_hi_rad;
  f->ramp_s = o->ramp_s;
  f->max_force = o->max_force_N;
}

/* Top of the V_ref range at angle a: below the pressure limit and, at the base, below the
 * command whose steady muscle pressure (K_V V) gives the force limit statically, so that
 * most of the box is feasible (the limits are still checked on every simulation). */
static double fam_vtop(const family *f, double a) {
  if (!f->m) return f->vhi;
  const double KV = pf_model_params(f->m)->valve.K_V;
  double F;
  if (static_force(f->m, a, KV * f->vhi, &F) || fabs(F) <= f->max_force) return f->vhi;
  double lo = f->vlo, hi = f->vhi;
  for (int it = 0; it < 60; it++) {
    const double mid = 0.5 * (lo + hi);
    if (static_force(f->m, a, KV * mid, &F) || fabs(F) > f->max_force) hi = mid;
    else lo = mid;
  }
  return lo;
}

/* Start samples of the K levels (first[K] = n): every hold gets hmin samples plus a share
 * of the rest proportional to its weight (cumulative rounding, so the sum is exact). */
static void fam_bounds(const family *f, const double *z, long *first) {
  double W = 0;
  for (int k = 0; k < f->K; k++) W += 0.05 + z[f->K + k];
  const long extra = (long)f->n - (long)f->K * f->hmin;
  double cum = 0;
  long prev_c = 0;
  first[0] = 0;
  for (int k = 0; k < f->K; k++) {
    cum += 0.05 + z[f->K + k];
    const long c = k == f->K - 1 ? extra : lround(extra * cum / W);
    first[k + 1] = first[k] + f->hmin + (c - prev_c);
    prev_c = c;
  }
}

/* Set-point of level k (replay). */
static double fam_alpha(const family *f, const double *z, int k) {
  return f->free_alpha ? f->alo + (f->ahi - f->alo) * z[2 * f->K + fam_group(f, k)] : f->alo;
}

/* Writes the input of z into e (allocated for f->n samples). Replay: each level holds its
 * V_ref at its group's set-point; a new set-point is reached by a ramp of ramp_s at the
 * start of the group's first level. Closed: alpha_1 levels entered by ramps of ramp_s. */
static void fam_decode(const family *f, const double *z, pf_run_data *e) {
  long first[PF_DESIGN_MAXLEVELS + 1];
  fam_bounds(f, z, first);
  for (size_t i = 0; i < f->n; i++) e->time_s[i] = (double)i / f->rate;
  for (int k = 0; k < f->K; k++) {
    const double lev = f->closed ? f->alo + (f->ahi - f->alo) * z[k] : fam_alpha(f, z, k);
    const double prev = k == 0 ? lev : f->closed ? f->alo + (f->ahi - f->alo) * z[k - 1] : fam_alpha(f, z, k - 1);
    const double vtop = f->closed ? f->vhi : fam_vtop(f, fmax(lev, prev));
    for (long i = first[k]; i < first[k + 1]; i++) {
      const double u = fmin(1.0, (double)(i - first[k]) / (f->ramp_s * f->rate));
      e->alpha1_rad[i] = lev == prev ? lev : prev + (lev - prev) * u;
      if (!f->closed) e->vref_V[i] = f->vlo + (vtop - f->vlo) * z[k];
    }
  }
}

/* Start point: the levels evenly from the bottom to the top of the range (or, for replay
 * with the limits, up to 4 V, the hand-made staircase), equal holds, the mid angle. */
static void fam_start(const family *f, double *z) {
  const double amid = f->free_alpha ? 0.5 * (f->alo + f->ahi) : f->alo;
  const double vt = f->closed ? f->vhi : fam_vtop(f, amid);
  const double top = f->closed ? 1.0 : fmin(1.0, (4.0 - f->vlo) / fmax(vt - f->vlo, 1e-12));
  for (int k = 0; k < f->K; k++) {
    z[k] = top * (double)k / (f->K - 1);
    z[f->K + k] = 0.5;
  }
  for (int g = 0; g < f->free_alpha; g++) z[2 * f->K + g] = f->free_alpha > 1 ? (double)g / (f->free_alpha - 1) : 0.5;
}

/* ---------------------------------------------------------------- optimisation */

#define BAD_OBJ 1e6 /* objective of an input that cannot be simulated or has no information */

typedef struct dopt {
  const family *f;
  const pf_design_options *o;
  int np;
  sens_ws w;
  pf_params *pts;
  pf_run_data e;
  double *dFda;
  double zc[2 * PF_DESIGN_MAXLEVELS + 1]; /* cache of the last evaluation */
  int have_cache;
  double obj, g, gc, mean_crit;
  /* best inputs: [0] within the limits with the least excess over the correlation cap
   * (then the best criterion), [1] within the limits and the cap */
  double zbest[2][2 * PF_DESIGN_MAXLEVELS + 1], best_crit[2], best_excess;
  int have_best[2];
  int evals, budget, cancelled;
  double rho;
  nlopt_opt cur; /* the optimiser running (NULL between phases): a cancel stops it */
} dopt;

/* Mean criterion over the robust points and the worst relative limit violation g
 * (<= 0: every limit holds at every point). */
static void dopt_eval(dopt *D, const double *z) {
  const int nv = fam_nvars(D->f);
  /* cancelled: no more simulations (CRS2's initial population does not look at
   * nlopt_force_stop, so the stop below alone would leave it simulating to its budget) */
  if (D->cancelled) return;
  if (D->have_cache && !memcmp(z, D->zc, (size_t)nv * sizeof *z)) return;
  memcpy(D->zc, z, (size_t)nv * sizeof *z);
  D->have_cache = 1;
  fam_decode(D->f, z, &D->e);
  D->evals++;
  D->obj = BAD_OBJ;
  D->g = D->gc = 1.0;
  D->mean_crit = -INFINITY;
  if (sens_fd(&D->w, &D->e, D->pts, NULL) == PF_OK) {
    double sum = 0, g = -INFINITY, gc = -INFINITY;
    int ok = 1;
    for (int pt = 0; pt < D->o->robust && ok; pt++) {
      double M[PF_ID_MAXP * PF_ID_MAXP];
      pf_design_eval ev;
      double A[PF_ID_MAXP * PF_ID_MAXP];
      if (fim_point(&D->w, pt, &D->o->noise, M, A, NULL, D->dFda)) break;
      fim_summary(M, D->np, D->o->criterion, &ev);
      fit_corr(A, D->np, &ev);
      limits_point(&D->w, pt, &ev);
      ok = ev.ok;
      sum += ev.crit;
      g = fmax(g, fmax(ev.max_abs_force_N / D->o->max_force_N - 1, ev.max_pmu_Pa / D->o->max_pressure_Pa - 1));
      if (D->np > 1) gc = fmax(gc, ev.worst_corr - D->o->max_corr); /* identify's covariance sees the offsets */
    }
    if (ok) {
      D->mean_crit = sum / D->o->robust;
      D->obj = -D->mean_crit;
      D->g = g;
      D->gc = gc;
      const double ex = fmax(gc, 0);
      for (int b = 0; b < 2; b++) {
        const int better = !D->have_best[b] || (b == 0 && ex < D->best_excess) ||
                           ((b == 1 || ex == D->best_excess) && D->mean_crit > D->best_crit[b]);
        if (g <= 0 && (b == 0 || gc <= 0) && better) {
          D->have_best[b] = 1;
          D->best_crit[b] = D->mean_crit;
          if (b == 0) D->best_excess = ex;
          memcpy(D->zbest[b], z, (size_t)nv * sizeof *z);
        }
      }
    }
  }
  const int b = D->have_best[1] ? 1 : 0;
  if (D->o->progress &&
      D->o->progress(D->evals, D->budget, D->have_best[b] ? D->best_crit[b] : NAN, D->o->progress_user))
    D->cancelled = 1;
  /* every callback (objective and constraints of either phase) evaluates here: stop the
   * running optimiser at once, not after its budget (nlopt_force_stop on that handle) */
  if (D->cancelled && D->cur) nlopt_force_stop(D->cur);
}

static double obj_penalised(unsigned n, const double *z, double *grad, void *user) {
  (void)n;
  (void)grad;
  dopt *D = user;
  dopt_eval(D, z);
  return D->obj + D->rho * (fmax(0, D->g) + fmax(0, D->gc));
}

static double obj_plain(unsigned n, const double *z, double *grad, void *user) {
  (void)n;
  (void)grad;
  dopt *D = user;
  dopt_eval(D, z);
  return D->obj;
}

static double con_limits(unsigned n, const double *z, double *grad, void *user) {
  (void)n;
  (void)grad;
  dopt *D = user;
  dopt_eval(D, z);
  return D->g;
}

static double con_corr(unsigned n, const double *z, double *grad, void *user) {
  (void)n;
  (void)grad;
  dopt *D = user;
  dopt_eval(D, z);
  return D->gc;
}

/* The best input so far: within the correlation cap if one was found, else the one within
 * the limits that comes closest to the cap. Returns 0 if neither exists. */
static int dopt_best(const dopt *D, double *z) {
  const int b = D->have_best[1] ? 1 : 0;
  if (!D->have_best[b]) return 0;
  memcpy(z, D->zbest[b], (size_t)fam_nvars(D->f) * sizeof *z);
  return 1;
}

/* Global phase (CRS2-LM on the penalised criterion, the start in its population), then
 * the COBYLA polish with the limits as a constraint from the best feasible point. */
static int dopt_run(dopt *D, double *z) {
  const unsigned nv = (unsigned)fam_nvars(D->f);
  double lo[2 * PF_DESIGN_MAXLEVELS + 1], hi[2 * PF_DESIGN_MAXLEVELS + 1];
  for (unsigned i = 0; i < nv; i++) lo[i] = 0, hi[i] = 1;
  nlopt_srand(D->o->seed);
  double fval;
  if (D->o->global_evals > 0) {
    nlopt_opt g = nlopt_create(NLOPT_GN_CRS2_LM, nv);
    if (!g) return PF_ERR_NOMEM;
    nlopt_set_lower_bounds(g, lo);
    nlopt_set_upper_bounds(g, hi);
    nlopt_set_min_objective(g, obj_penalised, D);
    nlopt_set_maxeval(g, D->o->global_evals);
    double zg[2 * PF_DESIGN_MAXLEVELS + 1];
    memcpy(zg, z, nv * sizeof *z);
    D->cur = g;
    nlopt_optimize(g, zg, &fval);
    D->cur = NULL;
    nlopt_destroy(g);
    if (D->cancelled) return PF_ERR_CANCELLED;
  }
  const int have = dopt_best(D, z);
  if (D->o->local_evals > 0) {
    nlopt_opt l = nlopt_create(NLOPT_LN_COBYLA, nv);
    if (!l) return PF_ERR_NOMEM;
    nlopt_set_lower_bounds(l, lo);
    nlopt_set_upper_bounds(l, hi);
    /* from an infeasible start COBYLA would stall on the constraints: penalty instead */
    nlopt_set_min_objective(l, have ? obj_plain : obj_penalised, D);
    if (have) nlopt_add_inequality_constraint(l, con_limits, D, 1e-6);
    /* the cap also when no input met it yet: COBYLA then walks towards it */
    if (have && D->np > 1 && D->o->max_corr < 1) nlopt_add_inequality_constraint(l, con_corr, D, 1e-6);
    nlopt_set_maxeval(l, D->o->local_evals);
    nlopt_set_ftol_abs(l, 1e-7);
    /* first steps of about a tenth of a level range / hold weight */
    double dz[2 * PF_DESIGN_MAXLEVELS + 1];
    for (unsigned i = 0; i < nv; i++) dz[i] = 0.1;
    nlopt_set_initial_step(l, dz);
    double zl[2 * PF_DESIGN_MAXLEVELS + 1];
    memcpy(zl, z, nv * sizeof *z);
    D->cur = l;
    nlopt_optimize(l, zl, &fval);
    D->cur = NULL;
    nlopt_destroy(l);
    if (D->cancelled) return PF_ERR_CANCELLED;
  }
  return dopt_best(D, z) ? PF_OK : PF_ERR_INFEASIBLE;
}

static void dopt_free(dopt *D) {
  sens_free(&D->w);
  free(D->pts);
  free(D->dFda);
  pf_run_free(&D->e);
}

/* ---------------------------------------------------------------- what each level does */

/* Evaluates the designed input at the base with central differences: res->ev, the
 * predicted response and, per level, its share of every parameter's information and how
 * much of it ran with choked flow. */
static int analyse(const pf_params *base, const pf_id_spec *spec, const pf_design_options *o,
                   const family *f, const double *z, pf_design_result *res, pf_error *err) {
  const size_t n = f->n;
  const int np = spec->n;
  sens_ws w;
  int st = sens_init(&w, spec, 1, 1, o, n, err);
  if (st) return st;
  pf_params pt = *base;
  pt.solver.rtol = pt.solver.atol = o->sim_rtol;
  double *diag = malloc(n * (size_t)np * sizeof *diag), *dFda = malloc(n * sizeof *dFda);
  res->F_N = malloc(n * sizeof(double));
  res->pmu_Pa = malloc(n * sizeof(double));
  res->p1_Pa = malloc(n * sizeof(double));
  double M[PF_ID_MAXP * PF_ID_MAXP];
  if (!diag || !dFda || !res->F_N || !res->pmu_Pa || !res->p1_Pa)
    st = pf_seterr(err, PF_ERR_NOMEM, "out of memory");
  if (!st) st = sens_fd(&w, &res->exp, &pt, err);
  double A[PF_ID_MAXP * PF_ID_MAXP];
  if (!st && fim_point(&w, 0, &o->noise, M, A, diag, dFda)) st = pf_seterr(err, PF_ERR_INVALID, "model");
  if (!st) {
    fim_summary(M, np, o->criterion, &res->ev);
    fit_corr(A, np, &res->ev);
    memcpy(res->ev.idx, spec->idx, sizeof res->ev.idx);
    limits_point(&w, 0, &res->ev);
    memcpy(res->F_N, w.F, n * sizeof(double));
    memcpy(res->pmu_Pa, w.pmu, n * sizeof(double));
    memcpy(res->p1_Pa, w.p1, n * sizeof(double));
    long first[PF_DESIGN_MAXLEVELS + 1];
    fam_bounds(f, z, first);
    res->nseg = f->K;
    const double patm = base->environment.p_atm, b = base->flow.b;
    for (int k = 0; k < f->K; k++) {
      pf_design_segment *s = &res->seg[k];
      const long i0 = first[k], i1 = first[k + 1];
      s->t0_s = (double)i0 / f->rate;
      s->t1_s = (double)i1 / f->rate;
      s->vref_V = f->closed ? NAN : res->exp.vref_V[i0];
      s->alpha1_rad = f->closed ? f->alo + (f->ahi - f->alo) * z[k] : fam_alpha(f, z, k);
      s->pmu_end_Pa = res->pmu_Pa[i1 - 1];
      long nch = 0;
      for (long i = i0; i < i1; i++) {
        const double P1 = fmax(res->p1_Pa[i], 0) + patm, Pm = res->pmu_Pa[i] + patm;
        if (fmin(P1, Pm) / fmax(P1, Pm) <= b) nch++;
      }
      s->choked_frac = (double)nch / (double)(i1 - i0);
      for (int j = 0; j < np; j++) {
        double sj = 0;
        for (long i = i0; i < i1; i++) sj += diag[(size_t)i * (size_t)np + (size_t)j];
        s->info_share[j] = A[j * np + j] > 0 ? sj / A[j * np + j] : 0; /* of S^T W S */
      }
    }
  }
  free(diag);
  free(dFda);
  sens_free(&w);
  return st;
}

/* Sets up the optimisation workspace D for the family f and the robust points. */
static int dopt_init(dopt *D, const family *f, const pf_params *base, const pf_id_spec *spec,
                     const pf_design_options *o, pf_error *err) {
  memset(D, 0, sizeof *D);
  D->f = f;
  D->o = o;
  D->np = spec->n;
  D->rho = 100.0; /* per unit of relative violation: far above the criterion's range */
  D->budget = o->global_evals + o->local_evals;
  D->pts = malloc((size_t)o->robust * sizeof *D->pts);
  D->dFda = malloc(f->n * sizeof *D->dFda);
  if (!D->pts || !D->dFda) return pf_seterr(err, PF_ERR_NOMEM, "out of memory");
  int st = id_robust_points(base, spec, o, D->pts, err);
  if (!st) st = sens_init(&D->w, spec, o->robust, 0, o, f->n, err);
  if (!st) st = exp_alloc(&D->e, f->n, !f->closed, err);
  return st;
}

pf_status pf_design_optimize(const pf_params *base, const pf_id_spec *spec, const pf_design_options *oin,
                       pf_design_result *res, pf_error *err) {
  if (!res) return pf_seterr(err, PF_ERR_INVALID, "pf_design_optimize: NULL result");
  memset(res, 0, sizeof *res);
  if (!base || !spec) return pf_seterr(err, PF_ERR_INVALID, "pf_design_optimize: NULL argument");
  pf_design_options o;
  if (oin) o = *oin; else pf_design_default_options(&o);
  int st = pf_design_check_options(&o, base, err);
  if (!st) st = check_spec_positive(base, spec, err);
  if (st) return st;
  double L[PF_ID_MAXP * PF_ID_MAXP];
  if (o.robust_cov && chol_lower(o.robust_logcov, spec->n, L))
    return pf_seterr(err, PF_ERR_INVALID, "the robust covariance is not positive definite");
  const double t0 = pf_clock_s();
  family f;
  fam_init(&f, base, &o);
  pf_model *bm = pf_model_create(base, err);
  if (!bm) return err ? err->status : PF_ERR_INVALID;
  f.m = bm;
  dopt D;
  double z[2 * PF_DESIGN_MAXLEVELS + 1];
  if ((st = dopt_init(&D, &f, base, spec, &o, err))) goto done;
  fam_start(&f, z);
  /* the start must simulate: this is where a base the model cannot run is reported */
  fam_decode(&f, z, &D.e);
  if ((st = sens_fd(&D.w, &D.e, D.pts, err))) goto done;
  dopt_eval(&D, z);
  res->start_crit = D.mean_crit;
  st = dopt_run(&D, z);
  res->evals = D.evals;
  if (st == PF_ERR_CANCELLED) {
    pf_seterr(err, st, "design cancelled after %d evaluations", res->evals);
    goto done;
  }
  if (st == PF_ERR_INFEASIBLE) {
    pf_seterr(err, st,
              "no input of the family kept |F| < %g N and p_mu < %g kPa at every robust point "
              "(%d evaluations); lower the angle or raise the limits",
              o.max_force_N, o.max_pressure_Pa / 1e3, res->evals);
    goto done;
  }
  if (st) {
    pf_seterr(err, st, "NLopt failed (status %d)", st);
    goto done;
  }
  res->corr_met = D.have_best[1];
  res->robust_crit = D.best_crit[res->corr_met];
  res->feasible = 1;
  st = exp_alloc(&res->exp, f.n, !f.closed, err);
  if (!st) {
    fam_decode(&f, z, &res->exp);
    snprintf(res->exp.path, sizeof res->exp.path, "designed experiment");
    st = analyse(base, spec, &o, &f, z, res, err);
  }
done:
  dopt_free(&D);
  pf_model_destroy(bm);
  res->wall_s = pf_clock_s() - t0;
  if (st) pf_design_result_free(res);
  return st;
}

void pf_design_result_free(pf_design_result *res) {
  if (!res) return;
  pf_run_free(&res->exp);
  free(res->F_N);
  free(res->pmu_Pa);
  free(res->p1_Pa);
  res->F_N = res->pmu_Pa = res->p1_Pa = NULL;
}

/* ---------------------------------------------------------------- verification */

/* A recording of exp at truth: force + N(0, sigma_F), encoder angle quantised with a
 * random zero, muscle pressure + noise when that sensor exists. rec is allocated. */
static int make_recording(const pf_params *truth, const pf_run_data *exp, const pf_design_noise *nz,
                          gsl_rng *rng, pf_run_data *rec, pf_error *err) {
  const size_t n = exp->n;
  pf_params p = *truth;
  p.solver.rtol = p.solver.atol = 1e-10;
  pf_model *m = pf_model_create(&p, err);
  if (!m) return err ? err->status : PF_ERR_INVALID;
  pf_sim *s = pf_sim_create(n, err);
  int st = s ? pf_sim_set_input(s, n, exp->time_s, exp->alpha1_rad, exp->vref_V, err) : PF_ERR_NOMEM;
  if (!st) st = pf_simulate(m, s, err);
  if (!st) st = exp_alloc(rec, n, exp->vref_V != NULL, err);
  if (!st) {
    rec->force_N = malloc(n * sizeof(double));
    rec->pmu_Pa = nz->sigma_pmu_Pa > 0 ? malloc(n * sizeof(double)) : NULL;
    if (!rec->force_N || (nz->sigma_pmu_Pa > 0 && !rec->pmu_Pa))
      st = pf_seterr(err, PF_ERR_NOMEM, "out of memory");
  }
  if (!st) {
    const pf_trace *tr = pf_sim_trace(s);
    const double q = nz->sigma_alpha1_rad * sqrt(12.0), zero = q * gsl_rng_uniform(rng);
    for (size_t i = 0; i < n; i++) {
      rec->time_s[i] = exp->time_s[i];
      if (rec->vref_V) rec->vref_V[i] = exp->vref_V[i];
      rec->alpha1_rad[i] = q > 0 ? zero + q * floor((exp->alpha1_rad[i] - zero) / q + 0.5) : exp->alpha1_rad[i];
      rec->force_N[i] = tr->F_N[i] + gsl_ran_gaussian(rng, nz->sigma_force_N);
      if (rec->pmu_Pa) rec->pmu_Pa[i] = tr->pmu_Pa[i] + gsl_ran_gaussian(rng, nz->sigma_pmu_Pa);
    }
    snprintf(rec->path, sizeof rec->path, "simulated recording of the designed experiment");
  }
  pf_sim_destroy(s);
  pf_model_destroy(m);
  return st;
}

pf_status pf_design_run_verify(const pf_params *truth, const pf_params *start, const pf_id_spec *spec,
                         const pf_run_data *exp, const pf_design_options *oin, unsigned long seed,
                         pf_design_verify *v, pf_error *err) {
  if (!truth || !start || !spec || !exp || !v)
    return pf_seterr(err, PF_ERR_INVALID, "pf_design_run_verify: NULL argument");
  pf_design_options o;
  if (oin) o = *oin; else pf_design_default_options(&o);
  memset(v, 0, sizeof *v);
  pf_design_eval ev;
  int st = pf_design_evaluate(truth, spec, exp, &o, &ev, NULL, NULL, err);
  if (st) return st;
  for (int j = 0; j < spec->n; j++) v->pred_rse[j] = ev.rse[j];
  v->pred_worst_corr = ev.worst_corr;
  v->pred_worst_corr_fit = ev.worst_corr_fit;
  gsl_rng *rng = gsl_rng_alloc(gsl_rng_mt19937);
  if (!rng) return pf_seterr(err, PF_ERR_NOMEM, "out of memory");
  gsl_rng_set(rng, seed);
  pf_run_data rec;
  st = make_recording(truth, exp, &o.noise, rng, &rec, err);
  gsl_rng_free(rng);
  if (st) return st;
  pf_id_run run;
  memset(&run, 0, sizeof run);
  run.data = &rec;
  run.replay = exp->vref_V != NULL;
  run.params = *start;
  pf_id_options io;
  pf_id_default_options(&io);
  io.sigma_force_N = o.noise.sigma_force_N;
  io.sigma_pmu_Pa = o.noise.sigma_pmu_Pa;
  io.sigma_alpha1_rad = o.noise.sigma_alpha1_rad; /* identify's effective variance too */
  io.alpha1_step_rad = o.noise.sigma_alpha1_rad * sqrt(12.0);
  io.nthreads = o.nthreads;
  pf_id_spec sp = *spec;
  st = pf_identify(&run, 1, &sp, &io, &v->fit, err);
  if (!st)
    for (int j = 0; j < spec->n; j++) {
      v->truth[j] = pf_param_get(truth, spec->idx[j]);
      v->rel_err[j] = (v->fit.value[j] - v->truth[j]) / v->truth[j];
      v->z[j] = (v->fit.value[j] - v->truth[j]) / v->fit.se[j];
      v->z_pred[j] = v->rel_err[j] / v->pred_rse[j];
    }
  pf_run_free(&rec);
  return st;
}
