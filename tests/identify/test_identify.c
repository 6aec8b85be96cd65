/*
 * test_identify.c: tests of the identification engine (identify/pf_identify.h) on the
 * synthetic recorded runs of datasets/synthetic/ (true parameters E = 1.10 MPa,
 * n_i = 1.48, zeta = 1.5, omega_n = 120 rad/s, C = 4.5e-9 m^3/(s Pa), b = 0.33):
 *   1. noise-free steps run, start 20 % above the truth: all six recovered to < 1e-4;
 *   2. noisy steps run from Table 1: every parameter within 3 standard errors of the truth;
 *   3. noisy paper_free_motion run: standard errors of zeta and omega_n >= 10x those of
 *      the steps fit, and both flagged; every verdict follows from the numbers stored
 *      next to it, and the printed summary quotes them;
 *   4. bad inputs give clear errors (no force column, unknown fit key, bounds lo >= hi,
 *      start outside the bounds, a run the linkage cannot follow, replay without vref_V);
 *   5. an iteration callback that stops after 2 iterations -> PF_ERR_CANCELLED, cleanly;
 *   6. the summary CSV header and the absence of NaN in it;
 *   7. pf_id_fisher agrees with the fit's classic standard errors;
 *   8. misfit: the right model on the noisy steps run raises no misfit warning; fitting
 *      only E and n_i while the valve and flow parameters are wrong (Table 1) raises the
 *      s^2, autocorrelation and step-edge warnings, printed before the parameter table;
 *   9. advice on data with a pressure channel (closed loop: points to open-loop commands
 *      and `pamfinger design`) and without (asks for pmu_Pa);
 *  10. multi-start: the starts table, bit-identical results for 1 and 3 threads.
 * Assumes PF_SOURCE_DIR points at the source tree (set by CMake).
 */
#include "pf_identify.h"
#include "id_internal.h" /* pf_id_resolve */
#include "pf_math.h"
#include "../pf_test.h"

#include <gsl/gsl_errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#ifndef PF_SOURCE_DIR
#define PF_SOURCE_DIR "."
#endif

static const double truth[6] = {1.10e6, 1.48, 1.5, 120.0, 4.5e-9, 0.33};

static int load(const char *name, pf_run_data *d) {
  char path[1024];
  snprintf(path, sizeof path, "%s/datasets/synthetic/%s", PF_SOURCE_DIR, name);
  pf_error err;
  int st = pf_run_read(path, d, &err);
  if (st) fprintf(stderr, "%s\n", err.msg);
  return st;
}

static void run_init(pf_id_run *r, const pf_run_data *d) {
  memset(r, 0, sizeof *r);
  r->data = d;
  pf_default_params(&r->params);
  r->params.object.alpha_contact = 20 * PF_PI / 180; /* the files' header comment */
}

static void set_truth(pf_params *p, double f) {
  p->muscle.E = truth[0] * f;
  p->muscle.n_i = truth[1] * f;
  p->valve.zeta = truth[2] * f;
  p->valve.omega_n = truth[3] * f;
  p->flow.C = truth[4] * f;
  p->flow.b = truth[5] * f;
}

/* load + run_init; non-zero (and a failed check) if the file cannot be read. */
static int load_run(const char *name, pf_run_data *d, pf_id_run *r) {
  if (load(name, d)) {
    CHECK(0);
    return 1;
  }
  run_init(r, d);
  return 0;
}

/* Writes a small CSV into the working directory. */
static void write_file(const char *path, const char *text) {
  FILE *f = fopen(path, "w");
  if (f) {
    fputs(text, f);
    fclose(f);
  }
}

static pf_id_result res_clean, res_steps, res_free, res_cancel;

static void test_clean_recovery(void) {
  pf_run_data d;
  pf_id_run run;
  if (load_run("steps_clean.csv", &d, &run)) return;
  set_truth(&run.params, 1.2);
  pf_id_spec spec;
  pf_error err;
  CHECK(pf_id_spec_init(&spec, NULL, &run.params, &err) == PF_OK);
  CHECK(spec.n == 6);
  int st = pf_identify(&run, 1, &spec, NULL, &res_clean, &err);
  CHECK(st == PF_OK);
  if (st) fprintf(stderr, "clean: %s\n", err.msg);
  for (int j = 0; j < 6; j++) {
    const double rel = fabs(res_clean.value[j] - truth[j]) / truth[j];
    fprintf(stderr, "clean recovery %-14s %.10g (truth %.6g) rel. error %.2e\n",
            pf_param_info(res_clean.idx[j])->name, res_clean.value[j], truth[j], rel);
    CHECK(rel < 1e-4);
  }
  pf_run_free(&d);
}

static void test_noisy_steps(void) {
  pf_run_data d;
  pf_id_run run;
  if (load_run("steps_noisy.csv", &d, &run)) return; /* start: Table 1 */
  pf_id_spec spec;
  pf_error err;
  CHECK(pf_id_spec_init(&spec, "E,n_i,zeta,omega_n,C,b", &run.params, &err) == PF_OK);
  int st = pf_identify(&run, 1, &spec, NULL, &res_steps, &err);
  CHECK(st == PF_OK);
  CHECK(res_steps.cov_ok);
  CHECK(res_steps.dof == 8001 - 6);
  for (int j = 0; j < 6; j++) {
    const double z = (res_steps.value[j] - truth[j]) / res_steps.se[j];
    fprintf(stderr, "noisy steps %-14s %.6g +- %.3g (truth %.6g), z = %.2f\n",
            pf_param_info(res_steps.idx[j])->name, res_steps.value[j], res_steps.se[j], truth[j], z);
    CHECK(fabs(z) < 3);
    /* the interval is value -+ t se */
    CHECK_NEAR(res_steps.ci_hi[j] - res_steps.value[j], res_steps.tcrit * res_steps.se[j],
               1e-9 * fabs(res_steps.value[j]));
  }
  CHECK(res_steps.tcrit > 1.95 && res_steps.tcrit < 1.97);
  /* noise level: s^2 ~ 1 for sigma = 0.05 N */
  CHECK(res_steps.s2 > 0.8 && res_steps.s2 < 1.3);
  CHECK(res_steps.run[0].rmse_N > 0.04 && res_steps.run[0].rmse_N < 0.07);
  /* zeta and omega_n are identifiable from steps */
  CHECK(!(res_steps.flags[2] & (PF_ID_FLAG_CORR | PF_ID_FLAG_RSE)));
  CHECK(!(res_steps.flags[3] & (PF_ID_FLAG_CORR | PF_ID_FLAG_RSE)));
  /* may it be written? yes; not if it explained too little, did not converge or FAILED */
  CHECK(res_steps.summary.iterations >= 1 && res_steps.summary.termination == PF_LSQ_CONVERGENCE);
  CHECK(pf_id_check_result(&res_steps, 10, &err) == PF_OK);
  CHECK(pf_id_check_result(&res_steps, 99.9, &err) == PF_ERR_INVALID);
  /* a good fit under a strict --min-fit is "too little", not noise */
  CHECK_STR_CONTAINS(err.msg, "explains too little of the measured force");
  CHECK(!strstr(err.msg, "noise"));
  static pf_id_result bad;
  bad = res_steps;
  bad.summary.termination = PF_LSQ_NO_CONVERGENCE;
  CHECK(pf_id_check_result(&bad, 10, &err) == PF_ERR_NOCONVERGE);
  CHECK_STR_CONTAINS(err.msg, "the fit did not converge: the solver stopped with NO_CONVERGENCE");
  bad = res_steps;
  bad.verdict = PF_ID_VERDICT_FAILED;
  snprintf(bad.verdict_msg, sizeof bad.verdict_msg, "s^2 = 42");
  CHECK(pf_id_check_result(&bad, 10, &err) == PF_ERR_INVALID);
  CHECK_STR_CONTAINS(err.msg, "the fit FAILED (no output written): s^2 = 42");
  pf_run_free(&d);
}

/* Every verdict is the rule applied to the numbers stored with it. */
/* The sensitivity fit (default: coarse phase, then the polish at fit_rtol) reaches the
 * minimum of the cost, checked with an independent Jacobian. Central differences are
 * only reproducible to their own noise floor (the FD fit from Table 1 stops ~0.25 s.e.
 * short in the flat C-b valley, at a cost 0.09 higher), so the comparison starts both
 * fits at the sensitivity estimate, where they share the weights: restarted there, the
 * sensitivity fit stays within 1 % of a s.e.; the FD fit finds no lower cost and stays
 * within its noise floor; both Jacobians give the same classic s.e. */
static void test_fd_vs_sens(void) {
  pf_run_data d;
  pf_id_run run;
  if (load_run("steps_noisy.csv", &d, &run)) return;
  pf_id_spec spec;
  pf_error err;
  CHECK(pf_id_spec_init(&spec, NULL, &run.params, &err) == PF_OK);
  CHECK(pf_id_apply(&res_steps, &run.params, &err) == PF_OK);
  pf_id_options o;
  pf_id_default_options(&o);
  o.input_draws = 0; /* the point and the classic s.e. are compared, not the angle term */
  o.initial_trust_region = 1e4; /* full Gauss-Newton steps from the estimate */
  static pf_id_result sens, fd;
  CHECK(pf_identify(&run, 1, &spec, &o, &sens, &err) == PF_OK);
  o.jacobian = PF_ID_JAC_FD;
  CHECK(pf_identify(&run, 1, &spec, &o, &fd, &err) == PF_OK);
  CHECK(res_steps.jacobian == PF_ID_JAC_AUTO && fd.jacobian == PF_ID_JAC_FD);
  CHECK(res_steps.sims_per_jacobian == 1 && fd.sims_per_jacobian == 13);
  fprintf(stderr, "restarted at the estimate: cost %.6f (sensitivities) vs %.6f (FD)\n", sens.cost,
          fd.cost);
  fprintf(stderr, "iterations %d (%s) / %d (%s)\n", sens.summary.iterations, sens.summary.message, fd.summary.iterations, fd.summary.message);
  CHECK(fd.cost >= sens.cost - 5e-5); /* a lower cost by 5e-5 = a move of 1 % of a s.e. */
  for (int j = 0; j < 6; j++) {
    const double dz_s = fabs(sens.value[j] - res_steps.value[j]) / res_steps.se[j];
    const double dz_f = fabs(fd.value[j] - sens.value[j]) / res_steps.se[j];
    fprintf(stderr, "%-14s restarted: sensitivities moved %.2e s.e., FD %.2e s.e.; "
            "classic s.e. %.6g vs %.6g\n", pf_param_info(fd.idx[j])->name, dz_s, dz_f,
            sens.se_classic[j], fd.se_classic[j]);
    CHECK(dz_s < 0.01);
    CHECK(dz_f < 0.05);
    CHECK_NEAR(sens.se_classic[j], fd.se_classic[j], 0.01 * fd.se_classic[j]);
  }
  pf_run_free(&d);
}

static void check_verdicts(const pf_id_result *r) {
  const pf_id_options *o = NULL;
  pf_id_options def;
  pf_id_default_options(&def);
  o = &def;
  for (int j = 0; j < r->n; j++) {
    double best = 0;
    for (int k = 0; k < r->n; k++)
      if (k != j) best = fmax(best, fabs(r->corr[j * r->n + k]));
    CHECK_NEAR(best, r->corr_abs[j], 1e-15);
    CHECK(!!(r->flags[j] & PF_ID_FLAG_CORR) == (r->corr_abs[j] > o->corr_limit));
    CHECK(!!(r->flags[j] & PF_ID_FLAG_RSE) == (r->rse[j] > o->rse_limit));
    CHECK_NEAR(r->rse[j], r->se[j] / fabs(r->value[j]), 1e-12 * r->rse[j]);
    CHECK_NEAR(r->se[j], sqrt(r->cov[j * r->n + j]), 1e-12 * r->se[j]);
  }
}

static void test_free_motion(void) {
  pf_run_data d;
  pf_id_run run;
  if (load_run("free_motion_noisy.csv", &d, &run)) return;
  /* Start at the truth: this compares what the two inputs determine around the true
   * parameters. (From Table 1 this slow input leads Levenberg-Marquardt into a worse local
   * minimum, zeta ~ 0.95, omega_n ~ 67 rad/s, cost 4089.9 vs 4081.4: see docs.) */
  set_truth(&run.params, 1.0);
  pf_id_spec spec;
  pf_error err;
  CHECK(pf_id_spec_init(&spec, NULL, &run.params, &err) == PF_OK);
  int st = pf_identify(&run, 1, &spec, NULL, &res_free, &err);
  CHECK(st == PF_OK);
  CHECK(res_free.cov_ok);
  for (int j = 2; j <= 3; j++) {
    const double ratio = res_free.se[j] / res_steps.se[j];
    fprintf(stderr, "%s: s.e. free motion %.4g vs steps %.4g: ratio %.1f\n",
            pf_param_info(res_free.idx[j])->name, res_free.se[j], res_steps.se[j], ratio);
    CHECK(ratio >= 10);
    CHECK(res_free.flags[j] & (PF_ID_FLAG_CORR | PF_ID_FLAG_RSE));
  }
  check_verdicts(&res_free);
  check_verdicts(&res_steps);
  /* the printed warning quotes the number that triggered it */
  static char text[32768];
  pf_id_summary_text(&res_free, &run, 1, text, sizeof text);
  char want[128];
  snprintf(want, sizeof want, "zeta and omega_n are correlated (corr %.4f)", res_free.corr[2 * 6 + 3]);
  CHECK_STR_CONTAINS(text, want);
  /* correlated but determined (small rel. s.e.) is told apart from not determined */
  CHECK_STR_CONTAINS(text, res_free.rse[2] <= 0.5 && res_free.rse[3] <= 0.5
                               ? "but both are determined" : "not determined separately");
  CHECK_STR_CONTAINS(text, "The data determine zeta^1.00 omega_n^");
  CHECK_STR_CONTAINS(text, "To fit one of them, fix the other");
  /* C and b are not determined; no pressure channel in this run: the advice says so */
  CHECK(res_free.flags[4] & PF_ID_FLAG_RSE);
  CHECK_STR_CONTAINS(text, "WARNING: flow.C is not determined");
  CHECK_STR_CONTAINS(text, "the runs have no muscle pressure");
  CHECK_STR_CONTAINS(text, "pamfinger design");
  CHECK(res_free.verdict == PF_ID_VERDICT_WARNING);
  pf_run_free(&d);
}

static int stop_after_2(int start, int nstarts, const pf_lsq_iter *it, void *user) {
  (void)start, (void)nstarts;
  int *calls = user;
  (*calls)++;
  return it->iteration >= 2;
}

static void test_cancel(void) {
  pf_run_data d;
  if (load("steps_noisy.csv", &d)) { CHECK(0); return; }
  d.n = 2001; /* the first 2 s are enough here */
  pf_id_run run;
  run_init(&run, &d);
  pf_id_spec spec;
  pf_error err;
  CHECK(pf_id_spec_init(&spec, NULL, &run.params, &err) == PF_OK);
  pf_id_options o;
  pf_id_default_options(&o);
  int calls = 0;
  o.iter_cb = stop_after_2;
  o.iter_user = &calls;
  o.starts = 3;
  int st = pf_identify(&run, 1, &spec, &o, &res_cancel, &err);
  CHECK(st == PF_ERR_CANCELLED);
  CHECK_STR_CONTAINS(err.msg, "cancelled");
  CHECK(calls == 3); /* iterations 0, 1, 2 */
  CHECK(res_cancel.cov_ok == 0);
  for (int j = 0; j < spec.n; j++) CHECK(isfinite(res_cancel.value[j]));
  d.n = 8001;
  pf_run_free(&d);
}

static void test_bad_inputs(void) {
  pf_error err;
  pf_params p;
  pf_default_params(&p);
  pf_id_spec spec;
  int idx;
  /* names */
  CHECK(pf_id_resolve("E", &idx, &err) == PF_OK && idx == pf_param_index("muscle.E"));
  CHECK(pf_id_resolve("b", &idx, &err) == PF_OK && idx == pf_param_index("flow.b"));
  CHECK(pf_id_resolve("C", &idx, &err) == PF_OK && idx == pf_param_index("flow.C"));
  CHECK(pf_id_resolve("valve.omega_n", &idx, &err) == PF_OK);
  CHECK(pf_id_spec_init(&spec, "E,Q_bogus", &p, &err) == PF_ERR_INVALID);
  CHECK_STR_CONTAINS(err.msg, "unknown parameter 'Q_bogus'");
  CHECK_STR_CONTAINS(err.msg, "E, n_i, zeta, omega_n, C, b");
  CHECK(pf_id_spec_init(&spec, "linkage.tendon", &p, &err) == PF_ERR_INVALID);
  CHECK_STR_CONTAINS(err.msg, "word option");
  CHECK(pf_id_spec_init(&spec, "E,muscle.E", &p, &err) == PF_ERR_INVALID);
  CHECK_STR_CONTAINS(err.msg, "twice");
  /* bounds */
  CHECK(pf_id_spec_init(&spec, NULL, &p, &err) == PF_OK);
  CHECK(spec.lo[5] > 0 && spec.hi[5] < 1); /* 0 < b < 1 */
  for (int j = 0; j < 6; j++) CHECK(spec.lo[j] > 0);
  CHECK(pf_id_spec_set_bounds(&spec, "E=2MPa:1MPa", &err) == PF_ERR_INVALID);
  CHECK_STR_CONTAINS(err.msg, "muscle.E");
  CHECK_STR_CONTAINS(err.msg, "lower bound");
  CHECK(pf_id_spec_set_bounds(&spec, "E=1e6", &err) == PF_ERR_INVALID);
  CHECK(pf_id_spec_set_bounds(&spec, "k_m=1:2", &err) == PF_ERR_INVALID);
  CHECK_STR_CONTAINS(err.msg, "not in the fit set");
  CHECK(pf_id_spec_set_bounds(&spec, "E=1MPa:2MPa", &err) == PF_OK);
  CHECK_NEAR(spec.lo[0], 1e6, 1e-6);
  /* start (0.95 MPa) outside [1, 2] MPa */
  CHECK(pf_id_spec_check(&spec, &p, &err) == PF_ERR_INVALID);
  CHECK_STR_CONTAINS(err.msg, "muscle.E = 0.95 MPa");
  CHECK_STR_CONTAINS(err.msg, "[1 MPa, 2 MPa]");

  /* runs: no force column; linkage cannot follow; replay without vref_V */
  write_file("id_noforce.csv", "# alpha_contact = 20 deg\ntime_s,alpha1_deg\n0,20\n0.001,20\n0.002,21\n");
  {
    /* 20 samples sweeping a1 from 20 to 172 deg: far beyond what the linkage assembles */
    char txt[2048] = "time_s,alpha1_deg,force_N\n";
    for (int i = 0; i < 20; i++) {
      size_t l = strlen(txt);
      snprintf(txt + l, sizeof txt - l, "%g,%g,0\n", i * 1e-3, 20.0 + 8.0 * i);
    }
    write_file("id_badlink.csv", txt);
  }
  write_file("id_novref.csv", "time_s,alpha1_deg,force_N\n0,20,0\n0.001,21,0\n0.002,22,0\n");
  pf_run_data d;
  pf_id_run run;
  pf_id_spec s6;
  static pf_id_result r;
  CHECK(pf_id_spec_init(&s6, NULL, &p, &err) == PF_OK);
  if (pf_run_read("id_noforce.csv", &d, &err) == PF_OK) {
    run_init(&run, &d);
    CHECK(pf_identify(&run, 1, &s6, NULL, &r, &err) == PF_ERR_INVALID);
    CHECK_STR_CONTAINS(err.msg, "id_noforce.csv: no force_N column: identify needs a measured force");
    pf_run_free(&d);
  } else CHECK(0);
  if (pf_run_read("id_badlink.csv", &d, &err) == PF_OK) {
    run_init(&run, &d);
    const int st = pf_identify(&run, 1, &s6, NULL, &r, &err);
    CHECK(st == PF_ERR_ASSEMBLY || st == PF_ERR_DOMAIN || st == PF_ERR_INTEGRATOR);
    CHECK_STR_CONTAINS(err.msg, "id_badlink.csv: t = ");
    CHECK_STR_CONTAINS(err.msg, "alpha1 = ");
    fprintf(stderr, "linkage error: %s\n", err.msg);
    pf_run_free(&d);
  } else CHECK(0);
  if (pf_run_read("id_novref.csv", &d, &err) == PF_OK) {
    run_init(&run, &d);
    run.replay = 1;
    CHECK(pf_identify(&run, 1, &s6, NULL, &r, &err) == PF_ERR_INVALID);
    CHECK_STR_CONTAINS(err.msg, "vref_V");
    /* the checks before a fit: replay needs vref_V; a force flat within 4 sigma (all 0
     * here) holds nothing to fit, unless it is only validated (sigma 0) */
    CHECK(pf_id_check_run(&d, 1, 0, &err) == PF_ERR_INVALID);
    CHECK_STR_CONTAINS(err.msg, "id_novref.csv: --drive replay needs a vref_V column");
    CHECK(pf_id_check_run(&d, 0, 0.05, &err) == PF_ERR_INVALID);
    CHECK_STR_CONTAINS(err.msg, "varies by only 0 N");
    CHECK_STR_CONTAINS(err.msg, "nothing to fit");
    CHECK(pf_id_check_run(&d, 0, 0, &err) == PF_OK);
    d.force_N[1] = 0.25; /* varies by 0.25 N > 4 x 0.05 N */
    CHECK(pf_id_check_run(&d, 0, 0.05, &err) == PF_OK);
    CHECK(pf_id_check_run(&d, 0, 0.07, &err) == PF_ERR_INVALID);
    /* option checks of the two-phase fit */
    pf_id_options o;
    pf_id_default_options(&o);
    o.coarse_rtol = 0.5;
    CHECK(pf_identify(&run, 1, &s6, &o, &r, &err) == PF_ERR_INVALID);
    CHECK_STR_CONTAINS(err.msg, "coarse_rtol = 0.5");
    pf_id_default_options(&o);
    o.polish_trust_region = 0;
    CHECK(pf_identify(&run, 1, &s6, &o, &r, &err) == PF_ERR_INVALID);
    CHECK_STR_CONTAINS(err.msg, "polish_trust_region");
    pf_id_default_options(&o);
    o.coarse_function_tolerance = -1;
    CHECK(pf_identify(&run, 1, &s6, &o, &r, &err) == PF_ERR_INVALID);
    CHECK_STR_CONTAINS(err.msg, "coarse_function_tolerance");
    pf_run_free(&d);
  } else CHECK(0);
  /* start outside the bounds through pf_identify itself */
  if (pf_run_read("id_novref.csv", &d, &err) == PF_OK) {
    run_init(&run, &d);
    CHECK(pf_id_spec_set_bounds(&s6, "zeta=2:3", &err) == PF_OK);
    CHECK(pf_identify(&run, 1, &s6, NULL, &r, &err) == PF_ERR_INVALID);
    CHECK_STR_CONTAINS(err.msg, "valve.zeta = 1.8");
    pf_run_free(&d);
  } else CHECK(0);
  unlink("id_noforce.csv");
  unlink("id_badlink.csv");
  unlink("id_novref.csv");
}

static void test_summary_csv(void) {
  pf_run_data d;
  pf_id_run run;
  if (load_run("steps_noisy.csv", &d, &run)) return;
  pf_error err;
  /* a result without covariance: empty cells, never NaN */
  static pf_id_result r;
  r = res_steps;
  r.cov_ok = 0;
  for (int j = 0; j < r.n; j++) r.se[j] = r.ci_lo[j] = r.ci_hi[j] = NAN;
  pf_id_quality vq = r.run[0];
  CHECK(pf_id_write_summary("id_summary.csv", &r, &run, 1, &run, &vq, 1, &err) == PF_OK);
  FILE *f = fopen("id_summary.csv", "r");
  char line[512];
  int rows = 0, nan = 0;
  if (f) {
    if (fgets(line, sizeof line, f)) CHECK(strcmp(line, "name,value,std_error,ci95_low,ci95_high,unit\n") == 0);
    while (fgets(line, sizeof line, f)) {
      rows++;
      if (strstr(line, "nan") || strstr(line, "inf")) nan = 1;
      /* display units as in the report, named in the unit column */
      if (rows == 1) CHECK(strncmp(line, "muscle.E,", 9) == 0 && strstr(line, ",,,,MPa"));
      if (rows == 7) CHECK(strncmp(line, "verdict,", 8) == 0);
      if (rows == 8) CHECK(strncmp(line, "cost,", 5) == 0);
      if (rows == 11) CHECK(strncmp(line, "rmse_force_N,", 13) == 0);
      if (rows == 12) CHECK(strncmp(line, "rmse_force_N:steps_noisy.csv,", 29) == 0);
      if (rows == 15) CHECK(strncmp(line, "val_rmse_force_N:steps_noisy.csv,", 33) == 0);
      if (rows == 17) CHECK(strncmp(line, "start1:cost,", 12) == 0);
      if (rows == 16) CHECK(strncmp(line, "val_fit_pct:steps_noisy.csv,", 28) == 0);
    }
    fclose(f);
  }
  CHECK(rows == 25);
  CHECK(!nan);
  unlink("id_summary.csv");
  pf_run_free(&d);
}

/* pf_id_fisher at the estimate: its standard errors (known noise, s^2 = 1) times sqrt(s^2)
 * are the classic ones of the fit; the Jacobian it returns has the residual count rows. */
static void test_fisher(void) {
  pf_run_data d;
  pf_id_run run;
  if (load_run("steps_noisy.csv", &d, &run)) return;
  CHECK(pf_id_apply(&res_steps, &run.params, NULL) == PF_OK);
  pf_id_spec spec;
  pf_error err;
  CHECK(pf_id_spec_init(&spec, NULL, &run.params, &err) == PF_OK);
  static pf_id_fim fim;
  CHECK(pf_id_fisher(&run, 1, &spec, NULL, &fim, NULL, &err) == PF_OK);
  CHECK(fim.ok && fim.m == 8001 && fim.n == 6);
  double *J = malloc((size_t)fim.m * 6 * sizeof *J);
  CHECK(J && pf_id_fisher(&run, 1, &spec, NULL, &fim, J, &err) == PF_OK);
  for (int j = 0; j < 6; j++) {
    const double se = fim.se[j] * sqrt(res_steps.s2);
    fprintf(stderr, "fisher %-14s se %.4g vs classic %.4g\n", pf_param_info(spec.idx[j])->name, se,
            res_steps.se_classic[j]);
    CHECK_NEAR(se, res_steps.se_classic[j], 0.02 * res_steps.se_classic[j]);
    CHECK_NEAR(fim.value[j], res_steps.value[j], 1e-12 * fabs(res_steps.value[j]));
    double s = 0; /* the diagonal of the FIM is the column norm of J */
    for (long i = 0; J && i < fim.m; i++) s += J[i * 6 + j] * J[i * 6 + j];
    CHECK_NEAR(s, fim.fim[j * 6 + j], 1e-9 * s);
  }
  free(J);
  pf_run_free(&d);
}

/* The right model fits; the wrong one (valve and flow at Table 1) is told apart. */
static void test_misfit(void) {
  CHECK(res_steps.misfit == 0);
  CHECK(res_steps.verdict != PF_ID_VERDICT_FAILED);
  fprintf(stderr, "right model: s^2 %.4f in [%.4f, %.4f], lag-1 %.3f, edge ratio %.3f (limit %.3f)\n",
          res_steps.s2, res_steps.s2_lo, res_steps.s2_hi, res_steps.mf[0].lag1,
          res_steps.mf[0].edge_ratio, res_steps.mf[0].edge_limit);
  pf_run_data d;
  pf_id_run run;
  if (load_run("steps_noisy.csv", &d, &run)) return; /* Table 1: valve and flow wrong */
  run.params.muscle.E = truth[0];
  run.params.muscle.n_i = truth[1];
  pf_id_spec spec;
  pf_error err;
  CHECK(pf_id_spec_init(&spec, "E,n_i", &run.params, &err) == PF_OK);
  static pf_id_result r;
  CHECK(pf_identify(&run, 1, &spec, NULL, &r, &err) == PF_OK);
  fprintf(stderr, "wrong model: s^2 %.4f in [%.4f, %.4f], lag-1 %.3f, edge ratio %.3f (limit %.3f), "
                  "verdict %s\n", r.s2, r.s2_lo, r.s2_hi, r.mf[0].lag1, r.mf[0].edge_ratio,
          r.mf[0].edge_limit, pf_id_verdict_name(r.verdict));
  CHECK(r.misfit & PF_ID_MISFIT_S2);
  CHECK(r.misfit & PF_ID_MISFIT_AUTOCORR);
  CHECK(r.misfit & PF_ID_MISFIT_EDGES);
  CHECK(r.s2 > r.s2_hi && r.mf[0].lag1 > 0.2 && r.mf[0].edge_ratio > r.mf[0].edge_limit);
  CHECK(r.verdict != PF_ID_VERDICT_OK);
  static char text[32768];
  pf_id_summary_text(&r, &run, 1, text, sizeof text);
  const char *w = strstr(text, "WARNING: misfit: s^2"), *t = strstr(text, "parameter ");
  CHECK(w && t && w < t); /* before the parameter table */
  char want[128];
  snprintf(want, sizeof want, "s^2 = %.4g is outside [%.4g, %.4g]", r.s2, r.s2_lo, r.s2_hi);
  CHECK_STR_CONTAINS(text, want);
  snprintf(want, sizeof want, "lag-1 autocorrelation %.3f", r.mf[0].lag1);
  CHECK_STR_CONTAINS(text, want);
  CHECK_STR_CONTAINS(text, "after the input's steps");
  pf_run_free(&d);
}

/* Advice with a pressure channel, closed loop: the flow pair points to open-loop commands. */
static void test_pressure_advice(void) {
  pf_run_data d;
  pf_id_run run;
  if (load_run("steps_pressure_noisy.csv", &d, &run)) return;
  set_truth(&run.params, 1.1);
  pf_id_spec spec;
  pf_error err;
  CHECK(pf_id_spec_init(&spec, NULL, &run.params, &err) == PF_OK);
  static pf_id_result r;
  CHECK(pf_identify(&run, 1, &spec, NULL, &r, &err) == PF_OK);
  static char text[32768];
  pf_id_summary_text(&r, &run, 1, text, sizeof text);
  CHECK(r.flags[4] & PF_ID_FLAG_CORR); /* C and b stay correlated on closed-loop data */
  CHECK_STR_CONTAINS(text, "C and b are correlated");
  CHECK_STR_CONTAINS(text, "the runs have a pmu_Pa channel but are closed loop");
  CHECK_STR_CONTAINS(text, "--drive replay");
  CHECK(!strstr(text, "the runs have no muscle pressure"));
  for (int j = 0; j < 6; j++) CHECK(fabs(r.value[j] - truth[j]) <= r.tcrit * r.se[j]);
  pf_run_free(&d);
}

/* Multi-start on a 2-s slice: same result and starts table for 1 and 3 threads. */
static void test_multistart(void) {
  pf_run_data d;
  if (load("steps_noisy.csv", &d)) { CHECK(0); return; }
  d.n = 2001;
  pf_id_run run;
  run_init(&run, &d);
  set_truth(&run.params, 1.0);
  pf_id_spec spec;
  pf_error err;
  CHECK(pf_id_spec_init(&spec, "zeta,omega_n", &run.params, &err) == PF_OK);
  static pf_id_result r1, r3;
  pf_id_options o;
  pf_id_default_options(&o);
  o.starts = 4;
  o.nthreads = 1;
  CHECK(pf_identify(&run, 1, &spec, &o, &r1, &err) == PF_OK);
  o.nthreads = 3;
  CHECK(pf_identify(&run, 1, &spec, &o, &r3, &err) == PF_OK);
  CHECK(r1.nstarts == 4 && r1.starts_ok >= 1);
  CHECK(memcmp(r1.value, r3.value, sizeof r1.value) == 0);
  CHECK(memcmp(r1.se, r3.se, sizeof r1.se) == 0);
  for (int k = 0; k < 4; k++) {
    CHECK(memcmp(&r1.starts[k].cost, &r3.starts[k].cost, sizeof(double)) == 0);
    CHECK(r1.starts[k].iterations == r3.starts[k].iterations);
  }
  CHECK(r1.starts[r1.best_start].at_best);
  static char text[32768];
  pf_id_summary_text(&r1, &run, 1, text, sizeof text);
  CHECK_STR_CONTAINS(text, "starts (4 tried");
  CHECK_STR_CONTAINS(text, "final cost");
  d.n = 8001;
  pf_run_free(&d);
}

int main(void) {
  gsl_set_error_handler_off();
  test_bad_inputs();
  test_cancel();
  test_clean_recovery();
  test_noisy_steps();
  test_fd_vs_sens();
  test_free_motion();
  test_fisher();
  test_misfit();
  test_pressure_advice();
  test_multistart();
  test_summary_csv();
  PF_TEST_END();
}
