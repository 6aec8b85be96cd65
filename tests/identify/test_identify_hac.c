/*
 * test_identify_hac.c: the robust covariance and the misfit tests on right-model data
 * where the old ones went wrong (docs/identify.md, stress study).
 *
 * 1. A fast valve (omega_n = 250 rad/s), white sensor noise, the exact angle: the
 *    information on zeta and omega_n comes from a few samples after each step. The
 *    robust standard errors must then agree with the classic ones (both estimate the
 *    same white-noise variance): within 12 % for every parameter of 4 recordings. The
 *    Newey-West form of the scores (each squared residual weighted by its Jacobian row)
 *    gave 0.64-1.38 x the s.e. at the truth, and intervals that held omega_n in 88 %.
 * 2. Open-loop valve commands replayed at a fixed angle with the encoder quantised (0.09
 *    deg): the encoder offset is one constant error for the whole run, most of which the
 *    fit absorbs. Neither the s^2 test nor the serial-correlation test may warn on these
 *    right-model fits (4 recordings; the old s^2 expectation counted the absorbed part
 *    and the chi-square band ignored the offset's spread: 3 of these 4 warned).
 * 3. The same commands with the random flexion steps: each hold's encoder offset is a
 *    force error the valve does not counter (open loop), so the residuals of a right model
 *    are serially correlated (lag 1 about 0.1-0.2). The angle-error draws must predict
 *    that (lag1_expected > 0.05) and the serial-correlation test must not warn (3
 *    recordings the old test, |lag 1| > 0.2, flagged).
 */
#include "pf_identify.h"
#include "pf_math.h"
#include "../pf_test.h"
#include "rig_recording.h"

#include <gsl/gsl_errno.h>

static void steps_angle(gsl_rng *rng, const double *t, size_t n, double *a) { rig_steps(rng, t, n, 0.35, a); }
static void hold35(gsl_rng *rng, const double *t, size_t n, double *a) {
  (void)rng, (void)t;
  for (size_t i = 0; i < n; i++) a[i] = 35 * PF_PI / 180;
}

/* Fits all six to d from 5-15 % off the truth (the generator of recording `seed`). */
static int fit(const pf_run_data *d, const pf_params *truth, int replay, double enc_deg,
               unsigned long seed, pf_id_result *res) {
  pf_id_run run = {d, *truth, replay};
  gsl_rng *rng = gsl_rng_alloc(gsl_rng_mt19937);
  gsl_rng_set(rng, seed);
  rig_start_off(rng, &run.params);
  gsl_rng_free(rng);
  pf_id_spec spec;
  pf_error err;
  int st = pf_id_spec_init(&spec, NULL, &run.params, &err);
  pf_id_options o;
  pf_id_default_options(&o);
  o.alpha1_step_rad = enc_deg * PF_PI / 180;
  if (!st) st = pf_identify(&run, 1, &spec, &o, res, &err);
  if (st) fprintf(stderr, "%s: %s\n", d->path, err.msg);
  return st;
}

/* Recording r of the open-loop rig (V_ref levels every 0.2 s replayed, the angle from
 * `angle`, encoder 0.09 deg) fitted: no misfit warning, s^2's expectation inside its band. */
static void open_loop(rig_angle_fn angle, unsigned long r, const pf_params *truth, pf_id_result *res) {
  rig_config c;
  rig_config_init(&c, angle, 2.0, 0.09);
  c.vref_hold_s = 0.2;
  pf_run_data d;
  CHECK(rig_record(&c, 1000 + r, "open-loop", &d) == PF_OK);
  CHECK(fit(&d, truth, 1, 0.09, 177 + r, res) == PF_OK);
  fprintf(stderr, "open loop %lu: s^2 %.4f in [%.4f, %.4f] (expected %.4f); lag-1 %.3f "
                  "(expected %.3f, limit %.3f); misfit %d\n", r, res->s2, res->s2_lo, res->s2_hi,
          res->s2_expected, res->mf[0].lag1, res->mf[0].lag1_expected, res->mf[0].lag1_limit,
          res->misfit);
  CHECK(res->misfit == 0);
  CHECK(res->s2_lo < res->s2_expected && res->s2_expected < res->s2_hi);
  pf_run_free(&d);
}

int main(void) {
  gsl_set_error_handler_off();
  static pf_id_result res;
  pf_params truth;
  rig_truth_params(&truth);
  truth.valve.omega_n = 250;
  for (unsigned long r = 0; r < 4; r++) {
    rig_config c;
    rig_config_init(&c, steps_angle, 2.0, 0);
    c.truth = &truth;
    pf_run_data d;
    CHECK(rig_record(&c, 1000 + r, "fast-valve", &d) == PF_OK);
    CHECK(fit(&d, &truth, 0, 0, 77 + r, &res) == PF_OK);
    fprintf(stderr, "fast valve %lu: robust / classic s.e.:", r);
    for (int j = 0; j < 6; j++) {
      const double q = res.se[j] / res.se_classic[j];
      fprintf(stderr, " %.3f", q);
      CHECK(q > 0.88 && q < 1.12);
    }
    fprintf(stderr, "  misfit %d\n", res.misfit);
    CHECK(res.misfit == 0);
    pf_run_free(&d);
  }
  rig_truth_params(&truth);
  for (unsigned long r = 0; r < 4; r++) open_loop(hold35, r, &truth, &res);
  for (unsigned long r = 11; r < 14; r++) {
    open_loop(steps_angle, r, &truth, &res);
    CHECK(res.mf[0].lag1_expected > 0.05);
  }
  PF_TEST_END();
}
