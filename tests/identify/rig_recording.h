/*
 * rig_recording.h: the rig-like synthetic recording shared by the identification's
 * statistical tests (coverage, slow motion): the true angle from `angle` (which may draw
 * from rng), the truth simulated at rtol = atol = 1e-10 with the exact angle, then
 * recorded like a rig: encoder quantised to enc_deg, force + N(0, 0.05 N), muscle pressure
 * + N(0, 500 Pa) (GSL mt19937 seeded with `seed`, drawn in sample order after the angle).
 * Also the tests' truth (rig_truth) and start (rig_start_off). Header-only (static
 * functions) for the test programs.
 */
#ifndef PF_TEST_RIG_RECORDING_H
#define PF_TEST_RIG_RECORDING_H

#include "pf_identify.h"
#include "pf_math.h"

#include <gsl/gsl_randist.h>
#include <gsl/gsl_rng.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* The truth of the statistical tests (not Table 1): E, n_i, zeta, omega_n, C, b, SI. */
static const double rig_truth[6] = {1.22e6, 1.44, 1.35, 112.0, 4.1e-9, 0.35};

/* Table 1 with rig_truth and the contact at 20 deg. */
static inline void rig_truth_params(pf_params *p) {
  pf_default_params(p);
  p->muscle.E = rig_truth[0];
  p->muscle.n_i = rig_truth[1];
  p->valve.zeta = rig_truth[2];
  p->valve.omega_n = rig_truth[3];
  p->flow.C = rig_truth[4];
  p->flow.b = rig_truth[5];
  p->object.alpha_contact = 20 * PF_PI / 180;
}

/* Moves the six fitted parameters of p 5..15 % off, either side (12 draws of rng). */
static inline void rig_start_off(gsl_rng *rng, pf_params *p) {
  double *pp[6] = {&p->muscle.E, &p->muscle.n_i, &p->valve.zeta, &p->valve.omega_n, &p->flow.C,
                   &p->flow.b};
  for (int j = 0; j < 6; j++)
    *pp[j] *= 1 + (gsl_rng_uniform(rng) < 0.5 ? -1 : 1) * (0.05 + 0.1 * gsl_rng_uniform(rng));
}

/* Flexion steps: from 15 deg, after 0.15 s a step every hold_s, levels alternating in
 * 30..50 and 15..28 deg (uniform draws of rng), 80-ms cosine ramps; a in rad. */
static inline void rig_steps(gsl_rng *rng, const double *t, size_t n, double hold_s, double *a) {
  double from = 15, to = 30 + 20 * gsl_rng_uniform(rng), t0 = 0.15;
  int high = 1;
  for (size_t i = 0; i < n; i++) {
    if (t[i] >= t0 + hold_s) {
      t0 += hold_s, from = to, high = !high;
      to = high ? 30 + 20 * gsl_rng_uniform(rng) : 15 + 13 * gsl_rng_uniform(rng);
    }
    const double u = t[i] < t0 ? 0 : fmin(1, (t[i] - t0) / 0.08);
    a[i] = (from + (to - from) * 0.5 * (1 - cos(PF_PI * u))) * PF_PI / 180;
  }
}

/* Fills a[0..n-1] (rad) at the times t (s). */
typedef void (*rig_angle_fn)(gsl_rng *rng, const double *t, size_t n, double *a);

/* One recording of dur_s at 1 kHz into d (arrays allocated here, freed by pf_run_free),
 * simulated with the parameters *truth (NULL: rig_truth_params). Returns the
 * simulation's status. */
static inline int rig_recording(const pf_params *truth, rig_angle_fn angle, double dur_s, double enc_deg,
                         unsigned long seed, const char *name, pf_run_data *d) {
  gsl_rng *rng = gsl_rng_alloc(gsl_rng_mt19937);
  gsl_rng_set(rng, seed);
  const size_t n = (size_t)(dur_s * 1000 + 0.5) + 1;
  memset(d, 0, sizeof *d);
  d->n = n;
  d->time_s = malloc(n * sizeof(double));
  d->alpha1_rad = malloc(n * sizeof(double));
  d->force_N = malloc(n * sizeof(double));
  d->pmu_Pa = malloc(n * sizeof(double));
  double *a = malloc(n * sizeof(double));
  for (size_t i = 0; i < n; i++) d->time_s[i] = 1e-3 * (double)i;
  angle(rng, d->time_s, n, a);
  pf_params p;
  if (truth) p = *truth; else rig_truth_params(&p);
  p.solver.rtol = p.solver.atol = 1e-10;
  pf_error err;
  pf_model *m = pf_model_create(&p, &err);
  pf_sim *s = pf_sim_create(n, &err);
  int st = (m && s) ? pf_sim_set_input(s, n, d->time_s, a, NULL, &err) : PF_ERR_NOMEM;
  if (!st) st = pf_simulate(m, s, &err);
  if (!st) {
    const pf_trace *tr = pf_sim_trace(s);
    const double q = enc_deg * PF_PI / 180;
    for (size_t i = 0; i < n; i++) {
      d->alpha1_rad[i] = q * floor(a[i] / q + 0.5);
      d->force_N[i] = tr->F_N[i] + gsl_ran_gaussian(rng, 0.05);
      d->pmu_Pa[i] = tr->pmu_Pa[i] + gsl_ran_gaussian(rng, 500);
    }
  } else {
    fprintf(stderr, "recording %lu: %s\n", seed, err.msg);
  }
  snprintf(d->path, sizeof d->path, "%s-%lu", name, seed);
  pf_sim_destroy(s);
  pf_model_destroy(m);
  free(a);
  gsl_rng_free(rng);
  return st;
}

/* Fits all six to recording d from the start in *start (default options, the encoder
 * step enc_deg given); res and err as pf_identify (the error is printed). */
static inline int rig_fit(const pf_run_data *d, const pf_params *start, double enc_deg,
                   pf_id_result *res, pf_error *err) {
  pf_id_run run;
  memset(&run, 0, sizeof run);
  run.data = d;
  run.params = *start;
  pf_id_spec spec;
  int st = pf_id_spec_init(&spec, NULL, &run.params, err);
  pf_id_options o;
  pf_id_default_options(&o);
  o.alpha1_step_rad = enc_deg * PF_PI / 180;
  if (!st) st = pf_identify(&run, 1, &spec, &o, res, err);
  if (st) fprintf(stderr, "%s: %s\n", d->path, err->msg);
  return st;
}

#endif
