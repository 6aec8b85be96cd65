/*
 * id_text.c: the plain-text outputs of an identification: the fit summary printed by the
 * CLI and stored in FITTED.ini's header (verdict, misfit warnings, angle-error model,
 * starts table, parameter table with units, correlations, what the data determine and
 * advice that fits the data), the --summary CSV (display units as in the report, a unit
 * column, validation and start rows), pf_id_advice, and the reader of that header's
 * covariance (pf_id_read_covariance, for `design --robust-cov`).
 *
 * Assumptions: res is a result of pf_identify (after PF_OK); buffers are truncated, never
 * overrun. Nothing here simulates.
 */
#include "id_internal.h"
#include "pf_math.h"

#include <errno.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>


typedef struct sbuf {
  char *b;
  size_t len, cap;
} sbuf;

static void sb_printf(sbuf *s, const char *fmt, ...) __attribute__((format(printf, 2, 3)));
static void sb_printf(sbuf *s, const char *fmt, ...) {
  if (s->len + 1 >= s->cap) return;
  va_list ap;
  va_start(ap, fmt);
  int w = vsnprintf(s->b + s->len, s->cap - s->len, fmt, ap);
  va_end(ap);
  if (w > 0) s->len = (s->len + (size_t)w < s->cap) ? s->len + (size_t)w : s->cap - 1;
}

static const char *base_name(const char *p) {
  const char *s = strrchr(p, '/');
  return s ? s + 1 : p;
}

/* ---------------------------------------------------------------- what the data contain */

typedef struct content {
  int pmu, p1, vref, replay, closed;
  double max_rate;          /* rad/s */
  double amin, amax;        /* angle range covered, rad */
} content;

static void data_content(const pf_id_run *runs, int nruns, content *c) {
  memset(c, 0, sizeof *c);
  c->amin = INFINITY;
  c->amax = -INFINITY;
  for (int k = 0; k < nruns; k++) {
    const pf_run_data *d = runs[k].data;
    c->pmu |= d->pmu_Pa != NULL;
    c->p1 |= d->p1_Pa != NULL;
    c->vref |= d->vref_V != NULL;
    c->replay |= runs[k].replay;
    c->closed |= !runs[k].replay;
    for (size_t i = 0; i < d->n; i++) {
      c->amin = fmin(c->amin, d->alpha1_rad[i]);
      c->amax = fmax(c->amax, d->alpha1_rad[i]);
    }
  }
  c->max_rate = id_max_angle_rate(runs, nruns);
}

char *pf_id_advice(const pf_id_result *res, const pf_id_run *runs, int nruns, int j, char *buf,
                   size_t len) {
  if (!buf || !len) return buf;
  buf[0] = '\0';
  sbuf s = {buf, 0, len};
  content c;
  data_content(runs, nruns, &c);
  const char *nm = pf_param_info(res->idx[j])->name;
  const double rate_deg = c.max_rate * 180 / PF_PI;
  if (!strncmp(nm, "valve.", 6)) {
    if (c.max_rate < ID_STEP_RATE_RAD_S)
      sb_printf(&s, "the runs contain only slow motion (fastest angle change %.0f deg/s): fast "
                    "flexion steps (ramps of about 80 ms) excite the valve dynamics", rate_deg);
    else if (!c.p1)
      sb_printf(&s, "the runs have steps (up to %.0f deg/s) but no valve pressure: a measured "
                    "p1_Pa channel would observe the valve directly", rate_deg);
    else
      sb_printf(&s, "the runs already have steps and a p1_Pa channel: larger or more frequent "
                    "steps, or a longer run, would help");
  } else if (!strncmp(nm, "flow.", 5)) {
    if (!c.pmu)
      sb_printf(&s, "the runs have no muscle pressure: a measured pmu_Pa channel observes the "
                    "flow into the muscle");
    if (c.max_rate < ID_STEP_RATE_RAD_S)
      sb_printf(&s, "%sthe runs contain only slow motion (fastest angle change %.0f deg/s), "
                    "where C and b trade off: fast flexion steps (ramps of about 80 ms) drive "
                    "the flow through its choked and unchoked ranges", c.pmu ? "" : "; ", rate_deg);
    else if (c.pmu && !c.replay)
      sb_printf(&s, "the runs have a pmu_Pa channel but are closed loop, where the controller "
                    "ties the flow to the force error: open-loop valve commands (--drive replay "
                    "with a designed vref_V) separate the flow coefficients");
    else if (c.pmu)
      sb_printf(&s, "the runs have pmu_Pa and replayed commands: commands at several pressure "
                    "levels (choked and unchoked flow) would help");
  } else if (!strncmp(nm, "muscle.", 7)) {
    sb_printf(&s, "%s; the runs cover alpha_1 = %.0f..%.0f deg%s", c.pmu ? "the runs have pmu_Pa"
              : "a measured muscle pressure (pmu_Pa column) separates the muscle's elastic and "
                "geometric terms", c.amin * 180 / PF_PI, c.amax * 180 / PF_PI,
              c.amax - c.amin < PF_DEG2RAD(30) ? ": flexion over more of the working range would help" : "");
  } else {
    sb_printf(&s, "%s", pf_id_hint(res->idx[j]));
  }
  sb_printf(&s, "; `pamfinger design` proposes an experiment that determines it");
  return buf;
}

/* ---------------------------------------------------------------- summary text */

static void misfit_lines(sbuf *s, const pf_id_result *res, const pf_id_run *runs, int nruns) {
  if (res->misfit & PF_ID_MISFIT_S2)
    sb_printf(s, "WARNING: misfit: s^2 = %.4g is outside [%.4g, %.4g], the %.1f %% band (chi-square, "
                 "%ld dof, widened by the angle error's spread) around its expected value %.4g: the "
                 "model or the noise levels (--sigma) do not match the data\n", res->s2, res->s2_lo,
              res->s2_hi, 100 * (1 - 1e-3), res->dof, res->s2_expected);
  for (int k = 0; k < nruns && k < res->nruns; k++) {
    const pf_id_misfit *mf = &res->mf[k];
    const char *b = base_name(runs[k].data->path);
    if (id_lag1_fires(mf->lag1, mf->lag1_expected, mf->lag1_limit))
      sb_printf(s, "WARNING: misfit: %s: force residuals are serially correlated: lag-1 "
                   "autocorrelation %.3f (%.3f of it expected from the encoder's held offsets; "
                   "Durbin-Watson %.3f, Ljung-Box Q = %.4g over %d lags, p = %.2g), more than "
                   "%.3f beyond the expected: structure the model does not reproduce, or coloured "
                   "sensor noise. The intervals allow for the correlation (long-run variance of "
                   "stationary residuals, Bartlett lag up to %d samples, lengthened to the "
                   "residuals' correlation time, t at its degrees of freedom) but may still be "
                   "too narrow: with force noise correlated over 20-50 ms 92-100 %% of the 95 %% "
                   "intervals held the truth (docs/identify.md)\n",
                b, mf->lag1, mf->lag1_expected, mf->dw, mf->ljung_box, mf->lb_lags, mf->lb_p,
                mf->lag1_limit, res->hac_lag);
    if (mf->edge_ratio > mf->edge_limit)
      sb_printf(s, "WARNING: misfit: %s: residuals within 100 ms after the input's steps are "
                   "%.3g x larger (RMS) than elsewhere (limit %.3g, %ld samples): the transients "
                   "(valve, flow) are not reproduced\n", b, mf->edge_ratio, mf->edge_limit, mf->n_edge);
  }
}

static void angle_lines(sbuf *s, const pf_id_result *res, const pf_id_run *runs, int nruns) {
  for (int k = 0; k < nruns && k < res->nruns; k++) {
    const pf_id_angle_error *a = &res->angle[k];
    const char *b = base_name(runs[k].data->path);
    if (!strcmp(a->source, "unknown"))
      sb_printf(s, "NOTE: %s: the angle's quantisation is unknown (no '# alpha1_step = ...' "
                   "header, no --sigma alpha1_step_deg=...): the intervals ignore the encoder's "
                   "error and may be too narrow\n", b);
    else
      sb_printf(s, "angle error %s: step %.4g deg, noise %.4g deg -> sigma %.4g deg (%s)\n", b,
                a->step_rad * 180 / PF_PI, a->noise_rad * 180 / PF_PI, a->sigma_rad * 180 / PF_PI, a->source);
  }
}

/* The accuracy guard's warning on each run's simulation at the estimate, one line each
 * after pre: pf_guard_warning's words (the same as simulate's and sensitivity's), then
 * that identify's simulations ran at its fit tolerance, not at solver.rtol. */
static void guard_lines(sbuf *s, const char *pre, const pf_id_result *res, const pf_id_run *runs, int nruns) {
  for (int k = 0; k < nruns && k < res->nruns; k++) {
    if (!(res->guard[k] & PF_GUARD_WARN)) continue;
    pf_sim_stats g;
    memset(&g, 0, sizeof g);
    g.guard = res->guard[k];
    char w[512];
    pf_guard_warning(&g, res->guard_target_N[k], w, sizeof w);
    sb_printf(s,
              "%saccuracy guard: %s: the model trace at the estimate (and so the fit to it) is in doubt: "
              "%s (identify simulates at rtol = atol = %.0e, its fit tolerance, whatever solver.rtol "
              "says: check the estimate with pamfinger simulate --params FITTED.ini at tighter "
              "tolerances or a larger solver.max_steps)\n",
              pre, base_name(runs[k].data->path), w, res->guard_target_N[k] / PF_GUARD_TARGET_ATOL);
  }
}

char *pf_id_guard_text(const pf_id_result *res, const pf_id_run *runs, int nruns, char *buf, size_t len) {
  if (!buf || len == 0) return buf;
  buf[0] = '\0';
  sbuf s = {buf, 0, len};
  guard_lines(&s, "", res, runs, nruns);
  return buf;
}

static void starts_table(sbuf *s, const pf_id_result *res) {
  char nm[64];
  sb_printf(s, "starts (%d tried, %d finished, %d reached the best cost within %.0e; best = "
               "start %d):\n  %5s", res->nstarts, res->starts_ok, res->starts_at_best, 1e-6,
            res->best_start + 1, "start");
  for (int j = 0; j < res->n; j++) sb_printf(s, " %11.11s", pf_id_short_name(res->idx[j], nm, sizeof nm));
  sb_printf(s, " %14s %5s %-15s %s\n", "final cost", "iter", "termination", "best?");
  for (int k = 0; k < res->nstarts; k++) {
    const pf_id_start *st = &res->starts[k];
    sb_printf(s, "  %5d", k + 1);
    for (int j = 0; j < res->n; j++)
      sb_printf(s, " %11.5g", st->x0[j] / pf_param_info(res->idx[j])->show_scale);
    sb_printf(s, " %14.8g %5d %-15s %s\n", st->cost, st->iterations,
              st->status == PF_OK ? pf_lsq_termination_name(st->termination) : pf_strerror(st->status),
              st->at_best ? "yes" : "no");
  }
}

int id_rse_shown(const pf_id_result *res, int j) {
  return isfinite(res->se[j]) && isfinite(res->rse[j]) && fabs(res->value[j]) >= res->se[j];
}

char *id_rse_cell(const pf_id_result *res, int j, int pct, char *buf, size_t len) {
  if (id_rse_shown(res, j)) snprintf(buf, len, pct ? "%.3g %%" : "%.3g", 100 * res->rse[j]);
  else snprintf(buf, len, "n/a");
  return buf;
}

char *id_rse_words(const pf_id_result *res, int j, double limit, char *buf, size_t len) {
  if (id_rse_shown(res, j) || !isfinite(res->se[j])) {
    snprintf(buf, len, "rel. s.e. %.3g %% > %.0f %%", 100 * res->rse[j], 100 * limit);
  } else {
    char se[64], v[64];
    id_show(res->idx[j], res->se[j], se, sizeof se);
    id_show(res->idx[j], res->value[j], v, sizeof v);
    snprintf(buf, len, "s.e. %s against an estimate of %s: within one s.e. of 0", se, v);
  }
  return buf;
}

static void param_table(sbuf *s, const pf_id_result *res) {
  sb_printf(s, "%-16s %13s %11s %13s %13s %8s %8s %7s  %s\n", "parameter", "value", "std_error",
            "ci95_low", "ci95_high", "rel_se_%", "se/clas.", "angle_%", "unit");
  for (int j = 0; j < res->n; j++) {
    const pf_param_desc *d = pf_param_info(res->idx[j]);
    const double sc = d->show_scale;
    char rse[32];
    sb_printf(s, "%-16s %13.6g %11.4g %13.6g %13.6g %8s %8.3g %7.3g  %s\n", d->name,
              res->value[j] / sc, res->se[j] / sc, res->ci_lo[j] / sc, res->ci_hi[j] / sc,
              id_rse_cell(res, j, 0, rse, sizeof rse), res->se[j] / res->se_classic[j],
              100 * res->input_var_share[j], d->show_unit);
  }
  for (int j = 0; j < res->n; j++)
    if (isfinite(res->se[j]) && !id_rse_shown(res, j)) {
      sb_printf(s, "(rel_se_%% n/a: the estimate is within one s.e. of 0, where se/|value| says "
                   "nothing; std_error is the absolute s.e.)\n");
      break;
    }
  if (res->cov_ok && res->cov_method == PF_ID_COV_ROBUST) {
    char an[128] = " (the angle error is not included: unknown)";
    if (res->input_draws) snprintf(an, sizeof an, " + the angle error propagated through the model "
                                   "by %d draws", res->input_draws);
    sb_printf(s, "(robust s.e.: long-run variance of stationary residuals, Bartlett lag up to %d "
                 "samples%s; se/clas. = ratio to the classic "
                 "s^2 (J^T J)^-1 s.e.; angle_%% = share of the variance due to the angle error)\n",
              res->hac_lag, an);
  }
  if (res->cov_ok && res->n > 1) {
    char nm[64];
    sb_printf(s, "correlation:\n%10s", "");
    for (int j = 0; j < res->n; j++) sb_printf(s, " %8.8s", pf_id_short_name(res->idx[j], nm, sizeof nm));
    sb_printf(s, "\n");
    for (int i = 0; i < res->n; i++) {
      sb_printf(s, "%10.10s", pf_id_short_name(res->idx[i], nm, sizeof nm));
      for (int j = 0; j < res->n; j++) sb_printf(s, " %8.4f", res->corr[i * res->n + j]);
      sb_printf(s, "\n");
    }
  }
}

/* The combination of a correlated pair that the data determine, in plain words. */
static void pair_lines(sbuf *s, const pf_id_result *res, const pf_id_run *runs, int nruns) {
  for (int q = 0; q < res->npairs; q++) {
    const pf_id_pair *pr = &res->pair[q];
    char a[64], b[64], fa[64], fb[64];
    pf_id_short_name(res->idx[pr->i], a, sizeof a);
    pf_id_short_name(res->idx[pr->j], b, sizeof b);
    const double ra = res->rse[pr->i], rb = res->rse[pr->j];
    const int det = ra <= res->rse_limit && rb <= res->rse_limit;
    char ca[32], cb[32];
    sb_printf(s, "%s %s and %s are correlated (corr %.4f) %s (rel. s.e. %s and %s).",
              det ? "NOTE:" : "WARNING:", a, b, pr->corr,
              det ? "but both are determined" : "and not determined separately",
              id_rse_cell(res, pr->i, 1, ca, sizeof ca), id_rse_cell(res, pr->j, 1, cb, sizeof cb));
    const double ej = pr->ej;
    const char *plain = fabs(ej + 1) < 0.15 ? "/" : fabs(ej - 1) < 0.15 ? "*" : NULL;
    sb_printf(s, " The data determine %s^%.2f %s^%.2f", a, pr->ei, b, ej);
    if (plain) sb_printf(s, " (about %s %s %s)", a, plain, b);
    sb_printf(s, " = %.5g to %.3g %%", pr->value, 100 * pr->rse);
    if (id_rse_shown(res, pr->i) && id_rse_shown(res, pr->j))
      sb_printf(s, " (the other combination only to %.3g %%)", 100 * pr->rse_worst);
    else /* a relative s.e. of a combination with a parameter near 0 is no measure either */
      sb_printf(s, " (the other combination not at all: %s is within one s.e. of 0)",
                id_rse_shown(res, pr->i) ? b : a);
    if (plain && plain[0] == '/' &&
        !strcmp(pf_param_info(res->idx[pr->i])->name, "valve.zeta") &&
        !strcmp(pf_param_info(res->idx[pr->j])->name, "valve.omega_n"))
      sb_printf(s, ": the valve's time constant 2 zeta/omega_n = %.4g ms",
                2e3 * res->value[pr->i] / res->value[pr->j]);
    id_show(res->idx[pr->j], res->value[pr->j], fb, sizeof fb);
    id_show(res->idx[pr->i], res->value[pr->i], fa, sizeof fa);
    sb_printf(s, ". To fit one of them, fix the other: leave %s out of --fit and --set %s=%s "
                 "(or %s, --set %s=%s).", b, pf_param_info(res->idx[pr->j])->name, fb, a,
              pf_param_info(res->idx[pr->i])->name, fa);
    char adv[1024];
    sb_printf(s, " What would separate them: %s.\n", pf_id_advice(res, runs, nruns, pr->j, adv, sizeof adv));
  }
}

static void flag_lines(sbuf *s, const pf_id_result *res, const pf_id_run *runs, int nruns) {
  if (!res->cov_ok) sb_printf(s, "WARNING: no covariance: %s\n", res->cov_msg);
  for (int j = 0; j < res->n; j++) {
    const pf_param_desc *d = pf_param_info(res->idx[j]);
    char adv[1024];
    if (res->flags[j] & (PF_ID_FLAG_RSE | PF_ID_FLAG_NOCOV))
      sb_printf(s, "WARNING: %s is not determined by these data (%s); what would help: %s\n",
                d->name, (res->flags[j] & PF_ID_FLAG_NOCOV) ? "no covariance"
                : id_rse_shown(res, j)               ? "rel. s.e. above the limit"
                                                     : "its estimate is within one s.e. of 0",
                pf_id_advice(res, runs, nruns, j, adv, sizeof adv));
    if (res->flags[j] & PF_ID_FLAG_RSE)
      sb_printf(s, "  (%s: %s)\n", d->name, id_rse_words(res, j, res->rse_limit, adv, sizeof adv));
    if (res->flags[j] & PF_ID_FLAG_BOUND) {
      char v[64], a[64], b[64];
      id_show(res->idx[j], res->value[j], v, sizeof v);
      id_show(res->idx[j], res->lo[j], a, sizeof a);
      id_show(res->idx[j], res->hi[j], b, sizeof b);
      sb_printf(s, "WARNING: %s = %s ended on a bound of [%s, %s]: the bound, not the data, "
                   "determines it and its interval is not meaningful\n", d->name, v, a, b);
    }
    if ((res->flags[j] & PF_ID_FLAG_NONLIN) && res->nonlin[j] < res->nonlin_limit) {
      char pt[512];
      sb_printf(s, "WARNING: %s\n", id_probe_text(res, j, pt, sizeof pt));
    } else if (res->flags[j] & PF_ID_FLAG_NONLIN)
      sb_printf(s, "WARNING: the 95 %% interval of %s is not reliable: fitted to slow motion "
                   "only, the flow coefficients trade off along a valley of near-equal cost "
                   "that the local interval does not see; what would help: %s\n", d->name,
                pf_id_advice(res, runs, nruns, j, adv, sizeof adv));
  }
}

char *id_probe_text(const pf_id_result *res, int j, char *buf, size_t len) {
  const char *nm = pf_param_info(res->idx[j])->name;
  char at[64] = "one of its ends";
  if (isfinite(res->nonlin_at[j])) {
    char v[48];
    id_show(res->idx[j], res->nonlin_at[j], v, sizeof v);
    snprintf(at, sizeof at, "%s = %s", nm, v);
  }
  if (res->nonlin_end[j] == PF_ID_PROBE_NOSIM)
    snprintf(buf, len, "the 95 %% interval of %s is not reliable: at %s, inside it (the other "
                       "parameters following their correlation), the model cannot be simulated, "
                       "so how well values there fit is unknown", nm, at);
  else if (res->nonlin_end[j] == PF_ID_PROBE_BELOW)
    snprintf(buf, len, "the 95 %% interval of %s is not reliable: at %s, inside it, the cost "
                       "(re-fitted over the other parameters) is lower than at the estimate: the "
                       "fit did not end at a minimum along that direction; refit with --starts "
                       "or from there", nm, at);
  else
    snprintf(buf, len, "the 95 %% interval of %s is too short: towards %s the cost, re-fitted "
                       "over the other parameters, rises by only %.2g x what the linearisation "
                       "predicts (limit %.2g); values beyond it fit almost as well", nm, at,
             res->nonlin[j], res->nonlin_limit);
  return buf;
}

/* Buffer versions for the report (id_internal.h). */
#define ID_TEXT_FN(name, fn)                                                                     \
  char *name(const pf_id_result *res, const pf_id_run *runs, int nruns, char *buf, size_t len) { \
    if (!buf || !len) return buf;                                                                \
    buf[0] = '\0';                                                                               \
    sbuf s = {buf, 0, len};                                                                      \
    fn(&s, res, runs, nruns);                                                                    \
    return buf;                                                                                  \
  }
ID_TEXT_FN(id_misfit_text, misfit_lines)
ID_TEXT_FN(id_angle_text, angle_lines)
ID_TEXT_FN(id_pair_text, pair_lines)
ID_TEXT_FN(id_flag_text, flag_lines)

char *pf_id_summary_text(const pf_id_result *res, const pf_id_run *runs, int nruns, char *buf,
                         size_t len) {
  if (!buf || len == 0) return buf;
  buf[0] = '\0';
  sbuf s = {buf, 0, len};
  sb_printf(&s, "identification: %d parameter(s), %d run(s), %ld residuals, %ld degrees of freedom\n",
            res->n, nruns, res->m, res->dof);
  sb_printf(&s, "VERDICT: %s%s%s\n", pf_id_verdict_name(res->verdict), res->verdict_msg[0] ? ": " : "",
            res->verdict == PF_ID_VERDICT_OK ? "" : "see below");
  if (res->verdict_msg[0]) {
    char tmp[sizeof res->verdict_msg];
    snprintf(tmp, sizeof tmp, "%s", res->verdict_msg);
    char *save = NULL;
    for (char *l = strtok_r(tmp, "\n", &save); l; l = strtok_r(NULL, "\n", &save))
      sb_printf(&s, "  - %s\n", l);
  }
  sb_printf(&s, "termination %s after %d iterations; cost %.6g, s^2 = %.4g (expected %.4g, band "
                "[%.4g, %.4g]); force RMSE %.4g N\n",
            pf_lsq_termination_name(res->summary.termination), res->summary.iterations, res->cost,
            res->s2, res->s2_expected, res->s2_lo, res->s2_hi, res->rmse_force_N);
  misfit_lines(&s, res, runs, nruns);
  angle_lines(&s, res, runs, nruns);
  guard_lines(&s, "WARNING: ", res, runs, nruns);
  for (int k = 0; k < nruns && k < res->nruns; k++)
    sb_printf(&s, "residuals %s: lag-1 autocorrelation %.3f, Durbin-Watson %.3f, edge RMS ratio %.3g\n",
              base_name(runs[k].data->path), res->mf[k].lag1, res->mf[k].dw, res->mf[k].edge_ratio);
  if (res->nstarts > 1) starts_table(&s, res);
  param_table(&s, res);
  pair_lines(&s, res, runs, nruns);
  flag_lines(&s, res, runs, nruns);
  for (int k = 0; k < nruns && k < res->nruns; k++) {
    const pf_id_quality *q = &res->run[k];
    sb_printf(&s, "run %s: RMSE %.4g N, fit %.2f %%, max |residual| %.4g N", base_name(runs[k].data->path),
              q->rmse_N, q->nrmse_fit_pct, q->max_abs_N);
    if (isfinite(q->rmse_pmu_Pa)) sb_printf(&s, ", pmu RMSE %.4g kPa", q->rmse_pmu_Pa / 1e3);
    if (isfinite(q->rmse_p1_Pa)) sb_printf(&s, ", p1 RMSE %.4g kPa", q->rmse_p1_Pa / 1e3);
    sb_printf(&s, "\n");
  }
  return buf;
}

/* ---------------------------------------------------------------- summary CSV */

typedef struct sum_ctx {
  const pf_id_result *res;
  const pf_id_run *runs, *val;
  const pf_id_quality *val_q;
  int nruns, nval;
} sum_ctx;

static void csv_num(FILE *f, double v) {
  char b[32];
  pf_format_double(v, b, sizeof b); /* shortest exact text; empty for NaN */
  fputc(',', f);
  fputs(b, f);
}

static void csv_name(FILE *f, const char *s) {
  if (strpbrk(s, ",\"\n")) {
    fputc('"', f);
    for (; *s; s++) {
      if (*s == '"') fputc('"', f);
      fputc(*s == '\n' ? ' ' : *s, f);
    }
    fputc('"', f);
  } else {
    fputs(s, f);
  }
}

/* name,value,,,,unit */
static void csv_row(FILE *f, const char *name, const char *tag, double v, const char *unit) {
  char nm[700];
  snprintf(nm, sizeof nm, "%s%s%s", name, tag ? ":" : "", tag ? base_name(tag) : "");
  csv_name(f, nm);
  csv_num(f, v);
  fprintf(f, ",,,,");
  csv_name(f, unit);
  fputc('\n', f);
}

static int sum_writer(FILE *f, void *user) {
  const sum_ctx *c = user;
  const pf_id_result *res = c->res;
  fprintf(f, "name,value,std_error,ci95_low,ci95_high,unit\n");
  for (int j = 0; j < res->n; j++) {
    const pf_param_desc *d = pf_param_info(res->idx[j]);
    const double sc = d->show_scale;
    /* an estimate held by a bound has no meaningful s.e. or interval (the bound, not the
     * data, determines it): empty cells, and an on_bound row names the bound */
    const int held = res->flags[j] & PF_ID_FLAG_BOUND;
    csv_name(f, d->name);
    csv_num(f, res->value[j] / sc);
    csv_num(f, held ? NAN : res->se[j] / sc);
    csv_num(f, held ? NAN : res->ci_lo[j] / sc);
    csv_num(f, held ? NAN : res->ci_hi[j] / sc);
    fputc(',', f);
    csv_name(f, d->show_unit);
    fputc('\n', f);
  }
  for (int j = 0; j < res->n; j++)
    if (res->flags[j] & PF_ID_FLAG_BOUND) {
      const pf_param_desc *d = pf_param_info(res->idx[j]);
      const double b = fabs(res->value[j] - res->lo[j]) <= fabs(res->hi[j] - res->value[j]) ? res->lo[j] : res->hi[j];
      csv_row(f, "on_bound", d->name, b / d->show_scale, d->show_unit);
    }
  csv_row(f, "verdict", NULL, res->verdict, "0 ok, 1 warning, 2 failed");
  csv_row(f, "cost", NULL, res->cost, "");
  csv_row(f, "s2", NULL, res->s2, "");
  csv_row(f, "s2_expected", NULL, res->s2_expected, "");
  csv_row(f, "rmse_force_N", NULL, res->rmse_force_N, "N");
  for (int k = 0; k < c->nruns && k < res->nruns; k++) {
    const char *p = c->runs[k].data->path;
    csv_row(f, "rmse_force_N", p, res->run[k].rmse_N, "N");
    csv_row(f, "lag1", p, res->mf[k].lag1, "");
    csv_row(f, "edge_ratio", p, res->mf[k].edge_ratio, "");
  }
  for (int k = 0; c->val && c->val_q && k < c->nval; k++) {
    const char *p = c->val[k].data->path;
    csv_row(f, "val_rmse_force_N", p, c->val_q[k].rmse_N, "N");
    csv_row(f, "val_fit_pct", p, c->val_q[k].nrmse_fit_pct, "%");
    if (isfinite(c->val_q[k].rmse_pmu_Pa)) csv_row(f, "val_rmse_pmu_kPa", p, c->val_q[k].rmse_pmu_Pa / 1e3, "kPa");
  }
  for (int k = 0; k < res->nstarts; k++) {
    char tag[32], nm[96];
    snprintf(tag, sizeof tag, "start%d", k + 1);
    csv_row(f, tag, "cost", res->starts[k].cost, "");
    csv_row(f, tag, "iterations", res->starts[k].iterations, "");
    csv_row(f, tag, "at_best", res->starts[k].at_best, "1 = reached the best cost");
    for (int j = 0; j < res->n; j++) {
      const pf_param_desc *d = pf_param_info(res->idx[j]);
      csv_row(f, tag, pf_id_short_name(res->idx[j], nm, sizeof nm), res->starts[k].x0[j] / d->show_scale,
              d->show_unit);
    }
  }
  return ferror(f) ? 1 : 0;
}

pf_status pf_id_write_summary(const char *path, const pf_id_result *res, const pf_id_run *runs,
                        int nruns, const pf_id_run *val, const pf_id_quality *val_q, int nval,
                        pf_error *err) {
  if (!path || !res || (nruns > 0 && !runs))
    return pf_seterr(err, PF_ERR_INVALID, "pf_id_write_summary: NULL argument");
  sum_ctx c = {res, runs, val, val_q, nruns, nval};
  return pf_write_atomic(path, sum_writer, &c, err);
}

/* ---------------------------------------------------------------- reading a fit's covariance */

/* Next line of f without the "# " comment prefix into buf; 0 at the end, -1 at a line
 * that is not a comment (the header is over), 1 otherwise. *line counts lines. */
static int header_line(FILE *f, char *buf, size_t len, long *line) {
  if (!fgets(buf, (int)len, f)) return 0;
  (*line)++;
  if (buf[0] != '#') return -1;
  memmove(buf, buf + 1 + (buf[1] == ' '), strlen(buf + 1 + (buf[1] == ' ')) + 1);
  buf[strcspn(buf, "\r\n")] = '\0';
  return 1;
}

/* The parameter table and the correlation block of the header param_table() writes. */
typedef struct fit_table {
  int n;
  char name[PF_ID_MAXP][64];
  double rse[PF_ID_MAXP];
  double corr[PF_ID_MAXP * PF_ID_MAXP];
  int have_corr;
} fit_table;

/* A row "NAME value se lo hi rel_se_%" of that table: 1 with NAME and rel_se_% (decimal
 * numbers only, as everything a user may edit), 0 for any other line. */
static int table_row(const char *buf, char *nm, size_t len, double *rse) {
  const char *s = buf + strspn(buf, " \t");
  const size_t k = strcspn(s, " \t");
  if (k == 0 || k >= len) return 0;
  memcpy(nm, s, k);
  nm[k] = '\0';
  s += k;
  for (int j = 0; j < 5; j++) {
    char *end;
    if (j == 4 && !strncmp(s + strspn(s, " \t"), "n/a", 3)) { /* id_rse_cell: not shown */
      *rse = NAN;
      return 1;
    }
    const double v = pf_strtod_decimal(s, &end);
    if (end == s || (*end && *end != ' ' && *end != '\t')) return 0;
    if (j == 4) *rse = v;
    s = end;
  }
  return 1;
}

static int read_fit_table(FILE *f, const char *path, fit_table *t, pf_error *err) {
  char buf[1024];
  long line = 0;
  int r, in_table = 0, corr_row = -1;
  memset(t, 0, sizeof *t);
  while ((r = header_line(f, buf, sizeof buf, &line)) == 1) {
    if (!strncmp(buf, "parameter ", 10) && strstr(buf, "rel_se_%")) {
      in_table = 1;
      t->n = 0;
      continue;
    }
    if (in_table) {
      char nm[64];
      double rse;
      if (table_row(buf, nm, sizeof nm, &rse) && strchr(nm, '.')) {
        if (t->n == PF_ID_MAXP)
          return pf_seterr(err, PF_ERR_PARSE, "%s:%ld: more than %d fitted parameters", path, line, PF_ID_MAXP);
        snprintf(t->name[t->n], sizeof t->name[0], "%s", nm);
        t->rse[t->n++] = rse / 100;
        continue;
      }
      in_table = 0;
    }
    if (!strcmp(buf, "correlation:")) {
      corr_row = -2; /* the column names come next */
      continue;
    }
    if (corr_row == -2) {
      corr_row = 0;
      continue;
    }
    if (corr_row >= 0 && corr_row < t->n) {
      const char *s = buf + strspn(buf, " ");
      s += strcspn(s, " "); /* the row's name */
      for (int j = 0; j < t->n; j++) {
        char *end;
        t->corr[corr_row * t->n + j] = pf_strtod_decimal(s, &end);
        if (end == s)
          return pf_seterr(err, PF_ERR_PARSE, "%s:%ld: correlation row %d: expected %d numbers", path,
                           line, corr_row + 1, t->n);
        s = end;
      }
      if (++corr_row == t->n) t->have_corr = 1;
    }
  }
  if (!t->n)
    return pf_seterr(err, PF_ERR_PARSE,
                     "%s: no parameter table of `pamfinger identify --out` in its '#' header", path);
  if (t->n == 1) t->corr[0] = 1, t->have_corr = 1;
  if (!t->have_corr)
    return pf_seterr(err, PF_ERR_PARSE, "%s: the fit stored no correlation matrix (it had no covariance)", path);
  return PF_OK;
}

pf_status pf_id_read_covariance(const char *path, const pf_id_spec *spec, double *logcov, pf_error *err) {
  if (!path || !spec || !logcov) return pf_seterr(err, PF_ERR_INVALID, "pf_id_read_covariance: NULL argument");
  FILE *f = fopen(path, "r");
  if (!f) return pf_seterr(err, PF_ERR_IO, "%s: cannot open: %s", path, strerror(errno));
  fit_table t;
  int st = read_fit_table(f, path, &t, err);
  fclose(f);
  if (st) return st;
  int pos[PF_ID_MAXP];
  for (int j = 0; j < spec->n; j++) {
    const char *want = pf_param_info(spec->idx[j])->name;
    pos[j] = -1;
    for (int k = 0; k < t.n; k++)
      if (!strcmp(t.name[k], want)) pos[j] = k;
    if (pos[j] < 0)
      return pf_seterr(err, PF_ERR_INVALID, "%s: %s was not fitted there (no covariance for it)", path, want);
    if (!(t.rse[pos[j]] > 0) || !isfinite(t.rse[pos[j]]))
      return pf_seterr(err, PF_ERR_PARSE,
                       "%s: %s has no finite relative standard error (n/a there: its estimate is within "
                       "one s.e. of 0, or the fit had no covariance), which a prior on log %s needs",
                       path, want, want);
  }
  for (int j = 0; j < spec->n; j++)
    for (int k = 0; k < spec->n; k++) {
      const double c = j == k ? 1.0 : t.corr[pos[j] * t.n + pos[k]];
      if (!(fabs(c) <= 1))
        return pf_seterr(err, PF_ERR_PARSE, "%s: correlation %g of %s: expected in [-1, 1]", path, c,
                         pf_param_info(spec->idx[j])->name);
      logcov[j * spec->n + k] = t.rse[pos[j]] * t.rse[pos[k]] * c;
    }
  return PF_OK;
}
