/*
 * test_identify_coloured.c: coloured force noise is said to narrow the intervals. A
 * rig-like 2-s steps recording (tests/identify/rig_recording.h) with AR(1) force noise of
 * 20 ms correlation time added (0.05 N stationary, on top of the white 0.05 N): in the
 * stress study (docs/identify.md, Coverage) such noise left the robust intervals holding
 * the truth in about 90 % of runs instead of 95 % even with the HAC lag lengthened to the
 * residuals' correlation time (residuals that sum to zero at the estimate under-estimate
 * a long-run variance).
 * Checks: the serial-correlation misfit fires, and both the verdict and the summary text
 * say that the intervals may be too narrow (not only that the model may be wrong).
 */
#include "pf_identify.h"
#include "pf_math.h"
#include "../pf_test.h"
#include "rig_recording.h"

#include <gsl/gsl_errno.h>

#define TAU_S 0.02 /* correlation time of the added force noise */

/* Steps every 0.35 s between alternating levels, as the coverage test's. */
static void steps_angle(gsl_rng *rng, const double *t, size_t n, double *a) {
  rig_steps(rng, t, n, 0.35, a);
}

int main(void) {
  gsl_set_error_handler_off();
  static pf_id_result res;
  pf_run_data d;
  CHECK(rig_recording(NULL, steps_angle, 2.0, 0.09, 3001, "coloured", &d) == PF_OK);
  gsl_rng *rng = gsl_rng_alloc(gsl_rng_mt19937);
  gsl_rng_set(rng, 77);
  const double phi = exp(-1e-3 / TAU_S); /* AR(1) coefficient at 1 kHz */
  double e = gsl_ran_gaussian(rng, 0.05);
  for (size_t i = 0; i < d.n; i++) {
    if (i > 0) e = phi * e + sqrt(1 - phi * phi) * gsl_ran_gaussian(rng, 0.05);
    d.force_N[i] += e;
  }
  gsl_rng_free(rng);
  pf_params start;
  rig_truth_params(&start);
  start.muscle.E *= 1.1, start.valve.zeta *= 0.9, start.flow.C *= 1.1;
  pf_error err;
  CHECK(rig_fit(&d, &start, 0.09, &res, &err) == PF_OK);
  fprintf(stderr, "lag-1 %.3f, HAC lag %d, verdict %s:\n%s\n", res.mf[0].lag1, res.hac_lag,
          pf_id_verdict_name(res.verdict), res.verdict_msg);
  CHECK(res.misfit & PF_ID_MISFIT_AUTOCORR);
  CHECK(res.hac_lag >= 40); /* lengthened to the noise's correlation time (20 samples) */
  CHECK(res.verdict == PF_ID_VERDICT_WARNING);
  CHECK(strstr(res.verdict_msg, "intervals may be too narrow") != NULL);
  pf_id_run run = {&d, start, 0};
  char *txt = malloc(1 << 16);
  CHECK(txt && strstr(pf_id_summary_text(&res, &run, 1, txt, 1 << 16), "coloured sensor noise"));
  free(txt);
  pf_run_free(&d);
  PF_TEST_END();
}
