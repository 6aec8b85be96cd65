/*
 * test_identify_noeffect.c: a fitted parameter without any effect is named. A rig-like
 * 2-s recording (tests/identify/rig_recording.h) with only two flexion steps (0.925-s
 * holds; recording 4 of that stress-study scenario, docs/identify.md): muscle.E changes
 * no output at all there (its Fisher-information entry is exactly 0, by the sensitivities
 * and by central differences), so J^T J is singular. The fit must FAIL with no
 * covariance, and the message must say which parameter has no effect (before, it gave
 * only the reciprocal condition number 0).
 */
#include "pf_identify.h"
#include "pf_math.h"
#include "../pf_test.h"
#include "rig_recording.h"

#include <gsl/gsl_errno.h>

#define HOLD_S 0.925 /* two holds after the first 0.15 s of the 2-s run */

/* Two steps between alternating levels (high 30..50 deg, then low 15..28 deg). */
static void two_steps(gsl_rng *rng, const double *t, size_t n, double *a) {
  rig_steps(rng, t, n, HOLD_S, a);
}

int main(void) {
  gsl_set_error_handler_off();
  static pf_id_result res;
  pf_run_data d;
  CHECK(rig_recording(NULL, two_steps, 2.0, 0.09, 1004, "two-steps", &d) == PF_OK);
  pf_params start;
  rig_truth_params(&start);
  pf_error err;
  CHECK(rig_fit(&d, &start, 0.09, &res, &err) == PF_OK);
  fprintf(stderr, "verdict %s: %s\n", pf_id_verdict_name(res.verdict), res.verdict_msg);
  CHECK(!res.cov_ok);
  CHECK(res.verdict == PF_ID_VERDICT_FAILED);
  CHECK(strstr(res.cov_msg, "muscle.E has no effect on any residual") != NULL);
  CHECK(strstr(res.verdict_msg, "muscle.E has no effect") != NULL);
  pf_run_free(&d);
  PF_TEST_END();
}
