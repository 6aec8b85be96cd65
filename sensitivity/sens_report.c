/*
 * sens_report.c: output of a sensitivity study (pf_study, sensitivity.c): the Markdown
 * report with pf_report (tornado charts, sweep curves, heat maps, Morris and Sobol bar
 * charts, tables of every number with units, the failed runs, and a plain-language reading
 * generated from the numbers), and the CSV files for scripts (atomic, never NaN: an empty
 * cell means "not available").
 *
 * Assumes one thread (PLplot is not thread-safe) and a study produced by pf_study_run.
 * Includes the report header by relative path because pf_optimize does not link the
 * reports module itself; programs that call these functions link pf_reports.
 */
#include "pf_sensitivity.h"

#include "pf_report.h"

#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* ---------------------------------------------------------------- helpers */

static const char *pname(const pf_study *s, size_t q) { return pf_param_info(s->par[q].index)->name; }
static const char *punit(const pf_study *s, size_t q) { return pf_param_info(s->par[q].index)->unit; }
static const char *mname(size_t j) { return pf_metric_info((int)j)->name; }

/* "name (unit)" or "name" */
static void label_pu(const char *name, const char *unit, char *buf, size_t len) {
  if (unit && *unit) snprintf(buf, len, "%s (%s)", name, unit);
  else snprintf(buf, len, "%s", name);
}

/* Appends printf text to buf (of total length len). */
static void cat(char *buf, size_t len, const char *fmt, ...) __attribute__((format(printf, 3, 4)));
static void cat(char *buf, size_t len, const char *fmt, ...) {
  const size_t u = strlen(buf);
  if (u + 1 >= len) return;
  va_list ap;
  va_start(ap, fmt);
  vsnprintf(buf + u, len - u, fmt, ap);
  va_end(ap);
}

/* A plot-name prefix of [A-Za-z0-9_] from the method and the input's base name. */
static void plot_prefix(const pf_study *s, const char *input, char *buf, size_t len) {
  const char *b = input ? strrchr(input, '/') : NULL;
  b = b ? b + 1 : (input ? input : "run");
  snprintf(buf, len, "sens_%s_", pf_study_method_name(s->method));
  size_t u = strlen(buf);
  for (const char *c = b; *c && *c != '.' && u + 2 < len && u < 40; c++)
    buf[u++] = (char)((*c >= 'A' && *c <= 'Z') || (*c >= 'a' && *c <= 'z') || (*c >= '0' && *c <= '9') ? *c : '_');
  if (u + 1 < len) buf[u++] = '_';
  buf[u] = '\0';
}

/* Indices outside [0, 1] (pf_sobol_range_flag): listed, with the N that would fix them.
 * Writes the sentence into buf (may be NULL) and returns the number of flagged indices. */
static int sobol_range_text(const pf_study *s, char *buf, size_t len, size_t *N_max) {
  int n = 0;
  *N_max = 0;
  for (size_t j = 0; j < s->m; j++)
    for (size_t q = 0; q < s->k; q++) {
      const pf_sobol_index *x = &s->sobol[j * s->k + q];
      const double v[2] = {x->S1, x->ST}, lo[2] = {x->S1_lo, x->ST_lo}, hi[2] = {x->S1_hi, x->ST_hi};
      for (int u = 0; u < 2; u++) {
        size_t Nr = 0;
        const int f = pf_sobol_range_flag(v[u], lo[u], hi[u], s->N_or_r, s->opt.sobol_tol, &Nr);
        if (!f) continue;
        if (buf && n < 12)
          cat(buf, len, "%s%s of %s for %s = %.3g [%.3g, %.3g]%s", n ? "; " : "", u ? "S_T" : "S1", pname(s, q), mname(j),
              v[u], lo[u], hi[u], f == 2 ? " (beyond its interval)" : "");
        if (Nr > *N_max) *N_max = Nr;
        n++;
      }
    }
  if (buf && n > 12) cat(buf, len, "; and %d more", n - 12);
  return n;
}

/* Sentences on where the grid's best cell lies (edge of the range, stability limit). */
static void grid_best_warning(const pf_study *s, char *buf, size_t len) {
  static const struct { int bit; size_t q; const char *end; } edges[4] = {
      {PF_EDGE_A_LO, 0, "lower"}, {PF_EDGE_A_HI, 0, "upper"}, {PF_EDGE_B_LO, 1, "lower"}, {PF_EDGE_B_HI, 1, "upper"}};
  for (int u = 0; u < 4; u++)
    if (s->best_edge & edges[u].bit)
      cat(buf, len, "The best cell lies on the %s end of the %s range (%.4g %s): the optimum may lie outside it, "
                    "extend the range. ", edges[u].end, pname(s, edges[u].q),
          edges[u].bit & (PF_EDGE_A_LO | PF_EDGE_B_LO) ? s->par[edges[u].q].lo : s->par[edges[u].q].hi, punit(s, edges[u].q));
  if (s->best_near_osc)
    cat(buf, len, "The best cell is next to a cell that oscillates: it is at the stability limit, and a small "
                  "change of the plant (or a finer grid) can make it oscillate; choose a cell with margin. ");
}

/* ---------------------------------------------------------------- reading */

/* The reading of sweep q: only what was simulated (the range of the points that ran,
 * not the one asked, when some failed). */
static void sweep_reading(const pf_study *s, size_t q, char *buf, size_t len) {
  const size_t k = s->k, m = s->m;
  const size_t o = s->sweep_off[q], n = s->sweep_n[q];
  double y0 = NAN, y1 = NAN, x0 = NAN, x1 = NAN, onset = NAN;
  size_t nok = 0;
  for (size_t u = 0; u < n; u++) {
    const double *y = s->Y + (o + u) * m;
    if (s->status[o + u] != PF_OK) continue;
    const double x = s->X[(o + u) * k + q];
    if (!nok++) { y0 = y[PF_MET_RMSE]; x0 = x; }
    y1 = y[PF_MET_RMSE];
    x1 = x;
    if (!isfinite(onset) && y[PF_MET_OSC] > s->opt.osc_threshold_N) onset = x;
  }
  if (nok == 0) {
    cat(buf, len, "Sweeping %s from %.4g to %.4g %s: none of its %zu points could be simulated. ",
        pname(s, q), s->par[q].lo, s->par[q].hi, punit(s, q), n);
    return;
  }
  if (nok == n)
    cat(buf, len, "Sweeping %s from %.4g to %.4g %s moves rmse_N from %.3g to %.3g N", pname(s, q),
        s->par[q].lo, s->par[q].hi, punit(s, q), y0, y1);
  else if (nok == 1)
    cat(buf, len, "Sweeping %s from %.4g to %.4g %s: only 1 of %zu points could be simulated (%.4g %s, "
                  "rmse_N = %.3g N), so the sweep shows no trend", pname(s, q), s->par[q].lo, s->par[q].hi,
        punit(s, q), n, x0, punit(s, q), y0);
  else
    cat(buf, len, "Sweeping %s from %.4g to %.4g %s: only %zu of %zu points could be simulated; from %.4g to "
                  "%.4g %s rmse_N moves from %.3g to %.3g N", pname(s, q), s->par[q].lo, s->par[q].hi,
        punit(s, q), nok, n, x0, x1, punit(s, q), y0, y1);
  if (isfinite(onset)) cat(buf, len, "; the force oscillates (oscillation_index_N > %.3g N) from %.4g %s on. ", s->opt.osc_threshold_N, onset, punit(s, q));
  else cat(buf, len, "; no oscillation %s. ", nok == n ? "in the range" : "at the simulated points");
}

void pf_study_reading(const pf_study *s, char *buf, size_t len) {
  if (!s || !buf || len == 0) return;
  const size_t k = s->k, m = s->m;
  if (s->nfailed)
    cat(buf, len, "%zu of %zu runs could not be simulated and are excluded. ", s->nfailed, s->nrun);
  /* Sobol estimates outside [0, 1] beyond their interval: say so first and rank without
   * "dominates" (S_T = 298 from N = 2 must not read as a finding) */
  size_t Nmax = 0;
  const int nf = s->method == PF_STUDY_SOBOL && s->sobol ? sobol_range_text(s, NULL, 0, &Nmax) : 0;
  if (nf)
    cat(buf, len, "N = %zu is too small for firm numbers: %d index estimate%s outside [0, 1], so the "
                  "ranking below is tentative; use --samples %zu. ", s->N_or_r, nf, nf == 1 ? " lies" : "s lie", Nmax);
  static const int key_metrics[] = {PF_MET_RMSE, PF_MET_SSE, PF_MET_OSC, PF_MET_PEAK_PMU};
  for (size_t u = 0; u < sizeof key_metrics / sizeof key_metrics[0]; u++) {
    const size_t j = (size_t)key_metrics[u];
    double best = -1, second = -1;
    size_t bq = 0;
    const char *what = NULL;
    for (size_t q = 0; q < k; q++) {
      double v = NAN;
      if (s->method == PF_STUDY_LOCAL && s->local) {
        what = "normalised sensitivity";
        /* rank only the (dJ/dp)(p/J) coefficients; range-normalised ones are another scale */
        if (!s->local[j * k + q].range_norm) v = fabs(s->local[j * k + q].normalized);
      }
      else if (s->method == PF_STUDY_SOBOL && s->sobol) { v = s->sobol[j * k + q].ST; what = "total Sobol index S_T"; }
      else if (s->method == PF_STUDY_MORRIS && s->morris) { v = s->morris[j * k + q].mu_star; what = "Morris mu*"; }
      if (!isfinite(v)) continue;
      if (v > best) { second = best; best = v; bq = q; }
      else if (v > second) second = v;
    }
    if (!what) break;
    if (best < 0) {
      cat(buf, len, "%s: not applicable on this input. ", mname(j));
      continue;
    }
    if (best == 0) { /* every one exactly 0: none "matters most" */
      int range_nz = 0; /* a parameter at nominal 0 with a slope (ranked apart, below) */
      for (size_t q = 0; s->method == PF_STUDY_LOCAL && q < k; q++)
        range_nz |= s->local[j * k + q].range_norm && isfinite(s->local[j * k + q].normalized) &&
                    s->local[j * k + q].normalized != 0;
      cat(buf, len, "%s does not move with any varied parameter%s (every %s is 0). ", mname(j),
          range_nz ? " of nonzero nominal value" : "", what);
      continue;
    }
    double shown = best;
    if (s->method == PF_STUDY_LOCAL) shown = s->local[j * k + bq].normalized;
    cat(buf, len, "%s %s %s (%s = %.3g%s). ", pname(s, bq),
        nf ? "ranks first (tentatively) for" : second >= 0 && best > 2 * second ? "dominates" : "matters most for",
        mname(j), what, shown,
        s->method == PF_STUDY_LOCAL ? (s->local[j * k + bq].check_ok ? ", % per %"
                                                                     : ", % per %; step check failed, unreliable")
                                    : "");
  }
  if (s->method == PF_STUDY_LOCAL && s->local && s->nominal_ok) {
    for (size_t q = 0; q < k; q++) {
      const pf_local_sens *ls = &s->local[PF_MET_RMSE * k + q];
      if (!ls->range_norm || !isfinite(ls->normalized)) continue;
      cat(buf, len, "%s is 0 at the nominal point: its slope, linearised over its range [%.3g, %.3g] %s, would "
                    "change rmse_N by %.3g times its value (a local slope only; see the sweep or Sobol study "
                    "for the actual effect). ", pname(s, q), s->par[q].lo, s->par[q].hi, punit(s, q), ls->normalized);
    }
  }
  if (s->method == PF_STUDY_SWEEP)
    for (size_t q = 0; q < k; q++) sweep_reading(s, q, buf, len);
  if (s->method == PF_STUDY_GRID) {
    const size_t ga = s->ga, gb = s->gb;
    int any = 0;
    for (size_t t = 0; t < gb; t++) {
      for (size_t a = 0; a < ga; a++) {
        const size_t r = 1 + a * gb + t;
        if (s->status[r] == PF_OK && s->Y[r * m + PF_MET_OSC] > s->opt.osc_threshold_N) {
          if (!any) cat(buf, len, "The loop starts to oscillate (oscillation_index_N > %.3g N) at %s = ", s->opt.osc_threshold_N, pname(s, 0));
          if (a > 0) cat(buf, len, "%s%.4g %s (stable at %.4g) for %s = %.4g %s", any ? "; " : "", s->gx[a], punit(s, 0), s->gx[a - 1], pname(s, 1), s->gy[t], punit(s, 1));
          else cat(buf, len, "%s%.4g %s (the lowest value) for %s = %.4g %s", any ? "; " : "", s->gx[a], punit(s, 0), pname(s, 1), s->gy[t], punit(s, 1));
          any = 1;
          break;
        }
      }
      if (any && t + 1 < gb && gb > 4) { /* keep the sentence short: first, middle, last row */
        const size_t mid = gb / 2;
        if (t < mid) t = mid - 1;
        else if (t < gb - 1) t = gb - 2;
      }
    }
    cat(buf, len, any ? ". " : "No cell of the grid oscillates. ");
    if (s->best_row >= 0) {
      const double *x = s->X + (size_t)s->best_row * k;
      cat(buf, len, "The best cell for %s is %s = %.4g %s, %s = %.4g %s (%s = %.4g %s). ", mname((size_t)s->opt.grid_metric),
          pname(s, 0), x[0], punit(s, 0), pname(s, 1), x[1], punit(s, 1), mname((size_t)s->opt.grid_metric),
          s->Y[(size_t)s->best_row * m + (size_t)s->opt.grid_metric], pf_metric_info(s->opt.grid_metric)->unit);
      char w[512] = "";
      grid_best_warning(s, w, sizeof w);
      cat(buf, len, "%s", w);
    }
  }
  if (isfinite(s->J0[PF_MET_OSC]))
    cat(buf, len, "At the nominal point rmse_N = %.3g N and oscillation_index_N = %.3g N (%s). ", s->J0[PF_MET_RMSE],
        s->J0[PF_MET_OSC], s->J0[PF_MET_OSC] > s->opt.osc_threshold_N ? "oscillating" : "no sustained oscillation");
}

/* ---------------------------------------------------------------- report sections */

static int sec_params(pf_report *r, const pf_study *s) {
  const char *h[] = {"parameter", "unit", "nominal", "lo", "hi", "points"};
  pf_table *t = pf_table_create(6, h);
  for (size_t q = 0; q < s->k; q++) {
    char c[4][40];
    snprintf(c[0], 40, "%.6g", s->nominal[q]);
    snprintf(c[1], 40, "%.6g", s->par[q].lo);
    snprintf(c[2], 40, "%.6g", s->par[q].hi);
    if (s->method == PF_STUDY_SWEEP) snprintf(c[3], 40, "%zu", s->sweep_n[q]);
    else if (s->method == PF_STUDY_GRID && q < 2) snprintf(c[3], 40, "%zu", q == 0 ? s->ga : s->gb);
    else snprintf(c[3], 40, "-");
    const char *row[6] = {pname(s, q), punit(s, q), c[0], c[1], c[2], c[3]};
    pf_table_add_row_str(t, row);
  }
  int st = pf_report_table(r, t);
  pf_table_destroy(t);
  return st;
}

static int sec_nominal(pf_report *r, const pf_study *s) {
  const char *h[] = {"metric", "unit", "value at the nominal point", "definition"};
  pf_table *t = pf_table_create(4, h);
  for (size_t j = 0; j < s->m; j++) {
    char v[40];
    if (isfinite(s->J0[j])) snprintf(v, sizeof v, "%.6g", s->J0[j]);
    else snprintf(v, sizeof v, "n/a");
    const char *row[4] = {mname(j), pf_metric_info((int)j)->unit, v, pf_metric_info((int)j)->doc};
    pf_table_add_row_str(t, row);
  }
  int st = pf_report_table(r, t);
  pf_table_destroy(t);
  return st;
}

/* runs_csv: the name of the runs CSV written beside the report, NULL if none. */
static int sec_failures(pf_report *r, const pf_study *s, int lvl, const char *runs_csv) {
  pf_report_heading(r, lvl, "Failed runs");
  if (s->nwarned) { /* simulated, but the accuracy guard doubts F */
    char w[1024];
    pf_study_guard_warning(s, w, sizeof w);
    pf_report_warning(r, "Accuracy guard: %s.", w);
  }
  if (s->nfailed == 0) return pf_report_para(r, "All %zu runs were simulated.", s->nrun);
  pf_report_warning(r, "%zu of %zu runs could not be simulated; they are excluded from every number above and below%s.",
                    s->nfailed, s->nrun, s->nominal_ok ? "" : " (including the nominal point, so local results are undefined)");
  const char *h[] = {"run", "parameters (SI)", "status", "reason (first 200 characters)"};
  pf_table *t = pf_table_create(4, h);
  size_t shown = 0;
  for (size_t i = 0; i < s->nrun && shown < 50; i++) {
    if (s->status[i] == PF_OK) continue;
    char run[24], ps[512] = "";
    snprintf(run, sizeof run, "%zu", i);
    for (size_t q = 0; q < s->k; q++) cat(ps, sizeof ps, "%s%s = %.6g", q ? ", " : "", pname(s, q), s->X[i * s->k + q]);
    const char *row[4] = {run, ps, pf_strerror(s->status[i]), s->msg[i]};
    pf_table_add_row_str(t, row);
    shown++;
  }
  int st = pf_report_table(r, t);
  pf_table_destroy(t);
  if (shown < s->nfailed)
    pf_report_para(r, "(first %zu of %zu failures listed%s%s%s)", shown, s->nfailed, runs_csv ? "; " : "",
                   runs_csv ? runs_csv : "", runs_csv ? " has all" : "");
  return st;
}

/* The "check" cell of a local sensitivity: step check and smoothness. */
static const char *local_verdict(const pf_local_sens *ls, char *buf, size_t len) {
  if (!isfinite(ls->J)) return "n/a";
  switch (ls->nondiff) {
  case PF_LOCAL_KINK:
    snprintf(buf, len, "NOT DIFFERENTIABLE: kink (one-sided slopes %.3g and %.3g)", ls->S_bwd, ls->S_fwd);
    return buf;
  case PF_LOCAL_PIECEWISE_CONSTANT:
    return "NOT DIFFERENTIABLE: piecewise constant (value = secant over the step; see a sweep)";
  case PF_LOCAL_FLAT: return "flat: unchanged for every step of the ladder";
  default: return ls->check_ok ? "ok" : "FAILED (noisy or non-smooth metric)";
  }
}

/* A warning listing the metric/parameter pairs without a derivative. */
static void local_nondiff_warning(pf_report *r, const pf_study *s) {
  char buf[2048] = "";
  int n = 0;
  for (size_t j = 0; j < s->m; j++)
    for (size_t q = 0; q < s->k; q++) {
      const pf_local_sens *ls = &s->local[j * s->k + q];
      if (ls->nondiff != PF_LOCAL_KINK && ls->nondiff != PF_LOCAL_PIECEWISE_CONSTANT) continue;
      cat(buf, sizeof buf, "%s%s in %s (%s)", n ? "; " : "", mname(j), pname(s, q),
          ls->nondiff == PF_LOCAL_KINK ? "kink" : "piecewise constant");
      n++;
    }
  if (n)
    pf_report_warning(r, "%d metric/parameter pair%s not differentiable at the nominal point, so their local "
                      "coefficients are no derivatives (secants or one-sided values): %s. Use a sweep, Morris or "
                      "Sobol study for them.", n, n == 1 ? " is" : "s are", buf);
}

static int sec_local(pf_report *r, const pf_study *s, const char *pre, int lvl, pf_error *err) {
  const size_t k = s->k, m = s->m;
  static const int tm[] = {PF_MET_RMSE, PF_MET_SSE, PF_MET_OSC, PF_MET_PEAK_PMU};
  pf_report_para(r, "Normalised sensitivity (dJ/dp)(p/J): the %% change of metric J per %% change of parameter p, "
                    "by central differences (one-sided second order where p - h leaves the admissible range), "
                    "for parameters with nominal value 0 dJ/dp (hi - lo)/J instead (change of J, as a fraction, "
                    "over the whole range width, linearised). Step check: the estimates with steps h and h/2 "
                    "must agree within %.3g relative + %.3g absolute; the ladder h/|p| = %g, %g, %g is tried in order.",
                 s->opt.local_rtol, s->opt.local_atol, s->opt.local_h[0], s->opt.local_h[1], s->opt.local_h[2]);
  pf_report_para(r, "Smoothness: a metric that keeps exactly its nominal value at the small steps but not at a larger "
                    "one is piecewise constant (e.g. max |e| at the 1 ms sample resolution); one-sided slopes that "
                    "differ beyond the step check and do not halve with the step mark a kink. Neither has a "
                    "derivative; the tables say so instead of reporting a slope of 0 as \"ok\". Tornado bars "
                    "marked [per range] belong to parameters with nominal 0 (absolute steps, coefficient "
                    "(dJ/dp)(hi - lo)/J).");
  local_nondiff_warning(r, s);
  int st = PF_OK;
  for (size_t u = 0; u < sizeof tm / sizeof tm[0] && st == PF_OK; u++) {
    const size_t j = (size_t)tm[u];
    /* only (dJ/dp)(p/J) coefficients share a scale; range-normalised ones (p = 0) are
     * listed in the table below instead of being drawn against them */
    int order[PF_STUDY_MAX_K], n = 0, nrange = 0;
    for (size_t q = 0; q < k; q++) {
      nrange += s->local[j * k + q].range_norm;
      order[n++] = (int)q;
    }
    for (int a = 1; a < n; a++) /* sort by |S| descending (NaN last) */
      for (int b = a; b > 0; b--) {
        const double x = fabs(s->local[j * k + (size_t)order[b]].normalized), y = fabs(s->local[j * k + (size_t)order[b - 1]].normalized);
        if ((isfinite(x) && !isfinite(y)) || x > y) { int tmp = order[b]; order[b] = order[b - 1]; order[b - 1] = tmp; }
      }
    const char *lab[PF_STUDY_MAX_K];
    char labbuf[PF_STUDY_MAX_K][96];
    double v[PF_STUDY_MAX_K];
    int any = 0;
    for (int a = 0; a < n; a++) {
      const pf_local_sens *ls = &s->local[j * k + (size_t)order[a]];
      snprintf(labbuf[a], sizeof labbuf[a], "%s%s%s", pname(s, (size_t)order[a]),
               ls->range_norm ? " [per range]" : "", ls->nondiff == PF_LOCAL_SMOOTH || ls->nondiff == PF_LOCAL_FLAT ? "" : " (not differentiable)");
      lab[a] = labbuf[a];
      v[a] = ls->normalized;
      any |= isfinite(v[a]);
    }
    if (!any) { pf_report_para(r, "%s: no defined local sensitivity (metric not applicable or zero at the nominal point).", mname(j)); continue; }
    char name[96], title[128], xl[128];
    snprintf(name, sizeof name, "%s%s_tornado", pre, mname(j));
    char cap[192];
    snprintf(title, sizeof title, "Local sensitivity of %s", mname(j));
    snprintf(cap, sizeof cap, "Local sensitivity of %s%s", mname(j), nrange ? " ([per range]: nominal 0, scaled by the range width)" : "");
    snprintf(xl, sizeof xl, "normalised sensitivity of %s (-)", mname(j));
    pf_plot_spec sp;
    pf_plot_spec_init(&sp, name);
    sp.title = title;
    sp.xlabel = xl;
    sp.caption = cap;
    sp.horizontal = 1;
    pf_bar_group g = {NULL, v, NULL, NULL, 0}; /* one group: the title names it */
    st = pf_report_plot_bars(r, &sp, n, lab, &g, 1, err);
  }
  if (st != PF_OK) return st;
  pf_report_heading(r, lvl, "All local sensitivities");
  const char *h[] = {"metric", "parameter", "J at nominal", "dJ/dp (J unit per p unit)", "normalised", "normalised by",
                     "scheme", "h/|p| or h/range", "h (SI)", "S with h", "S with h/2", "check"};
  pf_table *t = pf_table_create(12, h);
  for (size_t j = 0; j < m; j++)
    for (size_t q = 0; q < k; q++) {
      const pf_local_sens *ls = &s->local[j * k + q];
      char c[8][48], vbuf[160];
      const double vals[7] = {ls->J, ls->dJdp, ls->normalized, ls->h_rel, ls->h_abs, ls->S_h, ls->S_h2};
      for (int u = 0; u < 7; u++) {
        if (isfinite(vals[u])) snprintf(c[u], 48, "%.5g", vals[u]);
        else snprintf(c[u], 48, "n/a");
      }
      char mu[64];
      label_pu(mname(j), pf_metric_info((int)j)->unit, mu, sizeof mu);
      const char *row[12] = {mu, pname(s, q), c[0], c[1], c[2], ls->range_norm ? "range width" : "p/J",
                             ls->one_sided ? "one-sided" : "central", c[3], c[4], c[5], c[6],
                             local_verdict(ls, vbuf, sizeof vbuf)};
      pf_table_add_row_str(t, row);
    }
  st = pf_report_table(r, t);
  pf_table_destroy(t);
  return st;
}

/* The force metrics drawn in the sweep plots (all in N, so they share one axis); the
 * others are in the tables below the plots. */
static const int sweep_plotted[] = {PF_MET_RMSE, PF_MET_MAX_ABS, PF_MET_SSE, PF_MET_OSC};
#define NSWEEP_PLOTTED ((int)(sizeof sweep_plotted / sizeof sweep_plotted[0]))

/* One plot per parameter: the force metrics over the parameter in its own unit, with the
 * nominal value marked by a vertical line and the oscillation threshold by a horizontal
 * one. */
static int sweep_plot(pf_report *r, const pf_study *s, const char *pre, size_t q, pf_error *err) {
  const size_t k = s->k, m = s->m, o = s->sweep_off[q], n = s->sweep_n[q];
  double *xs = malloc(n * sizeof *xs), *ys = malloc((size_t)NSWEEP_PLOTTED * n * sizeof *ys);
  if (!xs || !ys) { free(xs); free(ys); return pf_seterr(err, PF_ERR_NOMEM, "out of memory"); }
  pf_series ser[NSWEEP_PLOTTED + 2];
  int ns = 0;
  double ymin = INFINITY, ymax = -INFINITY;
  for (size_t u = 0; u < n; u++) xs[u] = s->X[(o + u) * k + q];
  for (int c = 0; c < NSWEEP_PLOTTED; c++) {
    const size_t j = (size_t)sweep_plotted[c];
    double *y = ys + (size_t)c * n;
    int any = 0;
    for (size_t u = 0; u < n; u++) {
      y[u] = s->Y[(o + u) * m + j];
      if (isfinite(y[u])) { any = 1; ymin = fmin(ymin, y[u]); ymax = fmax(ymax, y[u]); }
    }
    if (any) ser[ns++] = (pf_series){mname(j), n, xs, y, PF_STYLE_LINE_POINTS, 0};
  }
  if (ns == 0) { free(xs); free(ys); return PF_OK; }
  ymin = fmin(ymin, 0.0);
  char nomlab[96], thrlab[96];
  snprintf(nomlab, sizeof nomlab, "nominal %s = %.4g %s", pname(s, q), s->nominal[q], punit(s, q));
  snprintf(thrlab, sizeof thrlab, "oscillation threshold %.3g N", s->opt.osc_threshold_N);
  double nx[2] = {s->nominal[q], s->nominal[q]}, ny[2] = {ymin, ymax};
  double tx[2] = {s->par[q].lo, s->par[q].hi}, ty[2] = {s->opt.osc_threshold_N, s->opt.osc_threshold_N};
  if (s->nominal[q] >= s->par[q].lo && s->nominal[q] <= s->par[q].hi)
    ser[ns++] = (pf_series){nomlab, 2, nx, ny, PF_STYLE_LINE, PF_COLOR_BLACK};
  ser[ns++] = (pf_series){thrlab, 2, tx, ty, PF_STYLE_LINE, 8};
  char name[96], title[160], xl[96];
  snprintf(name, sizeof name, "%s%s", pre, pname(s, q));
  for (char *c = name; *c; c++) if (*c == '.') *c = '_';
  snprintf(title, sizeof title, "Sweep of %s: force-tracking metrics", pname(s, q));
  label_pu(pname(s, q), punit(s, q), xl, sizeof xl);
  pf_plot_spec sp;
  pf_plot_spec_init(&sp, name);
  sp.title = title;
  sp.xlabel = xl;
  sp.ylabel = "metric (N)";
  /* automatic x range (the range plus 5 %): with the frame at lo and hi the markers of the
   * end points were cut in half */
  int st = pf_report_plot_xy(r, &sp, ser, ns, err);
  free(xs);
  free(ys);
  return st;
}

static int sec_sweep(pf_report *r, const pf_study *s, const char *pre, int lvl, pf_error *err) {
  const size_t k = s->k, m = s->m;
  int st = PF_OK;
  pf_report_para(r, "Each plot varies one parameter over its range (horizontal axis, in the parameter's unit) "
                    "with the others at their nominal values; the vertical line marks the nominal value, the "
                    "grey horizontal line the oscillation threshold. The plots show the force metrics (N); "
                    "the tables list every metric. Failed runs leave gaps.");
  for (size_t q = 0; q < k && st == PF_OK; q++) st = sweep_plot(r, s, pre, q, err);
  if (st != PF_OK) return st;
  for (size_t q = 0; q < k && st == PF_OK; q++) {
    pf_report_heading(r, lvl, "Sweep of %s", pname(s, q));
    const char *h[PF_NMETRICS + 2];
    char hb[PF_NMETRICS + 2][64];
    label_pu(pname(s, q), punit(s, q), hb[0], 64);
    h[0] = hb[0];
    for (size_t j = 0; j < m; j++) { label_pu(mname(j), pf_metric_info((int)j)->unit, hb[j + 1], 64); h[j + 1] = hb[j + 1]; }
    h[m + 1] = "run";
    pf_table *t = pf_table_create((int)m + 2, h);
    for (size_t u = 0; u < s->sweep_n[q]; u++) {
      const size_t row = s->sweep_off[q] + u;
      double v[PF_NMETRICS + 2];
      v[0] = s->X[row * k + q];
      for (size_t j = 0; j < m; j++) v[j + 1] = s->Y[row * m + j];
      v[m + 1] = (double)row;
      pf_table_add_row(t, v, "%.5g");
    }
    st = pf_report_table(r, t);
    pf_table_destroy(t);
  }
  return st;
}

static int grid_map(pf_report *r, const pf_study *s, const char *pre, size_t j, pf_error *err) {
  const size_t ga = s->ga, gb = s->gb, m = s->m;
  double *z = malloc(ga * gb * sizeof *z);
  pf_marker *mk = malloc((2 * ga * gb + 2) * sizeof *mk);
  if (!z || !mk) { free(z); free(mk); return pf_seterr(err, PF_ERR_NOMEM, "out of memory"); }
  int nm = 0;
  for (size_t a = 0; a < ga; a++)
    for (size_t t = 0; t < gb; t++) {
      const size_t row = 1 + a * gb + t;
      const double *y = s->Y + row * m;
      z[t * ga + a] = s->status[row] == PF_OK ? y[j] : NAN;
      if (s->status[row] != PF_OK) mk[nm++] = (pf_marker){s->gx[a], s->gy[t], PF_MARK_CROSS, "failed", 0};
      else {
        if (y[PF_MET_OSC] > s->opt.osc_threshold_N) mk[nm++] = (pf_marker){s->gx[a], s->gy[t], PF_MARK_CIRCLE, "oscillates", 0};
        if (y[PF_MET_SAT] > s->opt.sat_threshold) mk[nm++] = (pf_marker){s->gx[a], s->gy[t], PF_MARK_TRIANGLE, "saturates", 0};
      }
    }
  if (s->best_row >= 0)
    mk[nm++] = (pf_marker){s->X[(size_t)s->best_row * 2], s->X[(size_t)s->best_row * 2 + 1], PF_MARK_STAR, "best cell", 0};
  mk[nm++] = (pf_marker){s->nominal[0], s->nominal[1], PF_MARK_DIAMOND, "nominal", 0};
  char name[96], title[160], xl[96], yl[96], zl[96];
  snprintf(name, sizeof name, "%sheat_%s", pre, mname(j));
  snprintf(title, sizeof title, "%s over %s x %s", mname(j), pname(s, 0), pname(s, 1));
  label_pu(pname(s, 0), punit(s, 0), xl, sizeof xl);
  label_pu(pname(s, 1), punit(s, 1), yl, sizeof yl);
  label_pu(mname(j), pf_metric_info((int)j)->unit, zl, sizeof zl);
  pf_plot_spec sp;
  pf_plot_spec_init(&sp, name);
  sp.title = title;
  sp.xlabel = xl;
  sp.ylabel = yl;
  sp.zlabel = zl;
  int st = pf_report_plot_heatmap(r, &sp, (int)ga, s->gx, (int)gb, s->gy, z, mk, nm, err);
  free(z);
  free(mk);
  return st;
}

static int sec_grid(pf_report *r, const pf_study *s, const char *pre, int lvl, const char *runs_csv,
                    pf_error *err) {
  const size_t ga = s->ga, gb = s->gb, m = s->m;
  const size_t jm = (size_t)s->opt.grid_metric;
  pf_report_para(r, "Markers: circle = oscillates (oscillation_index_N > %.3g N), triangle = saturates (valve "
                    "command at a bound more than %.3g of the time), cross = failed run, star = best cell (smallest "
                    "%s among the cells that do not oscillate), diamond = nominal point.",
                 s->opt.osc_threshold_N, s->opt.sat_threshold, mname(jm));
  char w[512] = "";
  grid_best_warning(s, w, sizeof w);
  if (w[0]) pf_report_warning(r, "%s", w);
  int st = grid_map(r, s, pre, jm, err);
  if (st == PF_OK && jm != PF_MET_OSC) st = grid_map(r, s, pre, PF_MET_OSC, err);
  if (st != PF_OK) return st;
  const size_t show[2] = {jm, PF_MET_OSC};
  for (int u = 0; u < (jm == PF_MET_OSC ? 1 : 2) && st == PF_OK; u++) {
    const size_t j = show[u];
    pf_report_heading(r, lvl, "%s (%s): rows %s (%s), columns %s (%s)", mname(j), pf_metric_info((int)j)->unit,
                      pname(s, 1), punit(s, 1), pname(s, 0), punit(s, 0));
    const char **h = malloc((ga + 1) * sizeof *h);
    char (*hb)[32] = malloc((ga + 1) * sizeof *hb);
    double *v = malloc((ga + 1) * sizeof *v);
    if (!h || !hb || !v) { free(h); free(hb); free(v); return pf_seterr(err, PF_ERR_NOMEM, "out of memory"); }
    h[0] = pname(s, 1);
    for (size_t a = 0; a < ga; a++) { snprintf(hb[a + 1], 32, "%.4g", s->gx[a]); h[a + 1] = hb[a + 1]; }
    pf_table *t = pf_table_create((int)ga + 1, h);
    for (size_t tt = 0; tt < gb; tt++) {
      v[0] = s->gy[tt];
      for (size_t a = 0; a < ga; a++) {
        const size_t row = 1 + a * gb + tt;
        v[a + 1] = s->status[row] == PF_OK ? s->Y[row * m + j] : NAN;
      }
      pf_table_add_row(t, v, "%.4g");
    }
    st = pf_report_table(r, t);
    pf_table_destroy(t);
    free(h);
    free(hb);
    free(v);
  }
  if (runs_csv) pf_report_para(r, "%s lists every metric of every cell.", runs_csv);
  return st;
}

/* Says which metrics rest on fewer trajectories (Morris) or base rows (Sobol) than were
 * run, and why: a unit with a point where the metric is n/a (a failed run, or a step
 * metric whose steps were all skipped) is left out whole. */
static void dropped_note(pf_report *r, const pf_study *s, const char *units) {
  char buf[1024] = "";
  size_t len = 0;
  int n = 0;
  for (size_t j = 0; j < s->m && len + 80 < sizeof buf; j++) {
    if (s->used[j] == 0 || s->used[j] >= s->N_or_r) continue; /* none: said per metric */
    len += (size_t)snprintf(buf + len, sizeof buf - len, "%s%s %zu of %zu", n ? ", " : "", mname(j),
                            s->used[j], s->N_or_r);
    n++;
  }
  if (n)
    pf_report_para(r, "Fewer %s for some metrics: %s. A %s with a point where the metric is n/a "
                      "(a failed run, or a step metric whose steps were all skipped) is left out "
                      "whole, so these rankings rest on fewer effects than the others.",
                   units, buf, strcmp(units, "trajectories") == 0 ? "trajectory" : "base row");
}

static int sec_morris(pf_report *r, const pf_study *s, const char *pre, int lvl, pf_error *err) {
  const size_t k = s->k, m = s->m;
  pf_report_para(r, "Morris elementary effects from r = %zu trajectories on a %d-level grid: mu* (mean |EE|) ranks "
                    "the importance, sigma (standard deviation of EE) flags non-linearity or interactions. Effects "
                    "are in metric units per whole parameter range (the normalised [0, 1] range).",
                 s->N_or_r, s->opt.morris_levels);
  dropped_note(r, s, "trajectories");
  const char *lab[PF_STUDY_MAX_K];
  for (size_t q = 0; q < k; q++) lab[q] = pname(s, q);
  int st = PF_OK;
  for (size_t j = 0; j < m && st == PF_OK; j++) {
    double mu[PF_STUDY_MAX_K], sg[PF_STUDY_MAX_K];
    int any = 0;
    for (size_t q = 0; q < k; q++) { mu[q] = s->morris[j * k + q].mu_star; sg[q] = s->morris[j * k + q].sigma; any |= isfinite(mu[q]); }
    if (!any) { pf_report_para(r, "%s: not applicable on this input.", mname(j)); continue; }
    char name[96], title[128], yl[96];
    snprintf(name, sizeof name, "%s%s", pre, mname(j));
    snprintf(title, sizeof title, "Morris mu* and sigma: %s (r used = %zu)", mname(j), s->used[j]);
    label_pu("effect per range", pf_metric_info((int)j)->unit, yl, sizeof yl);
    pf_plot_spec sp;
    pf_plot_spec_init(&sp, name);
    sp.title = title;
    sp.ylabel = yl;
    pf_bar_group g[2] = {{"mu*", mu, NULL, NULL, 0}, {"sigma", sg, NULL, NULL, 0}};
    st = pf_report_plot_bars(r, &sp, (int)k, lab, g, 2, err);
  }
  if (st != PF_OK) return st;
  pf_report_heading(r, lvl, "All Morris statistics");
  const char *h[] = {"metric", "parameter", "mu (metric unit)", "mu* (metric unit)", "sigma (metric unit)", "trajectories used"};
  pf_table *t = pf_table_create(6, h);
  for (size_t j = 0; j < m; j++)
    for (size_t q = 0; q < k; q++) {
      const pf_morris_effect *e = &s->morris[j * k + q];
      char mu[64], c[4][40];
      label_pu(mname(j), pf_metric_info((int)j)->unit, mu, sizeof mu);
      const double vv[3] = {e->mu, e->mu_star, e->sigma};
      for (int u = 0; u < 3; u++) { if (isfinite(vv[u])) snprintf(c[u], 40, "%.5g", vv[u]); else snprintf(c[u], 40, "n/a"); }
      snprintf(c[3], 40, "%zu", s->used[j]);
      const char *row[6] = {mu, pname(s, q), c[0], c[1], c[2], c[3]};
      pf_table_add_row_str(t, row);
    }
  st = pf_report_table(r, t);
  pf_table_destroy(t);
  return st;
}

static void sobol_range_warning(pf_report *r, const pf_study *s) {
  char buf[3072] = "";
  size_t Nmax = 0;
  const int n = sobol_range_text(s, buf, sizeof buf, &Nmax);
  if (n)
    pf_report_warning(r, "%d Sobol index estimate%s outside [0, 1] by more than %.3g, which a Sobol index "
                      "cannot be: N = %zu base rows are too few for %s. %s. Rerun with --samples %zu (the "
                      "intervals shrink as 1/sqrt(N); this N brings their half-width to %.3g).", n,
                      n == 1 ? " lies" : "s lie", s->opt.sobol_tol, s->N_or_r, n == 1 ? "it" : "them", buf, Nmax,
                      s->opt.sobol_tol);
}

static int sec_sobol(pf_report *r, const pf_study *s, const char *pre, int lvl, pf_error *err) {
  const size_t k = s->k, m = s->m;
  pf_report_para(r, "Sobol indices from a Saltelli plan of N = %zu base rows (%zu runs) drawn from GSL's Sobol "
                    "sequence: first-order S1 (Saltelli 2010) and total S_T (Jansen 1999), with %zu bootstrap "
                    "replicates for the %.0f %% percentile intervals (error bars). S1 is the share of the metric's "
                    "variance explained by the parameter alone, S_T including its interactions.",
                 s->N_or_r, s->nrun - 1, s->opt.n_boot, 100 * s->opt.conf);
  dropped_note(r, s, "base rows");
  const char *lab[PF_STUDY_MAX_K];
  for (size_t q = 0; q < k; q++) lab[q] = pname(s, q);
  int st = PF_OK;
  for (size_t j = 0; j < m && st == PF_OK; j++) {
    double v[6][PF_STUDY_MAX_K];
    int any = 0;
    for (size_t q = 0; q < k; q++) {
      const pf_sobol_index *x = &s->sobol[j * k + q];
      v[0][q] = x->S1; v[1][q] = x->S1_lo; v[2][q] = x->S1_hi;
      v[3][q] = x->ST; v[4][q] = x->ST_lo; v[5][q] = x->ST_hi;
      any |= isfinite(x->ST);
    }
    if (!any) { pf_report_para(r, "%s: not applicable on this input (or constant over the box).", mname(j)); continue; }
    char name[96], title[128];
    snprintf(name, sizeof name, "%s%s", pre, mname(j));
    snprintf(title, sizeof title, "Sobol indices: %s (rows used = %zu)", mname(j), s->used[j]);
    pf_plot_spec sp;
    pf_plot_spec_init(&sp, name);
    sp.title = title;
    sp.ylabel = "Sobol index (-)";
    pf_bar_group g[2] = {{"S1", v[0], v[1], v[2], 0}, {"S_T", v[3], v[4], v[5], 0}};
    st = pf_report_plot_bars(r, &sp, (int)k, lab, g, 2, err);
  }
  if (st != PF_OK) return st;
  sobol_range_warning(r, s);
  pf_report_heading(r, lvl, "All Sobol indices");
  const char *h[] = {"metric", "parameter", "S1", "S1 95% lo", "S1 95% hi", "S_T", "S_T 95% lo", "S_T 95% hi",
                     "variance (metric unit^2)", "rows used"};
  pf_table *t = pf_table_create(10, h);
  for (size_t j = 0; j < m; j++)
    for (size_t q = 0; q < k; q++) {
      const pf_sobol_index *x = &s->sobol[j * k + q];
      const double vv[7] = {x->S1, x->S1_lo, x->S1_hi, x->ST, x->ST_lo, x->ST_hi, s->var[j]};
      char c[8][40], mu[64];
      for (int u = 0; u < 7; u++) { if (isfinite(vv[u])) snprintf(c[u], 40, "%.4g", vv[u]); else snprintf(c[u], 40, "n/a"); }
      snprintf(c[7], 40, "%zu", s->used[j]);
      label_pu(mname(j), pf_metric_info((int)j)->unit, mu, sizeof mu);
      const char *row[10] = {mu, pname(s, q), c[0], c[1], c[2], c[3], c[4], c[5], c[6], c[7]};
      pf_table_add_row_str(t, row);
    }
  st = pf_report_table(r, t);
  pf_table_destroy(t);
  return st;
}

pf_status pf_study_report_append(pf_report *r, const pf_study *s, int lvl, const char *input_name,
                           const char *runs_csv, pf_error *err) {
  if (!r || !s || lvl < 1 || lvl > 5) return pf_seterr(err, PF_ERR_INVALID, "pf_study_report_append: bad argument");
  char pre[64];
  plot_prefix(s, input_name, pre, sizeof pre);
  pf_report_heading(r, lvl, "Sensitivity study (%s) on %s", pf_study_method_name(s->method), input_name ? input_name : "the input");
  pf_report_para(r, "%zu simulations (%zu failed) on %d thread%s; closed-loop controller; metrics as defined in "
                    "docs/sensitivity.md (n/a = not applicable, e.g. step metrics on an input without steps).",
                 s->nrun, s->nfailed, s->nthreads_used, s->nthreads_used == 1 ? "" : "s");
  char reading[4096] = "";
  pf_study_reading(s, reading, sizeof reading);
  pf_report_heading(r, lvl + 1, "Reading");
  pf_report_para(r, "%s", reading);
  pf_report_heading(r, lvl + 1, "Varied parameters (SI units)");
  sec_params(r, s);
  pf_report_heading(r, lvl + 1, "Metrics at the nominal point");
  if (!s->nominal_ok) pf_report_warning(r, "the nominal point could not be simulated: %s", s->nominal_msg);
  sec_nominal(r, s);
  pf_report_heading(r, lvl + 1, "Results");
  int st = PF_OK;
  switch (s->method) {
  case PF_STUDY_LOCAL: st = sec_local(r, s, pre, lvl + 2, err); break;
  case PF_STUDY_SWEEP: st = sec_sweep(r, s, pre, lvl + 2, err); break;
  case PF_STUDY_GRID: st = sec_grid(r, s, pre, lvl + 2, runs_csv, err); break;
  case PF_STUDY_MORRIS: st = sec_morris(r, s, pre, lvl + 2, err); break;
  case PF_STUDY_SOBOL: st = sec_sobol(r, s, pre, lvl + 2, err); break;
  default: break;
  }
  if (st != PF_OK) return st;
  sec_failures(r, s, lvl + 1, runs_csv);
  return pf_report_status(r, err);
}

pf_status pf_study_report_write(const char *dir, const pf_study *s, const char *input_name, pf_error *err) {
  if (!dir || !s) return pf_seterr(err, PF_ERR_INVALID, "pf_study_report_write: NULL argument");
  pf_report *r = pf_report_create(dir, "pamfinger sensitivity study", err);
  if (!r) return err ? err->status : PF_ERR_IO;
  int st = pf_study_report_append(r, s, 2, input_name, "runs.csv", err);
  if (st != PF_OK) {
    pf_report_abort(r);
    return st;
  }
  char *path = malloc(strlen(dir) + sizeof "/runs.csv");
  if (!path) {
    pf_report_abort(r);
    return pf_seterr(err, PF_ERR_NOMEM, "%s: out of memory", dir);
  }
  sprintf(path, "%s/runs.csv", dir);
  st = pf_study_write_runs_csv(path, s, err);
  free(path);
  if (st != PF_OK) {
    pf_report_abort(r);
    return st;
  }
  return pf_report_close(r, err);
}

/* ---------------------------------------------------------------- CSV */

/* A number, or nothing for NaN/Inf. */
static void num(FILE *f, double v) {
  char b[32];
  pf_format_double(v, b, sizeof b); /* shortest exact text; "" for NaN */
  fputs(b, f);
}

/* A text field, quoted, with '"' doubled. */
static void text(FILE *f, const char *t) {
  fputc('"', f);
  for (; *t; t++) {
    if (*t == '"') fputc('"', f);
    fputc(*t == '\n' ? ' ' : *t, f);
  }
  fputc('"', f);
}

typedef struct csv_job { const pf_study *s; int runs; } csv_job;

static int write_runs(FILE *f, const pf_study *s) {
  fprintf(f, "run,status");
  for (size_t q = 0; q < s->k; q++) fprintf(f, ",%s", pname(s, q));
  for (size_t j = 0; j < s->m; j++) fprintf(f, ",%s", mname(j));
  fprintf(f, ",message\n");
  for (size_t i = 0; i < s->nrun; i++) {
    fprintf(f, "%zu,%s", i, s->status[i] == PF_OK ? "ok" : "failed");
    for (size_t q = 0; q < s->k; q++) { fputc(',', f); num(f, s->X[i * s->k + q]); }
    for (size_t j = 0; j < s->m; j++) { fputc(',', f); num(f, s->Y[i * s->m + j]); }
    fputc(',', f);
    text(f, s->msg[i]);
    fputc('\n', f);
  }
  return ferror(f) ? 1 : 0;
}

static int csv_writer(FILE *f, void *user) {
  const csv_job *cj = user;
  const pf_study *s = cj->s;
  const size_t k = s->k, m = s->m;
  if (cj->runs || s->method == PF_STUDY_SWEEP || s->method == PF_STUDY_GRID) return write_runs(f, s);
  if (s->method == PF_STUDY_LOCAL) {
    fprintf(f, "metric,parameter,nominal,value,normalized_sensitivity\n");
    for (size_t j = 0; j < m; j++)
      for (size_t q = 0; q < k; q++) {
        fprintf(f, "%s,%s,", mname(j), pname(s, q));
        num(f, s->nominal[q]);
        fputc(',', f);
        num(f, s->local[j * k + q].J);
        fputc(',', f);
        num(f, s->local[j * k + q].normalized);
        fputc('\n', f);
      }
  } else if (s->method == PF_STUDY_MORRIS) {
    fprintf(f, "metric,parameter,mu,mu_star,sigma,trajectories_used\n");
    for (size_t j = 0; j < m; j++)
      for (size_t q = 0; q < k; q++) {
        const pf_morris_effect *e = &s->morris[j * k + q];
        fprintf(f, "%s,%s,", mname(j), pname(s, q));
        num(f, e->mu); fputc(',', f); num(f, e->mu_star); fputc(',', f); num(f, e->sigma);
        fprintf(f, ",%zu\n", s->used[j]);
      }
  } else if (s->method == PF_STUDY_SOBOL) {
    fprintf(f, "metric,parameter,S1,S1_lo,S1_hi,ST,ST_lo,ST_hi,variance,rows_used\n");
    for (size_t j = 0; j < m; j++)
      for (size_t q = 0; q < k; q++) {
        const pf_sobol_index *x = &s->sobol[j * k + q];
        const double v[7] = {x->S1, x->S1_lo, x->S1_hi, x->ST, x->ST_lo, x->ST_hi, s->var[j]};
        fprintf(f, "%s,%s", mname(j), pname(s, q));
        for (int u = 0; u < 7; u++) { fputc(',', f); num(f, v[u]); }
        fprintf(f, ",%zu\n", s->used[j]);
      }
  }
  return ferror(f) ? 1 : 0;
}

pf_status pf_study_write_csv(const char *path, const pf_study *s, pf_error *err) {
  if (!path || !s) return pf_seterr(err, PF_ERR_INVALID, "pf_study_write_csv: NULL argument");
  csv_job cj = {s, 0};
  return pf_write_atomic(path, csv_writer, &cj, err);
}

pf_status pf_study_write_runs_csv(const char *path, const pf_study *s, pf_error *err) {
  if (!path || !s) return pf_seterr(err, PF_ERR_INVALID, "pf_study_write_runs_csv: NULL argument");
  csv_job cj = {s, 1};
  return pf_write_atomic(path, csv_writer, &cj, err);
}
