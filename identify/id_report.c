/*
 * id_report.c: the Markdown report of an identification (pf_id_write_report) through
 * reports/pf_report.h: what was fitted to what, the estimates with standard errors and
 * 95 % intervals, the correlation matrix, one warning per parameter the data could not
 * determine (quoting the number that triggered it), fit quality per run, validation
 * scores, and plots of measured vs fitted force, residuals and force vs alpha_1.
 *
 * Assumptions: called from one thread (PLplot is not thread-safe); the runs are
 * re-simulated here with the fitted values (pf_id_score), which costs one simulation
 * per run. On any failure the report is aborted, so no partial report.md is left.
 */
#include "id_internal.h"
#include "pf_math.h"
#include "pf_report.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>


static const char *base_name(const char *p) {
  const char *s = strrchr(p, '/');
  return s ? s + 1 : p;
}

static void fmt(char *buf, size_t len, double v, const char *f) {
  if (isfinite(v)) snprintf(buf, len, f, v);
  else snprintf(buf, len, "n/a");
}

/* Plots of one run: measured vs simulated F(t), residual(t), F vs alpha_1; pmu(t) if
 * measured. tag is "fit1", "val1", ... */
static int run_plots(pf_report *r, const pf_id_run *run, const double *F, const double *pmu,
                     const char *tag, int with_resid, pf_error *err) {
  const pf_run_data *d = run->data;
  const size_t n = d->n;
  char name[80], title[700];
  double *res = malloc(n * sizeof *res), *adeg = malloc(n * sizeof *adeg);
  double *pk = malloc(n * sizeof *pk), *pmk = malloc(n * sizeof *pmk);
  if (!res || !adeg || !pk || !pmk) {
    free(res), free(adeg), free(pk), free(pmk);
    return pf_seterr(err, PF_ERR_NOMEM, "out of memory for plots");
  }
  for (size_t i = 0; i < n; i++) {
    res[i] = F[i] - d->force_N[i];
    adeg[i] = d->alpha1_rad[i] * 180 / PF_PI;
    pk[i] = pmu ? pmu[i] / 1e3 : NAN;
    pmk[i] = d->pmu_Pa ? d->pmu_Pa[i] / 1e3 : NAN;
  }
  int st = PF_OK;
  snprintf(name, sizeof name, "%s_force", tag);
  snprintf(title, sizeof title, "%s: measured and simulated force", base_name(d->path));
  pf_series s2[2] = {{"measured", n, d->time_s, d->force_N, PF_STYLE_LINE, 8},
                     {"model (fitted parameters)", n, d->time_s, F, PF_STYLE_LINE, 1}};
  st = pf_report_plot_lines(r, name, title, "t (s)", "F (N)", s2, 2, err);
  if (!st && with_resid) {
    snprintf(name, sizeof name, "%s_residual", tag);
    snprintf(title, sizeof title, "%s: residual F_model - F_measured", base_name(d->path));
    pf_series s1 = {"F_model - F_measured", n, d->time_s, res, PF_STYLE_LINE, 4};
    st = pf_report_plot_lines(r, name, title, "t (s)", "residual (N)", &s1, 1, err);
  }
  if (!st) {
    snprintf(name, sizeof name, "%s_force_alpha", tag);
    snprintf(title, sizeof title, "%s: force vs rocker angle", base_name(d->path));
    pf_series sa[2] = {{"measured", n, adeg, d->force_N, PF_STYLE_POINTS, 8},
                       {"model (fitted parameters)", n, adeg, F, PF_STYLE_LINE, 1}};
    st = pf_report_plot_lines(r, name, title, "alpha_1 (deg)", "F (N)", sa, 2, err);
  }
  if (!st && d->pmu_Pa && pmu) {
    snprintf(name, sizeof name, "%s_pmu", tag);
    snprintf(title, sizeof title, "%s: muscle gauge pressure", base_name(d->path));
    pf_series sp2[2] = {{"measured", n, d->time_s, pmk, PF_STYLE_LINE, 8},
                        {"model (fitted parameters)", n, d->time_s, pk, PF_STYLE_LINE, 1}};
    st = pf_report_plot_lines(r, name, title, "t (s)", "p_mu (kPa)", sp2, 2, err);
  }
  free(res), free(adeg), free(pk), free(pmk);
  return st;
}

static int quality_table(pf_report *r, const pf_id_run *runs, int nruns, const pf_id_quality *q) {
  static const char *const hdr[6] = {"run", "samples", "RMSE (N)", "fit NRMSE (%)",
                                     "max abs residual (N)", "RMSE p_mu (kPa)"};
  pf_table *t = pf_table_create(6, hdr);
  if (!t) return PF_ERR_NOMEM;
  for (int k = 0; k < nruns; k++) {
    char c[5][64];
    snprintf(c[0], sizeof c[0], "%zu", q[k].n);
    fmt(c[1], sizeof c[1], q[k].rmse_N, "%.4g");
    fmt(c[2], sizeof c[2], q[k].nrmse_fit_pct, "%.2f");
    fmt(c[3], sizeof c[3], q[k].max_abs_N, "%.4g");
    fmt(c[4], sizeof c[4], q[k].rmse_pmu_Pa / 1e3, "%.4g");
    const char *cells[6] = {base_name(runs[k].data->path), c[0], c[1], c[2], c[3], c[4]};
    pf_table_add_row_str(t, cells);
  }
  int st = pf_report_table(r, t);
  pf_table_destroy(t);
  return st;
}

/* Lines of text from id_text.c: "WARNING: ..." as warnings, "NOTE: ..." as paragraphs. */
static void text_lines(pf_report *r, char *buf) {
  char *save = NULL;
  for (char *l = strtok_r(buf, "\n", &save); l; l = strtok_r(NULL, "\n", &save)) {
    if (!strncmp(l, "WARNING: ", 9)) pf_report_warning(r, "%s", l + 9);
    else if (!strncmp(l, "NOTE: ", 6)) pf_report_para(r, "%s", l + 6);
    else pf_report_para(r, "%s", l);
  }
}

static void verdict_section(pf_report *r, const pf_id_report_input *in, const pf_id_result *res) {
  pf_report_heading(r, 2, "Verdict: %s", pf_id_verdict_name(res->verdict));
  if (res->verdict == PF_ID_VERDICT_OK)
    pf_report_para(r, "The solver converged, the residuals look like the noise (no misfit "
                      "warning) and every fitted parameter is determined.");
  char buf[8192];
  snprintf(buf, sizeof buf, "%s", res->verdict_msg);
  char *save = NULL;
  for (char *l = strtok_r(buf, "\n", &save); l; l = strtok_r(NULL, "\n", &save))
    pf_report_bullet(r, "%s", l);
  id_misfit_text(res, in->runs, in->nruns, buf, sizeof buf);
  text_lines(r, buf);
  id_angle_text(res, in->runs, in->nruns, buf, sizeof buf);
  text_lines(r, buf);
  pf_id_guard_text(res, in->runs, in->nruns, buf, sizeof buf);
  char *save2 = NULL;
  for (char *l = strtok_r(buf, "\n", &save2); l; l = strtok_r(NULL, "\n", &save2)) pf_report_warning(r, "%s", l);
  static const char *const hdr[7] = {"run", "lag-1 autocorr. (angle part)", "Durbin-Watson", "Ljung-Box p",
                                     "edge RMS ratio", "edge limit", "s^2 band"};
  pf_table *t = pf_table_create(7, hdr);
  for (int k = 0; t && k < in->nruns && k < res->nruns; k++) {
    const pf_id_misfit *mf = &res->mf[k];
    char c[6][64];
    snprintf(c[0], 64, "%.3f (%.3f)", mf->lag1, mf->lag1_expected);
    fmt(c[1], 64, mf->dw, "%.3f");
    fmt(c[2], 64, mf->lb_p, "%.3g");
    fmt(c[3], 64, mf->edge_ratio, "%.3f");
    fmt(c[4], 64, mf->edge_limit, "%.3f");
    snprintf(c[5], 64, "s^2 = %.4g in [%.4g, %.4g]?", res->s2, res->s2_lo, res->s2_hi);
    const char *cells[7] = {base_name(in->runs[k].data->path), c[0], c[1], c[2], c[3], c[4], c[5]};
    pf_table_add_row_str(t, cells);
  }
  if (t) pf_report_table(r, t);
  pf_table_destroy(t);
  pf_report_para(r, "Misfit tests: s^2 against its chi-square band (%ld dof, false-alarm rate "
                    "1e-3; widened by the spread of the angle error's part over its simulated "
                    "realisations) around the value a right model gives (%.4g: sensor noise plus "
                    "the part of the angle error the fit does not absorb); the lag-1 "
                    "autocorrelation of the force residuals more than %.2f (plus the spread over "
                    "the draws) away from what the encoder's held offsets give (in brackets); RMS of "
                    "the residual within 100 ms after the input's steps against the rest above the "
                    "F quantile (at least 1.25).", res->dof, res->s2_expected, res->autocorr_limit);
}

static void estimates_table(pf_report *r, const pf_id_result *res) {
  static const char *const hdr[11] = {"parameter", "unit", "start", "estimate", "std. error",
                                      "95% low", "95% high", "rel. s.e. (%)", "se/classic",
                                      "angle (%)", "verdict"};
  pf_table *t = pf_table_create(11, hdr);
  for (int j = 0; t && j < res->n; j++) {
    const pf_param_desc *d = pf_param_info(res->idx[j]);
    const double sc = d->show_scale;
    char c[9][160], nm[64];
    fmt(c[0], 160, res->start[j] / sc, "%.6g");
    fmt(c[1], 160, res->value[j] / sc, "%.6g");
    fmt(c[2], 160, res->se[j] / sc, "%.3g");
    fmt(c[3], 160, res->ci_lo[j] / sc, "%.6g");
    fmt(c[4], 160, res->ci_hi[j] / sc, "%.6g");
    id_rse_cell(res, j, 0, c[5], 160);
    fmt(c[6], 160, res->se[j] / res->se_classic[j], "%.3g");
    fmt(c[7], 160, 100 * res->input_var_share[j], "%.3g");
    const int f = res->flags[j];
    if (f & PF_ID_FLAG_ABSURD) snprintf(c[8], 160, "ABSURD (far from the start)");
    else if (f & PF_ID_FLAG_NOCOV) snprintf(c[8], 160, "no covariance");
    else if (f & PF_ID_FLAG_RSE)
      snprintf(c[8], 160, id_rse_shown(res, j) ? "NOT determined (rel. s.e.)" : "NOT determined (within one s.e. of 0)");
    else if (f & PF_ID_FLAG_CORR)
      snprintf(c[8], 160, "determined, correlated with %s (%.4f)",
               pf_id_short_name(res->idx[res->corr_with[j]], nm, sizeof nm), res->corr_abs[j]);
    else snprintf(c[8], 160, "determined");
    if (f & PF_ID_FLAG_BOUND) strncat(c[8], "; on a bound", 159 - strlen(c[8]));
    if (f & PF_ID_FLAG_NONLIN) strncat(c[8], "; interval NOT reliable (see the warnings)", 159 - strlen(c[8]));
    const char *cells[11] = {d->name, d->show_unit, c[0], c[1], c[2], c[3], c[4], c[5], c[6], c[7], c[8]};
    pf_table_add_row_str(t, cells);
  }
  if (t) pf_report_table(r, t);
  pf_table_destroy(t);
  for (int j = 0; j < res->n; j++)
    if (isfinite(res->se[j]) && !id_rse_shown(res, j)) {
      pf_report_para(r, "rel. s.e. n/a: the estimate is within one standard error of 0, where "
                        "se / |estimate| is no measure of how well the data determine it (it only "
                        "grows as the estimate nears 0); the std. error column gives the absolute "
                        "uncertainty.");
      break;
    }
}

static void determined_section(pf_report *r, const pf_id_report_input *in, const pf_id_result *res) {
  pf_report_heading(r, 2, "What these data determine");
  char buf[8192];
  id_pair_text(res, in->runs, in->nruns, buf, sizeof buf);
  id_flag_text(res, in->runs, in->nruns, buf + strlen(buf), sizeof buf - strlen(buf));
  if (!buf[0])
    pf_report_para(r, "Every fitted parameter is determined: no |correlation| above %.2f and no "
                      "relative standard error above %.0f %%.", res->corr_limit, 100 * res->rse_limit);
  text_lines(r, buf);
  if (isfinite(res->sv_ratio)) {
    char dir_txt[512] = "";
    size_t l = 0;
    for (int j = 0; j < res->n && l < sizeof dir_txt; j++) {
      char nm[64];
      l += (size_t)snprintf(dir_txt + l, sizeof dir_txt - l, "%s%+.3f %s", j ? ", " : "",
                            res->sv_min_dir[j], pf_id_short_name(res->idx[j], nm, sizeof nm));
    }
    pf_report_para(r, "Least determined combination (smallest singular value of the column-"
                      "normalised Jacobian, s_min/s_max = %.3g): %s.", res->sv_ratio, dir_txt);
  }
}

static void starts_table(pf_report *r, const pf_id_result *res, const pf_id_options *o) {
  const int n = res->n;
  const char *hdr[PF_ID_MAXP + 5];
  char names[PF_ID_MAXP][96];
  hdr[0] = "start";
  for (int j = 0; j < n; j++) {
    const pf_param_desc *d = pf_param_info(res->idx[j]);
    char nm[64];
    snprintf(names[j], sizeof names[j], "%s%s%s%s", pf_id_short_name(res->idx[j], nm, sizeof nm),
             d->show_unit[0] ? " (" : "", d->show_unit, d->show_unit[0] ? ")" : "");
    hdr[j + 1] = names[j];
  }
  hdr[n + 1] = "final cost";
  hdr[n + 2] = "iterations";
  hdr[n + 3] = "termination";
  hdr[n + 4] = "reached the best?";
  pf_report_para(r, "Starts: %d (the given start plus Latin hypercube points, seed %lu), %d "
                    "finished, %d reached the best cost within %.0e relative; best = start %d.",
                 res->nstarts, o->seed, res->starts_ok, res->starts_at_best, o->best_rtol,
                 res->best_start + 1);
  pf_table *t = pf_table_create(n + 5, hdr);
  for (int k = 0; t && k < res->nstarts; k++) {
    const pf_id_start *st = &res->starts[k];
    char c[PF_ID_MAXP + 5][64];
    const char *cells[PF_ID_MAXP + 5];
    snprintf(c[0], 64, "%d%s", k + 1, k == res->best_start ? " (best)" : "");
    for (int j = 0; j < n; j++) fmt(c[j + 1], 64, st->x0[j] / pf_param_info(res->idx[j])->show_scale, "%.5g");
    fmt(c[n + 1], 64, st->cost, "%.8g");
    snprintf(c[n + 2], 64, "%d", st->iterations);
    snprintf(c[n + 3], 64, "%s", st->status == PF_OK ? pf_lsq_termination_name(st->termination)
                                                     : pf_strerror(st->status));
    snprintf(c[n + 4], 64, "%s", st->at_best ? "yes" : "no");
    for (int j = 0; j < n + 5; j++) cells[j] = c[j];
    pf_table_add_row_str(t, cells);
  }
  if (t) pf_report_table(r, t);
  pf_table_destroy(t);
}

pf_status pf_id_write_report(const char *dir, const pf_id_report_input *in, const pf_id_result *res,
                       pf_error *err) {
  if (!dir || !in || !res || !in->runs || in->nruns < 1 || !in->opt)
    return pf_seterr(err, PF_ERR_INVALID, "pf_id_write_report: NULL argument");
  pf_report *r = pf_report_create(dir, in->title ? in->title : "Parameter identification", err);
  if (!r) return err ? err->status : PF_ERR_IO;
  const pf_id_options *o = in->opt;
  const int n = res->n;
  int st = PF_OK;
  double *F = NULL, *pmu = NULL;

  int anyp = 0;
  for (int k = 0; k < in->nruns; k++)
    if ((in->runs[k].data->pmu_Pa && o->sigma_pmu_Pa > 0) || (in->runs[k].data->p1_Pa && o->sigma_p1_Pa > 0))
      anyp = 1;
  pf_report_para(r, "Fit of %d model parameter(s) to %d recorded run(s) by weighted nonlinear "
                    "least squares (Ceres, Levenberg-Marquardt, %s). Residuals: (F_model - "
                    "F_measured) / sigma_eff for every sample, sigma_eff^2 = (%.4g N)^2 + (dF/dalpha_1 "
                    "sigma_alpha)^2 (the measured angle's error)%s. See docs/identify.md for the "
                    "method and its caveats.",
                 n, in->nruns, res->jacobian == PF_ID_JAC_FD ? "central-difference Jacobian of the simulation"
                                                             : "Jacobian from the forward sensitivities",
                 o->sigma_force_N,
                 anyp ? ", plus the measured pressure channels divided by their sigma (below)" : "");
  if (anyp)
    pf_report_para(r, "Pressure sigmas: pmu_Pa %.4g Pa, p1_Pa %.4g Pa (0 = channel not fitted).",
                   o->sigma_pmu_Pa, o->sigma_p1_Pa);
  if (in->command) pf_report_para(r, "Command: `%s`", in->command);
  for (int k = 0; k < in->nruns; k++) {
    const pf_run_data *d = in->runs[k].data;
    char ac[64], ko[64];
    pf_param_format(&in->runs[k].params, pf_param_index("object.alpha_contact"), 0, ac, sizeof ac);
    pf_param_format(&in->runs[k].params, pf_param_index("object.K_obj"), 0, ko, sizeof ko);
    pf_report_bullet(r, "`%s`: %zu samples, %.4g s; channels: force_N%s%s%s; drive: %s; "
                        "alpha_contact = %s, K_obj = %s",
                     d->path, d->n, d->time_s[d->n - 1] - d->time_s[0],
                     (d->pmu_Pa && o->sigma_pmu_Pa > 0) ? ", pmu_Pa (fitted)" : (d->pmu_Pa ? ", pmu_Pa (not fitted)" : ""),
                     (d->p1_Pa && o->sigma_p1_Pa > 0) ? ", p1_Pa (fitted)" : (d->p1_Pa ? ", p1_Pa (not fitted)" : ""),
                     d->vref_V ? ", vref_V" : "",
                     in->runs[k].replay ? "replayed vref_V" : "simulated controller", ac, ko);
  }
  if (in->fitted_path) pf_report_para(r, "Fitted parameter file: `%s` (loads into every subcommand).",
                                      in->fitted_path);

  /* ---- verdict and misfit first: before any number of the fit */
  verdict_section(r, in, res);

  /* ---- estimates */
  pf_report_heading(r, 2, "Estimates");
  estimates_table(r, res);
  if (res->cov_method == PF_ID_COV_ROBUST)
    pf_report_para(r, "Standard errors (robust): the sandwich A^-1 B A^-1 with A = J^T J of the "
                      "weighted residuals and B the long-run variance of the scores J^T r for "
                      "residuals that are stationary in each channel (their autocovariances from "
                      "all samples, Bartlett, lag up to %d samples: serially correlated "
                      "residuals), plus the "
                      "measured angle's error propagated through the model (%d simulated "
                      "encoder-error realisations; column 'angle %%' is its share of the variance). "
                      "Column 'se/classic' compares with s^2 (J^T J)^-1, s^2 = %.4g. Intervals: "
                      "estimate -+ t(0.975, %.4g) s.e. = %.4f s.e. (m = %ld residuals, n = %d; "
                      "the degrees of freedom are those of the long-run variance, 1.5 T / lag, "
                      "where fewer than m - n = %ld). "
                      "These are local, linearised uncertainties; they assume the model is right.",
                   res->hac_lag, res->input_draws, res->s2, fmin((double)res->dof, res->hac_edf),
                   res->tcrit, res->m, n, res->dof);
  else
    pf_report_para(r, "Standard errors (classic): square roots of the diagonal of cov = s^2 "
                      "(J^T J)^-1 with s^2 = %.4g (m = %ld residuals, n = %d); intervals: estimate "
                      "-+ t(0.975, %ld) s.e. = %.4f s.e. They assume white noise and an exact "
                      "angle.", res->s2, res->m, n, res->dof, res->tcrit);
  if (res->cov_ok && n > 1) {
    pf_report_heading(r, 3, "Correlation matrix");
    const char *hdr[PF_ID_MAXP + 1];
    char names[PF_ID_MAXP][64];
    hdr[0] = "";
    for (int j = 0; j < n; j++) hdr[j + 1] = pf_id_short_name(res->idx[j], names[j], 64);
    pf_table *t = pf_table_create(n + 1, hdr);
    for (int i = 0; i < n; i++) pf_table_add_row_labeled(t, hdr[i + 1], res->corr + i * n, "%.4f");
    pf_report_table(r, t);
    pf_table_destroy(t);
  }
  determined_section(r, in, res);

  /* ---- solver */
  pf_report_heading(r, 2, "Solver and starts");
  pf_report_bullet(r, "termination of the best start: %s after %d iterations (%d successful "
                      "steps): %s", pf_lsq_termination_name(res->summary.termination),
                   res->summary.iterations, res->summary.successful_steps, res->summary.message);
  pf_report_bullet(r, "cost (1/2 sum of squared weighted residuals): start %.6g, final %.6g",
                   res->summary.initial_cost, res->cost);
  pf_report_bullet(r, "%ld simulations (%d per Jacobian, %s), %ld Jacobian and %ld residual "
                      "evaluations; %.3f s wall, %.3f s in the simulator",
                   res->n_sims, res->sims_per_jacobian,
                   res->jacobian == PF_ID_JAC_FD ? "central differences" : "forward sensitivities",
                   res->n_jacobian_evals, res->n_residual_evals, res->wall_s, res->sim_s);
  if (res->jacobian == PF_ID_JAC_FD || !(o->coarse_rtol > o->fit_rtol && o->fit_rtol > 0))
    pf_report_bullet(r, "integration tolerance during the fit: rtol = atol = %.1e; central-"
                        "difference step %.1e (scaled variables)", o->fit_rtol, o->diff_step);
  else
    pf_report_bullet(r, "integration tolerance during the fit: rtol = atol = %.1e to the coarse "
                        "minimum (and for the angle-error draws), then %.1e for the final "
                        "iterations from there", o->coarse_rtol, o->fit_rtol);
  starts_table(r, res, o);

  /* ---- quality */
  pf_report_heading(r, 2, "Fit quality per run");
  quality_table(r, in->runs, in->nruns, res->run);
  pf_report_para(r, "NRMSE fit = 100 (1 - |F_model - F_measured| / |F_measured - mean|) %%; "
                    "with a %.3g N force noise the RMSE cannot fall below about that value.",
                 o->sigma_force_N);
  if (in->nval > 0 && in->val && in->val_q) {
    pf_report_heading(r, 2, "Validation (fitted parameters, not refitted)");
    quality_table(r, in->val, in->nval, in->val_q);
  }

  /* ---- plots */
  pf_report_heading(r, 2, "Plots");
  st = pf_report_status(r, err);
  for (int k = 0; !st && k < in->nruns + in->nval; k++) {
    const int isval = k >= in->nruns;
    const pf_id_run *run0 = isval ? &in->val[k - in->nruns] : &in->runs[k];
    pf_id_run run = *run0;
    if (!isval && (st = pf_id_apply(res, &run.params, err))) break;
    const size_t nn = run.data->n;
    free(F);
    free(pmu);
    F = malloc(nn * sizeof *F);
    pmu = malloc(nn * sizeof *pmu);
    if (!F || !pmu) {
      st = pf_seterr(err, PF_ERR_NOMEM, "out of memory");
      break;
    }
    pf_id_quality q;
    if ((st = pf_id_score(&run, o, &q, F, pmu, err))) break;
    char tag[32];
    snprintf(tag, sizeof tag, "%s%d", isval ? "val" : "fit", isval ? k - in->nruns + 1 : k + 1);
    pf_report_heading(r, 3, "%s `%s`", isval ? "Validation run" : "Fitted run", run.data->path);
    st = run_plots(r, &run, F, pmu, tag, 1, err);
  }
  free(F);
  free(pmu);
  if (!st) st = pf_report_status(r, err);
  if (st) {
    pf_report_abort(r);
    return st;
  }
  return pf_report_close(r, err);
}
