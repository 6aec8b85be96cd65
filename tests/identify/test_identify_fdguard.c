/*
 * test_identify_fdguard.c: identify's central-difference Jacobian (--jacobian fd) across
 * the accuracy guard's refine decision (model/guard.c, docs/model.md section 9), and the
 * model's pf_sim_pin_guard that fixes it.
 *
 * At the fit tolerance (1e-8) the guard's prediction on the synthetic steps run (true
 * parameters) is within 10 % of its threshold: lowering valve.zeta from 1.5 to about 1.4
 * makes it refine. A central difference in zeta there can pair a refined run with an
 * unrefined one, and the column is then off by the unrefined run's error over the step
 * 2h. The test finds the switching point by bisection at run time (the threshold moves
 * with any change of the step control, so no hard-coded value), checks that the two
 * perturbed runs do fall on both sides (the case is hard), and compares with a reference
 * quotient of the same step from two runs at rtol = atol = 1e-11 (the differences' own
 * truncation and kinks cancel; it agrees with the forward sensitivities at 1e-10, which
 * the test also checks), in weighted residual units per unit of log zeta:
 *   - the old quotient (two unpinned runs) is off by the refinement's jump, several times
 *     the error of identify's new column (the perturbed runs pinned to the central run's
 *     decision), whose own error is the 1e-8 runs' noise;
 *   - identify's Jacobian is bit-identical for 1 and 2 threads;
 *   - the design's differences (pf_design_evaluate with differences = 1, whose perturbed
 *     runs are pinned likewise) give zeta's information and predicted rel. s.e. of the
 *     model's sensitivities (unpinned: off by 1.1e-4 and up to 6e-3 relative);
 *   - pinned runs: pf_guard_decision, PF_GUARD_PINNED and guard_rtol, a pinned run is
 *     bit-identical to the unpinned run whose guard made that decision (refined and not),
 *     a refined pin where the guard could not refine (rtol / 100 < 1e-12) warns and runs
 *     at the set tolerances, and pf_sim_pin_guard's errors.
 * Assumes PF_SOURCE_DIR points at the source tree (set by CMake).
 */
#include "pf_identify.h"
#include "id_internal.h" /* id_prob, id_lane, id_jac_cb */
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

#define FIT_RTOL 1e-8 /* pf_id_default_options' fit_rtol */
#define REF_RTOL 1e-11

static pf_run_data d;

/* Simulates the truth with valve.zeta = zeta at rtol = atol = tol (steps_sim). */
static int sim(pf_sim *s, double zeta, double tol, double *F) { return steps_sim(s, d.n, zeta, tol, F); }

static int refined_at(pf_sim *s, double zeta) {
  const int g = sim(s, zeta, FIT_RTOL, NULL);
  return g >= 0 && (g & PF_GUARD_REFINED);
}

/* Narrows [*lo, *hi] to where the guard's decision at the fit tolerance switches, to a
 * relative 2e-5 (well inside the difference step 1e-4): refined at *lo, not at *hi. 0 if
 * the start does not bracket it. */
static int threshold(pf_sim *s, double *lo, double *hi) {
  if (!refined_at(s, *lo) || refined_at(s, *hi)) return 0;
  while (*hi / *lo - 1 > 2e-5) {
    const double mid = sqrt(*lo * *hi);
    *(refined_at(s, mid) ? lo : hi) = mid;
  }
  return 1;
}

/* rms and max over T samples of a[i * stride] - b[i] */
static double rms_diff(const double *a, size_t stride, const double *b, size_t T, double *mx) {
  double s2 = 0;
  *mx = 0;
  for (size_t i = 0; i < T; i++) {
    const double e = a[i * stride] - b[i];
    s2 += e * e;
    *mx = fmax(*mx, fabs(e));
  }
  return sqrt(s2 / (double)T);
}

/* A pinned run at zeta z against the unpinned one (F0, F1: n-value scratch buffers). */
static void pinned_runs(pf_sim *s, double z, double *F0, double *F1) {
  pf_error err;
  const int g = sim(s, z, FIT_RTOL, F0);
  const pf_guard_pin pin = pf_guard_decision(pf_sim_get_stats(s));
  CHECK(pin == ((g & PF_GUARD_REFINED) ? PF_GUARD_PIN_REFINED : PF_GUARD_PIN_SET));
  CHECK(pf_sim_pin_guard(s, pin, &err) == PF_OK);
  const int gp = sim(s, z, FIT_RTOL, F1);
  CHECK(gp == (PF_GUARD_PINNED | (g & PF_GUARD_REFINED)));
  CHECK(pf_sim_get_stats(s)->guard_rtol == ((g & PF_GUARD_REFINED) ? FIT_RTOL / PF_GUARD_FACTOR : FIT_RTOL));
  CHECK(memcmp(F0, F1, d.n * sizeof *F0) == 0);
  CHECK(pf_sim_pin_guard(s, PF_GUARD_PIN_NONE, &err) == PF_OK);
}

/* A centre near the switching point [lo, hi] whose guard refines (refined = 1) or not,
 * and whose two perturbed runs (step h in log zeta) fall on both sides: the decisions
 * near the threshold are not monotone (the mean step of a run enters the prediction), so
 * a few candidates are tried, each pairing the centre with a point known to be on the
 * other side. 0 if none fits. */
static double pick(pf_sim *s, double lo, double hi, double h, int refined) {
  const double a = refined ? hi : lo, sg = refined ? -1 : 1;
  const double cand[5] = {a * exp(sg * h), sqrt(lo * hi), a * exp(sg * 1.5 * h), a * exp(sg * 0.5 * h),
                          a * exp(sg * 2 * h)};
  for (int k = 0; k < 5; k++) {
    const double c = cand[k];
    if (refined_at(s, c) == refined && refined_at(s, c * exp(h)) != refined_at(s, c * exp(-h))) return c;
  }
  return 0;
}

/* Buffers of d.n values and the workspaces (s: plain, ss: sensitivities of zeta). */
typedef struct bufs {
  pf_sim *s, *ss;
  double *Fp, *Fm, *ref, *old, *sens;
} bufs;

/* The old quotient, the reference, identify's column at the centre zc (refined: whether
 * the guard refines there); the assertions of the file comment. */
static void at_centre(bufs *b, double zc, int refined) {
  const size_t T = d.n;
  pf_error err;
  pf_id_options o;
  pf_id_default_options(&o);
  o.jacobian = PF_ID_JAC_FD;
  const double h = o.diff_step, w = 1.0 / o.sigma_force_N; /* log variable: zeta exp(+-h) */
  const int gc = sim(b->s, zc, FIT_RTOL, NULL);
  const int gp = sim(b->s, zc * exp(h), FIT_RTOL, b->Fp), gm = sim(b->s, zc * exp(-h), FIT_RTOL, b->Fm);
  fprintf(stderr, "zeta = %.9g: guard bits central %d, zeta exp(+h) %d, zeta exp(-h) %d\n", zc, gc, gp, gm);
  CHECK(gc >= 0 && gp >= 0 && gm >= 0);
  CHECK(((gc & PF_GUARD_REFINED) != 0) == refined);
  CHECK((gp & PF_GUARD_REFINED) != (gm & PF_GUARD_REFINED)); /* the case is hard */
  for (size_t i = 0; i < T; i++) b->old[i] = w * (b->Fp[i] - b->Fm[i]) / (2 * h);

  /* the reference quotient at 1e-11, no refinement (the guard pinned to the set
   * tolerances), checked against the forward sensitivities at 1e-10 */
  CHECK(pf_sim_pin_guard(b->s, PF_GUARD_PIN_SET, &err) == PF_OK);
  CHECK(sim(b->s, zc * exp(h), REF_RTOL, b->Fp) == PF_GUARD_PINNED);
  CHECK(sim(b->s, zc * exp(-h), REF_RTOL, b->Fm) == PF_GUARD_PINNED);
  for (size_t i = 0; i < T; i++) b->ref[i] = w * (b->Fp[i] - b->Fm[i]) / (2 * h);
  /* a refined pin below PF_GUARD_TOL_MIN: warned, at the set tolerances */
  CHECK(pf_sim_pin_guard(b->s, PF_GUARD_PIN_REFINED, &err) == PF_OK);
  CHECK(sim(b->s, zc * exp(-h), REF_RTOL, b->Fp) == (PF_GUARD_PINNED | PF_GUARD_WARN));
  CHECK(memcmp(b->Fp, b->Fm, T * sizeof *b->Fp) == 0);
  CHECK(pf_sim_pin_guard(b->s, PF_GUARD_PIN_NONE, &err) == PF_OK);
  CHECK(sim(b->ss, zc, 1e-10, NULL) >= 0);
  const double *S = pf_sim_sensitivity(b->ss, PF_OUT_F, 0);
  CHECK(S != NULL);
  for (size_t i = 0; i < T; i++) b->sens[i] = S ? w * S[i] * zc : 0; /* d r / d log zeta */
  double mx_ref, col_rms = 0;
  const double sens_rms = rms_diff(b->ref, 1, b->sens, T, &mx_ref);
  for (size_t i = 0; i < T; i++) col_rms += b->ref[i] * b->ref[i];
  col_rms = sqrt(col_rms / (double)T);
  fprintf(stderr, "  reference column: rms %.4g; against the sensitivities rms %.3g, max %.3g\n", col_rms,
          sens_rms, mx_ref);
  CHECK(sens_rms < 1e-4 * col_rms);

  /* identify's central differences: the six default parameters at this point */
  pf_id_run run;
  pf_id_spec spec;
  CHECK(steps_run(&d, zc, &run, &spec) == 0);
  id_prob P;
  if (id_prob_init(&P, &run, 1, &spec, &o, NULL, &err) != PF_OK) {
    CHECK(0);
    return;
  }
  const int n = P.n, jz = 2;
  CHECK(n == 6 && P.idx[jz] == pf_param_index("valve.zeta") && P.logv[jz] && P.m == (long)T);
  double x[PF_ID_MAXP];
  for (int j = 0; j < n; j++) x[j] = id_to_x(&P, j, pf_param_get(&run.params, P.idx[j]));
  double *r = malloc((size_t)P.m * sizeof *r), *J[2];
  for (int th = 0; th < 2; th++) {
    id_lane L;
    J[th] = calloc((size_t)P.m * (size_t)n, sizeof *J[th]);
    CHECK(r && J[th] && id_lane_init(&L, &P, th + 1, &err) == PF_OK);
    CHECK(r && J[th] && id_jac_cb(x, r, J[th], &L) == 0);
    id_lane_free(&L);
  }
  CHECK(J[0] && J[1] && memcmp(J[0], J[1], (size_t)P.m * (size_t)n * sizeof *J[0]) == 0);
  double mx_old, mx_new, mx_jump;
  const double e_old = rms_diff(b->old, 1, b->ref, T, &mx_old);
  const double e_new = rms_diff(J[0] + jz, (size_t)n, b->ref, T, &mx_new);
  const double jump = rms_diff(J[0] + jz, (size_t)n, b->old, T, &mx_jump);
  fprintf(stderr,
          "  zeta column against the reference: old quotient rms %.3g max %.3g; new rms %.3g max %.3g "
          "(old - new: rms %.3g, max %.3g)\n",
          e_old, mx_old, e_new, mx_new, jump, mx_jump);
  /* a refined centre: the perturbed runs refined too, the quotient is that of two runs at
   * 1e-10; an unrefined one: of two runs at 1e-8, whose own noise is then what is left */
  const double f = refined ? 20 : 2;
  CHECK(e_old > f * e_new);
  CHECK(mx_old > f * mx_new);
  CHECK(e_new < (refined ? 1e-5 : 2e-4) * col_rms);
  free(r);
  free(J[0]);
  free(J[1]);
  id_prob_free(&P);

  /* the design's differences (pf_design_evaluate, central) against its sensitivities */
  pf_run_data ex = d;
  ex.vref_V = NULL; /* closed loop, as the run was recorded */
  pf_design_options dop;
  pf_design_default_options(&dop);
  pf_design_eval e0, e1;
  CHECK(pf_design_evaluate(&run.params, &spec, &ex, &dop, &e0, NULL, NULL, &err) == PF_OK);
  dop.differences = 1;
  CHECK(pf_design_evaluate(&run.params, &spec, &ex, &dop, &e1, NULL, NULL, &err) == PF_OK);
  const double dm = e1.fim[jz * n + jz] / e0.fim[jz * n + jz] - 1, dr = e1.rse[jz] / e0.rse[jz] - 1;
  fprintf(stderr, "  design: M_zeta,zeta from differences / from sensitivities - 1 = %.3g; rse(zeta) %.3g\n",
          dm, dr);
  /* with the perturbed runs unpinned: 1.1e-4 and 1.2e-4 (rse 1e-4 and 6e-3) */
  CHECK(fabs(dm) < 2e-5);
  CHECK(fabs(dr) < 1e-3);
}

int main(void) {
  if (steps_read(PF_SOURCE_DIR, &d)) return 1;
  pf_error err;
  const size_t T = d.n;
  bufs b = {pf_sim_create(T, &err), pf_sim_create(T, &err), malloc(T * sizeof(double)), malloc(T * sizeof(double)),
            malloc(T * sizeof(double)), malloc(T * sizeof(double)), malloc(T * sizeof(double))};
  if (!b.s || !b.ss || !b.Fp || !b.Fm || !b.ref || !b.old || !b.sens) return 1;
  CHECK(pf_sim_set_input(b.s, T, d.time_s, d.alpha1_rad, NULL, &err) == PF_OK);
  CHECK(pf_sim_set_input(b.ss, T, d.time_s, d.alpha1_rad, NULL, &err) == PF_OK);
  const int iz = pf_param_index("valve.zeta");
  CHECK(pf_sim_set_sensitivities(b.ss, 1, &iz, &err) == PF_OK);

  /* the switching point; the centre on either side of it */
  double lo = 1.25, hi = 1.5;
  const int found = threshold(b.s, &lo, &hi);
  fprintf(stderr, "guard threshold at fit_rtol %.0e: valve.zeta in [%.9g, %.9g]\n", FIT_RTOL, lo, hi);
  CHECK(found);
  pf_id_options o;
  pf_id_default_options(&o);
  for (int refined = 1; found && refined >= 0; refined--) {
    const double c = pick(b.s, lo, hi, o.diff_step, refined);
    CHECK(c > 0);
    if (c > 0) at_centre(&b, c, refined);
  }

  /* pinned runs repeat the unpinned decision bit for bit: both sides of the threshold */
  pinned_runs(b.s, lo, b.Fp, b.Fm);
  pinned_runs(b.s, hi, b.Fp, b.Fm);
  CHECK(pf_guard_decision(NULL) == PF_GUARD_PIN_NONE);
  CHECK(pf_sim_pin_guard(NULL, PF_GUARD_PIN_SET, &err) == PF_ERR_INVALID);
  CHECK(pf_sim_pin_guard(b.s, (pf_guard_pin)4, &err) == PF_ERR_INVALID);
  CHECK_STR_CONTAINS(err.msg, "pin 4");

  free(b.Fp);
  free(b.Fm);
  free(b.ref);
  free(b.old);
  free(b.sens);
  pf_sim_destroy(b.s);
  pf_sim_destroy(b.ss);
  pf_run_free(&d);
  PF_TEST_END();
}
