/*
 * identify.c: the parts of pf_identify.h around the fit: parameter names, default bounds,
 * the fit set (pf_id_spec), the default options, the hint sentences, applying an estimate
 * and scoring a run with given parameters (validation). The fit itself is id_fit.c, its
 * statistics id_stats.c and id_diag.c, the text and CSV outputs id_text.c.
 *
 * Assumptions: names are those of the model's parameter table; nothing prints; no global
 * mutable state.
 */
#include "id_internal.h"

#include <gsl/gsl_cdf.h>
#include <gsl/gsl_linalg.h>
#include <gsl/gsl_randist.h>
#include <gsl/gsl_rng.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

/* The default fit set of the issue, by short name. */
#define DEFAULT_LIST "E,n_i,zeta,omega_n,C,b"


/* ---------------------------------------------------------------- names and bounds */

const char *pf_id_short_name(int idx, char *buf, size_t len) {
  const pf_param_desc *d = pf_param_info(idx);
  if (!d) {
    snprintf(buf, len, "?");
    return buf;
  }
  const char *dot = strchr(d->name, '.');
  const char *key = dot ? dot + 1 : d->name;
  int count = 0;
  for (int i = 0; i < pf_param_count(); i++) {
    const char *nm = pf_param_info(i)->name, *dt = strchr(nm, '.');
    if (!strcmp(dt ? dt + 1 : nm, key)) count++;
  }
  snprintf(buf, len, "%s", count == 1 ? key : d->name);
  return buf;
}

pf_status pf_id_resolve(const char *name, int *idx, pf_error *err) {
  if (!name || !idx) return pf_seterr(err, PF_ERR_INVALID, "pf_id_resolve: NULL argument");
  *idx = -1;
  pf_error le;
  pf_clearerr(&le);
  const int found = pf_param_lookup(name, &le); /* the model's one resolver of names */
  if (found < 0)
    return pf_seterr(err, PF_ERR_INVALID, "%s (short names of the default fit set: E, n_i, zeta, "
                     "omega_n, C, b)", le.msg);
  if (pf_param_info(found)->kind != PF_PARAM_REAL)
    return pf_seterr(err, PF_ERR_INVALID, "parameter '%s' (%s) is a word option and cannot be fitted",
                     name, pf_param_info(found)->name);
  *idx = found;
  return PF_OK;
}

void pf_id_default_bounds(int idx, const pf_params *p, double *lo, double *hi) {
  const pf_param_desc *d = pf_param_info(idx);
  const double s = pf_param_get(p, idx);
  double l = d->lo, h = d->hi;
  const double range = (isfinite(l) && isfinite(h)) ? h - l : 1.0;
  if (d->lo_open) l = (l == 0 && s > 0) ? s * 1e-3 : l + 1e-9 * range;
  if (d->hi_open) h = h - 1e-9 * range;
  if (!strcmp(d->name, "flow.b")) {
    /* the model requires b < laminar_ratio (pf_params_validate) */
    const double cap = p->flow.laminar_ratio - 1e-6;
    if (h > cap) h = cap;
  }
  *lo = l;
  *hi = h;
}

pf_status pf_id_spec_init(pf_id_spec *spec, const char *names, const pf_params *p, pf_error *err) {
  if (!spec || !p) return pf_seterr(err, PF_ERR_INVALID, "pf_id_spec_init: NULL argument");
  memset(spec, 0, sizeof *spec);
  char buf[1024];
  snprintf(buf, sizeof buf, "%s", names ? names : DEFAULT_LIST);
  char *save = NULL;
  for (char *tok = strtok_r(buf, ",", &save); tok; tok = strtok_r(NULL, ",", &save)) {
    while (*tok == ' ') tok++;
    size_t l = strlen(tok);
    while (l && tok[l - 1] == ' ') tok[--l] = '\0';
    if (!*tok) continue;
    int idx;
    int st = pf_id_resolve(tok, &idx, err);
    if (st) return st;
    for (int j = 0; j < spec->n; j++)
      if (spec->idx[j] == idx)
        return pf_seterr(err, PF_ERR_INVALID, "parameter '%s' (%s) is listed twice in the fit set",
                         tok, pf_param_info(idx)->name);
    if (spec->n >= PF_ID_MAXP)
      return pf_seterr(err, PF_ERR_INVALID, "too many fitted parameters (at most %d)", PF_ID_MAXP);
    spec->idx[spec->n] = idx;
    pf_id_default_bounds(idx, p, &spec->lo[spec->n], &spec->hi[spec->n]);
    spec->n++;
  }
  if (spec->n == 0) return pf_seterr(err, PF_ERR_INVALID, "the fit set is empty");
  return PF_OK;
}

pf_status pf_id_spec_set_bounds(pf_id_spec *spec, const char *a, pf_error *err) {
  if (!spec || !a) return pf_seterr(err, PF_ERR_INVALID, "pf_id_spec_set_bounds: NULL argument");
  char buf[512];
  snprintf(buf, sizeof buf, "%s", a);
  char *eq = strchr(buf, '=');
  char *colon = eq ? strchr(eq + 1, ':') : NULL;
  if (!eq || !colon)
    return pf_seterr(err, PF_ERR_INVALID, "bounds '%s': expected key=lo:hi (e.g. E=0.5MPa:2MPa)", a);
  *eq = '\0';
  *colon = '\0';
  int idx;
  int st = pf_id_resolve(buf, &idx, err);
  if (st) return st;
  int j = -1;
  for (int k = 0; k < spec->n; k++)
    if (spec->idx[k] == idx) j = k;
  if (j < 0)
    return pf_seterr(err, PF_ERR_INVALID, "bounds '%s': %s is not in the fit set (--fit)", a,
                     pf_param_info(idx)->name);
  const char *side[2] = {eq + 1, colon + 1};
  double v[2] = {spec->lo[j], spec->hi[j]};
  for (int k = 0; k < 2; k++) {
    const char *t = side[k];
    while (*t == ' ') t++;
    if (!*t) continue;
    pf_error e2;
    st = pf_param_parse(idx, t, &v[k], &e2);
    if (st)
      return pf_seterr(err, st, "bounds '%s': %s bound: %s", a, k ? "upper" : "lower", e2.msg);
  }
  if (!(v[0] < v[1]))
    return pf_seterr(err, PF_ERR_INVALID,
                     "bounds '%s' of %s: lower bound %.6g must be below the upper bound %.6g (SI)",
                     a, pf_param_info(idx)->name, v[0], v[1]);
  spec->lo[j] = v[0];
  spec->hi[j] = v[1];
  return PF_OK;
}

void id_show(int idx, double v, char *buf, size_t len) {
  const pf_param_desc *d = pf_param_info(idx);
  snprintf(buf, len, "%.6g%s%s", v / d->show_scale, d->show_unit[0] ? " " : "", d->show_unit);
}

pf_status pf_id_spec_check(const pf_id_spec *spec, const pf_params *p, pf_error *err) {
  if (!spec || !p) return pf_seterr(err, PF_ERR_INVALID, "pf_id_spec_check: NULL argument");
  if (spec->n < 1 || spec->n > PF_ID_MAXP)
    return pf_seterr(err, PF_ERR_INVALID, "fit set of %d parameters (expected 1..%d)", spec->n,
                     PF_ID_MAXP);
  for (int j = 0; j < spec->n; j++) {
    const pf_param_desc *d = pf_param_info(spec->idx[j]);
    if (!d || d->kind != PF_PARAM_REAL)
      return pf_seterr(err, PF_ERR_INVALID, "fitted parameter %d is not a real table entry", j);
    for (int k = 0; k < j; k++)
      if (spec->idx[k] == spec->idx[j])
        return pf_seterr(err, PF_ERR_INVALID, "%s is fitted twice", d->name);
    char a[64], b[64], c[64];
    id_show(spec->idx[j], spec->lo[j], a, sizeof a);
    id_show(spec->idx[j], spec->hi[j], b, sizeof b);
    if (isnan(spec->lo[j]) || isnan(spec->hi[j]) || !(spec->lo[j] < spec->hi[j]))
      return pf_seterr(err, PF_ERR_INVALID, "bounds of %s: lower %s is not below upper %s",
                       d->name, a, b);
    const double v = pf_param_get(p, spec->idx[j]);
    id_show(spec->idx[j], v, c, sizeof c);
    if (!(v >= spec->lo[j] && v <= spec->hi[j]))
      return pf_seterr(err, PF_ERR_INVALID,
                       "start value of %s = %s is outside its bounds [%s, %s] (set it with "
                       "--params/--set or widen --bounds)",
                       d->name, c, a, b);
  }
  return PF_OK;
}

void pf_id_default_options(pf_id_options *o) {
  memset(o, 0, sizeof *o);
  o->sigma_force_N = 0.05;
  o->sigma_pmu_Pa = 500;
  o->sigma_p1_Pa = 500;
  o->loss = PF_LSQ_LOSS_NONE;
  o->loss_scale = 1.0;
  o->starts = 1;
  o->seed = 12345;
  o->lhs_factor = 3.0;
  o->best_rtol = 1e-6;
  o->max_iterations = 100;
  o->function_tolerance = 1e-8;
  o->gradient_tolerance = 1e-10;
  o->parameter_tolerance = 1e-10;
  o->fit_rtol = 1e-8;
  o->coarse_rtol = 1e-6;
  o->coarse_function_tolerance = 3e-7;
  o->polish_trust_region = 1e4;
  o->log_params = 1;
  o->initial_trust_region = 0.1;
  o->diff_step = 1e-4;
  o->nthreads = 1;
  o->corr_limit = 0.95;
  o->rse_limit = 0.5;
  o->sigma_alpha1_rad = NAN;
  o->alpha1_step_rad = NAN;
  o->jacobian = PF_ID_JAC_AUTO;
  o->cov_method = PF_ID_COV_ROBUST;
  o->input_draws = 32;
  o->hac_lag = 0;
  o->hac_lag_max_frac = 0.25;
  o->misfit_alpha = 1e-3;
  o->autocorr_limit = 0.2;
  o->fail_s2_factor = 10;
  o->fail_range = 1000;
  o->nonlin_limit = 0.5;
  o->nonlin_refine = 3;
}

const char *pf_id_hint(int idx) {
  const pf_param_desc *d = pf_param_info(idx);
  if (!d) return "an input that changes this parameter's effect on the force";
  if (!strncmp(d->name, "valve.", 6))
    return "faster flexion steps (ramps of about 80 ms, as in the 'steps' input) excite the "
           "valve dynamics; a measured valve pressure (p1_Pa column) would observe them directly";
  if (!strncmp(d->name, "flow.", 5))
    return "a measured muscle pressure (pmu_Pa column) and fast flexion steps separate the flow "
           "coefficients (C sets the flow rate, b where the flow chokes)";
  if (!strncmp(d->name, "muscle.", 7))
    return "flexion over the whole working range at several force levels and a measured muscle "
           "pressure (pmu_Pa column) separate the muscle's elastic and geometric terms";
  if (!strncmp(d->name, "spring.", 7))
    return "slow flexion over the whole working range with the tendon taut";
  if (!strncmp(d->name, "object.", 7) || !strncmp(d->name, "controller.", 11))
    return "runs with different object stiffness and contact angle";
  return "an input that changes this parameter's effect on the force independently of the others";
}

pf_status pf_id_check_run(const pf_run_data *d, int replay, double sigma_force_N, pf_error *err) {
  if (!d) return pf_seterr(err, PF_ERR_INVALID, "pf_id_check_run: NULL run");
  if (!d->force_N)
    return pf_seterr(err, PF_ERR_INVALID, "%s: no force_N column: identify needs a measured force",
                     d->path);
  if (replay && !d->vref_V)
    return pf_seterr(err, PF_ERR_INVALID,
                     "%s: --drive replay needs a vref_V column (the recorded valve command)", d->path);
  if (!(sigma_force_N > 0) || d->n == 0) return PF_OK;
  double lo = d->force_N[0], hi = d->force_N[0];
  for (size_t i = 1; i < d->n; i++) {
    lo = fmin(lo, d->force_N[i]);
    hi = fmax(hi, d->force_N[i]);
  }
  if (hi - lo > 4 * sigma_force_N) return PF_OK;
  return pf_seterr(err, PF_ERR_INVALID,
                   "%s: the measured force_N varies by only %.4g N (from %.6g to %.6g N), less "
                   "than 4 x its noise level sigma = %.4g N (--sigma force_N): there is nothing "
                   "to fit", d->path, hi - lo, lo, hi, sigma_force_N);
}

pf_status pf_id_check_result(const pf_id_result *res, double min_fit_pct, pf_error *err) {
  if (!res) return pf_seterr(err, PF_ERR_INVALID, "pf_id_check_result: NULL result");
  if (res->summary.termination != PF_LSQ_CONVERGENCE)
    return pf_seterr(err, PF_ERR_NOCONVERGE,
                     "the fit did not converge: the solver stopped with %s (%.300s); no file "
                     "written (try other start values with --params/--set, --starts N, or fewer "
                     "--fit parameters)",
                     pf_lsq_termination_name(res->summary.termination), res->summary.message);
  /* a fit that explains (almost) none of the measured variation is noise, not a result */
  double best = -INFINITY;
  for (int k = 0; k < res->nruns; k++)
    if (isfinite(res->run[k].nrmse_fit_pct)) best = fmax(best, res->run[k].nrmse_fit_pct);
  if (!(best >= min_fit_pct))
    return pf_seterr(err, PF_ERR_INVALID,
                     "the fitted model explains %s of the measured force (best run: fit %.2f %% "
                     "< --min-fit %.4g %%, reduced chi-square s^2 = %.4g)%s; no file written",
                     !isfinite(best) ? "none" : best < 10 ? "almost none" : "too little",
                     isfinite(best) ? best : 0.0, min_fit_pct, res->s2,
                     !isfinite(best) || best < 10 ? ": the data look like noise to this model" : "");
  /* a confident parameter file from a failed fit would be the worst outcome */
  if (res->verdict == PF_ID_VERDICT_FAILED)
    return pf_seterr(err, PF_ERR_INVALID, "the fit FAILED (no output written): %.900s",
                     res->verdict_msg);
  return PF_OK;
}

pf_status pf_id_validate(const pf_id_result *res, pf_id_run *val, int nval, const pf_id_options *o,
                   pf_id_quality *q, pf_error *err) {
  if (!res || (nval > 0 && (!val || !q)))
    return pf_seterr(err, PF_ERR_INVALID, "pf_id_validate: NULL argument");
  for (int k = 0; k < nval; k++) {
    pf_error e2;
    const int st = pf_id_apply(res, &val[k].params, &e2);
    if (st || (pf_id_score(&val[k], o, &q[k], NULL, NULL, &e2) != PF_OK))
      return pf_seterr(err, e2.status, "validation: %s", e2.msg);
  }
  return PF_OK;
}

pf_status pf_id_apply(const pf_id_result *res, pf_params *p, pf_error *err) {
  if (!res || !p) return pf_seterr(err, PF_ERR_INVALID, "pf_id_apply: NULL argument");
  for (int j = 0; j < res->n; j++) {
    int st = pf_param_set(p, res->idx[j], res->value[j], err);
    if (st) return st;
  }
  return PF_OK;
}

pf_status pf_id_score(const pf_id_run *run, const pf_id_options *oin, pf_id_quality *q,
                double *force_out, double *pmu_out, pf_error *err) {
  if (!run || !run->data || !q) return pf_seterr(err, PF_ERR_INVALID, "pf_id_score: NULL argument");
  pf_id_options o;
  if (oin) o = *oin; else pf_id_default_options(&o);
  const pf_run_data *d = run->data;
  if (!d->force_N)
    return pf_seterr(err, PF_ERR_INVALID, "%s: no force_N column: identify needs a measured force",
                     d->path);
  if (run->replay && !d->vref_V)
    return pf_seterr(err, PF_ERR_INVALID, "%s: replay drive needs a vref_V column", d->path);
  pf_params p = run->params;
  if (o.fit_rtol > 0) p.solver.rtol = p.solver.atol = o.fit_rtol;
  pf_error e2;
  pf_model *m = pf_model_create(&p, &e2);
  if (!m) return pf_seterr(err, e2.status, "%s: %s", d->path, e2.msg);
  pf_sim *s = pf_sim_create(d->n, &e2);
  int st = s ? pf_sim_set_input(s, d->n, d->time_s, d->alpha1_rad, run->replay ? d->vref_V : NULL, &e2)
             : e2.status;
  if (!st) st = pf_simulate(m, s, &e2);
  if (st) {
    pf_sim_destroy(s);
    pf_model_destroy(m);
    return pf_seterr(err, st, "%s: %s", d->path, e2.msg);
  }
  const pf_trace *tr = pf_sim_trace(s);
  const size_t n = d->n;
  double se = 0, mx = 0, mean = 0, var = 0, sp = 0, s1 = 0;
  for (size_t i = 0; i < n; i++) mean += d->force_N[i];
  mean /= (double)n;
  for (size_t i = 0; i < n; i++) {
    const double e = tr->F_N[i] - d->force_N[i];
    se += e * e;
    mx = fmax(mx, fabs(e));
    var += (d->force_N[i] - mean) * (d->force_N[i] - mean);
    if (d->pmu_Pa) sp += (tr->pmu_Pa[i] - d->pmu_Pa[i]) * (tr->pmu_Pa[i] - d->pmu_Pa[i]);
    if (d->p1_Pa) s1 += (tr->p1_Pa[i] - d->p1_Pa[i]) * (tr->p1_Pa[i] - d->p1_Pa[i]);
  }
  q->n = n;
  q->rmse_N = sqrt(se / (double)n);
  q->max_abs_N = mx;
  q->nrmse_fit_pct = var > 0 ? 100.0 * (1.0 - sqrt(se / var)) : NAN;
  q->rmse_pmu_Pa = d->pmu_Pa ? sqrt(sp / (double)n) : NAN;
  q->rmse_p1_Pa = d->p1_Pa ? sqrt(s1 / (double)n) : NAN;
  if (force_out) memcpy(force_out, tr->F_N, n * sizeof *force_out);
  if (pmu_out) memcpy(pmu_out, tr->pmu_Pa, n * sizeof *pmu_out);
  pf_sim_destroy(s);
  pf_model_destroy(m);
  return PF_OK;
}

