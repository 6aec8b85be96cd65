/*
 * test_accuracy_guard.c: the accuracy guard of pf_simulate (model/guard.c, docs/model.md
 * section 9) on lightly damped loops, where the default tolerance alone missed the
 * 1e-4 N promise (cases of the wide sweep's kinds, bench/sweep_accuracy.c, on the shipped
 * inputs): a valve with zeta = 0.1, a proportional gain near the loop's stability limit
 * with a pushing tendon, a PI loop on an underdamped valve, and the Ki = 100 V/(N s) limit
 * cycle. For each: the unguarded default run (the guard's refinement switched off, the
 * old behaviour) is off by more than 1e-4 N against Dormand-Prince at 1e-11 with exact
 * kinematics (so the cases are hard), the guarded run is within 1e-4 N and says it was
 * refined, its estimate of its own error is within the promise, and a second run is
 * bit-identical. On the two reference P loops the guard sees no risk and the result is
 * bit-identical to the unguarded run. With forward sensitivities on, a refined run gives
 * the same F as without them.
 */
#include "pf_model.h"
#include "model_internal.h" /* pf_sim_set_exact_kinematics, pf__sim_set_guard */
#include "pf_math.h"
#include "../pf_test.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#define F_TOL 1e-4 /* N: the promise */

static double max_diff(const double *a, const double *b, size_t n) {
  double w = 0;
  for (size_t i = 0; i < n; i++) w = fmax(w, fabs(a[i] - b[i]));
  return w;
}

static int run(const pf_params *p, const pf_run_data *in, pf_sim *s, int exact, int guard) {
  pf_error err;
  pf_model *m = pf_model_create(p, &err);
  int st = m ? pf_sim_set_input(s, in->n, in->time_s, in->alpha1_rad, NULL, &err) : err.status;
  pf_sim_set_exact_kinematics(s, exact);
  pf__sim_set_guard(s, guard);
  if (st == PF_OK) st = pf_simulate(m, s, &err);
  if (st != PF_OK) fprintf(stderr, "simulation failed: %s\n", err.msg);
  pf_model_destroy(m);
  return st;
}

static void base(pf_params *p) {
  pf_default_params(p);
  p->object.alpha_contact = PF_DEG2RAD(20);
}

int main(void) {
  pf_error err;
  pf_run_data pfm, stp;
  memset(&pfm, 0, sizeof pfm);
  memset(&stp, 0, sizeof stp);
  CHECK(pf_run_read(PF_SOURCE_DIR "/datasets/paper_free_motion.csv", &pfm, &err) == PF_OK);
  CHECK(pf_run_read(PF_SOURCE_DIR "/datasets/steps.csv", &stp, &err) == PF_OK);
  const size_t n = pfm.n > stp.n ? pfm.n : stp.n;
  pf_sim *s = pf_sim_create(n, &err), *sr = pf_sim_create(n, &err), *s2 = pf_sim_create(n, &err);
  double *F1 = malloc(n * sizeof *F1), *F2 = malloc(n * sizeof *F2);
  CHECK(s && sr && s2 && F1 && F2);

  /* the reference P loops: no risk seen, bit-identical to the unguarded run */
  const pf_run_data *refs[2] = {&pfm, &stp};
  for (int r = 0; r < 2; r++) {
    pf_params p;
    base(&p);
    CHECK(run(&p, refs[r], s, 0, 1) == PF_OK);
    const pf_sim_stats *g = pf_sim_get_stats(s);
    CHECK(g->guard == 0);
    CHECK(g->guard_predicted_N > 0 && g->guard_predicted_N < 0.2 * F_TOL);
    memcpy(F1, pf_sim_trace(s)->F_N, refs[r]->n * sizeof *F1);
    CHECK(run(&p, refs[r], s, 0, 0) == PF_OK);
    CHECK(memcmp(F1, pf_sim_trace(s)->F_N, refs[r]->n * sizeof *F1) == 0);
    printf("%s: no refinement (predicted %.2e N, slowest decay %.3g 1/s)\n", r ? "steps" : "paper_free_motion",
           g->guard_predicted_N, g->guard_decay_per_s);
  }

  static const struct {
    const char *name;
    int steps; /* input: 0 paper_free_motion, 1 steps */
    double Kp, Ki, zeta;
    int bilateral;
    double ref_tol; /* of the Dormand-Prince reference (the limit cycle's sliding steps
                       underflow at 1e-11) */
  } cases[] = {
      {"valve zeta = 0.1, P", 0, 0.28, 0.0, 0.1, 0, 1e-11},
      {"Kp = 0.9 V/N, pushing tendon", 1, 0.9, 0.0, 1.5, 1, 1e-11},
      {"Kp = 0.85 V/N", 1, 0.85, 0.0, 1.5, 0, 1e-11},
      {"PI, Ki = 5 V/(N s), valve zeta = 0.11", 1, 0.26, 5.0, 0.11, 0, 1e-11},
      {"limit cycle, Ki = 100 V/(N s)", 0, 0.28, 100.0, 1.8, 0, 1e-10},
  };
  const int nc = (int)(sizeof cases / sizeof cases[0]);
  for (int c = 0; c < nc; c++) {
    const pf_run_data *in = cases[c].steps ? &stp : &pfm;
    pf_params p;
    base(&p);
    p.controller.Kp = cases[c].Kp;
    p.controller.Ki = cases[c].Ki;
    p.valve.zeta = cases[c].zeta;
    if (cases[c].bilateral) p.linkage.tendon = PF_TENDON_BILATERAL;
    pf_params q = p;
    q.solver.method = PF_METHOD_DP54;
    q.solver.rtol = q.solver.atol = cases[c].ref_tol;
    q.solver.max_steps = 1e8;
    CHECK(run(&q, in, sr, 1, 0) == PF_OK);
    const double *Fr = pf_sim_trace(sr)->F_N;
    CHECK(run(&p, in, s, 0, 0) == PF_OK); /* unguarded: the old default */
    const double e_old = max_diff(pf_sim_trace(s)->F_N, Fr, in->n);
    CHECK(pf_sim_get_stats(s)->guard & PF_GUARD_WARN); /* predicted, not refined */
    CHECK(run(&p, in, s, 0, 1) == PF_OK);
    const pf_sim_stats *g = pf_sim_get_stats(s);
    const double e_new = max_diff(pf_sim_trace(s)->F_N, Fr, in->n);
    printf("%-40s unguarded %.2e N, guarded %.2e N (refined to rtol %g, estimated %.2e N, "
           "predicted %.2e N, decay %.3g 1/s, %ld + %ld evaluations)\n",
           cases[c].name, e_old, e_new, g->guard_rtol, g->guard_error_N, g->guard_predicted_N,
           g->guard_decay_per_s, g->rhs_evals, g->guard_evals);
    CHECK(e_old > F_TOL);
    CHECK(e_new <= F_TOL);
    CHECK((g->guard & PF_GUARD_REFINED) && !(g->guard & PF_GUARD_WARN));
    CHECK(g->guard_error_N <= F_TOL && g->guard_rtol < p.solver.rtol);
    /* the estimate is of the right size: within a factor 10 of the real error, or both small */
    CHECK(e_new <= fmax(10 * g->guard_error_N, 1e-6));
    memcpy(F1, pf_sim_trace(s)->F_N, in->n * sizeof *F1);
    CHECK(run(&p, in, s2, 0, 1) == PF_OK); /* deterministic, on another workspace */
    CHECK(memcmp(F1, pf_sim_trace(s2)->F_N, in->n * sizeof *F1) == 0);
    if (c == 0) { /* sensitivities do not change the state or the guard's decisions */
      const int idx[2] = {pf_param_index("valve.zeta"), pf_param_index("controller.Kp")};
      CHECK(pf_sim_set_sensitivities(s2, 2, idx, &err) == PF_OK);
      CHECK(run(&p, in, s2, 0, 1) == PF_OK);
      CHECK(memcmp(F1, pf_sim_trace(s2)->F_N, in->n * sizeof *F1) == 0);
      CHECK(pf_sim_get_stats(s2)->guard == g->guard);
      CHECK(pf_sim_sensitivity(s2, 0, 0) != NULL);
      CHECK(pf_sim_set_sensitivities(s2, 0, NULL, &err) == PF_OK);
    }
  }
  /* a refinement that exhausts the step budget: the first run is returned (bit-identical to
   * the unguarded run at the same budget) with PF_GUARD_BUDGET and a warning, and the
   * failed rerun's evaluations are counted in guard_evals */
  {
    const pf_run_data *in = &pfm;
    pf_params p;
    base(&p);
    p.controller.Kp = cases[0].Kp;
    p.valve.zeta = cases[0].zeta;
    CHECK(run(&p, in, s, 0, 0) == PF_OK);
    const pf_sim_stats *g0 = pf_sim_get_stats(s);
    const long attempts = g0->steps + g0->rejected + g0->kinks, evals = g0->rhs_evals;
    p.solver.max_steps = 2.0 * (double)attempts; /* the refinement needs ~4.6x the steps */
    CHECK(run(&p, in, s, 0, 0) == PF_OK);
    memcpy(F1, pf_sim_trace(s)->F_N, in->n * sizeof *F1);
    CHECK(run(&p, in, s, 0, 1) == PF_OK);
    const pf_sim_stats *g = pf_sim_get_stats(s);
    printf("step budget %.0f: guard bits %d, %ld + %ld evaluations\n", p.solver.max_steps, g->guard,
           g->rhs_evals, g->guard_evals);
    CHECK((g->guard & PF_GUARD_BUDGET) && (g->guard & PF_GUARD_WARN) && !(g->guard & PF_GUARD_REFINED));
    CHECK(memcmp(F1, pf_sim_trace(s)->F_N, in->n * sizeof *F1) == 0);
    CHECK(g->rhs_evals == evals);
    /* the first run's evaluations and the failed rerun's (it ran into the budget of 2x the
     * first run's attempts, 3 evaluations each less the FSAL reuse) */
    CHECK(g->guard_evals > 2 * evals);
  }
  free(F1);
  free(F2);
  pf_sim_destroy(s);
  pf_sim_destroy(sr);
  pf_sim_destroy(s2);
  pf_run_free(&pfm);
  pf_run_free(&stp);
  PF_TEST_END();
}
