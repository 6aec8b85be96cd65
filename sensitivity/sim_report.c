/*
 * sim_report.c: the Markdown report of one simulation (`pamfinger simulate --report DIR`):
 * summary numbers, the parameter table with origins, and the plots F/F_ref vs t, F vs
 * alpha_1 (the paper's Fig. 6b view), pressures vs t and the valve command.
 *
 * The tracking numbers are the sensitivity module's metrics (pf_track_metrics_trace), so
 * the report, `simulate`'s printed summary and every study agree on what "rmse_N" means.
 * Measured channels of the input are drawn as light points under the model's lines, so
 * the model stays visible where both overlap. One thread only (PLplot).
 */
#include "pf_sensitivity.h"
#include "pf_math.h"

#include "pf_report.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>


void pf_sim_summarize(const pf_trace *tr, const pf_params *p, const pf_run_data *run,
                      pf_sim_summary *s) {
  pf_track_metrics tm;
  if (pf_track_metrics_trace(tr, p, NULL, &tm, NULL) != PF_OK) memset(&tm, 0, sizeof tm);
  s->rmse_N = tm.rmse_N;
  s->max_abs_error_N = tm.max_abs_error_N;
  s->peak_pmu_kPa = tm.peak_pmu_kPa;
  s->saturated_fraction = tm.saturated_fraction;
  double p1 = -INFINITY, sm = 0;
  size_t slack = 0;
  for (size_t i = 0; i < tr->n; i++) {
    p1 = fmax(p1, tr->p1_Pa[i]);
    if (tr->Fx_N[i] <= 0.0) slack++;
    if (run && run->force_N) sm += (tr->F_N[i] - run->force_N[i]) * (tr->F_N[i] - run->force_N[i]);
  }
  s->peak_p1_kPa = p1 / 1e3;
  s->slack_fraction = tr->n ? (double)slack / (double)tr->n : NAN;
  s->rmse_vs_measured_N = (run && run->force_N && tr->n) ? sqrt(sm / (double)tr->n) : NAN;
}

static int plots(pf_report *r, const pf_run_data *run, const pf_trace *tr, pf_error *err) {
  const size_t n = tr->n;
  double *deg = malloc(n * sizeof *deg), *p1k = malloc(n * sizeof *p1k), *pmk = malloc(n * sizeof *pmk);
  double *pmm = run && run->pmu_Pa ? malloc(n * sizeof *pmm) : NULL;
  const double *fmeas = run ? run->force_N : NULL;
  int st = PF_OK;
  if (!deg || !p1k || !pmk || (run && run->pmu_Pa && !pmm)) {
    st = pf_seterr(err, PF_ERR_NOMEM, "out of memory");
    goto out;
  }
  for (size_t i = 0; i < n; i++) {
    deg[i] = tr->alpha1_rad[i] * PF_DEG_PER_RAD;
    p1k[i] = tr->p1_Pa[i] / 1e3;
    pmk[i] = tr->pmu_Pa[i] / 1e3;
    if (pmm) pmm[i] = run->pmu_Pa[i] / 1e3;
  }
  pf_series s[3];
  int ns = 0;
  /* measured first (light points), then the model on top */
  if (fmeas) s[ns++] = (pf_series){"F (measured)", n, tr->time_s, fmeas, PF_STYLE_POINTS, 8};
  s[ns++] = (pf_series){"F (simulated)", n, tr->time_s, tr->F_N, PF_STYLE_LINE, 1};
  s[ns++] = (pf_series){"F_ref (virtual object)", n, tr->time_s, tr->Fref_N, PF_STYLE_LINE, 2};
  if ((st = pf_report_plot_lines(r, "force_time", "Fingertip force and reference", "t (s)",
                                 "force (N)", s, ns, err)) != PF_OK)
    goto out;
  ns = 0;
  if (fmeas) s[ns++] = (pf_series){"F (measured)", n, deg, fmeas, PF_STYLE_POINTS, 8};
  s[ns++] = (pf_series){"F (simulated)", n, deg, tr->F_N, PF_STYLE_LINE, 1};
  s[ns++] = (pf_series){"F_ref", n, deg, tr->Fref_N, PF_STYLE_LINE, 2};
  if ((st = pf_report_plot_lines(r, "force_alpha", "Force vs rocker angle (paper Fig. 6b view)",
                                 "alpha_1 (deg)", "force (N)", s, ns, err)) != PF_OK)
    goto out;
  ns = 0;
  if (pmm) s[ns++] = (pf_series){"p_mu (measured)", n, tr->time_s, pmm, PF_STYLE_POINTS, 8};
  s[ns++] = (pf_series){"p1 (valve output)", n, tr->time_s, p1k, PF_STYLE_LINE, 3};
  s[ns++] = (pf_series){"p_mu (muscle)", n, tr->time_s, pmk, PF_STYLE_LINE, 4};
  if ((st = pf_report_plot_lines(r, "pressures", "Valve output and muscle pressure (gauge)",
                                 "t (s)", "pressure (kPa)", s, ns, err)) != PF_OK)
    goto out;
  s[0] = (pf_series){"V_ref", n, tr->time_s, tr->vref_V, PF_STYLE_LINE, 5};
  st = pf_report_plot_lines(r, "valve_command", "Valve command", "t (s)", "V_ref (V)", s, 1, err);
out:
  free(deg);
  free(p1k);
  free(pmk);
  free(pmm);
  return st;
}

static void summary_table(pf_report *r, const pf_trace *tr, const pf_sim_summary *sm,
                          const pf_sim_stats *st) {
  const char *h[3] = {"quantity", "value", "unit"};
  pf_table *t = pf_table_create(3, h);
  char v[64];
  const struct { const char *name; double val; const char *unit; } rows[] = {
      {"samples", (double)tr->n, "-"},
      {"duration", tr->time_s[tr->n - 1] - tr->time_s[0], "s"},
      {"rmse_N: RMS of e = F_ref - F", sm->rmse_N, "N"},
      {"max_abs_error_N: max |e|", sm->max_abs_error_N, "N"},
      {"peak_pmu_kPa: peak muscle pressure p_mu", sm->peak_pmu_kPa, "kPa"},
      {"peak valve pressure p1", sm->peak_p1_kPa, "kPa"},
      {"time with slack tendon (F_x = 0)", 100.0 * sm->slack_fraction, "%"},
      {"time with saturated valve command", 100.0 * sm->saturated_fraction, "%"},
      {"RMS of F - measured force", sm->rmse_vs_measured_N, "N"},
  };
  for (size_t i = 0; i < sizeof rows / sizeof rows[0]; i++) {
    if (!isfinite(rows[i].val)) continue;
    snprintf(v, sizeof v, "%.6g", rows[i].val);
    const char *cells[3] = {rows[i].name, v, rows[i].unit};
    pf_table_add_row_str(t, cells);
  }
  if (st) {
    snprintf(v, sizeof v, "%ld (%ld rejected)", st->steps, st->rejected);
    const char *c1[3] = {"integrator steps", v, "-"};
    pf_table_add_row_str(t, c1);
    char w[64];
    snprintf(w, sizeof w, "%ld", st->rhs_evals);
    const char *c2[3] = {"right-hand-side evaluations", w, "-"};
    pf_table_add_row_str(t, c2);
  }
  pf_report_table(r, t);
  pf_table_destroy(t);
}

static void params_table(pf_report *r, const pf_params *p, const pf_param_origins *o) {
  const char *h[4] = {"parameter", "value", "unit", "origin"};
  pf_table *t = pf_table_create(4, h);
  for (int i = 0; i < pf_param_count(); i++) {
    const pf_param_desc *d = pf_param_info(i);
    char val[128];
    pf_param_format(p, i, 0, val, sizeof val);
    /* pf_param_format gives "55 mm": split value and unit for the table */
    const char *unit = d->show_unit && d->kind == PF_PARAM_REAL ? d->show_unit : "";
    size_t lv = strlen(val), lu = strlen(unit);
    if (lu && lv > lu + 1 && strcmp(val + lv - lu, unit) == 0) val[lv - lu - 1] = '\0';
    const char *cells[4] = {d->name, val, unit, o ? o->where[i] : ""};
    pf_table_add_row_str(t, cells);
  }
  pf_report_table(r, t);
  pf_table_destroy(t);
}

/* While the tendon is slack F is the weight term kW of the statics (docs/model.md
 * section 2); its range over the slack samples, from the model, not from Table 1. */
static void slack_note(pf_report *r, const pf_params *p, const pf_trace *tr) {
  double lo = INFINITY, hi = -INFINITY;
  for (size_t i = 0; i < tr->n; i++) {
    pf_pose ps;
    if (tr->Fx_N[i] > 0.0 || pf_linkage_pose(p, tr->alpha1_rad[i], &ps, NULL, NULL) != PF_OK) continue;
    lo = fmin(lo, ps.kW);
    hi = fmax(hi, ps.kW);
  }
  if (!(lo <= hi)) return;
  pf_report_para(r,
                 "While the tendon is slack the fingertip force is the coupler's weight alone "
                 "(here %.3g to %.3g N): below the angle where the controller's pressure "
                 "overcomes the spring preload the device cannot render small forces.",
                 lo, hi);
}

/* "What to distrust": the accuracy guard's verdict on the solver error in F (docs/model.md
 * section 9), a replayed command the valve clips, and how many physical parameters are
 * still the paper's defaults (the force is then the model's prediction for that device,
 * not for the user's). */
static void trust_section(pf_report *r, const pf_params *p, const pf_param_origins *o,
                          const pf_run_data *run, const pf_sim_stats *st, int vref_replayed) {
  pf_report_heading(r, 2, "What to distrust");
  const double target = PF_GUARD_TARGET_ATOL * p->solver.atol;
  if (st && (st->guard & PF_GUARD_WARN)) {
    char w[512];
    pf_guard_warning(st, target, w, sizeof w);
    pf_report_warning(r, "Solver accuracy: %s", w);
  } else if (st && (st->guard & PF_GUARD_REFINED)) {
    pf_report_bullet(r, "Solver accuracy: the accuracy guard (docs/model.md section 9) re-ran the "
                        "simulation at rtol = atol = %.3g; its estimate of |F - F_converged| is %.2g N, "
                        "within the target of %.2g N.", st->guard_rtol, st->guard_error_N, target);
  } else if (st) {
    pf_report_bullet(r, "Solver accuracy: the accuracy guard (docs/model.md section 9) predicted "
                        "|F - F_converged| = %.2g N at these tolerances, within the target of %.2g N "
                        "(an estimate from the linearised loop, not a bound).",
                     fmax(st->guard_predicted_N, st->guard_check_N), target);
  }
  if (vref_replayed && run && run->vref_V) {
    size_t out = 0, first = 0;
    for (size_t i = 0; i < run->n; i++)
      if (run->vref_V[i] < p->valve.V_min || run->vref_V[i] > p->valve.V_max)
        if (out++ == 0) first = i;
    if (out)
      pf_report_warning(r, "%zu of %zu recorded V_ref samples (first at t = %.6g s: %.6g V) lie outside "
                           "the valve's range [%.6g, %.6g] V (valve.V_min, valve.V_max); the replay "
                           "clips them, so the plant saw another command than the file holds.",
                        out, run->n, run->time_s[first], run->vref_V[first], p->valve.V_min, p->valve.V_max);
  }
  int nphys = 0, ndef = 0;
  for (int i = 0; o && i < pf_param_count(); i++) {
    if (!pf_param_is_physical(i)) continue;
    nphys++;
    ndef += strcmp(o->where[i], "default") == 0;
  }
  if (ndef)
    pf_report_bullet(r, "Parameters: %d of the %d physical parameters are the built-in defaults (the "
                        "paper's Table 1 device; 'default' in the table below), not values measured or "
                        "fitted for your device: the force is the model's prediction for that device. "
                        "`pamfinger identify` fits the uncertain ones to a recorded run.", ndef, nphys);
  pf_report_bullet(r, "Model: the numbers are the plant model's (docs/model.md: the paper's "
                      "linkage statics, muscle law, second-order valve and ISO 6358 flow, an isothermal "
                      "muscle pressure), not a measurement; how far it matches a real device is what "
                      "`pamfinger identify` measures on recorded runs.");
}

pf_status pf_sim_report_write(const char *dir, const char *title, const pf_params *p,
                        const pf_param_origins *o, const pf_run_data *run, const pf_trace *tr,
                        const pf_sim_stats *st, int vref_replayed, pf_error *err) {
  if (!dir || !p || !tr || tr->n < 1)
    return pf_seterr(err, PF_ERR_INVALID, "pf_sim_report_write: NULL argument or empty trace");
  pf_report *r = pf_report_create(dir, NULL, err);
  if (!r) return err ? err->status : PF_ERR_IO;
  pf_sim_summary sm;
  pf_sim_summarize(tr, p, run, &sm);
  pf_report_heading(r, 1, "Simulation of %s", title ? title : "the input");
  pf_report_para(r,
                 "Plant model of docs/model.md integrated with an embedded Runge-Kutta pair "
                 "(%s, rtol %.3g); one output row per input sample. Pressures are gauge. %s",
                 p->solver.method == PF_METHOD_DP54 ? "Dormand-Prince 5(4)" : "Bogacki-Shampine 3(2)",
                 p->solver.rtol,
                 vref_replayed ? "The valve was driven by the recorded V_ref (open-loop replay)."
                 : run && run->vref_V
                     ? "The valve was driven by the simulated PID controller (--closed-loop: the "
                       "input's vref_V column was ignored)."
                     : "The valve was driven by the simulated PID controller.");
  pf_report_heading(r, 2, "Summary");
  pf_report_para(r, "Tracking numbers as defined in docs/sensitivity.md (the same metrics as the "
                    "sensitivity studies).");
  summary_table(r, tr, &sm, st);
  if (st && isfinite(st->first_outside_t))
    pf_report_warning(r,
                      "alpha_1 leaves the working range [%.2f, %.2f] deg (first at t = %.4g s, "
                      "alpha_1 = %.2f deg); the linkage still assembles there, but the design was "
                      "not made for it.",
                      p->linkage.alpha_min * PF_DEG_PER_RAD, p->linkage.alpha_max * PF_DEG_PER_RAD,
                      st->first_outside_t, st->outside_a1 * PF_DEG_PER_RAD);
  if (sm.slack_fraction > 0) slack_note(r, p, tr);
  trust_section(r, p, o, run, st, vref_replayed);
  pf_report_heading(r, 2, "Plots");
  if (run && (run->force_N || run->pmu_Pa))
    pf_report_para(r, "Measured channels are the grey points, drawn under the model's lines.");
  int rc = plots(r, run, tr, err);
  if (rc != PF_OK) {
    pf_report_abort(r);
    return rc;
  }
  pf_report_heading(r, 2, "Parameters");
  params_table(r, p, o);
  return pf_report_close(r, err);
}
