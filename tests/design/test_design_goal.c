/*
 * test_design_goal.c: the goal of `pamfinger design` (library defaults, seed 1, but a
 * smaller search budget, see below): the designed 8-s replay experiment at the Table 1 base
 *   - keeps the rig limits on the simulation (|F| < 80 N, p_mu < 600 kPa, holds >= 0.1 s,
 *     alpha_1 inside 20-50 deg) and, at the off-base truths, |F| below the FR1020's 89 N;
 *   - beats the staircase (16 x 0.5 s, 0-4 V, 30 deg) on the D criterion;
 *   - at the base, at the synthetic truth of datasets/synthetic (5-17 % off in every
 *     parameter, unknown to the design) and at a second truth predicts every relative
 *     s.e. < 0.5 %; |corr| < 0.9 at the base (the cap, 0.8, holds there) and, off the base,
 *     below 0.95: the zeta/omega_n correlation drifts with the valve's parameters
 *     (docs/design.md, "What is left");
 *   - fitted by identify on simulated noisy recordings at the base and at those truths
 *     (force 0.05 N, a 0.09-deg encoder with a random zero, no pressure sensor; from a
 *     start 10 % off) gives identify's own relative s.e. < 0.5 %, |corr| < 0.9 at the base
 *     (< 0.95 off it) and errors within 4 predicted standard errors.
 * The budget: every evaluation is an 8-s simulation with six forward sensitivities at
 * rtol 1e-8 (about 50 ms), and the default 320 + 480 evaluations took 41 of the test's
 * 48 s of CPU in Release (the three verification fits about 1.7 s each). The design
 * below runs 80 + 120 (40 % global, 60 % local, the default split): on seeds 1-5 every
 * goal above holds there (largest predicted relative s.e. 0.30-0.48 %); at 60 + 90 seed 1
 * misses 0.5 % off the base (0.52 and 0.53 %), so this budget is no free pass. The
 * default budget stays what `pamfinger design` runs (its margin is for other bases,
 * durations and fitted sets); this test checks that the design logic reaches the goal.
 */
#include "pf_identify.h"
#include "pf_math.h"
#include "pf_test.h"

#include <gsl/gsl_errno.h>
#include <math.h>
#include <stdio.h>

static void truth_point(int k, pf_params *t) {
  pf_default_params(t);
  if (k == 1) { /* datasets/synthetic */
    t->muscle.E = 1.10e6, t->muscle.n_i = 1.48, t->valve.zeta = 1.5, t->valve.omega_n = 120;
    t->flow.C = 4.5e-9, t->flow.b = 0.33;
  } else if (k == 2) {
    t->muscle.E = 1.0e6, t->muscle.n_i = 1.55, t->valve.zeta = 1.95, t->valve.omega_n = 130;
    t->flow.C = 5.6e-9, t->flow.b = 0.36;
  }
}

static double worst_corr(const double *c, int n, int *wi, int *wj) {
  double w = 0;
  for (int i = 0; i < n; i++)
    for (int j = i + 1; j < n; j++)
      if (fabs(c[i * n + j]) > w) w = fabs(c[i * n + j]), *wi = i, *wj = j;
  return w;
}

int main(void) {
  gsl_set_error_handler_off();
  pf_params base;
  pf_default_params(&base);
  pf_id_spec sp;
  CHECK(pf_id_spec_init(&sp, NULL, &base, NULL) == 0);
  const int n = sp.n;
  pf_design_options o;
  pf_design_default_options(&o);
  o.global_evals = 80; /* of the default 320 + 480: see the budget above */
  o.local_evals = 120;
  pf_design_result r;
  pf_error err;
  CHECK(pf_design_optimize(&base, &sp, &o, &r, &err) == 0);
  CHECK(r.feasible && r.corr_met);
  const pf_run_data *e = &r.exp;
  CHECK(r.ev.max_abs_force_N < 80 && r.ev.max_pmu_Pa < 600e3 && r.ev.min_hold_s >= 0.1 - 1e-9);
  for (size_t i = 0; i < e->n; i++) {
    CHECK(e->alpha1_rad[i] >= 20 * PF_PI / 180 - 1e-12 && e->alpha1_rad[i] <= 50 * PF_PI / 180 + 1e-12);
    CHECK(e->vref_V[i] >= base.valve.V_min && e->vref_V[i] <= base.valve.V_max);
  }
  /* the staircase */
  pf_run_data st;
  pf_design_eval es;
  CHECK(pf_design_staircase(16, 0.0, 4.0, 0.5, 30 * PF_PI / 180, 1000, &st, NULL) == 0);
  CHECK(pf_design_evaluate(&base, &sp, &st, &o, &es, NULL, NULL, NULL) == 0);
  printf("designed: log det %.2f (staircase %.2f), A %.4f\n", r.ev.logdet, es.logdet, r.ev.crit);
  CHECK(r.ev.logdet > es.logdet + 10);
  pf_run_free(&st);
  for (int k = 0; k < 3; k++) {
    pf_params t;
    truth_point(k, &t);
    pf_design_eval ev;
    CHECK(pf_design_evaluate(&t, &sp, e, &o, &ev, NULL, NULL, NULL) == 0);
    printf("truth %d predicted rse %%:", k);
    for (int j = 0; j < n; j++) printf(" %.3f", 100 * ev.rse[j]);
    printf("  worst |corr| %.3f (fit %.3f), max |F| %.1f N\n", ev.worst_corr, ev.worst_corr_fit,
           ev.max_abs_force_N);
    const double cap = k == 0 ? 0.9 : 0.95;
    for (int j = 0; j < n; j++) CHECK(ev.rse[j] < 0.005);
    if (k == 0) CHECK(ev.worst_corr <= o.max_corr + 1e-9);
    CHECK(ev.worst_corr < cap);
    CHECK(ev.max_abs_force_N < 89 && ev.max_pmu_Pa < 600e3);
    pf_params start = t;
    for (int j = 0; j < n; j++)
      pf_param_set(&start, sp.idx[j], pf_param_get(&t, sp.idx[j]) * (j % 2 ? 0.9 : 1.1), NULL);
    static pf_design_verify v;
    CHECK(pf_design_run_verify(&t, &start, &sp, e, &o, o.seed, &v, &err) == 0);
    printf("truth %d identify rse %%:", k);
    for (int j = 0; j < n; j++) printf(" %.3f", 100 * v.fit.rse[j]);
    int wi = 0, wj = 0;
    const double wc = worst_corr(v.fit.corr, n, &wi, &wj);
    char a[64], b[64];
    printf("  worst |corr| %.3f (%s, %s), z_pred", wc, pf_id_short_name(sp.idx[wi], a, sizeof a),
           pf_id_short_name(sp.idx[wj], b, sizeof b));
    for (int j = 0; j < n; j++) printf(" %.2f", v.z_pred[j]);
    printf("\n");
    for (int j = 0; j < n; j++) {
      CHECK(v.fit.rse[j] < 0.005);
      CHECK(fabs(v.z_pred[j]) < 4);
    }
    CHECK(wc < cap);
  }
  pf_design_result_free(&r);
  PF_TEST_END();
}
