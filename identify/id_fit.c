/*
 * id_fit.c: the fit engine of pf_identify.h. Sets up the weighted least-squares problem
 * over one or more recorded runs (id_prob), evaluates residuals and Jacobians on
 * per-worker workspaces (id_lane), solves it with the Ceres shim (pf_lsq.h) from the given
 * start and from Latin hypercube starts (the project's one sampler, pf_random.h, seeded
 * by options.seed; starts run in parallel on options.nthreads workers, one lane per
 * worker, each start's result stored in its own slot so that the outcome is
 * bit-identical for any thread count), and hands the best
 * estimate to id_stats.c for covariance, diagnostics and verdict.
 *
 * Assumptions: the fitted parameters are REAL table entries shared by all runs; each run
 * keeps its own other parameters (contact angle, object stiffness). Every workspace
 * (the pf_sim of each run and worker, the residual and Jacobian buffers) is created
 * before the first solve; the callbacks still allocate: each simulation creates and
 * destroys the immutable pf_model of its parameter values (id_sim_run), and a
 * finite-difference Jacobian may start worker threads (pf_parallel_for). Such an
 * allocation failure fails the start with PF_ERR_NOMEM (id_lane.nomem), never silently.
 * A simulation failure returns non-zero from the callback (Ceres then rejects the step).
 * No global mutable state; nothing prints.
 */
#include "id_internal.h"
#include "pf_clock.h"
#include "pf_random.h"

#include <gsl/gsl_cdf.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

/* ---------------------------------------------------------------- variables */

double id_to_phys(const id_prob *P, int j, double x) {
  return P->logv[j] ? P->scale[j] * exp(x) : P->scale[j] * x;
}
double id_to_x(const id_prob *P, int j, double p) {
  if (P->logv[j]) return p > 0 ? (isfinite(p) ? log(p / P->scale[j]) : HUGE_VAL) : -HUGE_VAL;
  return p / P->scale[j];
}
double id_dpdx(const id_prob *P, int j, double x) {
  return P->logv[j] ? P->scale[j] * exp(x) : P->scale[j];
}

/* ---------------------------------------------------------------- problem and lanes */

void id_prob_free(id_prob *P) {
  free(P->base);
  free(P->w);
  P->base = NULL;
  P->w = NULL;
}

pf_status id_prob_init(id_prob *P, const pf_id_run *runs, int nruns, const pf_id_spec *spec,
                 const pf_id_options *o, pf_id_result *res, pf_error *err) {
  memset(P, 0, sizeof *P);
  P->runs = runs;
  P->nruns = nruns;
  P->n = spec->n;
  P->o = o;
  /* the model's forward sensitivities unless central differences are asked for */
  P->sens = o->jacobian != PF_ID_JAC_FD;
  /* central differences need fit_rtol everywhere; so does a coarse tolerance that is not
   * coarser */
  P->coarse_rtol = P->sens && o->coarse_rtol > o->fit_rtol && o->fit_rtol > 0 ? o->coarse_rtol : 0;
  for (int j = 0; j < spec->n; j++) {
    const double s = pf_param_get(&runs[0].params, spec->idx[j]);
    P->idx[j] = spec->idx[j];
    P->scale[j] = s != 0 ? fabs(s) : 1.0;
    /* log variables for strictly positive parameters: positivity for free and an even
     * treatment of factor-of-x errors in either direction */
    /* except fractions (range within [0, 1], e.g. the critical pressure ratio b): their
     * effect saturates instead of scaling, and a log variable bends the valley (on the
     * steps run b in log takes twice the iterations and stops short of the minimum) */
    const pf_param_desc *pd = pf_param_info(spec->idx[j]);
    const int fraction = pd && pd->lo == 0 && pd->hi == 1;
    P->logv[j] = o->log_params && spec->lo[j] > 0 && s > 0 && !fraction;
    P->xlo[j] = id_to_x(P, j, spec->lo[j]);
    P->xhi[j] = id_to_x(P, j, spec->hi[j]);
    if (res) {
      res->idx[j] = spec->idx[j];
      res->lo[j] = spec->lo[j];
      res->hi[j] = spec->hi[j];
      res->start[j] = s;
    }
  }
  P->base = malloc((size_t)nruns * sizeof *P->base);
  if (!P->base) return pf_seterr(err, PF_ERR_NOMEM, "out of memory");
  long m = 0;
  for (int k = 0; k < nruns; k++) {
    const pf_run_data *d = runs[k].data;
    P->base[k] = runs[k].params;
    if (o->fit_rtol > 0) P->base[k].solver.rtol = P->base[k].solver.atol = o->fit_rtol;
    P->off[k] = m;
    P->use_pmu[k] = d->pmu_Pa && o->sigma_pmu_Pa > 0;
    P->use_p1[k] = d->p1_Pa && o->sigma_p1_Pa > 0;
    m += (long)d->n * (1 + P->use_pmu[k] + P->use_p1[k]);
  }
  P->m = m;
  if (m <= P->n) {
    id_prob_free(P);
    return pf_seterr(err, PF_ERR_INVALID, "%ld residuals for %d parameters: no degrees of freedom",
                     m, P->n);
  }
  P->w = malloc((size_t)m * sizeof *P->w);
  if (!P->w) {
    id_prob_free(P);
    return pf_seterr(err, PF_ERR_NOMEM, "out of memory for %ld residuals", m);
  }
  /* plain weights until id_weights adds the angle error */
  for (int k = 0; k < nruns; k++) {
    const long n = (long)runs[k].data->n;
    double *w = P->w + P->off[k];
    for (long i = 0; i < n; i++) w[i] = 1.0 / o->sigma_force_N;
    w += n;
    if (P->use_pmu[k]) {
      for (long i = 0; i < n; i++) w[i] = 1.0 / o->sigma_pmu_Pa;
      w += n;
    }
    if (P->use_p1[k])
      for (long i = 0; i < n; i++) w[i] = 1.0 / o->sigma_p1_Pa;
  }
  return PF_OK;
}

void id_lane_free(id_lane *L) {
  if (L->sims)
    for (int i = 0; i < L->nthreads * L->P->nruns; i++) pf_sim_destroy(L->sims[i]);
  if (L->ssims)
    for (int i = 0; i < L->P->nruns; i++) pf_sim_destroy(L->ssims[i]);
  free(L->ssims);
  L->ssims = NULL;
  free(L->kbuf[0]);
  free(L->kbuf[1]);
  L->kbuf[0] = L->kbuf[1] = NULL;
  free(L->sims);
  free(L->rbuf);
  L->sims = NULL;
  L->rbuf = NULL;
}

pf_status id_lane_init(id_lane *L, const id_prob *P, int nthreads, pf_error *err) {
  memset(L, 0, sizeof *L);
  L->P = P;
  L->nthreads = nthreads < 1 ? 1 : nthreads;
  L->sims = calloc((size_t)(L->nthreads * P->nruns), sizeof *L->sims);
  L->ssims = P->sens ? calloc((size_t)P->nruns, sizeof *L->ssims) : NULL;
  L->rbuf = P->sens ? NULL : malloc((size_t)(2 * P->n) * (size_t)P->m * sizeof *L->rbuf);
  const int keep = P->o->starts == 1; /* several: the best start's lane depends on the schedule */
  for (int q = 0; q < 2 && keep; q++) L->kbuf[q] = malloc((size_t)(P->n + 1) * (size_t)P->m * sizeof(double));
  L->kacc = -1;
  if (!L->sims || (!P->sens && !L->rbuf) || (P->sens && !L->ssims) || (keep && (!L->kbuf[0] || !L->kbuf[1]))) {
    id_lane_free(L);
    return pf_seterr(err, PF_ERR_NOMEM, "out of memory for the fit workspace");
  }
  for (int k = 0; k < P->nruns; k++) {
    const pf_run_data *d = P->runs[k].data;
    for (int t = 0; t <= L->nthreads; t++) {
      if (t == L->nthreads && !P->sens) break;
      pf_error e2;
      pf_sim *s = pf_sim_create(d->n, &e2);
      *(t < L->nthreads ? &L->sims[t * P->nruns + k] : &L->ssims[k]) = s;
      int st = s ? pf_sim_set_input(s, d->n, d->time_s, d->alpha1_rad,
                                    P->runs[k].replay ? d->vref_V : NULL, &e2)
                 : PF_ERR_NOMEM;
      if (!st && t == L->nthreads) st = pf_sim_set_sensitivities(s, P->n, P->idx, &e2);
      if (st) {
        id_lane_free(L);
        return pf_seterr(err, st, "%s: %s", d->path, s ? e2.msg : "cannot create the simulation");
      }
    }
  }
  return PF_OK;
}

const pf_trace *id_lane_trace(const id_lane *L, int thread, int k) {
  return pf_sim_trace(L->sims[thread * L->P->nruns + k]);
}

/* ---------------------------------------------------------------- evaluation */

pf_status id_sim_run(const id_prob *P, pf_sim *s, int k, const double *x, double rtol, double *t_sim,
               int *ns, pf_error *err) {
  pf_params p = P->base[k];
  if (rtol > 0) p.solver.rtol = p.solver.atol = rtol;
  for (int j = 0; j < P->n; j++) {
    int st = pf_param_set(&p, P->idx[j], id_to_phys(P, j, x[j]), err);
    if (st) return st;
  }
  pf_error e2; /* its own record: err may be NULL, and the status matters (NOMEM) */
  pf_model *m = pf_model_create(&p, &e2);
  if (!m) return pf_seterr(err, e2.status, "%s", e2.msg);
  const double t0 = pf_clock_s();
  int st = pf_simulate(m, s, &e2);
  *t_sim += pf_clock_s() - t0;
  (*ns)++;
  pf_model_destroy(m);
  if (st) return pf_seterr(err, st, "%s: %s", P->runs[k].data->path, e2.msg);
  return PF_OK;
}

void id_residuals_of(const id_prob *P, int k, const pf_trace *tr, double *r) {
  const pf_run_data *d = P->runs[k].data;
  const size_t n = d->n;
  const double *w = P->w + P->off[k];
  double *rr = r + P->off[k];
  for (size_t i = 0; i < n; i++) rr[i] = (tr->F_N[i] - d->force_N[i]) * w[i];
  rr += n, w += n;
  if (P->use_pmu[k]) {
    for (size_t i = 0; i < n; i++) rr[i] = (tr->pmu_Pa[i] - d->pmu_Pa[i]) * w[i];
    rr += n, w += n;
  }
  if (P->use_p1[k])
    for (size_t i = 0; i < n; i++) rr[i] = (tr->p1_Pa[i] - d->p1_Pa[i]) * w[i];
}

static int eval_t(id_lane *L, int thread, const double *x, double *r, pf_error *err,
                  double *t_sim, int *ns) {
  const id_prob *P = L->P;
  for (int k = 0; k < P->nruns; k++) {
    int st = id_sim_run(P, L->sims[thread * P->nruns + k], k, x, L->rtol, t_sim, ns, err);
    if (st) return st;
    id_residuals_of(P, k, id_lane_trace(L, thread, k), r);
  }
  for (long i = 0; i < P->m; i++)
    if (!isfinite(r[i])) return pf_seterr(err, PF_ERR_NONFINITE, "non-finite residual %ld", i);
  return PF_OK;
}

pf_status id_eval(id_lane *L, int thread, const double *x, double *r, pf_error *err) {
  double t = 0;
  int ns = 0;
  int st = eval_t(L, thread, x, r, err, &t, &ns);
  L->sim_s += t;
  L->n_sims += ns;
  return st;
}

int id_res_cb(const double *x, double *r, void *user) {
  id_lane *L = user;
  L->n_res++;
  const int st = id_eval(L, 0, x, r, NULL);
  if (st == PF_ERR_NOMEM) L->nomem = 1;
  return st ? 1 : 0;
}

/* Item 0: r at x; item 2j+1: x + h e_j; item 2j+2: x - h e_j. */
static int jac_task(size_t item, int thread, void *user) {
  id_lane *L = user;
  double x[PF_ID_MAXP];
  memcpy(x, L->jx, (size_t)L->P->n * sizeof *x);
  double *r = L->jr;
  L->item_t[item] = 0;
  L->item_ns[item] = 0;
  if (item > 0) {
    const int j = (int)(item - 1) / 2;
    if (L->skip[item]) {
      L->item_st[item] = 0;
      return 0;
    }
    x[j] = (item % 2) ? L->xp[j] : L->xm[j];
    r = L->rbuf + (item - 1) * (size_t)L->P->m;
  }
  L->item_st[item] = eval_t(L, thread, x, r, NULL, &L->item_t[item], &L->item_ns[item]);
  return 0;
}

static int jac_task_perturbed(size_t item, int thread, void *user) {
  return jac_task(item + 1, thread, user);
}

void id_pin_guard(id_lane *L, int on) {
  const int nr = L->P->nruns;
  for (int k = 0; k < nr; k++) {
    const pf_guard_pin pin = on ? pf_guard_decision(pf_sim_get_stats(L->sims[k])) : PF_GUARD_PIN_NONE;
    for (int t = 0; t < L->nthreads; t++) pf_sim_pin_guard(L->sims[t * nr + k], pin, NULL);
  }
}

/* Central-difference columns from the perturbed residuals (one-sided where a perturbed
 * point failed or hit a bound, so that the Jacobian exists wherever the residuals do). */
static int fd_columns(id_lane *L, const double *x, const double *r, double *J) {
  const int n = L->P->n;
  const long m = L->P->m;
  for (int j = 0; j < n; j++) {
    int okp = L->skip[2 * j + 1] || !L->item_st[2 * j + 1];
    int okm = L->skip[2 * j + 2] || !L->item_st[2 * j + 2];
    if (!okp && !okm) return 1;
    const double *rp = (L->skip[2 * j + 1] || !okp) ? r : L->rbuf + (size_t)(2 * j) * m;
    const double *rm = (L->skip[2 * j + 2] || !okm) ? r : L->rbuf + (size_t)(2 * j + 1) * m;
    const double xp = okp ? L->xp[j] : x[j], xm = okm ? L->xm[j] : x[j];
    if (xp == xm) return 1;
    const double inv = 1.0 / (xp - xm);
    for (long i = 0; i < m; i++) J[i * n + j] = (rp[i] - rm[i]) * inv;
  }
  return 0;
}

static int jac_fd(id_lane *L, const double *x, double *r, double *J) {
  const id_prob *P = L->P;
  const int n = P->n;
  L->jx = x;
  L->jr = r;
  L->skip[0] = 0;
  for (int j = 0; j < n; j++) {
    const double h = P->o->diff_step * (P->logv[j] ? 1.0 : fmax(fabs(x[j]), 1e-3));
    double xp = x[j] + h, xm = x[j] - h;
    /* one-sided at a bound: the model may not accept values beyond it */
    if (xp > P->xhi[j]) xp = x[j];
    if (xm < P->xlo[j]) xm = x[j];
    if (xp == xm) return 1;
    L->xp[j] = xp;
    L->xm[j] = xm;
    L->skip[2 * j + 1] = (xp == x[j]);
    L->skip[2 * j + 2] = (xm == x[j]);
  }
  /* the central run first: the perturbed runs of each recorded run repeat its accuracy
   * guard decision (pf_sim_pin_guard), else a pair on both sides of a refinement would
   * mix two solver settings and a column be off by the unrefined run's error over 2h */
  const size_t items = (size_t)(2 * n + 1);
  jac_task(0, 0, L);
  int st = PF_OK;
  for (int k = 0; k < P->nruns; k++)
    L->jac_pin[k] = L->item_st[0] ? PF_GUARD_PIN_NONE : pf_guard_decision(pf_sim_get_stats(L->sims[k]));
  if (!L->item_st[0]) {
    id_pin_guard(L, 1);
    st = pf_parallel_for(items - 1, L->nthreads, jac_task_perturbed, L, NULL, NULL);
    id_pin_guard(L, 0);
  } else {
    for (size_t i = 1; i < items; i++) L->item_t[i] = 0, L->item_ns[i] = 0, L->item_st[i] = 0;
  }
  L->n_jac++;
  for (size_t i = 0; i < items; i++) {
    L->sim_s += L->item_t[i];
    L->n_sims += L->item_ns[i];
    if (L->item_st[i] == PF_ERR_NOMEM) L->nomem = 1;
  }
  if (st == PF_ERR_NOMEM) L->nomem = 1;
  if (st != PF_OK || L->item_st[0]) return 1;
  return fd_columns(L, x, r, J);
}

/* Residuals and Jacobian from one simulation per run with forward sensitivities:
 * J[row][j] = w_row d y_row / d p_j  dp_j/dx_j. */
static int jac_sens(id_lane *L, const double *x, double *r, double *J) {
  const id_prob *P = L->P;
  const int n = P->n;
  L->n_jac++;
  for (int k = 0; k < P->nruns; k++) {
    double t = 0;
    int ns = 0;
    const int st = id_sim_run(P, L->ssims[k], k, x, L->rtol, &t, &ns, NULL);
    L->sim_s += t;
    L->n_sims += ns;
    L->jac_pin[k] = st ? PF_GUARD_PIN_NONE : pf_guard_decision(pf_sim_get_stats(L->ssims[k]));
    if (st == PF_ERR_NOMEM) L->nomem = 1; /* a failure of the run, not of this point */
    if (st) return 1;
    id_residuals_of(P, k, pf_sim_trace(L->ssims[k]), r);
    const long T = (long)P->runs[k].data->n;
    const int outs[3] = {PF_OUT_F, P->use_pmu[k] ? PF_OUT_PMU : PF_OUT_P1, PF_OUT_P1};
    const int nch = 1 + P->use_pmu[k] + P->use_p1[k];
    for (int c = 0; c < nch; c++)
      for (int j = 0; j < n; j++) {
        const double *S = pf_sim_sensitivity(L->ssims[k], outs[c], j);
        if (!S) return 1;
        const double f = id_dpdx(P, j, x[j]);
        for (long i = 0; i < T; i++) {
          const long row = P->off[k] + c * T + i;
          J[row * n + j] = P->w[row] * S[i] * f;
        }
      }
  }
  for (long i = 0; i < P->m * n; i++)
    if (!isfinite(J[i])) return 1;
  for (long i = 0; i < P->m; i++)
    if (!isfinite(r[i])) return 1;
  return 0;
}

/* Keeps the evaluation (x, r, J, jac_pin) just made in the slot that does not hold the
 * accepted point's. */
static void jac_keep(id_lane *L, const double *x, const double *r, const double *J) {
  const id_prob *P = L->P;
  const int q = L->kacc == 0 ? 1 : 0;
  if (!L->kbuf[q]) return;
  const size_t mn = (size_t)P->m * (size_t)P->n;
  memcpy(L->kbuf[q], J, mn * sizeof *J);
  memcpy(L->kbuf[q] + mn, r, (size_t)P->m * sizeof *r);
  memcpy(L->kx[q], x, (size_t)P->n * sizeof *x);
  memcpy(L->kpin[q], L->jac_pin, sizeof L->kpin[q]);
  L->krtol[q] = L->rtol;
  L->kok[q] = 1;
  L->klast = q;
}

/* The solver accepted x (an iteration callback): the last evaluation is kept if it was there. */
static void jac_accepted(id_lane *L, const double *x) {
  const int q = L->klast;
  if (L->kbuf[q] && L->kok[q] && memcmp(L->kx[q], x, (size_t)L->P->n * sizeof *x) == 0) L->kacc = q;
}

int id_jac_cb(const double *x, double *r, double *J, void *user) {
  id_lane *L = user;
  if (!J) return id_res_cb(x, r, user);
  const int st = L->P->sens ? jac_sens(L, x, r, J) : jac_fd(L, x, r, J);
  if (st == 0) jac_keep(L, x, r, J);
  return st;
}

int id_jac_at(id_lane *L, const double *x, double *r, double *J) {
  const id_prob *P = L->P;
  const size_t mn = (size_t)P->m * (size_t)P->n;
  for (int i = 0; i < 2; i++) {
    const int q = i == 0 ? L->kacc : L->klast;
    if (q < 0 || !L->kbuf[q] || !L->kok[q] || L->krtol[q] != L->rtol ||
        memcmp(L->kx[q], x, (size_t)P->n * sizeof *x) != 0)
      continue;
    memcpy(J, L->kbuf[q], mn * sizeof *J);
    memcpy(r, L->kbuf[q] + mn, (size_t)P->m * sizeof *r);
    memcpy(L->jac_pin, L->kpin[q], sizeof L->jac_pin);
    return 0;
  }
  return id_jac_cb(x, r, J, L);
}

/* ---------------------------------------------------------------- starts */

static int iter_cb(const pf_lsq_iter *it, void *user) {
  id_lane *L = user;
  if (it->iteration == 0 || it->step_is_successful) jac_accepted(L, it->x);
  if (!L->call_iter) {
    if (L->stop && atomic_load(L->stop)) return L->cancelled = 1;
    return 0;
  }
  if (!L->P->o->iter_cb) return 0;
  pf_lsq_iter i2 = *it; /* one count over both phases */
  i2.iteration += L->it_offset;
  int stop = L->P->o->iter_cb(L->start, L->nstarts, &i2, L->P->o->iter_user);
  if (stop) L->cancelled = 1;
  return stop;
}

static int check_options(const pf_id_options *o, pf_error *err) {
  if (!(o->sigma_force_N > 0) || !isfinite(o->sigma_force_N))
    return pf_seterr(err, PF_ERR_INVALID, "sigma of force_N = %g N: expected > 0", o->sigma_force_N);
  if (!(o->sigma_pmu_Pa >= 0) || !isfinite(o->sigma_pmu_Pa) || !(o->sigma_p1_Pa >= 0) ||
      !isfinite(o->sigma_p1_Pa))
    return pf_seterr(err, PF_ERR_INVALID, "pressure sigmas must be >= 0 Pa (0 = channel unused)");
  if (!(isnan(o->sigma_alpha1_rad) || (o->sigma_alpha1_rad >= 0 && isfinite(o->sigma_alpha1_rad))) ||
      !(isnan(o->alpha1_step_rad) || (o->alpha1_step_rad >= 0 && isfinite(o->alpha1_step_rad))))
    return pf_seterr(err, PF_ERR_INVALID, "angle error: sigma and step must be >= 0 rad (NaN = from the header)");
  if (o->starts < 1 || o->starts > PF_ID_MAXSTARTS)
    return pf_seterr(err, PF_ERR_INVALID, "starts = %d: expected 1..%d", o->starts, PF_ID_MAXSTARTS);
  if (!(o->diff_step > 0 && o->diff_step < 0.1))
    return pf_seterr(err, PF_ERR_INVALID, "diff_step = %g: expected in (0, 0.1)", o->diff_step);
  if (!(o->lhs_factor > 1))
    return pf_seterr(err, PF_ERR_INVALID, "lhs_factor = %g: expected > 1", o->lhs_factor);
  if (!(o->fit_rtol >= 0 && o->fit_rtol < 0.1))
    return pf_seterr(err, PF_ERR_INVALID, "fit_rtol = %g: expected 0 or in (0, 0.1)", o->fit_rtol);
  if (!(o->coarse_rtol >= 0 && o->coarse_rtol < 0.1))
    return pf_seterr(err, PF_ERR_INVALID, "coarse_rtol = %g: expected 0 or in (0, 0.1)", o->coarse_rtol);
  if (!(o->coarse_function_tolerance >= 0 && o->coarse_function_tolerance < 1))
    return pf_seterr(err, PF_ERR_INVALID, "coarse_function_tolerance = %g: expected in [0, 1)",
                     o->coarse_function_tolerance);
  if (!(o->polish_trust_region > 0) || !isfinite(o->polish_trust_region))
    return pf_seterr(err, PF_ERR_INVALID, "polish_trust_region = %g: expected a finite value > 0",
                     o->polish_trust_region);
  if (o->loss != PF_LSQ_LOSS_NONE && !(o->loss_scale > 0))
    return pf_seterr(err, PF_ERR_INVALID, "robust loss scale %g: expected > 0", o->loss_scale);
  if (o->input_draws < 0 || o->input_draws > 10000 || o->hac_lag < 0 ||
      !(o->hac_lag_max_frac > 0 && o->hac_lag_max_frac <= 0.5))
    return pf_seterr(err, PF_ERR_INVALID, "input_draws = %d (0..10000), hac_lag = %d (>= 0), "
                     "hac_lag_max_frac = %g (in (0, 0.5])", o->input_draws, o->hac_lag,
                     o->hac_lag_max_frac);
  if (!(o->misfit_alpha > 0 && o->misfit_alpha < 0.5) || !(o->autocorr_limit > 0) ||
      !(o->fail_s2_factor > 1) || !(o->fail_range > 1) || !(o->nonlin_limit >= 0 && o->nonlin_limit < 1) ||
      !(o->nonlin_refine > 1))
    return pf_seterr(err, PF_ERR_INVALID, "misfit_alpha in (0, 0.5), autocorr_limit > 0, "
                                          "fail_s2_factor > 1, fail_range > 1, nonlin_limit in "
                                          "[0, 1) and nonlin_refine > 1 expected");
  return PF_OK;
}

/* The multi-start points: the project's one Latin hypercube (pf_lhs_unit, stream 0 of the
 * seed: the same strata as pf_lhs and the design's robust points for that seed), L points
 * mapped into the sampling box of each parameter (log-uniform where it spans more than a
 * factor 2), in scaled variables, clipped to the bounds. pts: L * n, also the
 * sampler's workspace (no allocation). PF_OK or PF_ERR_INVALID (no start beyond the
 * first may then be used). */
static int lhs_points(const id_prob *P, const pf_id_result *res, int L, unsigned long seed,
                      double *pts /* L * n */, pf_error *err) {
  pf_rng rng;
  pf_rng_seed(&rng, seed, 0);
  int st = pf_lhs_unit(&rng, (size_t)L, (size_t)P->n, pts, err);
  if (st) return st;
  const double f = P->o->lhs_factor;
  for (int j = 0; j < P->n; j++) {
    const double s = res->start[j], lo = res->lo[j], hi = res->hi[j];
    double blo, bhi;
    if (s > 0) {
      blo = fmax(lo, s / f);
      bhi = fmin(hi, s * f);
    } else {
      const double w = s != 0 ? (f - 1) * fabs(s) : 1.0;
      blo = fmax(lo, s - w);
      bhi = fmin(hi, s + w);
    }
    const int logu = blo > 0 && bhi / blo > 2;
    for (int k = 0; k < L; k++) {
      const double u = pts[k * P->n + j];
      const double v = logu ? exp(log(blo) + u * (log(bhi) - log(blo))) : blo + u * (bhi - blo);
      pts[k * P->n + j] = fmin(fmax(id_to_x(P, j, v), P->xlo[j]), P->xhi[j]);
    }
  }
  return PF_OK;
}

/* The multi-start: one lane (and one pf_lsq with its options) per worker. */
typedef struct ms_ctx {
  const id_prob *P;
  id_lane *lanes;
  pf_lsq **lsq;
  const pf_lsq_options *lo; /* per lane (iter_user = the lane) */
  const double *pts;        /* nstarts * n scaled start points */
  double *xend;             /* nstarts * n */
  pf_id_start *st;          /* result slots */
  pf_lsq_summary *sum;      /* per start */
  char (*msg)[PF_ERRMSG_LEN];
  atomic_int cancelled; /* raised by starts_progress (calling thread) and start_task (workers) */
  const pf_id_options *o;
} ms_ctx;

/* Phase 1 (only with coarse_rtol): the fit with simulations at the coarse tolerance, a
 * third of the cost each, to the coarse minimum; phase 2: from there at fit_rtol. Near
 * the minimum Gauss-Newton needs a few steps, so phase 2 starts with a wide trust region
 * (Ceres' default), not the cautious one for a far start. One summary for both. */
static int solve_phases(ms_ctx *c, int thread, double *x, pf_lsq_summary *sum, pf_error *err) {
  id_lane *L = &c->lanes[thread];
  L->it_offset = 0;
  L->rtol = 0;
  if (!(c->P->coarse_rtol > 0)) return pf_lsq_solve(c->lsq[thread], &c->lo[thread], x, sum, err);
  L->rtol = c->P->coarse_rtol;
  pf_lsq_summary s1;
  pf_lsq_options o1 = c->lo[thread];
  o1.function_tolerance = fmax(o1.function_tolerance, c->o->coarse_function_tolerance);
  int st = pf_lsq_solve(c->lsq[thread], &o1, x, &s1, err);
  L->rtol = 0;
  if (st != PF_OK && st != PF_ERR_NOCONVERGE) {
    *sum = s1;
    return st;
  }
  pf_lsq_options o2 = c->lo[thread];
  o2.initial_trust_region_radius = c->o->polish_trust_region;
  o2.max_iterations = o2.max_iterations > s1.iterations ? o2.max_iterations - s1.iterations : 1;
  L->it_offset = s1.iterations;
  st = pf_lsq_solve(c->lsq[thread], &o2, x, sum, err);
  sum->initial_cost = s1.initial_cost;
  sum->iterations += s1.iterations;
  sum->successful_steps += s1.successful_steps;
  sum->unsuccessful_steps += s1.unsuccessful_steps;
  sum->residual_evaluations += s1.residual_evaluations;
  sum->jacobian_evaluations += s1.jacobian_evaluations;
  sum->total_time_s += s1.total_time_s;
  return st;
}

static int start_task(size_t k, int thread, void *user) {
  ms_ctx *c = user;
  const id_prob *P = c->P;
  const int n = P->n;
  pf_id_start *s = &c->st[k];
  double *x = c->xend + k * (size_t)n;
  memcpy(x, c->pts + k * (size_t)n, (size_t)n * sizeof *x);
  s->cost = INFINITY;
  for (int j = 0; j < n; j++) {
    s->x0[j] = id_to_phys(P, j, x[j]);
    s->value[j] = NAN;
  }
  if (c->cancelled) { /* a serial run after a cancel: not started */
    s->status = PF_ERR_CANCELLED;
    snprintf(c->msg[k], PF_ERRMSG_LEN, "not run (cancelled)");
    return 0;
  }
  for (int j = 0; j < n; j++)
    if (!isfinite(x[j])) {
      s->status = PF_ERR_INVALID;
      snprintf(c->msg[k], PF_ERRMSG_LEN, "start point not finite");
      return 0;
    }
  c->lanes[thread].start = (int)k;
  c->lanes[thread].nomem = 0;
  c->lanes[thread].kok[0] = c->lanes[thread].kok[1] = 0;
  c->lanes[thread].kacc = -1;
  pf_error e2;
  s->status = solve_phases(c, thread, x, &c->sum[k], &e2);
  if (c->lanes[thread].nomem && s->status != PF_ERR_CANCELLED) {
    s->status = pf_seterr(&e2, PF_ERR_NOMEM, "out of memory while evaluating the model");
  }
  s->iterations = c->sum[k].iterations;
  s->termination = c->sum[k].termination;
  if (s->status != PF_OK) snprintf(c->msg[k], PF_ERRMSG_LEN, "%s", e2.msg);
  if (s->status == PF_OK || s->status == PF_ERR_NOCONVERGE || s->status == PF_ERR_CANCELLED)
    for (int j = 0; j < n; j++) s->value[j] = id_to_phys(P, j, x[j]);
  if (s->status == PF_OK) s->cost = c->sum[k].final_cost;
  if (s->status == PF_ERR_CANCELLED || c->lanes[thread].cancelled) c->cancelled = 1;
  return 0;
}

static int starts_progress(size_t done, size_t total, void *user) {
  ms_ctx *c = user;
  if (c->o->starts_cb && c->o->starts_cb((int)done, (int)total, c->o->starts_user)) {
    c->cancelled = 1;
    return 1;
  }
  return 0;
}

static void lsq_options(const pf_id_options *o, pf_lsq_options *lo) {
  pf_lsq_default_options(lo);
  lo->max_iterations = o->max_iterations;
  lo->function_tolerance = o->function_tolerance;
  lo->gradient_tolerance = o->gradient_tolerance;
  lo->parameter_tolerance = o->parameter_tolerance;
  lo->initial_trust_region_radius = o->initial_trust_region;
  lo->loss = o->loss;
  lo->loss_scale = o->loss_scale;
  lo->iter_cb = iter_cb;
  /* A few more failed evaluations in a row than Ceres' 5: far starts may cross regions
   * where the model cannot be simulated. */
  lo->max_consecutive_invalid_steps = 10;
}

/* The best start (lowest cost among those that finished) and who reached it. */
static int pick_best(const id_prob *P, const ms_ctx *c, double *best_x, pf_id_result *res,
                     pf_error *err) {
  const int ns = P->o->starts, n = P->n;
  double best = INFINITY;
  res->nstarts = ns;
  for (int k = 0; k < ns; k++) /* memory ran out: the result would depend on where */
    if (c->st[k].status == PF_ERR_NOMEM)
      return pf_seterr(err, PF_ERR_NOMEM, "start %d: %s", k + 1, c->msg[k]);
  for (int k = 0; k < ns; k++) {
    if (c->st[k].status != PF_OK) continue;
    res->starts_ok++;
    if (c->st[k].cost < best) {
      best = c->st[k].cost;
      res->best_start = k;
    }
  }
  if (res->best_start < 0) {
    res->summary = c->sum[0];
    res->solve_status = c->st[0].status;
    return pf_seterr(err, PF_ERR_NOCONVERGE, "no start converged (%d tried); start 1: %.900s", ns,
                     c->msg[0]);
  }
  for (int k = 0; k < ns; k++) {
    c->st[k].at_best = c->st[k].status == PF_OK && c->st[k].cost <= best * (1 + P->o->best_rtol) + 1e-300;
    res->starts_at_best += c->st[k].at_best;
  }
  const int b = res->best_start;
  memcpy(best_x, c->xend + (size_t)b * (size_t)n, (size_t)n * sizeof *best_x);
  res->summary = c->sum[b];
  res->solve_status = c->st[b].status;
  return PF_OK;
}

/* Runs every start (in parallel when there are several lanes); fills res->starts and the
 * best point; PF_OK, PF_ERR_NOCONVERGE, PF_ERR_CANCELLED or PF_ERR_NOMEM. */
static int run_starts(const id_prob *P, id_lane *lanes, int nlanes, const double *pts,
                      double *best_x, pf_id_result *res, pf_error *err) {
  const pf_id_options *o = P->o;
  const int n = P->n, ns = o->starts;
  pf_lsq *lsq[PF_ID_MAXSTARTS] = {0};
  pf_lsq_options *lo = malloc((size_t)nlanes * sizeof *lo);
  double *xend = malloc((size_t)ns * (size_t)n * sizeof *xend);
  pf_lsq_summary *sum = calloc((size_t)ns, sizeof *sum);
  char(*msg)[PF_ERRMSG_LEN] = calloc((size_t)ns, sizeof *msg);
  int st = (xend && msg && sum && lo) ? PF_OK : pf_seterr(err, PF_ERR_NOMEM, "out of memory");
  for (int t = 0; !st && t < nlanes; t++) {
    lsq_options(o, &lo[t]);
    lo[t].iter_user = &lanes[t];
    lanes[t].nstarts = ns;
    lanes[t].call_iter = nlanes == 1;
    lsq[t] = pf_lsq_create(n, (int)P->m, id_res_cb, &lanes[t]);
    if (!lsq[t]) {
      st = pf_seterr(err, PF_ERR_NOMEM, "cannot create the least-squares problem");
      break;
    }
    pf_lsq_set_jacobian(lsq[t], id_jac_cb);
    /* A sensitivity Jacobian comes with the residuals from the same simulation (about 3.5
     * plain ones): cheaper at every trial point than a residual-only simulation there
     * and another with sensitivities once the step is accepted, unless more than ~30 %
     * of the steps fail. Central differences (13 simulations) only at accepted points. */
    pf_lsq_set_jacobian_lazy(lsq[t], !P->sens);
    if (pf_lsq_set_bounds(lsq[t], P->xlo, P->xhi) != PF_OK)
      st = pf_seterr(err, PF_ERR_INVALID, "%s", pf_lsq_errmsg(lsq[t]));
  }
  if (!st) {
    ms_ctx c = {P, lanes, lsq, lo, pts, xend, res->starts, sum, msg, 0, o};
    for (int t = 0; t < nlanes; t++) lanes[t].stop = nlanes > 1 ? &c.cancelled : NULL;
    st = pf_parallel_for((size_t)ns, nlanes, start_task, &c, nlanes > 1 ? starts_progress : NULL, &c);
    for (int t = 0; t < nlanes; t++) lanes[t].stop = NULL; /* c ends here */
    if (st == PF_ERR_CANCELLED || atomic_load(&c.cancelled)) {
      st = pf_seterr(err, PF_ERR_CANCELLED, "identification cancelled by the callback");
      for (int k = 0; k < ns; k++)
        if (res->starts[k].status == PF_ERR_CANCELLED || k == ns - 1) {
          for (int j = 0; j < n; j++) res->value[j] = res->starts[k].value[j];
          res->summary = sum[k];
          res->solve_status = PF_ERR_CANCELLED;
          res->nstarts = k + 1;
          break;
        }
    } else if (st) {
      st = pf_seterr(err, st, "cannot run the starts: %s", pf_strerror(st));
    } else {
      st = pick_best(P, &c, best_x, res, err);
    }
  }
  for (int t = 0; t < nlanes; t++) pf_lsq_destroy(lsq[t]);
  free(xend);
  free(sum);
  free(msg);
  free(lo);
  return st;
}

/* ---------------------------------------------------------------- pf_identify */

static void res_init(pf_id_result *res) {
  memset(res, 0, sizeof *res);
  for (int j = 0; j < PF_ID_MAXP; j++) {
    res->se[j] = res->ci_lo[j] = res->ci_hi[j] = res->rse[j] = res->corr_abs[j] = NAN;
    res->se_classic[j] = res->input_var_share[j] = res->nonlin[j] = res->nonlin_at[j] = NAN;
    res->corr_with[j] = -1;
    res->sv_min_dir[j] = NAN;
  }
  res->sv_ratio = NAN;
  res->hac_edf = INFINITY;
  res->tcrit = res->cost = res->s2 = res->rmse_force_N = NAN;
  res->s2_expected = res->s2_lo = res->s2_hi = NAN;
  res->best_start = -1;
  res->verdict = PF_ID_VERDICT_FAILED;
}

static int check_runs(const pf_id_run *runs, int nruns, const pf_id_spec *spec, pf_error *err) {
  if (!runs || !spec || nruns < 1 || nruns > PF_ID_MAXRUNS)
    return pf_seterr(err, PF_ERR_INVALID, "pf_identify: need 1..%d runs and a fit set", PF_ID_MAXRUNS);
  for (int k = 0; k < nruns; k++) {
    const pf_run_data *d = runs[k].data;
    if (!d) return pf_seterr(err, PF_ERR_INVALID, "pf_identify: run %d has no data", k);
    if (!d->force_N)
      return pf_seterr(err, PF_ERR_INVALID, "%s: no force_N column: identify needs a measured force",
                       d->path);
    if (runs[k].replay && !d->vref_V)
      return pf_seterr(err, PF_ERR_INVALID,
                       "%s: replay drive needs a vref_V column (the recorded valve command)", d->path);
  }
  return pf_id_spec_check(spec, &runs[0].params, err);
}

/* Per-run quality from the weighted residuals at the estimate (unweighted again). */
static void quality_from_res(const id_prob *P, int k, const double *r, pf_id_quality *q) {
  const pf_run_data *d = P->runs[k].data;
  const size_t n = d->n;
  const double *rr = r + P->off[k], *w = P->w + P->off[k];
  double se = 0, mx = 0, mean = 0, var = 0;
  for (size_t i = 0; i < n; i++) mean += d->force_N[i];
  mean /= (double)n;
  for (size_t i = 0; i < n; i++) {
    const double e = rr[i] / w[i];
    se += e * e;
    mx = fmax(mx, fabs(e));
    var += (d->force_N[i] - mean) * (d->force_N[i] - mean);
  }
  q->n = n;
  q->rmse_N = sqrt(se / (double)n);
  q->max_abs_N = mx;
  q->nrmse_fit_pct = var > 0 ? 100.0 * (1.0 - sqrt(se / var)) : NAN;
  q->rmse_pmu_Pa = q->rmse_p1_Pa = NAN;
  rr += n, w += n;
  for (int c = 0; c < 2; c++) {
    if (!(c == 0 ? P->use_pmu[k] : P->use_p1[k])) continue;
    double s = 0;
    for (size_t i = 0; i < n; i++) s += (rr[i] / w[i]) * (rr[i] / w[i]);
    *(c == 0 ? &q->rmse_pmu_Pa : &q->rmse_p1_Pa) = sqrt(s / (double)n);
    rr += n, w += n;
  }
}

/* Fit statistics at the estimate x (r = residuals there). */
static int finish(const id_prob *P, id_lane *L, const double *x, double *r, pf_id_result *res,
                  pf_error *err) {
  const long m = P->m;
  const int n = P->n;
  double ss = 0, ssF = 0;
  long nF = 0;
  for (long i = 0; i < m; i++) ss += r[i] * r[i];
  res->cost = res->summary.final_cost;
  res->s2 = ss / (double)(m - n);
  for (int k = 0; k < P->nruns; k++) {
    quality_from_res(P, k, r, &res->run[k]);
    /* worker 0 holds the simulations at the estimate (the caller's id_eval at x) until
     * the Jacobian below re-simulates */
    res->guard[k] = pf_sim_get_stats(L->sims[k])->guard;
    res->guard_target_N[k] = PF_GUARD_TARGET_ATOL * P->base[k].solver.atol;
    res->nguard_warned += (res->guard[k] & PF_GUARD_WARN) != 0;
    ssF += res->run[k].rmse_N * res->run[k].rmse_N * (double)res->run[k].n;
    nF += (long)res->run[k].n;
  }
  res->rmse_force_N = sqrt(ssF / (double)nF);
  res->tcrit = gsl_cdf_tdist_Pinv(0.975, (double)(m - n));
  double *J = malloc((size_t)m * (size_t)n * sizeof *J);
  if (!J) return pf_seterr(err, PF_ERR_NOMEM, "out of memory for the Jacobian");
  int st = PF_OK;
  L->nomem = 0;
  const int jf = id_jac_at(L, x, r, J);
  if (L->nomem) { /* out of memory is a failure, not "no covariance" or one-sided columns */
    free(J);
    return pf_seterr(err, PF_ERR_NOMEM, "out of memory evaluating the Jacobian at the estimate");
  }
  if (jf != 0) {
    snprintf(res->cov_msg, sizeof res->cov_msg, "the Jacobian cannot be evaluated at the estimate");
  } else {
    id_sv_diagnostic(J, m, n, res);
    double Ai[PF_ID_MAXP * PF_ID_MAXP];
    st = id_covariance(P, L, x, J, r, res, Ai, err);
    if (!st) st = id_nonlinearity(P, L, x, J, Ai, res, err);
  }
  free(J);
  if (!st) id_diagnose(P, r, res);
  return st;
}

pf_status pf_identify(const pf_id_run *runs, int nruns, const pf_id_spec *spec,
                const pf_id_options *oin, pf_id_result *res, pf_error *err) {
  if (!res) return pf_seterr(err, PF_ERR_INVALID, "pf_identify: NULL result");
  res_init(res);
  pf_id_options o;
  if (oin) o = *oin; else pf_id_default_options(&o);
  int st = check_options(&o, err);
  if (!st) st = check_runs(runs, nruns, spec, err);
  if (st) return st;
  const double t_start = pf_clock_s();
  const int n = spec->n;
  res->n = n;
  res->nruns = nruns;
  id_prob P;
  if ((st = id_prob_init(&P, runs, nruns, spec, &o, res, err))) return st;
  res->m = P.m;
  res->dof = P.m - n;
  res->jacobian = P.sens ? PF_ID_JAC_AUTO : PF_ID_JAC_FD;
  const int nthr = o.nthreads <= 0 ? pf_ncores() : o.nthreads;
  const int nlanes = o.starts > 1 ? (nthr < o.starts ? nthr : o.starts) : 1;
  const int inner = nlanes > 1 ? 1 : (nthr < 2 * n + 1 ? nthr : 2 * n + 1);
  id_lane *lanes = calloc((size_t)nlanes, sizeof *lanes);
  int nl = 0;
  double *r = malloc((size_t)P.m * sizeof *r), *pts = NULL;
  if (!r || !lanes) st = pf_seterr(err, PF_ERR_NOMEM, "out of memory for %ld residuals", P.m);
  for (; !st && nl < nlanes; nl++)
    if ((st = id_lane_init(&lanes[nl], &P, inner, err))) break;
  /* The runs must simulate at the start values: this is where a run the linkage cannot
   * follow, or parameters the model rejects, are reported with file, time and angle. */
  double x0[PF_ID_MAXP], best_x[PF_ID_MAXP];
  for (int j = 0; j < n; j++) x0[j] = id_to_x(&P, j, res->start[j]);
  if (!st) st = id_angle_errors(runs, nruns, &o, res, err);
  if (!st) st = id_eval(&lanes[0], 0, x0, r, err);
  if (!st) st = id_weights(&P, &lanes[0], res, err);
  if (!st && !(pts = malloc((size_t)o.starts * (size_t)n * sizeof *pts)))
    st = pf_seterr(err, PF_ERR_NOMEM, "out of memory");
  if (!st) {
    memcpy(pts, x0, (size_t)n * sizeof *pts);
    for (long i = n; i < (long)o.starts * n; i++) pts[i] = NAN;
    if (o.starts > 1) st = lhs_points(&P, res, o.starts - 1, o.seed, pts + n, err);
    if (!st) st = run_starts(&P, lanes, nl, pts, best_x, res, err);
  }
  if (!st) {
    for (int j = 0; j < n; j++) res->value[j] = id_to_phys(&P, j, best_x[j]);
    st = id_eval(&lanes[0], 0, best_x, r, err);
    if (!st) st = finish(&P, &lanes[0], best_x, r, res, err);
  }
  for (int t = 0; t < nl; t++) {
    res->n_sims += lanes[t].n_sims;
    res->n_residual_evals += lanes[t].n_res;
    res->n_jacobian_evals += lanes[t].n_jac;
    res->sim_s += lanes[t].sim_s;
    id_lane_free(&lanes[t]);
  }
  free(lanes);
  res->sims_per_jacobian = (P.sens ? 1 : 2 * n + 1) * nruns;
  res->wall_s = pf_clock_s() - t_start;
  free(pts);
  free(r);
  id_prob_free(&P);
  return st;
}
