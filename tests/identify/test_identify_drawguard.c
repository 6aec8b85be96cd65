/*
 * test_identify_drawguard.c: the robust covariance's angle-error draws (id_stats.c) across
 * the accuracy guard's refine decision (model/guard.c, docs/model.md section 9).
 *
 * Each draw simulates the run with a perturbed recorded angle at the coarse tolerance
 * (1e-6) and takes u = r(draw) - r0, r0 the residuals of the recorded angles at the same
 * tolerance; J^T u (g) enters the covariance. On the synthetic steps run (true parameters)
 * the guard's check at 1e-6 decides to refine near valve.zeta = 1.13, and a draw there can
 * be refined where r0 is not (or the reverse): its u then carries the refinement's change
 * of F (the unrefined run's whole error) instead of a difference of two runs at the same
 * tolerance, whose errors largely cancel. The draws repeat r0's decision
 * (pf_sim_pin_guard). The test finds the switching point by bisection at run time (it
 * moves with any change of the step control), takes a centre on each side, and compares
 * each draw's g with a reference from runs at 1e-9 (centre and draw pinned to their set
 * tolerances, so that both are one run at 1e-9):
 *   - the case is hard: some draws, simulated unpinned as before, take the other decision;
 *   - on the draws whose decision agrees, identify's g is bit-identical to the unpinned
 *     one made here (the same draws, the same runs);
 *   - on the others, the unpinned g is off the reference by several times identify's;
 *   - the draws are bit-identical for 1 and 2 threads;
 *   - the interval probes at that centre (id_nonlin.c, also differences: cost rises from
 *     the estimate's cost at the coarse tolerance) repeat the estimate's decision too.
 * Assumes PF_SOURCE_DIR points at the source tree (set by CMake).
 */
#include "pf_identify.h"
#include "id_internal.h" /* id_prob, id_lane, id_angle_draws, id_angle_draw */
#include "pf_math.h"
#include "../pf_test.h"
#include "steps_truth.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#ifndef PF_SOURCE_DIR
#define PF_SOURCE_DIR "."
#endif

#define COARSE 1e-6 /* pf_id_default_options' coarse_rtol: the draws' tolerance */
#define REF_TOL 1e-9
#define NDRAWS 12

static pf_run_data d;

/* Simulates the truth at valve.zeta = zeta, rtol = atol = tol, on s (steps_sim). */
static int sim(pf_sim *s, double zeta, double tol) { return steps_sim(s, d.n, zeta, tol, NULL); }

static int refined_at(pf_sim *s, double zeta) {
  const int g = sim(s, zeta, COARSE);
  return g >= 0 && (g & PF_GUARD_REFINED);
}

/* g = J^T (r(trace) - r0) over the force rows of the single run (P->m = its samples). */
static void scores(const id_prob *P, const double *J, const pf_sim *s, const double *r0, double *u, double *g) {
  id_residuals_of(P, 0, pf_sim_trace(s), u);
  for (int a = 0; a < P->n; a++) g[a] = 0;
  for (long i = 0; i < P->m; i++)
    for (int a = 0; a < P->n; a++) g[a] += J[i * P->n + a] * (u[i] - r0[i]);
}

typedef struct bufs {
  pf_sim *ref, *s;       /* the recorded input (geometry for the draws), a draw's workspace */
  double *a, *u, *r0, *rr;
  double gnew[NDRAWS * PF_ID_MAXP], gnew2[NDRAWS * PF_ID_MAXP], gold[NDRAWS * PF_ID_MAXP];
  double gref[NDRAWS * PF_ID_MAXP];
  int flip[NDRAWS];
} bufs;

/* The draws at centre zc as identify makes them (gnew, and gnew2 with 2 threads), as they
 * were made before (unpinned: gold, with flip[] the draws whose decision differs from r0's)
 * and at REF_TOL (gref). */
static int draws_at(bufs *b, double zc) {
  pf_error err;
  pf_id_run run;
  pf_id_spec spec;
  CHECK(steps_run(&d, zc, &run, &spec) == 0);
  pf_id_options o;
  pf_id_default_options(&o);
  o.input_draws = NDRAWS;
  static pf_id_result res;
  memset(&res, 0, sizeof res);
  id_prob P;
  if (id_prob_init(&P, &run, 1, &spec, &o, &res, &err) != PF_OK ||
      id_angle_errors(&run, 1, &o, &res, &err) != PF_OK) {
    fprintf(stderr, "%s\n", err.msg);
    CHECK(0);
    return 0;
  }
  CHECK(P.coarse_rtol == COARSE && P.m == (long)d.n && res.angle[0].sigma_rad > 0);
  const int n = P.n;
  double x[PF_ID_MAXP];
  for (int j = 0; j < n; j++) x[j] = id_to_x(&P, j, pf_param_get(&run.params, P.idx[j]));
  double *J = malloc((size_t)P.m * (size_t)n * sizeof *J);
  int ok = J != NULL;
  pf_sim_stats sprobe = {0}; /* the statistics of the last interval probe */
  for (int th = 1; ok && th <= 2; th++) {
    o.nthreads = th;
    id_lane L;
    ok = id_lane_init(&L, &P, 1, &err) == PF_OK;
    CHECK(ok && id_jac_cb(x, b->rr, J, &L) == 0);
    CHECK(ok && id_angle_draws(&P, &L, x, J, b->rr, &res, th == 1 ? b->gnew : b->gnew2) == PF_OK);
    if (ok && th == 1) { /* the interval probes at this centre (id_nonlin.c) */
      double Ai[PF_ID_MAXP * PF_ID_MAXP], ss = 0;
      for (long i = 0; i < P.m; i++) ss += b->rr[i] * b->rr[i];
      res.s2 = ss / (double)(P.m - n);
      res.tcrit = 1.96;
      CHECK(id_covariance(&P, &L, x, J, b->rr, &res, Ai, &err) == PF_OK && res.cov_ok);
      CHECK(id_nonlinearity(&P, &L, x, J, Ai, &res, &err) == PF_OK);
      int probed = 0;
      for (int j = 0; j < n; j++) probed += isfinite(res.nonlin[j]);
      CHECK(probed > 0);
      sprobe = *pf_sim_get_stats(L.sims[0]);
    }
    if (ok) id_lane_free(&L);
  }
  /* r0 and the draws as before: every run decides for itself */
  const int gc = sim(b->ref, zc, COARSE);
  CHECK(gc >= 0);
  const pf_guard_pin pc = pf_guard_decision(pf_sim_get_stats(b->ref));
  /* the last probe repeated the estimate's decision at the coarse tolerance */
  CHECK((sprobe.guard & PF_GUARD_PINNED) && pf_guard_decision(&sprobe) == pc);
  id_residuals_of(&P, 0, pf_sim_trace(b->ref), b->r0);
  int nflip = 0;
  for (int k = 0; ok && k < NDRAWS; k++) {
    CHECK(id_angle_draw(&P, &res, (size_t)k, 0, b->a) == PF_OK);
    CHECK(pf_sim_set_input_near(b->s, b->ref, b->a, PF_NEAR_MAX_DA, &err) == PF_OK);
    CHECK(sim(b->s, zc, COARSE) >= 0);
    b->flip[k] = pf_guard_decision(pf_sim_get_stats(b->s)) != pc;
    nflip += b->flip[k];
    scores(&P, J, b->s, b->r0, b->u, b->gold + k * n);
  }
  /* the reference: centre and draws one run each at REF_TOL */
  CHECK(pf_sim_pin_guard(b->ref, PF_GUARD_PIN_SET, &err) == PF_OK);
  CHECK(pf_sim_pin_guard(b->s, PF_GUARD_PIN_SET, &err) == PF_OK);
  CHECK(sim(b->ref, zc, REF_TOL) == PF_GUARD_PINNED);
  id_residuals_of(&P, 0, pf_sim_trace(b->ref), b->r0);
  for (int k = 0; ok && k < NDRAWS; k++) {
    CHECK(id_angle_draw(&P, &res, (size_t)k, 0, b->a) == PF_OK);
    CHECK(pf_sim_set_input_near(b->s, b->ref, b->a, PF_NEAR_MAX_DA, &err) == PF_OK);
    CHECK(sim(b->s, zc, REF_TOL) == PF_GUARD_PINNED);
    scores(&P, J, b->s, b->r0, b->u, b->gref + k * n);
  }
  CHECK(pf_sim_pin_guard(b->ref, PF_GUARD_PIN_NONE, &err) == PF_OK);
  CHECK(pf_sim_pin_guard(b->s, PF_GUARD_PIN_NONE, &err) == PF_OK);
  CHECK(memcmp(b->gnew, b->gnew2, (size_t)NDRAWS * (size_t)n * sizeof *b->gnew) == 0);
  fprintf(stderr, "zeta = %.9g: centre guard bits %d, %d of %d draws decide otherwise\n", zc, gc, nflip, NDRAWS);
  free(J);
  id_prob_free(&P);
  return nflip;
}

/* Each component's rms over the draws of g_ref, and the rms over the flipped draws of
 * |(g - g_ref) / that| for g = gold (*eo) and gnew (*en); the agreeing draws' gnew must
 * equal gold bit for bit. */
static void compare(const bufs *b, int n, double *eo, double *en) {
  double sc[PF_ID_MAXP] = {0};
  for (int k = 0; k < NDRAWS; k++)
    for (int a = 0; a < n; a++) sc[a] += b->gref[k * n + a] * b->gref[k * n + a] / NDRAWS;
  double so = 0, sn = 0;
  int nf = 0;
  for (int k = 0; k < NDRAWS; k++) {
    if (!b->flip[k]) {
      CHECK(memcmp(b->gnew + k * n, b->gold + k * n, (size_t)n * sizeof *b->gnew) == 0);
      continue;
    }
    nf++;
    for (int a = 0; a < n; a++) {
      const double o = (b->gold[k * n + a] - b->gref[k * n + a]) / sqrt(sc[a]);
      const double w = (b->gnew[k * n + a] - b->gref[k * n + a]) / sqrt(sc[a]);
      so += o * o, sn += w * w;
    }
  }
  *eo = nf ? sqrt(so / (nf * n)) : 0;
  *en = nf ? sqrt(sn / (nf * n)) : 0;
}

int main(void) {
  if (steps_read(PF_SOURCE_DIR, &d)) return 1;
  pf_error err;
  const size_t T = d.n;
  static bufs b;
  b.ref = pf_sim_create(T, &err);
  b.s = pf_sim_create(T, &err);
  b.a = malloc(T * sizeof(double));
  b.u = malloc(T * sizeof(double));
  b.r0 = malloc(T * sizeof(double));
  b.rr = malloc(T * sizeof(double));
  if (!b.ref || !b.s || !b.a || !b.u || !b.r0 || !b.rr) return 1;
  CHECK(pf_sim_set_input(b.ref, T, d.time_s, d.alpha1_rad, NULL, &err) == PF_OK);

  /* the switching point of the decision at the coarse tolerance, to a relative 1e-5 */
  double lo = 0.95, hi = 1.25;
  const int bracket = refined_at(b.ref, lo) && !refined_at(b.ref, hi);
  CHECK(bracket);
  while (bracket && hi / lo - 1 > 1e-5) {
    const double mid = sqrt(lo * hi);
    *(refined_at(b.ref, mid) ? &lo : &hi) = mid;
  }
  fprintf(stderr, "guard threshold at %.0e: valve.zeta in [%.9g, %.9g]\n", COARSE, lo, hi);
  for (int side = 0; bracket && side < 2; side++) {
    const double zc = side ? hi : lo; /* a refined centre, then an unrefined one */
    const int nflip = draws_at(&b, zc);
    CHECK(nflip > 0); /* the case is hard */
    double eo, en;
    compare(&b, 6, &eo, &en);
    fprintf(stderr, "  flipped draws' J^T u against the reference (rms, in units of its spread): "
                    "unpinned %.3g, identify's %.3g\n", eo, en);
    CHECK(eo > 20 * en);
  }
  pf_sim_destroy(b.ref);
  pf_sim_destroy(b.s);
  free(b.a);
  free(b.u);
  free(b.r0);
  free(b.rr);
  pf_run_free(&d);
  PF_TEST_END();
}
