/*
 * steps_truth.h: the true parameters of datasets/synthetic/steps_*.csv (their header
 * comment: contact at 20 deg, E = 1.1 MPa, n_i = 1.48, omega_n = 120 rad/s, C = 4.5e-9,
 * b = 0.33) with valve.zeta as given, and one simulation of them, for the tests that
 * move valve.zeta across the accuracy guard's refine decision (test_identify_fdguard,
 * test_identify_drawguard), and the run they use. Header-only (static functions).
 */
#ifndef PF_TEST_STEPS_TRUTH_H
#define PF_TEST_STEPS_TRUTH_H

#include "pf_identify.h"
#include "pf_math.h"

#include <stdio.h>
#include <string.h>

static void steps_truth(pf_params *p, double zeta) {
  pf_default_params(p);
  p->object.alpha_contact = 20 * PF_PI / 180;
  p->muscle.E = 1.10e6;
  p->muscle.n_i = 1.48;
  p->valve.zeta = zeta;
  p->valve.omega_n = 120.0;
  p->flow.C = 4.5e-9;
  p->flow.b = 0.33;
}

/* Simulates the truth with valve.zeta = zeta at rtol = atol = tol on s (its input and the
 * guard's pin as set there); F into F (the n samples) if not NULL. The guard bits, -1 on
 * failure (the message on stderr). */
static int steps_sim(pf_sim *s, size_t n, double zeta, double tol, double *F) {
  pf_params p;
  steps_truth(&p, zeta);
  p.solver.rtol = p.solver.atol = tol;
  pf_error err;
  pf_model *m = pf_model_create(&p, &err);
  const int st = m ? pf_simulate(m, s, &err) : err.status;
  pf_model_destroy(m);
  if (st) fprintf(stderr, "simulation failed: %s\n", err.msg);
  if (!st && F) memcpy(F, pf_sim_trace(s)->F_N, n * sizeof *F);
  return st ? -1 : pf_sim_get_stats(s)->guard;
}

/* The fit problem of those tests: the run d with the truth at valve.zeta = zeta, and the
 * six default parameters in spec. 0, or 1 with the message on stderr. */
static int steps_run(const pf_run_data *d, double zeta, pf_id_run *run, pf_id_spec *spec) {
  memset(run, 0, sizeof *run);
  run->data = d;
  steps_truth(&run->params, zeta);
  pf_error err;
  if (pf_id_spec_init(spec, "E,n_i,zeta,omega_n,C,b", &run->params, &err) == PF_OK) return 0;
  fprintf(stderr, "%s\n", err.msg);
  return 1;
}

/* Reads srcdir/datasets/synthetic/steps_noisy.csv into d: 0, or 1 with the message on
 * stderr. */
static int steps_read(const char *srcdir, pf_run_data *d) {
  char path[1024];
  snprintf(path, sizeof path, "%s/datasets/synthetic/steps_noisy.csv", srcdir);
  pf_error err;
  if (pf_run_read(path, d, &err) == PF_OK) return 0;
  fprintf(stderr, "%s\n", err.msg);
  return 1;
}

#endif
