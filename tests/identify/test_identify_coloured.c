/*
 * test_identify_coloured.c: coloured force noise is said to narrow the intervals. A
 * rig-like 2-s steps recording (tests/identify/rig_recording.h) with AR(1) force noise of
 * 20 ms correlation time added (0.05 N stationary, on top of the white 0.05 N): in the
 * stress study (docs/identify.md, Coverage) such noise left the robust intervals holding
 * the truth in about 90 % of runs instead of 95 % with the HAC lag lengthened to the
 * residuals' correlation time and t at m - n (residuals that sum to zero at the estimate
 * under-estimate a long-run variance, and a long lag leaves it few degrees of freedom);
 * with t at those degrees of freedom 92-100 %.
 * Checks: the serial-correlation misfit fires, and both the verdict and the summary text
 * say that the intervals may be too narrow (not only that the model may be wrong); the
 * intervals take t at the long-run variance's equivalent degrees of freedom 1.5 T / lag
 * (not at m - n: a lag of 100 samples leaves 30 of them); and, force channel alone, the
 * lengthened lag chosen by the rule gives the same covariance as that lag given as
 * options.hac_lag: the angle-error draws' autocovariances come off the residuals' at
 * every lag used (they were kept only up to the Newey-West lag, so beyond it the angle
 * part was counted twice: in B_angle and in B_HAC).
 */
#include "pf_identify.h"
#include "pf_math.h"
#include "../pf_test.h"
#include "rig_recording.h"

#include <gsl/gsl_cdf.h>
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
  /* t at the HAC's equivalent degrees of freedom */
  const double edf = 1.5 * (double)d.n / (double)res.hac_lag;
  fprintf(stderr, "hac_edf %.4g (expected %.4g), tcrit %.4f\n", res.hac_edf, edf, res.tcrit);
  CHECK_NEAR(res.hac_edf, edf, 1e-9 * edf);
  CHECK_NEAR(res.tcrit, gsl_cdf_tdist_Pinv(0.975, edf), 1e-12);
  CHECK(res.tcrit > 1.99);
  for (int j = 0; j < res.n; j++) CHECK_NEAR(res.ci_hi[j] - res.value[j], res.tcrit * res.se[j], 1e-9 * res.se[j]);

  { /* force only: the rule's lag and the same lag given explicitly, the same covariance */
    static pf_id_result ra, rb;
    pf_id_options o;
    pf_id_default_options(&o);
    o.sigma_pmu_Pa = 0;
    CHECK(rig_fit_opt(&d, &start, 0.09, &o, &ra, &err) == PF_OK);
    o.hac_lag = ra.hac_lag;
    CHECK(rig_fit_opt(&d, &start, 0.09, &o, &rb, &err) == PF_OK);
    fprintf(stderr, "force only: lag %d (rule) / %d (given)\n", ra.hac_lag, rb.hac_lag);
    CHECK(ra.hac_lag > 40 && rb.hac_lag == ra.hac_lag);
    for (int j = 0; j < ra.n; j++) {
      fprintf(stderr, "  %-14s se %.12g / %.12g\n", pf_param_info(ra.idx[j])->name, ra.se[j], rb.se[j]);
      CHECK(ra.value[j] == rb.value[j]);
      CHECK_NEAR(ra.se[j], rb.se[j], 1e-10 * rb.se[j]);
    }
  }
  pf_id_run run = {&d, start, 0};
  char *txt = malloc(1 << 16);
  CHECK(txt && strstr(pf_id_summary_text(&res, &run, 1, txt, 1 << 16), "coloured sensor noise"));
  free(txt);
  pf_run_free(&d);
  PF_TEST_END();
}
