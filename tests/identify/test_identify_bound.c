/*
 * test_identify_bound.c: a poorly determined fraction that ends near 0 is warned about,
 * not FAILED as "absurd". The stress study's recording 10 of scenario b0.15
 * (bench/coverage_identify b0.15: the rig-like 2-s steps recording of
 * tests/identify/rig_recording.h with b = 0.15, seed 1010; bounds the defaults at the
 * truth, as the harness sets them, so b >= 0.15 / 1000; start 5-15 % off from seed 7929,
 * b = 0.165): b has a standard error of about 0.09 there and the fit ends at b = 1.6e-4,
 * below start / 1000. The absurd test (an estimate more than fail_range = 1000 x below
 * its start) FAILED the fit and no file was written, although the other five estimates
 * were within 1 s.e. of the truth. With the bounds at the start's defaults (the CLI's),
 * b's lower bound is start / 1000 itself, so a fit that ended on it was FAILED or not by
 * the rounding of s * 1e-3 against s / 1000. A ratio is the distance of a log (scale)
 * variable only; b is a linear one. Checks, for both bounds: b not absurd, verdict
 * warning, and the five other intervals hold the truth; with the start's bounds b is
 * flagged on a bound.
 * The interval probes (id_nonlin.c), which no other test looks at: the five determined
 * parameters' probe ratios lie in [0.5, 3] (a cost rising at their intervals'
 * ends), nothing is flagged "interval not reliable" (with the truth's bounds E, n_i, C
 * and b were: their probe paths run into b's bound within 1e-3 of the interval, where the
 * predicted rise is below the coarse simulations' cost noise, and the ratios came out as
 * -390 to -2700, "too short"); and the summary says what a probe found: a model that
 * could not be simulated there is not reported as "values beyond it fit almost as well".
 */
#include "pf_identify.h"
#include "pf_math.h"
#include "../pf_test.h"
#include "rig_recording.h"

#include <gsl/gsl_errno.h>
#include <stdlib.h>
#include <string.h>

static void steps_angle(gsl_rng *rng, const double *t, size_t n, double *a) {
  rig_steps(rng, t, n, 0.35, a);
}

static const double *truth_of(const pf_params *p, double *tr) {
  const double v[6] = {p->muscle.E, p->muscle.n_i, p->valve.zeta, p->valve.omega_n, p->flow.C, p->flow.b};
  memcpy(tr, v, sizeof v);
  return tr;
}

int main(void) {
  gsl_set_error_handler_off();
  static pf_id_result res;
  pf_params truth, start;
  rig_truth_params(&truth);
  truth.flow.b = 0.15;
  pf_run_data d;
  CHECK(rig_recording(&truth, steps_angle, 2.0, 0.09, 1010, "b0.15", &d) == PF_OK);
  start = truth;
  gsl_rng *rng = gsl_rng_alloc(gsl_rng_mt19937);
  gsl_rng_set(rng, 7919 + 10); /* the harness's start of recording 10, seed 1 */
  rig_start_off(rng, &start);
  gsl_rng_free(rng);
  double tr[6];
  truth_of(&truth, tr);
  for (int bounds_at_start = 0; bounds_at_start < 2; bounds_at_start++) {
    pf_id_spec spec;
    pf_error err;
    CHECK(pf_id_spec_init(&spec, NULL, bounds_at_start ? &start : &truth, &err) == PF_OK);
    pf_id_run run = {&d, start, 0};
    pf_id_options o;
    pf_id_default_options(&o);
    o.alpha1_step_rad = 0.09 * PF_PI / 180;
    CHECK(pf_identify(&run, 1, &spec, &o, &res, &err) == PF_OK);
    fprintf(stderr, "bounds at the %s: verdict %s:\n%s\n", bounds_at_start ? "start" : "truth",
            pf_id_verdict_name(res.verdict), res.verdict_msg);
    for (int j = 0; j < res.n; j++) {
      fprintf(stderr, "  %-14s %.5g +- %.3g (truth %.5g, lo %.3g) flags %d\n", pf_param_info(res.idx[j])->name,
              res.value[j], res.tcrit * res.se[j], tr[j], res.lo[j], res.flags[j]);
      CHECK(!(res.flags[j] & PF_ID_FLAG_ABSURD));
      if (j < 5) CHECK(fabs(res.value[j] - tr[j]) <= res.tcrit * res.se[j]);
    }
    CHECK(res.n == 6 && res.idx[5] == pf_param_index("flow.b"));
    CHECK(res.value[5] <= start.flow.b / 1000 * (1 + 1e-9)); /* the case this test is about */
    CHECK(res.verdict == PF_ID_VERDICT_WARNING);
    CHECK(strstr(res.verdict_msg, "flow.b is not determined") != NULL);
    if (bounds_at_start) {
      CHECK(res.flags[5] & PF_ID_FLAG_BOUND);
      CHECK(strstr(res.verdict_msg, "flow.b ended on a bound") != NULL);
    }
    for (int j = 0; j < res.n; j++) {
      fprintf(stderr, "  probe %-14s ratio %.3g (end %d at %.4g)\n", pf_param_info(res.idx[j])->name,
              res.nonlin[j], res.nonlin_end[j], res.nonlin_at[j]);
      CHECK(!(res.flags[j] & PF_ID_FLAG_NONLIN));
      if (j < 5) CHECK(res.nonlin[j] >= 0.5 && res.nonlin[j] <= 3); /* probed, rising */
    }
    if (bounds_at_start) { /* the words for each probe finding, on this result */
      static pf_id_run run;
      run.data = &d;
      run.params = start;
      char *txt = malloc(1 << 16);
      CHECK(txt != NULL);
      const pf_id_probe ends[3] = {PF_ID_PROBE_RISE, PF_ID_PROBE_NOSIM, PF_ID_PROBE_BELOW};
      const char *says[3] = {"fit almost as well", "cannot be simulated", "did not end at a minimum"};
      for (int e = 0; txt && e < 3; e++) {
        pf_id_result *rr = malloc(sizeof *rr);
        CHECK(rr != NULL);
        if (!rr) break;
        *rr = res;
        rr->flags[0] |= PF_ID_FLAG_NONLIN;
        rr->nonlin[0] = e == 2 ? -0.3 : e == 1 ? 0 : 0.2;
        rr->nonlin_end[0] = ends[e];
        rr->nonlin_at[0] = 0.9e6;
        pf_id_summary_text(rr, &run, 1, txt, 1 << 16);
        for (int k = 0; k < 3; k++) CHECK((strstr(txt, says[k]) != NULL) == (k == e));
        CHECK(strstr(txt, "muscle.E = 0.9") != NULL); /* where */
        free(rr);
      }
      free(txt);
    }
  }
  pf_run_free(&d);
  PF_TEST_END();
}
