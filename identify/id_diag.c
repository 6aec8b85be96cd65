/*
 * id_diag.c: does the model fit, and what do the data determine? From the weighted
 * residuals and the covariance at the estimate: the chi-square band of s^2 around its
 * expected value, the serial correlation of the force residuals (lag 1, Durbin-Watson,
 * Ljung-Box), residual structure right after the input's steps (RMS ratio against an F
 * quantile), the per-parameter flags, the correlated pairs with the combination the data
 * determine (eigenvector of their log-parameter covariance), and the overall verdict
 * (ok / warning / failed) with its reasons.
 *
 * Assumptions: res holds the estimate, s2, covariance (if any) and the thresholds in the
 * options; nothing here simulates or prints.
 */
#include "id_internal.h"
#include "pf_math.h"

#include <gsl/gsl_cdf.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <string.h>

#define EDGE_WINDOW 0.1   /* s after a step's start inspected for residual structure */

/* Lag-1 autocorrelation, Durbin-Watson and Ljung-Box of x[0..T-1]. */
static void serial(const double *x, long T, pf_id_misfit *mf) {
  double mean = 0, c0 = 0, dw = 0;
  for (long i = 0; i < T; i++) mean += x[i];
  mean /= (double)T;
  for (long i = 0; i < T; i++) c0 += (x[i] - mean) * (x[i] - mean);
  for (long i = 1; i < T; i++) dw += (x[i] - x[i - 1]) * (x[i] - x[i - 1]);
  const int h = T / 10 < 20 ? (int)(T / 10) : 20;
  double q = 0, r1 = NAN;
  for (int l = 1; l <= h; l++) {
    double c = 0;
    for (long i = 0; i + l < T; i++) c += (x[i] - mean) * (x[i + l] - mean);
    const double rho = c0 > 0 ? c / c0 : 0;
    if (l == 1) r1 = rho;
    q += rho * rho / (double)(T - l);
  }
  mf->lag1 = r1;
  mf->dw = c0 > 0 ? dw / c0 : NAN;
  mf->lb_lags = h;
  mf->ljung_box = (double)T * (double)(T + 2) * q;
  mf->lb_p = h > 0 ? gsl_cdf_chisq_Q(mf->ljung_box, h) : NAN;
}

/* RMS of the residual within EDGE_WINDOW after each step start against the rest. */
static void edges(const pf_run_data *d, const double *x, double alpha, pf_id_misfit *mf) {
  const long T = (long)d->n;
  double se = 0, so = 0, t_end = -INFINITY;
  long ne = 0, no = 0;
  int moving = 0;
  for (long i = 0; i < T; i++) {
    const long a = i >= 10 ? i - 10 : 0, b = i + 10 < T ? i + 10 : T - 1;
    const double rate = b > a ? fabs(d->alpha1_rad[b] - d->alpha1_rad[a]) /
                                    (d->time_s[b] - d->time_s[a]) : 0;
    if (rate > ID_STEP_RATE_RAD_S && !moving) t_end = d->time_s[i] + EDGE_WINDOW;
    moving = rate > ID_STEP_RATE_RAD_S;
    if (moving && d->time_s[i] + EDGE_WINDOW > t_end) t_end = d->time_s[i] + EDGE_WINDOW;
    if (d->time_s[i] <= t_end) se += x[i] * x[i], ne++;
    else so += x[i] * x[i], no++;
  }
  mf->n_edge = ne;
  mf->edge_ratio = NAN;
  mf->edge_limit = NAN;
  if (ne < 10 || no < 10) return;
  mf->edge_ratio = sqrt((se / (double)ne) / (so / (double)no));
  /* the residual near steps also carries the angle error's transients: at least 1.25 */
  mf->edge_limit = fmax(sqrt(id_fdist_upper_quantile(alpha, (double)ne, (double)no)), 1.25);
}

static void misfit(const id_prob *P, const double *r, pf_id_result *res) {
  const pf_id_options *o = P->o;
  const double nu = (double)res->dof, E = res->s2_expected;
  /* not gsl_cdf_chisq_Pinv/Qinv: wrong or the error handler from ~5e4 dof (id_numeric.c) */
  /* The chi-square band holds for the sensor noise; the angle error's part of s^2 is one
   * realisation of few encoder offsets (one per stretch of constant angle): its spread
   * over the draws widens the band (half-widths added in quadrature, normal quantile). */
  const double z = gsl_cdf_ugaussian_Qinv(o->misfit_alpha / 2);
  const double lo = E * id_chisq_quantile(o->misfit_alpha / 2, nu, 0) / nu;
  const double hi = E * id_chisq_quantile(o->misfit_alpha / 2, nu, 1) / nu;
  const double xa = z * z * (res->s2_angle_var > 0 ? res->s2_angle_var : 0);
  /* s^2 >= 0: a wide angle spread reaches below 0, where the band says "any small s^2"
   * (the same decisions as the unclamped end; a negative bound reads as nonsense) */
  res->s2_lo = fmax(0.0, E - sqrt((E - lo) * (E - lo) + xa));
  res->s2_hi = E + sqrt((hi - E) * (hi - E) + xa);
  res->misfit = 0;
  if (!(res->s2 >= res->s2_lo && res->s2 <= res->s2_hi)) res->misfit |= PF_ID_MISFIT_S2;
  for (int k = 0; k < P->nruns; k++) {
    const pf_run_data *d = P->runs[k].data;
    const double *x = r + P->off[k];
    serial(x, (long)d->n, &res->mf[k]);
    edges(d, x, o->misfit_alpha, &res->mf[k]);
    /* beyond the correlation the encoder's held offsets give a right model: by more than
     * autocorr_limit, or than that correlation's spread over the draws and the sampling
     * error of a lag-1 estimate (1/sqrt(T)) allow at misfit_alpha, if wider */
    res->mf[k].lag1_limit = id_lag1_limit(o, res->mf[k].lag1_sd, (long)d->n);
    if (id_lag1_fires(res->mf[k].lag1, res->mf[k].lag1_expected, res->mf[k].lag1_limit))
      res->misfit |= PF_ID_MISFIT_AUTOCORR;
    if (res->mf[k].edge_ratio > res->mf[k].edge_limit) res->misfit |= PF_ID_MISFIT_EDGES;
  }
}

/* The best- and worst-determined combinations of pair (i, j) in log parameters. */
static void pair_combo(pf_id_result *res, int i, int j, pf_id_pair *pr) {
  const int n = res->n;
  const double pi = res->value[i], pj = res->value[j];
  pr->i = i;
  pr->j = j;
  pr->corr = res->corr[i * n + j];
  const double a = res->cov[i * n + i] / (pi * pi), c = res->cov[j * n + j] / (pj * pj);
  const double b = res->cov[i * n + j] / (pi * pj);
  const double tr = a + c, det = a * c - b * b, disc = sqrt(fmax(tr * tr / 4 - det, 0));
  const double lmin = fmax(tr / 2 - disc, 0), lmax = tr / 2 + disc;
  /* eigenvector of lmin: (b, lmin - a) or (lmin - c, b) */
  double vi = b, vj = lmin - a;
  if (fabs(vi) + fabs(vj) < 1e-300) vi = lmin - c, vj = b;
  const double mx = fmax(fabs(vi), fabs(vj));
  vi /= mx, vj /= mx;
  if (vi < 0) vi = -vi, vj = -vj;
  pr->ei = vi;
  pr->ej = vj;
  pr->value = pow(fabs(pi), vi) * pow(fabs(pj), vj);
  pr->rse = sqrt(lmin) * sqrt(vi * vi + vj * vj); /* var of vi log pi + vj log pj */
  double wi = b, wj = lmax - a;
  if (fabs(wi) + fabs(wj) < 1e-300) wi = lmax - c, wj = b;
  const double mw = fmax(fabs(wi), fabs(wj));
  pr->rse_worst = sqrt(lmax) * sqrt(wi * wi + wj * wj) / (mw > 0 ? mw : 1);
}

double id_max_angle_rate(const pf_id_run *runs, int nruns) {
  double mx = 0;
  for (int k = 0; k < nruns; k++) {
    const pf_run_data *d = runs[k].data;
    for (size_t i = 10; i < d->n; i++)
      mx = fmax(mx, fabs(d->alpha1_rad[i] - d->alpha1_rad[i - 10]) / (d->time_s[i] - d->time_s[i - 10]));
  }
  return mx;
}

static void flags(const id_prob *P, pf_id_result *res) {
  const pf_id_options *o = P->o;
  const int n = res->n;
  /* Slow motion only: the flow coefficients trade off along a long valley of near-equal
   * cost that local intervals cannot see (docs/identify.md, Coverage: 8-s runs of
   * 0.25-Hz motion put the truth 15-26 s.e. outside intervals the probes passed). */
  res->slow_motion = id_max_angle_rate(P->runs, P->nruns) < ID_STEP_RATE_RAD_S;
  /* ... in closed loop, where the controller ties the flow to the force error. A replayed
   * valve command drives the flow itself: at a fixed angle with V_ref levels every 0.2 s
   * (the stress study's openloop35) C and b have rel. s.e. 0.05-0.34 % and 0.15-1.4 %,
   * probe ratios 0.98-1.00 at both ends of every interval and hold the truth like the
   * others (59 and 56 of 60): the flag said "not reliable" of the best-determined pair.
   * Replayed runs keep the probes' local check. */
  int closed_only = 1;
  for (int k = 0; k < P->nruns; k++) closed_only &= !P->runs[k].replay;
  res->corr_limit = o->corr_limit;
  res->rse_limit = o->rse_limit;
  res->nonlin_limit = o->nonlin_limit;
  res->autocorr_limit = o->autocorr_limit;
  res->npairs = 0;
  for (int j = 0; j < n; j++) {
    int f = 0;
    if (res->cov_ok) {
      double best = -1;
      for (int k = 0; k < n; k++)
        if (k != j && fabs(res->corr[j * n + k]) > best) {
          best = fabs(res->corr[j * n + k]);
          res->corr_with[j] = k;
        }
      if (n > 1) res->corr_abs[j] = best;
      if (n > 1 && best > o->corr_limit) f |= PF_ID_FLAG_CORR;
      if (!(res->rse[j] <= o->rse_limit)) f |= PF_ID_FLAG_RSE;
      for (int k = j + 1; k < n; k++)
        if (fabs(res->corr[j * n + k]) > o->corr_limit && res->value[j] != 0 && res->value[k] != 0)
          pair_combo(res, j, k, &res->pair[res->npairs++]);
    } else {
      f |= PF_ID_FLAG_NOCOV;
    }
    if (res->nonlin[j] < o->nonlin_limit) f |= PF_ID_FLAG_NONLIN;
    if (res->slow_motion && closed_only && res->cov_ok && !strncmp(pf_param_info(res->idx[j])->name, "flow.", 5))
      f |= PF_ID_FLAG_NONLIN;
    const double tolb = 1e-6 * P->scale[j];
    if (fabs(res->value[j] - res->lo[j]) <= tolb || fabs(res->value[j] - res->hi[j]) <= tolb)
      f |= PF_ID_FLAG_BOUND;
    /* absurd: more than fail_range x away from the start. Downwards only for a log
     * (scale) variable, whose distances are ratios: a linear one (a fraction such as b,
     * or one that may be <= 0) near 0 is not far from its start, and its default lower
     * bound is start / 1000 itself (pf_id_default_bounds), so a fit of a poorly
     * determined b that ended there was FAILED as absurd instead of warned about as on a
     * bound. <= : a log variable on that default bound is absurd whatever the rounding. */
    const double s = res->start[j], v = res->value[j];
    if (s != 0 && (fabs(v) > fabs(s) * o->fail_range ||
                   (P->logv[j] && fabs(v) <= fabs(s) / o->fail_range * (1 + 1e-12))))
      f |= PF_ID_FLAG_ABSURD;
    res->flags[j] = f;
  }
}

static void why(pf_id_result *res, const char *fmt, ...) __attribute__((format(printf, 2, 3)));
static void why(pf_id_result *res, const char *fmt, ...) {
  const size_t l = strlen(res->verdict_msg);
  if (l + 2 >= sizeof res->verdict_msg) return;
  va_list ap;
  va_start(ap, fmt);
  vsnprintf(res->verdict_msg + l, sizeof res->verdict_msg - l, fmt, ap);
  va_end(ap);
  const size_t l2 = strlen(res->verdict_msg);
  if (l2 + 1 < sizeof res->verdict_msg) strcat(res->verdict_msg, "\n");
}

static void verdict(pf_id_result *res, const pf_id_options *o) {
  int failed = 0, warn = 0;
  res->verdict_msg[0] = '\0';
  if (res->summary.termination != PF_LSQ_CONVERGENCE)
    failed = 1, why(res, "the solver did not converge (%s after %d iterations)",
                    pf_lsq_termination_name(res->summary.termination), res->summary.iterations);
  if (!res->cov_ok) failed = 1, why(res, "no covariance: %s", res->cov_msg);
  if (res->s2 > o->fail_s2_factor * res->s2_expected)
    failed = 1, why(res, "s^2 = %.4g is more than %.3g x its expected value %.4g: the model does "
                         "not explain the data (or the noise levels are far too small)",
                    res->s2, o->fail_s2_factor, res->s2_expected);
  for (int j = 0; j < res->n; j++)
    if (res->flags[j] & PF_ID_FLAG_ABSURD) {
      char v[64], s[64];
      id_show(res->idx[j], res->value[j], v, sizeof v);
      id_show(res->idx[j], res->start[j], s, sizeof s);
      failed = 1, why(res, "%s = %s is more than %.3g x away from its start %s: not a plausible "
                           "estimate", pf_param_info(res->idx[j])->name, v, o->fail_range, s);
    }
  if (res->misfit) warn = 1, why(res, "the model does not fit the data well (misfit warnings)");
  /* a trace at the estimate that the guard could not bring within its target makes the
   * residuals, and so the estimate and its intervals, uncertain by more than they say */
  if (res->nguard_warned)
    warn = 1, why(res, "the accuracy guard warned about the simulation at the estimate of %d "
                       "run(s): the model trace there may be off by more than its target",
                  res->nguard_warned);
  if (res->misfit & PF_ID_MISFIT_AUTOCORR) /* a model error or coloured sensor noise */
    why(res, "serially correlated residuals: the intervals may be too narrow (with force noise "
             "correlated over 20-50 ms, 92-100 %% of the 95 %% intervals held the truth, "
             "docs/identify.md)");
  if (res->hac_capped)
    warn = 1, why(res, "run %d: the residuals stay correlated beyond the longest HAC lag allowed "
                       "(%d samples, hac_lag_max_frac of the run): the intervals may be too narrow; "
                       "a longer recording or a model of the noise is needed", res->hac_capped,
                  res->hac_lag);
  for (int j = 0; j < res->n; j++) {
    if (res->flags[j] & PF_ID_FLAG_RSE) {
      char w[160];
      warn = 1, why(res, "%s is not determined (%s)", pf_param_info(res->idx[j])->name,
                    id_rse_words(res, j, o->rse_limit, w, sizeof w));
    }
    if (res->flags[j] & PF_ID_FLAG_BOUND)
      warn = 1, why(res, "%s ended on a bound", pf_param_info(res->idx[j])->name);
    if ((res->flags[j] & PF_ID_FLAG_NONLIN) && res->nonlin[j] < o->nonlin_limit) {
      char pt[512];
      warn = 1, why(res, "%s", id_probe_text(res, j, pt, sizeof pt));
    } else if (res->flags[j] & PF_ID_FLAG_NONLIN)
      warn = 1, why(res, "the interval of %s is not reliable: the runs have only slow motion "
                         "(no angle change faster than %.0f deg/s), where the flow coefficients "
                         "trade off along a valley the local interval does not see; add fast "
                         "flexion steps", pf_param_info(res->idx[j])->name,
                    ID_STEP_RATE_RAD_S * 180 / PF_PI);
  }
  res->verdict = failed ? PF_ID_VERDICT_FAILED : warn ? PF_ID_VERDICT_WARNING : PF_ID_VERDICT_OK;
  const size_t l = strlen(res->verdict_msg);
  if (l && res->verdict_msg[l - 1] == '\n') res->verdict_msg[l - 1] = '\0';
}

void id_diagnose(const id_prob *P, const double *r, pf_id_result *res) {
  misfit(P, r, res);
  flags(P, res);
  verdict(res, P->o);
}

const char *pf_id_verdict_name(int v) {
  return v == PF_ID_VERDICT_OK ? "ok" : v == PF_ID_VERDICT_WARNING ? "warning" : "failed";
}
