/*
 * sensitivity.c: tracking metrics of a simulated run and the sensitivity-study engine
 * (declared in the "study engine" section of pf_sensitivity.h; formulas and defaults in
 * docs/sensitivity.md).
 *
 * Metrics are pure functions of a sampled trace. Steps are found as plateaus of alpha_1
 * (runs of samples whose consecutive differences are below a tolerance, lasting at least
 * plateau_min_s) that follow a change of F_ref; inputs without plateaus (paper_free_motion)
 * give NaN ("not applicable") step metrics.
 *
 * The engine builds a plan with the estimators of sens_methods.c (or its own rows for the
 * checked finite differences of `local`), runs every row as one simulation with
 * pf_parallel_for (one pf_sim per worker thread, created up front and indexed by the
 * worker's number; one pf_model per row, created from a per-row copy of the base
 * parameters), stores each row's metrics or its failure (status and the first 200
 * characters of the message) in that row's slot only, and then computes the method's
 * results from the slots in row order. Hence the results are bit-identical for any thread
 * count. Assumes the model is deterministic for a given (params, input), which holds
 * because the pf_sim's geometry cache is a pure function of the parameters.
 */
#include "pf_sensitivity.h"
#include "pf_math.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

/* ---------------------------------------------------------------- metric table */

static const pf_metric_desc metric_table[PF_NMETRICS] = {
    {"rmse_N", "N", "RMS of the force error e = F_ref - F over the whole run"},
    {"max_abs_error_N", "N", "largest |e| over the run"},
    {"mean_error_loaded_N", "N", "mean of e over the samples with F_ref > 0"},
    {"steady_state_error_N", "N", "mean over steps of |mean e| in the final 20 % of each plateau"},
    {"overshoot_pct", "%", "mean over steps of the peak of F beyond its settled value, % of the step of F (steps where F moved less than 25 % of F_ref's change are skipped)"},
    {"settling_time_s", "s", "mean over steps of the time from the step start until F stays within +-2 % of the step of F"},
    {"oscillation_index_N", "N", "RMS of F minus its zero-phase 5 Hz low-pass trend, away from step edges of F_ref"},
    {"peak_pmu_kPa", "kPa", "largest muscle gauge pressure"},
    {"saturated_fraction", "", "fraction of samples with the valve command at V_min or V_max"},
};

int pf_metric_count(void) { return PF_NMETRICS; }

const pf_metric_desc *pf_metric_info(int j) {
  return (j >= 0 && j < PF_NMETRICS) ? &metric_table[j] : NULL;
}

int pf_metric_index(const char *name) {
  if (!name) return -1;
  for (int j = 0; j < PF_NMETRICS; j++)
    if (strcmp(name, metric_table[j].name) == 0) return j;
  return -1;
}

void pf_track_metrics_to_array(const pf_track_metrics *m, double *y) {
  y[PF_MET_RMSE] = m->rmse_N;
  y[PF_MET_MAX_ABS] = m->max_abs_error_N;
  y[PF_MET_MEAN_LOADED] = m->mean_error_loaded_N;
  y[PF_MET_SSE] = m->steady_state_error_N;
  y[PF_MET_OVERSHOOT] = m->overshoot_pct;
  y[PF_MET_SETTLING] = m->settling_time_s;
  y[PF_MET_OSC] = m->oscillation_index_N;
  y[PF_MET_PEAK_PMU] = m->peak_pmu_kPa;
  y[PF_MET_SAT] = m->saturated_fraction;
}

void pf_metric_default_options(pf_metric_options *o) {
  o->trend_fc_Hz = 5.0;      /* below the valve's 22 Hz and the loop's oscillation, above
                                the 0.25 Hz flexion and the 1 Hz step rate */
  o->settle_band = 0.02;     /* the usual 2 % band */
  o->plateau_tol_rad = 1e-6; /* far below the 1 kHz sample-to-sample change of any motion
                                (>= 1e-4 rad except within ~1 ms of a cosine extremum) */
  o->plateau_min_s = 0.1;    /* steps last ~1 s; a cosine extremum is flat for < 3 ms */
  o->final_frac = 0.2;
  o->min_step_N = 0.1;
  o->min_response_frac = 0.25; /* a loop that moves F by a quarter of the demanded step is
                                  already a failed tracker: rmse_N and steady_state_error_N
                                  say so, an overshoot percentage of it would not */
  o->fast_ref_Nps = 10.0; /* the steps' 80 ms ramps move F_ref at >= 17 N/s; the 0.25 Hz
                             flexion of paper_free_motion at most 3.8 N/s */
  o->osc_guard_s = 0.25;  /* ~8 time constants of the 5 Hz trend filter (32 ms), and the
                             transient of a step of the paper's loop (~0.1 s) */
}

/* ---------------------------------------------------------------- metrics */

/* RMS of x - lowpass(x) over the samples with use[i] != 0, the low-pass being a
 * first-order lag run forward and then backward (zero phase, |H|^2 = 1 / (1 + (f/fc)^2));
 * work holds n doubles. NaN if no sample is used. */
static double osc_rms(size_t n, const double *t, const double *x, const unsigned char *use,
                      double fc, double *work) {
  const double tau = 1.0 / (2.0 * PF_PI * fc);
  double y = x[0];
  work[0] = y;
  for (size_t i = 1; i < n; i++) {
    const double dt = t[i] - t[i - 1], a = dt / (tau + dt);
    y += a * (x[i] - y);
    work[i] = y;
  }
  y = work[n - 1];
  for (size_t i = n - 1; i-- > 0;) {
    const double dt = t[i + 1] - t[i], a = dt / (tau + dt);
    y += a * (work[i] - y);
    work[i] = y;
  }
  double s = 0;
  size_t nu = 0;
  for (size_t i = 0; i < n; i++)
    if (use[i]) { s += (x[i] - work[i]) * (x[i] - work[i]); nu++; }
  return nu ? sqrt(s / (double)nu) : NAN;
}

/* use[i] = 0 for samples within guard (s) of a reference change faster than rate (N/s). */
static void osc_mask(size_t n, const double *t, const double *Fref, double rate, double guard,
                     unsigned char *use) {
  double last = -INFINITY; /* time of the last fast segment seen going forward */
  for (size_t i = 0; i < n; i++) {
    if (i > 0 && fabs(Fref[i] - Fref[i - 1]) > rate * (t[i] - t[i - 1])) last = t[i];
    use[i] = !(t[i] - last <= guard);
  }
  double next = INFINITY; /* going backward: the next fast segment's start */
  for (size_t i = n; i-- > 0;) {
    if (i + 1 < n && fabs(Fref[i + 1] - Fref[i]) > rate * (t[i + 1] - t[i])) next = t[i];
    if (next - t[i] <= guard) use[i] = 0;
  }
}

pf_status pf_track_metrics_compute(size_t n, const double *t, const double *a1, const double *F,
                             const double *Fref, const double *pmu, const double *vcmd,
                             double V_min, double V_max, const pf_metric_options *opt,
                             pf_track_metrics *out, pf_error *err) {
  if (!t || !a1 || !F || !Fref || !out)
    return pf_seterr(err, PF_ERR_INVALID, "pf_track_metrics_compute: NULL argument");
  if (n < 2) return pf_seterr(err, PF_ERR_INVALID, "pf_track_metrics_compute: need >= 2 samples");
  pf_metric_options o;
  if (opt) o = *opt; else pf_metric_default_options(&o);
  if (!(o.trend_fc_Hz > 0) || !(o.settle_band > 0) || !(o.plateau_tol_rad >= 0) ||
      !(o.plateau_min_s > 0) || !(o.final_frac > 0 && o.final_frac <= 1) || !(o.min_step_N > 0) ||
      !(o.min_response_frac >= 0 && o.min_response_frac <= 1) ||
      !(o.fast_ref_Nps > 0) || !(o.osc_guard_s >= 0))
    return pf_seterr(err, PF_ERR_INVALID, "pf_track_metrics_compute: invalid metric options");
  double se = 0, mx = 0, sl = 0, pk = -INFINITY;
  size_t nl = 0, nsat = 0;
  for (size_t i = 0; i < n; i++) {
    const double e = Fref[i] - F[i];
    se += e * e;
    if (fabs(e) > mx) mx = fabs(e);
    if (Fref[i] > 0) { sl += e; nl++; }
    if (pmu && pmu[i] > pk) pk = pmu[i];
    if (vcmd && (vcmd[i] <= V_min || vcmd[i] >= V_max)) nsat++;
  }
  memset(out, 0, sizeof *out);
  out->rmse_N = sqrt(se / (double)n);
  out->max_abs_error_N = mx;
  out->mean_error_loaded_N = nl ? sl / (double)nl : NAN;
  out->peak_pmu_kPa = pmu ? pk / 1e3 : NAN;
  out->saturated_fraction = vcmd ? (double)nsat / (double)n : NAN;
  double *work = malloc(n * sizeof *work);
  unsigned char *use = malloc(n);
  if (!work || !use) {
    free(work);
    free(use);
    return pf_seterr(err, PF_ERR_NOMEM, "out of memory for metrics of %zu samples", n);
  }
  osc_mask(n, t, Fref, o.fast_ref_Nps, o.osc_guard_s, use);
  out->oscillation_index_N = osc_rms(n, t, F, use, o.trend_fc_Hz, work);
  free(work);
  free(use);

  /* steps: plateau j (samples [ps, pe]) after plateau j-1 ending at sample qe */
  double sum_ss = 0, sum_os = 0, sum_ts = 0;
  int nst = 0, ndyn = 0;
  size_t prev_end = 0;
  int have_prev = 0;
  size_t i = 0;
  while (i < n) {
    size_t ps = i, pe = i;
    while (pe + 1 < n && fabs(a1[pe + 1] - a1[pe]) <= o.plateau_tol_rad) pe++;
    i = pe + 1;
    if (t[pe] - t[ps] < o.plateau_min_s) continue;
    if (have_prev) {
      const size_t w0 = prev_end;
      const double dFref = Fref[pe] - Fref[w0];
      if (fabs(dFref) >= o.min_step_N) {
        const double tf0 = t[pe] - o.final_frac * (t[pe] - t[ps]);
        double me = 0, mf = 0;
        size_t nf = 0;
        for (size_t q = ps; q <= pe; q++)
          if (t[q] >= tf0) { me += Fref[q] - F[q]; mf += F[q]; nf++; }
        me /= (double)nf;
        mf /= (double)nf;
        sum_ss += fabs(me);
        nst++;
        const double dy = mf - F[w0];
        if (fabs(dy) >= 0.5 * o.min_step_N && fabs(dy) >= o.min_response_frac * fabs(dFref)) {
          const double d = dy > 0 ? 1.0 : -1.0, band = o.settle_band * fabs(dy);
          double peak = 0;
          size_t last_out = n; /* none */
          for (size_t q = w0; q <= pe; q++) {
            const double dev = d * (F[q] - mf);
            if (dev > peak) peak = dev;
            if (fabs(F[q] - mf) > band) last_out = q;
          }
          double ts;
          if (last_out == n) ts = 0;
          else if (last_out == pe) ts = t[pe] - t[w0]; /* not settled: censored at the window */
          else ts = t[last_out + 1] - t[w0];
          sum_os += 100.0 * peak / fabs(dy);
          sum_ts += ts;
          ndyn++;
        }
      }
    }
    prev_end = pe;
    have_prev = 1;
  }
  out->n_steps = nst;
  out->n_steps_dynamic = ndyn;
  out->steady_state_error_N = nst ? sum_ss / nst : NAN;
  out->overshoot_pct = ndyn ? sum_os / ndyn : NAN;
  out->settling_time_s = ndyn ? sum_ts / ndyn : NAN;
  return PF_OK;
}

pf_status pf_track_metrics_trace(const pf_trace *tr, const pf_params *p, const pf_metric_options *opt,
                           pf_track_metrics *out, pf_error *err) {
  if (!tr || !p || !out) return pf_seterr(err, PF_ERR_INVALID, "pf_track_metrics_trace: NULL argument");
  return pf_track_metrics_compute(tr->n, tr->time_s, tr->alpha1_rad, tr->F_N, tr->Fref_N,
                                  tr->pmu_Pa, tr->vref_V, p->valve.V_min, p->valve.V_max, opt,
                                  out, err);
}

/* ---------------------------------------------------------------- methods, specs */

static const char *const method_names[] = {"local", "sweep", "grid", "morris", "sobol"};

const char *pf_study_method_name(int method) {
  return (method >= 0 && method <= PF_STUDY_SOBOL) ? method_names[method] : "?";
}

int pf_study_method_parse(const char *name) {
  for (int i = 0; name && i <= PF_STUDY_SOBOL; i++)
    if (strcmp(name, method_names[i]) == 0) return i;
  return -1;
}

void pf_study_default_options(pf_study_options *o) {
  memset(o, 0, sizeof *o);
  o->method = PF_STUDY_LOCAL;
  o->nthreads = 0;
  o->samples = 0; /* method default: Sobol N = 256, Morris r = 20 */
  o->morris_levels = 4;
  o->seed = 1;
  o->n_boot = 500;
  o->conf = 0.95;
  o->sweep_n = 11;
  o->grid_n = 15;
  o->grid_metric = PF_MET_RMSE;
  o->osc_threshold_N = 0.05;
  o->sat_threshold = 0.05;
  o->local_h[0] = 1e-3;
  o->local_h[1] = 1e-2;
  o->local_h[2] = 5e-2;
  o->local_h[3] = 0;
  o->local_rtol = 0.05;
  o->local_atol = 1e-3;
  o->sobol_tol = 0.05;
  pf_metric_default_options(&o->metric);
  o->progress = NULL;
  o->progress_user = NULL;
}

/* 1 if v is inside the admissible range of entry d. */
static int in_domain(const pf_param_desc *d, double v) {
  if (!isfinite(v)) return 0;
  if (d->lo_open ? !(v > d->lo) : !(v >= d->lo)) return 0;
  if (d->hi_open ? !(v < d->hi) : !(v <= d->hi)) return 0;
  return 1;
}

static void fmt_range(const pf_param_desc *d, char *buf, size_t len) {
  snprintf(buf, len, "%s%.6g, %.6g%s %s", d->lo_open ? "(" : "[", d->lo, d->hi,
           d->hi_open ? ")" : "]", d->unit);
}

pf_status pf_study_param_check(const pf_study_param *sp, pf_error *err) {
  if (!sp) return pf_seterr(err, PF_ERR_INVALID, "pf_study_param_check: NULL argument");
  const pf_param_desc *d = pf_param_info(sp->index);
  if (!d) return pf_seterr(err, PF_ERR_INVALID, "parameter index %d is not in the table", sp->index);
  if (d->kind != PF_PARAM_REAL)
    return pf_seterr(err, PF_ERR_INVALID, "%s is a word option (%s) and cannot be varied", d->name,
                     d->words ? d->words : "");
  if (!isfinite(sp->lo) || !isfinite(sp->hi))
    return pf_seterr(err, PF_ERR_INVALID, "%s: the range bounds must be finite", d->name);
  if (!(sp->lo < sp->hi))
    return pf_seterr(err, PF_ERR_INVALID, "%s: lo = %.6g %s must be less than hi = %.6g %s", d->name,
                     sp->lo, d->unit, sp->hi, d->unit);
  char r[96];
  fmt_range(d, r, sizeof r);
  if (!in_domain(d, sp->lo) || !in_domain(d, sp->hi))
    return pf_seterr(err, PF_ERR_INVALID,
                     "%s: the range [%.6g, %.6g] %s leaves the admissible range %s", d->name,
                     sp->lo, sp->hi, d->unit, r);
  if (sp->n == 1 || sp->n < 0 || sp->n > 100000)
    return pf_seterr(err, PF_ERR_INVALID, "%s: the number of points must be >= 2 (got %d)", d->name,
                     sp->n);
  return PF_OK;
}

int pf_study_default_params(pf_study_param *par, int max) {
  static const struct { const char *name; double lo, hi; } def[] = {
      {"controller.Kp", 0.05, 1.0},  /* V/N; paper 0.28 */
      {"controller.Ki", 0.0, 2.0},   /* V/(N s); paper 0 */
      {"controller.Kd", 0.0, 0.01},  /* V s/N; paper 0 */
      {"spring.F_m0", 5.0, 20.0},    /* N; paper 13.934 */
      {"spring.k_m", 50.0, 300.0},   /* N/m; paper 140 */
  };
  const int nd = (int)(sizeof def / sizeof def[0]);
  for (int i = 0; i < nd && i < max; i++) {
    par[i].index = pf_param_index(def[i].name);
    par[i].lo = def[i].lo;
    par[i].hi = def[i].hi;
    par[i].n = 0;
  }
  return nd;
}

/* ---------------------------------------------------------------- running rows */

typedef struct job {
  const pf_params *base;
  size_t k;
  const pf_study_param *par;
  pf_sim **sims;
  const double *X;
  double *Y;
  int *status;
  char (*msg)[PF_STUDY_MSG_LEN];
  const pf_metric_options *mo;
  int *guard;
} job;

static void record_fail(job *j, size_t i, int st, const char *msg) {
  j->status[i] = st ? st : PF_ERR_INTERNAL;
  snprintf(j->msg[i], PF_STUDY_MSG_LEN, "%.200s", msg);
  for (size_t q = 0; q < PF_NMETRICS; q++) j->Y[i * PF_NMETRICS + q] = NAN;
}

static int run_row(size_t i, int thread, void *user) {
  job *j = user;
  pf_params p = *j->base;
  pf_error e;
  pf_clearerr(&e);
  for (size_t q = 0; q < j->k; q++) {
    const int st = pf_param_set(&p, j->par[q].index, j->X[i * j->k + q], &e);
    if (st != PF_OK) { record_fail(j, i, st, e.msg); return 0; }
  }
  pf_model *m = pf_model_create(&p, &e);
  if (!m) { record_fail(j, i, e.status, e.msg); return 0; }
  pf_sim *s = j->sims[thread];
  int st = pf_simulate(m, s, &e);
  if (st == PF_OK) {
    j->guard[i] = pf_sim_get_stats(s)->guard;
    pf_track_metrics tm;
    st = pf_track_metrics_trace(pf_sim_trace(s), &p, j->mo, &tm, &e);
    if (st == PF_OK) {
      pf_track_metrics_to_array(&tm, j->Y + i * PF_NMETRICS);
      j->status[i] = PF_OK;
      j->msg[i][0] = '\0';
    }
  }
  if (st != PF_OK) record_fail(j, i, st, e.msg);
  pf_model_destroy(m);
  return 0;
}

/* Allocates the run arrays of s for nrun rows. */
static int alloc_runs(pf_study *s, size_t nrun, pf_error *err) {
  s->nrun = nrun;
  s->X = calloc(nrun * s->k, sizeof *s->X);
  s->Y = calloc(nrun * s->m, sizeof *s->Y);
  s->status = calloc(nrun, sizeof *s->status);
  s->guard = calloc(nrun, sizeof *s->guard);
  s->msg = calloc(nrun, sizeof *s->msg);
  if (!s->X || !s->Y || !s->status || !s->msg || !s->guard)
    return pf_seterr(err, PF_ERR_NOMEM, "out of memory for a study of %zu runs", nrun);
  return PF_OK;
}

/* Runs every row of s->X; returns the pf_parallel_for status. */
static int run_all(pf_study *s, size_t n, const double *t, const double *a1, const double *vref,
                   pf_error *err) {
  int nth = s->opt.nthreads > 0 ? s->opt.nthreads : pf_ncores();
  if ((size_t)nth > s->nrun) nth = (int)s->nrun;
  if (nth < 1) nth = 1;
  s->nthreads_used = nth;
  pf_sim **sims = calloc((size_t)nth, sizeof *sims);
  if (!sims) return pf_seterr(err, PF_ERR_NOMEM, "out of memory for %d simulations", nth);
  int st = PF_OK;
  for (int w = 0; w < nth && st == PF_OK; w++) {
    sims[w] = pf_sim_create(n, err);
    if (!sims[w]) st = err ? err->status : PF_ERR_NOMEM;
    else st = pf_sim_set_input(sims[w], n, t, a1, vref, err);
  }
  if (st == PF_OK) {
    job j = {&s->base, s->k, s->par, sims, s->X, s->Y, s->status, s->msg, &s->opt.metric, s->guard};
    st = pf_parallel_for(s->nrun, nth, run_row, &j, s->opt.progress, s->opt.progress_user);
    if (st == PF_ERR_CANCELLED) pf_seterr(err, st, "the study was cancelled");
    else if (st != PF_OK) pf_seterr(err, st, "the worker threads could not be started");
  }
  for (int w = 0; w < nth; w++) pf_sim_destroy(sims[w]);
  free(sims);
  if (st == PF_OK)
    for (size_t i = 0; i < s->nrun; i++) {
      s->nfailed += s->status[i] != PF_OK;
      s->nwarned += s->status[i] == PF_OK && (s->guard[i] & PF_GUARD_WARN);
    }
  return st;
}

/* ---------------------------------------------------------------- local */

/* Finite-difference scheme of one (parameter, ladder step): 0 central (rows p-h, p+h,
 * p-h/2, p+h/2), +1 forward / -1 backward second order (rows p+-h/2, p+-h, p+-2h),
 * 2 = impossible (no rows). */
typedef struct fd_cell {
  int scheme;
  double h;
  size_t row0;
} fd_cell;

static int local_plan(pf_study *s, fd_cell *cells, int nl) {
  size_t rows = 1; /* nominal */
  for (size_t q = 0; q < s->k; q++) {
    const pf_param_desc *d = pf_param_info(s->par[q].index);
    const double p = s->nominal[q];
    for (int L = 0; L < nl; L++) {
      fd_cell *c = &cells[q * (size_t)nl + (size_t)L];
      const double h = s->opt.local_h[L] * (p != 0 ? fabs(p) : s->par[q].hi - s->par[q].lo);
      c->h = h;
      c->row0 = rows;
      if (in_domain(d, p - h) && in_domain(d, p + h)) { c->scheme = 0; rows += 4; }
      else if (in_domain(d, p + 2 * h)) { c->scheme = 1; rows += 3; }
      else if (in_domain(d, p - 2 * h)) { c->scheme = -1; rows += 3; }
      else c->scheme = 2;
    }
  }
  return (int)rows;
}

static void local_fill(pf_study *s, const fd_cell *cells, int nl) {
  for (size_t r = 0; r < s->nrun; r++)
    for (size_t q = 0; q < s->k; q++) s->X[r * s->k + q] = s->nominal[q];
  for (size_t q = 0; q < s->k; q++)
    for (int L = 0; L < nl; L++) {
      const fd_cell *c = &cells[q * (size_t)nl + (size_t)L];
      const double p = s->nominal[q], h = c->h;
      if (c->scheme == 0) {
        const double off[4] = {-h, h, -h / 2, h / 2};
        for (int u = 0; u < 4; u++) s->X[(c->row0 + (size_t)u) * s->k + q] = p + off[u];
      } else if (c->scheme == 1 || c->scheme == -1) {
        const double sg = c->scheme;
        const double off[3] = {sg * h / 2, sg * h, sg * 2 * h};
        for (int u = 0; u < 3; u++) s->X[(c->row0 + (size_t)u) * s->k + q] = p + off[u];
      }
    }
}

/* Rows of ladder step c (3 or 4, see fd_cell) all reproduce J0 exactly. */
static int cell_flat(const pf_study *s, const fd_cell *c, size_t j, double J0) {
  const size_t nr = c->scheme == 0 ? 4 : 3;
  for (size_t u = 0; u < nr; u++)
    if (s->Y[(c->row0 + u) * s->m + j] != J0) return 0;
  return 1;
}

/* Smoothness of metric j in parameter q from the ladder's rows (see PF_LOCAL_*): exact
 * plateaus first (a smooth function of a continuous parameter practically never repeats
 * its value bit for bit), then, for the chosen central step, one-sided slopes that differ
 * beyond the check tolerance and do not halve with the step. A piecewise-constant metric
 * switches the reported step to the smallest one that moved J (its secant slope). */
static void classify_local(const pf_study *s, const fd_cell *cells, int nl, size_t j, size_t q,
                           double norm, int *best, double *Dh, double *Dh2, pf_local_sens *ls) {
  const double J0 = s->J0[j];
  const size_t m = s->m;
  int nflat = 0, nused = 0, moved = -1;
  for (int L = 0; L < nl; L++) {
    const fd_cell *c = &cells[q * (size_t)nl + (size_t)L];
    if (c->scheme == 2) continue;
    nused++;
    if (cell_flat(s, c, j, J0)) nflat++;
    else if (moved < 0) moved = L;
  }
  if (nused > 0 && nflat == nused) {
    ls->nondiff = PF_LOCAL_FLAT;
    return;
  }
  if (moved > 0 && nflat > 0) { /* flat at the small steps, moved at a larger one */
    const fd_cell *c = &cells[q * (size_t)nl + (size_t)moved];
    const double *Y = s->Y;
    const size_t r0 = c->row0;
    ls->nondiff = PF_LOCAL_PIECEWISE_CONSTANT;
    ls->check_ok = 0; /* a secant, not a derivative */
    *best = moved;
    if (c->scheme == 0) {
      *Dh = (Y[(r0 + 1) * m + j] - Y[r0 * m + j]) / (2 * c->h);
    } else {
      *Dh = (Y[(r0 + 1) * m + j] - J0) / (c->scheme * c->h);
    }
    *Dh2 = *Dh; /* the secant over the whole step: the half step may not have moved J */
    return;
  }
  if (*best < 0) return;
  const fd_cell *c = &cells[q * (size_t)nl + (size_t)*best];
  if (c->scheme != 0) return;
  const double *Y = s->Y;
  const size_t r0 = c->row0;
  const double h = c->h;
  const double Sp = norm * (Y[(r0 + 1) * m + j] - J0) / h, Sm = norm * (J0 - Y[r0 * m + j]) / h;
  const double Sp2 = norm * (Y[(r0 + 3) * m + j] - J0) / (h / 2), Sm2 = norm * (J0 - Y[(r0 + 2) * m + j]) / (h / 2);
  ls->S_fwd = Sp2;
  ls->S_bwd = Sm2;
  const double jump = fabs(Sp - Sm), jump2 = fabs(Sp2 - Sm2);
  if (jump2 > s->opt.local_rtol * fmax(fabs(Sp2), fabs(Sm2)) + s->opt.local_atol && jump2 > 0.75 * jump)
    ls->nondiff = PF_LOCAL_KINK;
}

static void local_estimate(pf_study *s, const fd_cell *cells, int nl) {
  const size_t m = s->m, k = s->k;
  for (size_t j = 0; j < m; j++)
    for (size_t q = 0; q < k; q++) {
      pf_local_sens *ls = &s->local[j * k + q];
      const double J0 = s->J0[j], p = s->nominal[q];
      const double sc = p != 0 ? p : s->par[q].hi - s->par[q].lo;
      ls->J = J0;
      ls->range_norm = p == 0;
      ls->dJdp = ls->normalized = ls->S_h = ls->S_h2 = ls->h_abs = ls->h_rel = NAN;
      ls->check_ok = 0;
      ls->one_sided = 0;
      ls->nondiff = PF_LOCAL_SMOOTH;
      ls->S_fwd = ls->S_bwd = NAN;
      if (!isfinite(J0)) continue;
      /* quantity compared in the check: normalised coefficient, or dJ/dp * scale if J0 = 0 */
      const double norm = J0 != 0 ? sc / J0 : sc;
      int best = -1;
      double best_diff = INFINITY, bDh = NAN, bDh2 = NAN;
      for (int L = 0; L < nl; L++) {
        const fd_cell *c = &cells[q * (size_t)nl + (size_t)L];
        if (c->scheme == 2) continue;
        const double *Y = s->Y;
        double Dh, Dh2;
        const size_t r0 = c->row0;
        if (c->scheme == 0) {
          Dh = (Y[(r0 + 1) * m + j] - Y[r0 * m + j]) / (2 * c->h);
          Dh2 = (Y[(r0 + 3) * m + j] - Y[(r0 + 2) * m + j]) / c->h;
        } else {
          const double sg = c->scheme;
          const double y1 = Y[r0 * m + j], y2 = Y[(r0 + 1) * m + j], y4 = Y[(r0 + 2) * m + j];
          /* (-3 J0 + 4 J(p + s) - J(p + 2s)) / (2s) with s = h and s = h/2 */
          Dh = (-3 * J0 + 4 * y2 - y4) / (2 * sg * c->h);
          Dh2 = (-3 * J0 + 4 * y1 - y2) / (sg * c->h);
        }
        if (!isfinite(Dh) || !isfinite(Dh2)) continue;
        const double Sh = Dh * norm, Sh2 = Dh2 * norm, diff = fabs(Sh - Sh2);
        const int ok = diff <= s->opt.local_rtol * fmax(fabs(Sh), fabs(Sh2)) + s->opt.local_atol;
        if (ok || diff < best_diff) {
          best = L;
          best_diff = diff;
          bDh = Dh;
          bDh2 = Dh2;
        }
        if (ok) { ls->check_ok = 1; break; }
      }
      classify_local(s, cells, nl, j, q, norm, &best, &bDh, &bDh2, ls);
      if (best < 0) continue;
      const fd_cell *c = &cells[q * (size_t)nl + (size_t)best];
      ls->one_sided = c->scheme != 0;
      ls->h_abs = c->h;
      ls->h_rel = s->opt.local_h[best];
      ls->S_h = bDh * norm;
      ls->S_h2 = bDh2 * norm;
      ls->dJdp = bDh2;
      ls->normalized = J0 != 0 ? bDh2 * sc / J0 : NAN;
    }
}

/* Where the grid's best cell lies: on an edge of the ranges (the optimum may be outside:
 * "extend the range") and next to an oscillating cell (at the stability limit: a small
 * change of the plant tips it over). Row of cell (a, b) is 1 + a gb + b. */
static void grid_best_flags(pf_study *s) {
  s->best_edge = 0;
  s->best_near_osc = 0;
  if (s->best_row < 1) return;
  const long ga = (long)s->ga, gb = (long)s->gb, c = s->best_row - 1;
  const long a = c / gb, b = c % gb;
  if (a == 0) s->best_edge |= PF_EDGE_A_LO;
  if (a == ga - 1) s->best_edge |= PF_EDGE_A_HI;
  if (b == 0) s->best_edge |= PF_EDGE_B_LO;
  if (b == gb - 1) s->best_edge |= PF_EDGE_B_HI;
  for (long da = -1; da <= 1; da++)
    for (long db = -1; db <= 1; db++) {
      const long aa = a + da, bb = b + db;
      if ((da == 0 && db == 0) || aa < 0 || bb < 0 || aa >= ga || bb >= gb) continue;
      const size_t row = (size_t)(1 + aa * gb + bb);
      if (s->status[row] == PF_OK && s->Y[row * s->m + PF_MET_OSC] > s->opt.osc_threshold_N)
        s->best_near_osc = 1;
    }
}

/* ---------------------------------------------------------------- study */

void pf_study_guard_warning(const pf_study *s, char *buf, size_t len) {
  if (!buf || len == 0) return;
  buf[0] = '\0';
  if (!s || s->nwarned == 0) return;
  size_t first = 0;
  while (first < s->nrun && !(s->status[first] == PF_OK && (s->guard[first] & PF_GUARD_WARN))) first++;
  pf_sim_stats g;
  memset(&g, 0, sizeof g);
  g.guard = s->guard[first];
  char w[512], runs[256] = "";
  pf_guard_warning(&g, PF_GUARD_TARGET_ATOL * s->base.solver.atol, w, sizeof w);
  size_t shown = 0, at = 0;
  for (size_t i = first; i < s->nrun && shown < 20; i++) {
    if (s->status[i] != PF_OK || !(s->guard[i] & PF_GUARD_WARN)) continue;
    const int k = snprintf(runs + at, sizeof runs - at, "%s%zu", shown ? ", " : "", i);
    if (k < 0 || (size_t)k >= sizeof runs - at) break;
    at += (size_t)k;
    shown++;
  }
  snprintf(buf, len, "%zu of %zu runs: %s (run%s %s%s)", s->nwarned, s->nrun, w, s->nwarned == 1 ? "" : "s", runs,
           shown < s->nwarned ? ", ..." : "");
}

void pf_study_destroy(pf_study *s) {
  if (!s) return;
  free(s->X);
  free(s->Y);
  free(s->status);
  free(s->guard);
  free(s->msg);
  free(s->local);
  free(s->gx);
  free(s->gy);
  free(s->morris);
  free(s->used);
  free(s->sobol);
  free(s->var);
  free(s);
}

/* The runs of the study's plan into s->X (row 0 is the nominal point in every plan; a
 * nominal run is part of every study: reading, reference values); local: the
 * finite-difference cells (*cells, nl steps, caller frees). */
static int study_plan(pf_study *s, fd_cell **cells_out, int *nl_out, pf_error *err) {
  const pf_study_options *o = &s->opt;
  const size_t k = s->k;
  const pf_study_param *par = s->par;
  fd_cell *cells = NULL;
  int nl = 0, st = PF_OK;
  size_t rows = 0;
  double lo[PF_STUDY_MAX_K], hi[PF_STUDY_MAX_K];
  for (size_t q = 0; q < k; q++) {
    lo[q] = par[q].lo;
    hi[q] = par[q].hi;
  }
  switch (s->method) {
  case PF_STUDY_LOCAL: {
    while (nl < 4 && o->local_h[nl] > 0) nl++;
    if (nl == 0) { st = pf_seterr(err, PF_ERR_INVALID, "local: empty step ladder"); break; }
    cells = calloc(k * (size_t)nl, sizeof *cells);
    if (!cells) { st = pf_seterr(err, PF_ERR_NOMEM, "out of memory"); break; }
    rows = (size_t)local_plan(s, cells, nl);
    if ((st = alloc_runs(s, rows, err)) != PF_OK) break;
    local_fill(s, cells, nl);
    break;
  }
  case PF_STUDY_SWEEP: { /* row 0 the nominal point, then pf_oat_plan's blocks */
    size_t tot = 1;
    for (size_t q = 0; q < k; q++) {
      s->sweep_n[q] = (size_t)(par[q].n > 0 ? par[q].n : o->sweep_n);
      if (s->sweep_n[q] < 2) { st = pf_seterr(err, PF_ERR_INVALID, "sweep: need >= 2 points"); break; }
      s->sweep_off[q] = tot;
      tot += s->sweep_n[q];
    }
    if (st != PF_OK || (st = alloc_runs(s, tot, err)) != PF_OK) break;
    for (size_t q = 0; q < k; q++) s->X[q] = s->nominal[q];
    st = pf_oat_plan(k, 0, s->sweep_n, s->nominal, lo, hi, NULL, s->X + k, err);
    break;
  }
  case PF_STUDY_GRID: {
    if (k != 2) { st = pf_seterr(err, PF_ERR_INVALID, "grid: vary exactly two parameters (got %zu)", k); break; }
    if (o->grid_metric < 0 || o->grid_metric >= PF_NMETRICS) { st = pf_seterr(err, PF_ERR_INVALID, "grid: bad metric index"); break; }
    s->ga = (size_t)(par[0].n > 0 ? par[0].n : o->grid_n);
    s->gb = (size_t)(par[1].n > 0 ? par[1].n : o->grid_n);
    if (s->ga < 2 || s->gb < 2) { st = pf_seterr(err, PF_ERR_INVALID, "grid: need >= 2 points per axis"); break; }
    if ((st = alloc_runs(s, 1 + s->ga * s->gb, err)) != PF_OK) break;
    s->gx = malloc(s->ga * sizeof *s->gx);
    s->gy = malloc(s->gb * sizeof *s->gy);
    if (!s->gx || !s->gy) { st = pf_seterr(err, PF_ERR_NOMEM, "out of memory"); break; }
    if ((st = pf_sweep_values(s->ga, par[0].lo, par[0].hi, PF_SPACING_LINEAR, s->gx, err)) != PF_OK) break;
    if ((st = pf_sweep_values(s->gb, par[1].lo, par[1].hi, PF_SPACING_LINEAR, s->gy, err)) != PF_OK) break;
    s->X[0] = s->nominal[0];
    s->X[1] = s->nominal[1];
    st = pf_grid2_plan(2, s->nominal, 0, s->ga, par[0].lo, par[0].hi, PF_SPACING_LINEAR, 1, s->gb,
                       par[1].lo, par[1].hi, PF_SPACING_LINEAR, s->X + k, err);
    break;
  }
  case PF_STUDY_MORRIS: {
    const size_t r = o->samples ? o->samples : 20;
    s->N_or_r = r;
    const size_t nr = pf_morris_rows(k, r);
    if (nr == 0) { st = pf_seterr(err, PF_ERR_INVALID, "morris: bad trajectory count"); break; }
    if ((st = alloc_runs(s, 1 + nr, err)) != PF_OK) break;
    for (size_t q = 0; q < k; q++) s->X[q] = s->nominal[q];
    st = pf_morris_plan(k, r, o->morris_levels, o->seed, lo, hi, s->X + k, err);
    break;
  }
  case PF_STUDY_SOBOL: {
    const size_t N = o->samples ? o->samples : 256;
    s->N_or_r = N;
    const size_t nr = pf_saltelli_rows(k, N);
    if (nr == 0) { st = pf_seterr(err, PF_ERR_INVALID, "sobol: bad sample count"); break; }
    if ((st = alloc_runs(s, 1 + nr, err)) != PF_OK) break;
    for (size_t q = 0; q < k; q++) s->X[q] = s->nominal[q];
    st = pf_saltelli_plan(k, N, lo, hi, s->X + k, err);
    break;
  }
  default:
    st = pf_seterr(err, PF_ERR_INVALID, "unknown study method %d", s->method);
  }
  *cells_out = cells;
  *nl_out = nl;
  return st;
}

/* The method's estimates from the simulated rows (local derivatives, the grid's best
 * cell, elementary effects, Sobol indices). */
static int study_estimate(pf_study *s, const fd_cell *cells, int nl, pf_error *err) {
  const pf_study_options *o = &s->opt;
  const size_t k = s->k, m = s->m;
  const pf_study_param *par = s->par;
  int st = PF_OK;
  switch (s->method) {
    case PF_STUDY_LOCAL:
      s->local = calloc(m * k, sizeof *s->local);
      if (!s->local) { st = pf_seterr(err, PF_ERR_NOMEM, "out of memory"); break; }
      local_estimate(s, cells, nl);
      break;
    case PF_STUDY_GRID: {
      double best = INFINITY;
      int best_osc = 1;
      for (size_t r = 1; r < s->nrun; r++) {
        const double *y = s->Y + r * m;
        const double v = y[o->grid_metric];
        if (s->status[r] != PF_OK || !isfinite(v)) continue;
        const int osc = y[PF_MET_OSC] > o->osc_threshold_N;
        /* best = smallest metric among cells that do not oscillate (any cell if all do) */
        if ((best_osc && !osc) || (osc == best_osc && v < best)) {
          best = v;
          best_osc = osc;
          s->best_row = (long)r;
        }
      }
      grid_best_flags(s);
      break;
    }
    case PF_STUDY_MORRIS:
      s->morris = calloc(m * k, sizeof *s->morris);
      s->used = calloc(m, sizeof *s->used);
      if (!s->morris || !s->used) { st = pf_seterr(err, PF_ERR_NOMEM, "out of memory"); break; }
      {
        double lo[PF_STUDY_MAX_K], hi[PF_STUDY_MAX_K];
        for (size_t q = 0; q < k; q++) { lo[q] = par[q].lo; hi[q] = par[q].hi; }
        st = pf_morris_effects(k, s->N_or_r, m, s->X + k, lo, hi, s->Y + m, s->morris, s->used, err);
      }
      break;
    case PF_STUDY_SOBOL: {
      s->sobol = calloc(m * k, sizeof *s->sobol);
      s->used = calloc(m, sizeof *s->used);
      s->var = calloc(m, sizeof *s->var);
      if (!s->sobol || !s->used || !s->var) { st = pf_seterr(err, PF_ERR_NOMEM, "out of memory"); break; }
      pf_sobol_options so;
      pf_sobol_default_options(&so);
      so.n_boot = o->n_boot;
      so.conf = o->conf;
      so.seed = o->seed;
      st = pf_sobol_indices(k, s->N_or_r, m, s->Y + m, &so, s->sobol, s->used, s->var, err);
      break;
    }
    default: break;
    }
  return st;
}

pf_status pf_study_run(const pf_params *base, size_t n, const double *t, const double *a1,
                 const double *vref, size_t k, const pf_study_param *par,
                 const pf_study_options *opt, pf_study **out, pf_error *err) {
  if (out) *out = NULL;
  if (!base || !t || !a1 || !par || !out)
    return pf_seterr(err, PF_ERR_INVALID, "pf_study_run: NULL argument");
  if (k < 1 || k > PF_STUDY_MAX_K)
    return pf_seterr(err, PF_ERR_INVALID, "a study varies 1 to %d parameters, got %zu",
                     PF_STUDY_MAX_K, k);
  if (n < 2) return pf_seterr(err, PF_ERR_INVALID, "the input needs at least 2 samples");
  int st = pf_params_validate(base, err);
  if (st != PF_OK) return st;
  for (size_t q = 0; q < k; q++) {
    if ((st = pf_study_param_check(&par[q], err)) != PF_OK) return st;
    for (size_t r = 0; r < q; r++)
      if (par[r].index == par[q].index)
        return pf_seterr(err, PF_ERR_INVALID, "%s is varied twice", pf_param_info(par[q].index)->name);
  }
  pf_study *s = calloc(1, sizeof *s);
  if (!s) return pf_seterr(err, PF_ERR_NOMEM, "out of memory for a study");
  if (opt) s->opt = *opt; else pf_study_default_options(&s->opt);
  s->method = s->opt.method;
  s->k = k;
  s->m = PF_NMETRICS;
  s->base = *base;
  s->best_row = -1;
  memcpy(s->par, par, k * sizeof *par);
  for (size_t q = 0; q < k; q++) s->nominal[q] = pf_param_get(base, par[q].index);
  for (int j = 0; j < PF_NMETRICS; j++) s->J0[j] = NAN;
  const size_t m = s->m;

  fd_cell *cells = NULL;
  int nl = 0;
  st = study_plan(s, &cells, &nl, err);
  if (st == PF_OK) st = run_all(s, n, t, a1, vref, err);
  if (st == PF_OK) {
    /* row 0 is the nominal point in every plan */
    s->nominal_ok = s->status[0] == PF_OK;
    snprintf(s->nominal_msg, sizeof s->nominal_msg, "%.200s", s->msg[0]);
    for (size_t j = 0; j < m; j++) s->J0[j] = s->Y[j];
  }
  if (st == PF_OK) st = study_estimate(s, cells, nl, err);
  free(cells);
  if (st != PF_OK) {
    pf_study_destroy(s);
    return st;
  }
  *out = s;
  return PF_OK;
}
