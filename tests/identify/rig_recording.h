/*
 * rig_recording.h: the rig-like synthetic recording shared by the identification's
 * statistical tests (coverage, slow motion): the true angle from `angle` (which may draw
 * from rng), the truth simulated at rtol = atol = 1e-10 with the exact angle, then
 * recorded like a rig: encoder quantised to enc_deg, force + N(0, 0.05 N), muscle pressure
 * + N(0, 500 Pa) (GSL mt19937 seeded with `seed`, drawn in sample order after the angle);
 * rig_record makes other rigs (rate, noise levels, coloured noise, drift, open-loop valve
 * commands) for the stress harness bench/coverage_identify.c. Also the tests' truth
 * (rig_truth) and start (rig_start_off). Header-only (static functions) for the test and
 * bench programs.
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

/* How a recording is made (rig_config_init: the tests' rig). Extra disturbances (AR(1)
 * force noise, drift, offset) and the valve-command levels draw from their own generator
 * (seeded from `seed`), so the base draws stay the tests' sequence. */
typedef struct rig_config {
  const pf_params *truth; /* NULL: rig_truth_params */
  rig_angle_fn angle;     /* the true angle */
  double dur_s, rate_Hz;  /* length and sample rate */
  double enc_deg;         /* encoder step, deg (0: exact angle) */
  double sigma_F_N, sigma_pmu_Pa; /* white sensor noise (pmu_Pa <= 0: no pressure column) */
  double ar_tau_s, ar_sigma_N;    /* added AR(1) force noise: correlation time, stationary sd */
  double drift_N_s, offset_N;     /* added force drift (N/s from t = 0) and offset */
  double vref_hold_s;     /* > 0: open loop, V_ref levels uniform in [vref_lo, vref_hi] V
                             every vref_hold_s, replayed (vref_V recorded) */
  double vref_lo_V, vref_hi_V;
  int record_vref;        /* 1: record the simulated V_ref (for a replay fit) */
} rig_config;

static inline void rig_config_init(rig_config *c, rig_angle_fn angle, double dur_s, double enc_deg) {
  memset(c, 0, sizeof *c);
  c->angle = angle;
  c->dur_s = dur_s;
  c->rate_Hz = 1000;
  c->enc_deg = enc_deg;
  c->sigma_F_N = 0.05;
  c->sigma_pmu_Pa = 500;
  c->vref_lo_V = 0.5;
  c->vref_hi_V = 4;
}

/* The disturbances of c beyond the white noise, added to the force of d. */
static inline void rig_disturb(const rig_config *c, gsl_rng *rng, pf_run_data *d) {
  const double phi = c->ar_tau_s > 0 ? exp(-1 / (c->rate_Hz * c->ar_tau_s)) : 0;
  double e = c->ar_sigma_N > 0 ? gsl_ran_gaussian(rng, c->ar_sigma_N) : 0;
  for (size_t i = 0; i < d->n; i++) {
    if (i > 0 && c->ar_sigma_N > 0) e = phi * e + sqrt(1 - phi * phi) * gsl_ran_gaussian(rng, c->ar_sigma_N);
    d->force_N[i] += e + c->offset_N + c->drift_N_s * d->time_s[i];
  }
}

/* One recording made as c says into d (arrays allocated here, freed by pf_run_free).
 * Returns the simulation's status. */
static inline int rig_record(const rig_config *c, unsigned long seed, const char *name, pf_run_data *d) {
  gsl_rng *rng = gsl_rng_alloc(gsl_rng_mt19937), *rng2 = gsl_rng_alloc(gsl_rng_mt19937);
  gsl_rng_set(rng, seed);
  gsl_rng_set(rng2, seed * 2654435761UL + 17);
  const size_t n = (size_t)(c->dur_s * c->rate_Hz + 0.5) + 1;
  const int pmu = c->sigma_pmu_Pa > 0, vref = c->vref_hold_s > 0 || c->record_vref;
  memset(d, 0, sizeof *d);
  d->n = n;
  d->time_s = malloc(n * sizeof(double));
  d->alpha1_rad = malloc(n * sizeof(double));
  d->force_N = malloc(n * sizeof(double));
  d->pmu_Pa = pmu ? malloc(n * sizeof(double)) : NULL;
  d->vref_V = vref ? malloc(n * sizeof(double)) : NULL;
  double *a = malloc(n * sizeof(double));
  for (size_t i = 0; i < n; i++) d->time_s[i] = (double)i / c->rate_Hz;
  c->angle(rng, d->time_s, n, a);
  if (c->vref_hold_s > 0) {
    double v = 0, t_next = 0;
    for (size_t i = 0; i < n; i++) {
      if (d->time_s[i] >= t_next)
        v = c->vref_lo_V + (c->vref_hi_V - c->vref_lo_V) * gsl_rng_uniform(rng2), t_next += c->vref_hold_s;
      d->vref_V[i] = v;
    }
  }
  pf_params p;
  if (c->truth) p = *c->truth; else rig_truth_params(&p);
  p.solver.rtol = p.solver.atol = 1e-10;
  pf_error err;
  pf_model *m = pf_model_create(&p, &err);
  pf_sim *s = pf_sim_create(n, &err);
  int st = (m && s) ? pf_sim_set_input(s, n, d->time_s, a, c->vref_hold_s > 0 ? d->vref_V : NULL, &err)
                    : PF_ERR_NOMEM;
  if (!st) st = pf_simulate(m, s, &err);
  if (!st) {
    const pf_trace *tr = pf_sim_trace(s);
    const double q = c->enc_deg * PF_PI / 180;
    for (size_t i = 0; i < n; i++) {
      d->alpha1_rad[i] = q > 0 ? q * floor(a[i] / q + 0.5) : a[i];
      d->force_N[i] = tr->F_N[i] + gsl_ran_gaussian(rng, c->sigma_F_N);
      if (pmu) d->pmu_Pa[i] = tr->pmu_Pa[i] + gsl_ran_gaussian(rng, c->sigma_pmu_Pa);
      if (vref && c->vref_hold_s <= 0) d->vref_V[i] = tr->vref_V[i];
    }
    rig_disturb(c, rng2, d);
  } else {
    fprintf(stderr, "recording %lu: %s\n", seed, err.msg);
  }
  snprintf(d->path, sizeof d->path, "%s-%lu", name, seed);
  pf_sim_destroy(s);
  pf_model_destroy(m);
  free(a);
  gsl_rng_free(rng2);
  gsl_rng_free(rng);
  return st;
}

/* One recording of dur_s at 1 kHz into d (the tests' rig: force + N(0, 0.05 N), muscle
 * pressure + N(0, 500 Pa)), simulated with the parameters *truth (NULL:
 * rig_truth_params). Returns the simulation's status. */
static inline int rig_recording(const pf_params *truth, rig_angle_fn angle, double dur_s, double enc_deg,
                         unsigned long seed, const char *name, pf_run_data *d) {
  rig_config c;
  rig_config_init(&c, angle, dur_s, enc_deg);
  c.truth = truth;
  return rig_record(&c, seed, name, d);
}

/* Fits all six to recording d from the start in *start with the options *o (the encoder
 * step enc_deg given); res and err as pf_identify (the error is printed). */
static inline int rig_fit_opt(const pf_run_data *d, const pf_params *start, double enc_deg,
                              const pf_id_options *o, pf_id_result *res, pf_error *err) {
  pf_id_run run;
  memset(&run, 0, sizeof run);
  run.data = d;
  run.params = *start;
  pf_id_spec spec;
  int st = pf_id_spec_init(&spec, NULL, &run.params, err);
  pf_id_options oo = *o;
  oo.alpha1_step_rad = enc_deg * PF_PI / 180;
  if (!st) st = pf_identify(&run, 1, &spec, &oo, res, err);
  if (st) fprintf(stderr, "%s: %s\n", d->path, err->msg);
  return st;
}

/* rig_fit_opt with the default options. */
static inline int rig_fit(const pf_run_data *d, const pf_params *start, double enc_deg,
                   pf_id_result *res, pf_error *err) {
  pf_id_options o;
  pf_id_default_options(&o);
  return rig_fit_opt(d, start, enc_deg, &o, res, err);
}

#endif
