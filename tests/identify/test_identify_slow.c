/*
 * test_identify_slow.c: no confident wrong interval on slow motion. Rig-like recordings
 * of 2 s at 1 kHz of smooth flexion (alpha_1 = 32.5 - 17.5 cos(2 pi t / 4 s) deg, the
 * first half of the paper's free motion; fastest change 14 deg/s), with the coverage
 * test's truth and sensor model (encoder 0.09 deg, force + N(0, 0.05 N), muscle pressure
 * + N(0, 500 Pa)), all six parameters fitted from starts 5-15 % off. On such motion the
 * flow coefficients C and b trade off along a long valley of near-equal cost: before the
 * interval checks, recordings 1 and 6 of this sequence got the verdict "ok" with b = 0.89
 * +- 0.18 and 0.91 +- 0.18 (truth 0.35, z = 4.5 and 6.0).
 *
 * Checks, per recording: the fit runs and does not FAIL; slow motion is recognised and the
 * flow parameters' intervals are flagged PF_ID_FLAG_NONLIN (a warning); and no interval
 * that misses the truth comes with the verdict "ok" or without a flag on that parameter.
 * The flag is for closed loop only: an open-loop recording at a fixed 35 deg (no angle
 * change at all) with V_ref levels in 0.5-4 V every 0.2 s, replayed (the stress study's
 * openloop35, recording 1000), determines C and b to 0.07 % and 0.4 % with linear probes
 * (ratios 0.99) and intervals that hold the truth: there C and b must not be flagged (they
 * were, on 20 of 20 such recordings) and the verdict is ok.
 */
#include "pf_identify.h"
#include "pf_math.h"
#include "../pf_test.h"
#include "rig_recording.h"

#include <gsl/gsl_errno.h>
#include <gsl/gsl_randist.h>
#include <gsl/gsl_rng.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define DUR_S 2.0
#define ENC_DEG 0.09
#define NREC 8 /* the start sequence's length; only `fitted` below are fitted */

static const int fitted[] = {1, 6}; /* the two that were confidently wrong */


/* Smooth flexion (rng unused). */
static void slow_angle(gsl_rng *rng, const double *t, size_t n, double *a) {
  (void)rng;
  for (size_t i = 0; i < n; i++) a[i] = (32.5 - 17.5 * cos(2 * PF_PI * t[i] / 4.0)) * PF_PI / 180;
}

/* Fixed 35 deg (rng unused). */
static void hold35(gsl_rng *rng, const double *t, size_t n, double *a) {
  (void)rng, (void)t;
  for (size_t i = 0; i < n; i++) a[i] = 35 * PF_PI / 180;
}

/* The open-loop fixed-angle recording, fitted with the replayed V_ref: C and b determined. */
static void open_loop_fixed_angle(void) {
  static pf_id_result res;
  rig_config c;
  rig_config_init(&c, hold35, DUR_S, ENC_DEG);
  c.vref_hold_s = 0.2, c.record_vref = 1;
  pf_run_data d;
  pf_error err;
  CHECK(rig_record(&c, 1000, "openloop35", &d) == PF_OK);
  pf_id_run run;
  memset(&run, 0, sizeof run);
  run.data = &d;
  rig_truth_params(&run.params);
  run.replay = 1;
  pf_id_spec spec;
  CHECK(pf_id_spec_init(&spec, NULL, &run.params, &err) == PF_OK);
  gsl_rng *rng = gsl_rng_alloc(gsl_rng_mt19937);
  gsl_rng_set(rng, 7919); /* the stress harness's start of its recording 0, seed 1 */
  rig_start_off(rng, &run.params);
  gsl_rng_free(rng);
  pf_id_options o;
  pf_id_default_options(&o);
  o.alpha1_step_rad = ENC_DEG * PF_PI / 180;
  CHECK(pf_identify(&run, 1, &spec, &o, &res, &err) == PF_OK);
  fprintf(stderr, "open loop, fixed angle: verdict %s\n%s\n", pf_id_verdict_name(res.verdict), res.verdict_msg);
  CHECK(res.slow_motion == 1); /* no angle change, yet the flow is excited */
  for (int j = 0; j < res.n; j++) {
    fprintf(stderr, "  %-14s %.5g +- %.3g (truth %.5g) rel. s.e. %.2g %% probe %.3g flags %d\n",
            pf_param_info(res.idx[j])->name, res.value[j], res.tcrit * res.se[j], rig_truth[j],
            100 * res.rse[j], res.nonlin[j], res.flags[j]);
    CHECK(!(res.flags[j] & PF_ID_FLAG_NONLIN));
    CHECK(fabs(res.value[j] - rig_truth[j]) <= res.tcrit * res.se[j]);
  }
  CHECK(res.verdict == PF_ID_VERDICT_OK);
  pf_run_free(&d);
}

int main(void) {
  gsl_set_error_handler_off();
  static pf_id_result res;
  gsl_rng *rng = gsl_rng_alloc(gsl_rng_mt19937);
  gsl_rng_set(rng, 5242);
  size_t next = 0;
  for (int r = 0; r < NREC && next < sizeof fitted / sizeof *fitted; r++) {
    pf_params start; /* the start sequence: drawn for every r */
    rig_truth_params(&start);
    rig_start_off(rng, &start);
    if (r != fitted[next]) continue;
    next++;
    pf_run_data d;
    pf_error err;
    if (rig_recording(NULL, slow_angle, DUR_S, ENC_DEG, 1000 + (unsigned long)r, "slow", &d) ||
        rig_fit(&d, &start, ENC_DEG, &res, &err)) { /* the recording or its fit failed */
      CHECK(0);
      pf_run_free(&d);
      continue;
    }
    CHECK(res.verdict != PF_ID_VERDICT_FAILED);
    CHECK(res.slow_motion == 1);
    fprintf(stderr, "recording %d: verdict %s\n", r, pf_id_verdict_name(res.verdict));
    for (int j = 0; j < res.n; j++) {
      const char *nm = pf_param_info(res.idx[j])->name;
      const int miss = !(fabs(res.value[j] - rig_truth[j]) <= res.tcrit * res.se[j]);
      fprintf(stderr, "  %-14s %.5g +- %.3g (truth %.5g, z %+.2f) flags %d probe %.3g\n", nm,
              res.value[j], res.tcrit * res.se[j], rig_truth[j], (res.value[j] - rig_truth[j]) / res.se[j],
              res.flags[j], res.nonlin[j]);
      if (!strncmp(nm, "flow.", 5)) CHECK(res.flags[j] & PF_ID_FLAG_NONLIN);
      if (miss) { /* a miss must be flagged, never "ok" */
        CHECK(res.verdict != PF_ID_VERDICT_OK);
        CHECK(res.flags[j] & (PF_ID_FLAG_NONLIN | PF_ID_FLAG_RSE | PF_ID_FLAG_BOUND));
      }
    }
    CHECK(strstr(res.verdict_msg, "not reliable") != NULL);
    pf_run_free(&d);
  }
  gsl_rng_free(rng);
  open_loop_fixed_angle();
  PF_TEST_END();
}
