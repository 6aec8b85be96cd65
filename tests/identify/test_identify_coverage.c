/*
 * test_identify_coverage.c: do the 95 % intervals of pf_identify hold the truth at their
 * stated rate on rig-like data? PF_COVERAGE_REPLICATES (default 24; fewer under the
 * sanitizers) synthetic recordings of 2 s at 1 kHz, each with its own random flexion
 * steps (levels alternating in 15..28 and 30..50 deg, 80 ms cosine ramps, 0.35 s holds),
 * simulated with true parameters that are NOT Table 1 (integration tolerance 1e-10), and
 * recorded like a rig: encoder quantised to 0.09 deg (the simulation used the exact
 * angle), force + N(0, 0.05 N), muscle pressure + N(0, 500 Pa). Each is fitted alone (all
 * six parameters, start 5-15 % off the truth, the encoder step given as alpha1_step).
 *
 * Checks (with >= 20 replicates): every parameter's robust interval holds the truth in
 * >= 85 % of the recordings; no fit FAILS; at most 10 % raise a misfit warning (the model
 * is right) and at most 10 % of the intervals are flagged not reliable by the interval
 * probes (PF_ID_FLAG_NONLIN). The coverage of the classic s^2 (J^T J)^-1 intervals is printed for
 * comparison (docs/identify.md quotes both).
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

#ifndef PF_COVERAGE_REPLICATES
#define PF_COVERAGE_REPLICATES 24
#endif
#define DUR_S 2.0
#define HOLD_S 0.35
#define ENC_DEG 0.09


/* The true angle of recording `rng`: steps between alternating low and high levels. */
static void true_angle(gsl_rng *rng, const double *t, size_t n, double *a) {
  rig_steps(rng, t, n, HOLD_S, a);
}

int main(void) {
  gsl_set_error_handler_off();
  const int N = PF_COVERAGE_REPLICATES;
  int hit[6] = {0}, hit_classic[6] = {0}, misfits = 0, failed = 0, fits = 0, nonlin = 0;
  double probe_min = INFINITY;
  static pf_id_result res;
  gsl_rng *rng = gsl_rng_alloc(gsl_rng_mt19937);
  gsl_rng_set(rng, 4242);
  for (int r = 0; r < N; r++) {
    pf_run_data d;
    if (rig_recording(NULL, true_angle, DUR_S, ENC_DEG, 1000 + (unsigned long)r, "rig-like", &d)) { CHECK(0); continue; }
    pf_params start;
    rig_truth_params(&start);
    rig_start_off(rng, &start); /* start 5..15 % off, either side */
    pf_error err;
    const int st = rig_fit(&d, &start, ENC_DEG, &res, &err);
    CHECK(st == PF_OK);
    if (st) {
      pf_run_free(&d);
      continue;
    }
    fits++;
    failed += res.verdict == PF_ID_VERDICT_FAILED;
    misfits += res.misfit != 0;
    CHECK(res.slow_motion == 0);
    for (int j = 0; j < 6; j++) {
      nonlin += (res.flags[j] & PF_ID_FLAG_NONLIN) != 0;
      probe_min = fmin(probe_min, res.nonlin[j]);
    }
    fprintf(stderr, "recording %2d: s^2 %.3f (expected %.3f) verdict %s misfit %d  z:", r, res.s2,
            res.s2_expected, pf_id_verdict_name(res.verdict), res.misfit);
    for (int j = 0; j < 6; j++) {
      const double e = fabs(res.value[j] - rig_truth[j]);
      fprintf(stderr, " %6.2f", (res.value[j] - rig_truth[j]) / res.se[j]);
      hit[j] += e <= res.tcrit * res.se[j];
      hit_classic[j] += e <= res.tcrit * res.se_classic[j];
    }
    fprintf(stderr, "\n");
    pf_run_free(&d);
  }
  gsl_rng_free(rng);
  fprintf(stderr, "coverage of the 95 %% intervals over %d recordings (robust | classic):\n", fits);
  for (int j = 0; j < 6; j++) {
    fprintf(stderr, "  %-14s %2d/%d = %5.1f %%  |  %2d/%d = %5.1f %%\n", pf_param_info(res.idx[j])->name,
            hit[j], fits, 100.0 * hit[j] / fits, hit_classic[j], fits, 100.0 * hit_classic[j] / fits);
    if (N >= 20) CHECK(hit[j] >= (int)ceil(0.85 * fits));
  }
  fprintf(stderr, "misfit warnings on right-model fits: %d of %d; failed: %d; intervals flagged "
                  "not reliable: %d (lowest probe ratio %.3f)\n", misfits, fits, failed, nonlin, probe_min);
  CHECK(fits == N);
  CHECK(failed == 0);
  CHECK(misfits <= N / 10);
  CHECK(nonlin <= N / 10); /* the interval probes do not cry wolf on right-model steps */
  PF_TEST_END();
}
