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
  PF_TEST_END();
}
