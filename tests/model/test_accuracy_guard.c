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
 * the same F as without them. Two drawn cases of a transient the settled linearisation does
 * not see (the check run, and the refinement it asks for); the step-budget path.
 */
#include "pf_model.h"
#include "model_internal.h" /* pf_sim_set_exact_kinematics, pf__sim_set_guard */
#include "guard_run.h"
#include "pf_math.h"
#include "../pf_test.h"

#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define F_TOL 1e-4 /* N: the promise */

static double max_diff(const double *a, const double *b, size_t n) {
  double w = 0;
  for (size_t i = 0; i < n; i++) w = fmax(w, fabs(a[i] - b[i]));
  return w;
}

static int run(const pf_params *p, const pf_run_data *in, pf_sim *s, int exact, int guard) {
  return pf_test_guard_run(p, in->n, in->time_s, in->alpha1_rad, s, exact, guard);
}

static void base(pf_params *p) {
  pf_default_params(p);
  p->object.alpha_contact = PF_DEG2RAD(20);
}

/* Two drawn cases of the wide sweep (bench/sweep_accuracy: seed 2 case 511, seed 1 case
 * 133), every plant parameter drawn, on its hold-then-step input: a1 = 20 deg (the contact
 * angle) for 0.7 s, a ramp to 45 deg over 0.1 s, then held; 2 s. */
static const char *const transient_case[2] = {
    "linkage.l1=0.055454038378127901 linkage.d2=0.022081444926285387 linkage.g2=0.012704596335600759 "
    "linkage.l4=0.064198866403879951 linkage.h0=0.016282068792168307 linkage.hx1=0.018729061297417051 "
    "linkage.m_c=0.03749142733522498 muscle.l0=0.16217925752129328 muscle.l_i=0.11094328648988536 "
    "muscle.r_i=0.0095936841036726086 muscle.s_i=0.00056970079797944665 muscle.n_i=1.4056796675410095 "
    "muscle.h=0.1791184119238074 muscle.E=624056.35687748098 spring.k_m=220.94156031774551 "
    "spring.F_m0=16.568416560026453 spring.C_att1=0.01951954284321504 controller.Kp=0.40522975903910829 "
    "object.K_obj=14.218988195430041 valve.K_V=110587.07477452245 valve.zeta=1.3039094205965975 "
    "valve.omega_n=109.89549982705226 flow.C=1.4371238205538106e-08 flow.b=0.35688781166442141 "
    "environment.T=298.31509110030879",
    "linkage.l1=0.05489310197272599 linkage.d2=0.025846392882472022 linkage.g2=0.012256842476121447 "
    "linkage.l4=0.064221546860290649 linkage.h0=0.016292781952186149 linkage.hx1=0.01771741182900646 "
    "linkage.m_c=0.10072296625981426 linkage.tendon=bilateral muscle.l0=0.16260256168004167 "
    "muscle.l_i=0.1081871656748039 muscle.r_i=0.011290772554303108 muscle.s_i=0.00068652747942803648 "
    "muscle.n_i=1.4819877483398782 muscle.h=0.17883027492607503 muscle.E=690159.11313709209 "
    "muscle.p_mu0=159179.84317217369 spring.k_m=118.43314365898192 spring.F_m0=12.654418491545757 "
    "spring.C_att1=0.019437158141229469 controller.Kp=0.20933690012594378 object.K_obj=4.2377168851462024 "
    "valve.K_V=116894.37359393628 valve.zeta=1.7592400210521859 valve.omega_n=171.51034262659448 "
    "flow.C=3.4704746883753473e-09 flow.b=0.39822531854760118 environment.T=291.85252222540248"};
static const double transient_fs[2] = {1000, 2000};

static void transient_params(int c, pf_params *p) {
  base(p);
  char buf[2048];
  snprintf(buf, sizeof buf, "%s", transient_case[c]);
  for (char *tok = strtok(buf, " "); tok; tok = strtok(NULL, " ")) {
    pf_error err;
    CHECK(pf_params_set_text(p, tok, NULL, &err) == PF_OK);
  }
}

/* The converged reference of p into sr: Dormand-Prince at rtol = atol = tol, exact
 * kinematics, unguarded. */
static int reference(const pf_params *p, double tol, const pf_run_data *in, pf_sim *sr) {
  pf_params q = *p;
  q.solver.method = PF_METHOD_DP54;
  q.solver.rtol = q.solver.atol = tol;
  q.solver.max_steps = 1e8;
  return run(&q, in, sr, 1, 0);
}

static size_t hold_step(double fs, double *t, double *a) {
  const size_t n = (size_t)(2.0 * fs) + 1;
  for (size_t i = 0; i < n; i++) {
    t[i] = (double)i / fs;
    const double d = t[i] < 0.7 ? 20.0 : t[i] < 0.8 ? 20.0 + 25.0 * (t[i] - 0.7) / 0.1 : 45.0;
    a[i] = PF_DEG2RAD(d);
  }
  return n;
}

/* The two shipped inputs and the workspaces the parts share. */
typedef struct fixture {
  pf_run_data pfm, stp;
  pf_sim *s, *sr, *s2; /* guarded runs, references, a second workspace */
  double *F1;          /* a saved force trace */
} fixture;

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

/* The reference P loops: no risk seen, bit-identical to the unguarded run. */
static void test_reference(fixture *F) {
  pf_sim *s = F->s;
  double *F1 = F->F1;
  const pf_run_data *refs[2] = {&F->pfm, &F->stp};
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

}

/* The lightly damped loops: wrong without the guard, refined within the promise. */
static void test_loops(fixture *F) {
  pf_error err;
  pf_sim *s = F->s, *sr = F->sr, *s2 = F->s2;
  double *F1 = F->F1;
  const int nc = (int)(sizeof cases / sizeof cases[0]);
  for (int c = 0; c < nc; c++) {
    const pf_run_data *in = cases[c].steps ? &F->stp : &F->pfm;
    pf_params p;
    base(&p);
    p.controller.Kp = cases[c].Kp;
    p.controller.Ki = cases[c].Ki;
    p.valve.zeta = cases[c].zeta;
    if (cases[c].bilateral) p.linkage.tendon = PF_TENDON_BILATERAL;
    CHECK(reference(&p, cases[c].ref_tol, in, sr) == PF_OK);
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
}

/* Transients the settled linearisation does not see: after the step onto the object the
 * loop rings at 1-3 N with the valve and muscle pressures kilopascals apart, where the
 * flow's conductance is a tenth of the laminar one and the loop nearly undamped. Case 0
 * was 1.9e-4 N off without a warning (the settled prediction 1.4e-5 N): the linearisation
 * at the trace's own state sees the risk, the check run at 10x looser tolerances
 * confirms it and the run is refined. Case 1 is seen too, and the check clears it: the
 * first run is returned bit for bit (with its sensitivities), no refinement. */
static void test_transients(fixture *F) {
  pf_error err;
  pf_sim *sr = F->sr, *s2 = F->s2;
  const size_t nt = 4001;
  double *tt = malloc(nt * sizeof *tt), *aa = malloc(nt * sizeof *aa), *Fu = malloc(nt * sizeof *Fu);
  double *Su = malloc(nt * sizeof *Su);
  CHECK(tt && aa && Fu && Su);
  for (int c = 0; c < 2; c++) {
    pf_run_data in;
    memset(&in, 0, sizeof in);
    in.n = hold_step(transient_fs[c], tt, aa);
    in.time_s = tt;
    in.alpha1_rad = aa;
    pf_params p;
    transient_params(c, &p);
    CHECK(reference(&p, 1e-11, &in, sr) == PF_OK);
    const double *Fr = pf_sim_trace(sr)->F_N;
    const int idx = pf_param_index("flow.C");
    CHECK(pf_sim_set_sensitivities(s2, 1, &idx, &err) == PF_OK);
    CHECK(run(&p, &in, s2, 0, 0) == PF_OK); /* unguarded, with a sensitivity */
    const pf_sim_stats gu = *pf_sim_get_stats(s2);
    const double e_old = max_diff(pf_sim_trace(s2)->F_N, Fr, in.n);
    memcpy(Fu, pf_sim_trace(s2)->F_N, in.n * sizeof *Fu);
    memcpy(Su, pf_sim_sensitivity(s2, 0, 0), in.n * sizeof *Su);
    /* the settled prediction alone is within the margin: the old guard made no run */
    CHECK(gu.guard_predicted_N < 0.25 * F_TOL);
    CHECK(gu.guard & PF_GUARD_TRANSIENT);
    CHECK(run(&p, &in, s2, 0, 1) == PF_OK);
    const pf_sim_stats *g = pf_sim_get_stats(s2);
    const double e_new = max_diff(pf_sim_trace(s2)->F_N, Fr, in.n);
    printf("transient case %d: unguarded %.2e N (settled prediction %.2e N, at the trace's state %.2e N), "
           "check estimate %.2e N, guarded %.2e N, bits %d, %ld + %ld evaluations\n",
           c, e_old, g->guard_predicted_N, g->guard_transient_N, g->guard_check_N, e_new, g->guard,
           g->rhs_evals, g->guard_evals);
    CHECK((g->guard & PF_GUARD_TRANSIENT) && (g->guard & PF_GUARD_CHECKED) && !(g->guard & PF_GUARD_WARN));
    CHECK(e_new <= F_TOL);
    /* the check's estimate is of the right size: within a factor 3 of the real error */
    CHECK(g->guard_check_N <= 3 * e_old && e_old <= 3 * g->guard_check_N);
    if (c == 0) {
      CHECK(e_old > F_TOL);
      CHECK((g->guard & PF_GUARD_RISK) && (g->guard & PF_GUARD_REFINED));
    } else {
      CHECK(!(g->guard & (PF_GUARD_RISK | PF_GUARD_REFINED)));
      CHECK(memcmp(Fu, pf_sim_trace(s2)->F_N, in.n * sizeof *Fu) == 0);
      CHECK(memcmp(Su, pf_sim_sensitivity(s2, 0, 0), in.n * sizeof *Su) == 0);
      CHECK(g->rhs_evals == gu.rhs_evals && g->steps == gu.steps);
      CHECK(g->guard_evals > 0 && g->guard_evals < g->rhs_evals); /* the check is cheaper */
    }
    CHECK(pf_sim_set_sensitivities(s2, 0, NULL, &err) == PF_OK);
  }
  free(tt); free(aa); free(Fu); free(Su);
}

/* A trace whose tendon is slack at the middle of each of the guard's 8 windows but taut in
 * short presses between them (a1 at the contact angle, a 25 deg press late in each
 * window): F sees the state there, so the guard linearises at the taut sample
 * nearest the middle and predicts an error, not 0 (it skipped the slack middles and
 * predicted 0). */
static void test_slack_middles(fixture *F) {
  pf_sim *s = F->s;
  const size_t nt = 2001;
  double *tt = malloc(nt * sizeof *tt), *aa = malloc(nt * sizeof *aa);
  CHECK(tt && aa);
  for (size_t i = 0; i < nt; i++) {
    tt[i] = (double)i / 1000.0;
    const double w = (fmod(tt[i], 0.25) - 0.15) / 0.09; /* a press over [0.15, 0.24) s of 0.25 s */
    aa[i] = PF_DEG2RAD(20.0 + (w > 0.0 && w < 1.0 ? 25.0 * sin(PF_PI * w) * sin(PF_PI * w) : 0.0));
  }
  pf_run_data in;
  memset(&in, 0, sizeof in);
  in.n = nt;
  in.time_s = tt;
  in.alpha1_rad = aa;
  pf_params p;
  base(&p);
  CHECK(run(&p, &in, s, 0, 1) == PF_OK);
  const pf_trace *tr = pf_sim_trace(s);
  int slack_mid = 1;
  size_t taut = 0;
  for (int j = 0; j < 8; j++) slack_mid &= tr->Fx_N[(size_t)((j + 0.5) * (double)nt / 8)] == 0.0;
  for (size_t i = 0; i < nt; i++) taut += tr->Fx_N[i] > 0.0;
  const pf_sim_stats *g = pf_sim_get_stats(s);
  printf("presses between slack middles: %zu of %zu samples taut, predicted %.2e N, slowest decay %.3g 1/s\n",
         taut, nt, g->guard_predicted_N, g->guard_decay_per_s);
  CHECK(slack_mid && taut > 0);
  CHECK(g->guard_predicted_N > 0.0 && isfinite(g->guard_decay_per_s));
  free(tt); free(aa);
}

/* a refinement that exhausts the step budget: the first run is returned (bit-identical to
 * the unguarded run at the same budget) with PF_GUARD_BUDGET and a warning, and the
 * failed rerun's evaluations are counted in guard_evals */
static void test_budget(fixture *F) {
  pf_sim *s = F->s;
  double *F1 = F->F1;
  const pf_run_data *in = &F->pfm;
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

/* The guard's memo (a Jacobian's modes kept per window, keyed on the whole Jacobian): a
 * workspace that ran other models, or this one before, decides as a fresh one does, to
 * the bit: the same predictions, decay rates, flags and F. Three loops on
 * paper_free_motion (the reference, one refined, the limit cycle) and a transient case
 * (seen at the trace's own state, checked), in an order that repeats each and changes
 * the model between runs. */
static void memo_params(int c, pf_params *p) {
  if (c == 3) {
    transient_params(1, p);
    return;
  }
  base(p);
  const int k = c == 0 ? -1 : c == 1 ? 0 : 4;
  if (k < 0) return;
  p->controller.Kp = cases[k].Kp;
  p->controller.Ki = cases[k].Ki;
  p->valve.zeta = cases[k].zeta;
}

static int same_guard(const pf_sim_stats *a, const pf_sim_stats *b) {
  return a->guard == b->guard && a->guard_evals == b->guard_evals &&
         memcmp(&a->guard_decay_per_s, &b->guard_decay_per_s, sizeof(double)) == 0 &&
         memcmp(&a->guard_predicted_N, &b->guard_predicted_N, sizeof(double)) == 0 &&
         memcmp(&a->guard_transient_N, &b->guard_transient_N, sizeof(double)) == 0 &&
         memcmp(&a->guard_check_N, &b->guard_check_N, sizeof(double)) == 0 &&
         memcmp(&a->guard_error_N, &b->guard_error_N, sizeof(double)) == 0;
}

static void test_memo(fixture *F) {
  pf_error err;
  pf_sim *s = F->s;
  const size_t nt = 4001;
  double *tt = malloc(nt * sizeof *tt), *aa = malloc(nt * sizeof *aa);
  double *Fs[4] = {0};
  pf_sim_stats st[4];
  pf_run_data hs;
  memset(&hs, 0, sizeof hs);
  CHECK(tt && aa);
  hs.n = hold_step(transient_fs[1], tt, aa);
  hs.time_s = tt;
  hs.alpha1_rad = aa;
  for (int c = 0; c < 4; c++) { /* each on a fresh workspace */
    const pf_run_data *in = c == 3 ? &hs : &F->pfm;
    pf_params p;
    memo_params(c, &p);
    pf_sim *f = pf_sim_create(in->n, &err);
    Fs[c] = malloc(in->n * sizeof *Fs[c]);
    CHECK(f && Fs[c]);
    CHECK(run(&p, in, f, 0, 1) == PF_OK);
    st[c] = *pf_sim_get_stats(f);
    memcpy(Fs[c], pf_sim_trace(f)->F_N, in->n * sizeof *Fs[c]);
    pf_sim_destroy(f);
  }
  CHECK(!(st[0].guard & PF_GUARD_REFINED) && (st[1].guard & PF_GUARD_REFINED) &&
        (st[3].guard & PF_GUARD_CHECKED));
  static const int order[] = {1, 0, 0, 2, 1, 3, 0, 3, 3, 2, 2, 1};
  int same = 0;
  const int no = (int)(sizeof order / sizeof order[0]);
  for (int r = 0; r < no; r++) {
    const int c = order[r];
    const pf_run_data *in = c == 3 ? &hs : &F->pfm;
    pf_params p;
    memo_params(c, &p);
    CHECK(run(&p, in, s, 0, 1) == PF_OK);
    const int ok = same_guard(pf_sim_get_stats(s), &st[c]) &&
                   memcmp(pf_sim_trace(s)->F_N, Fs[c], in->n * sizeof *Fs[c]) == 0;
    if (!ok) printf("memo: run %d (loop %d) differs from a fresh workspace\n", r, c);
    same += ok;
  }
  printf("memo: %d of %d runs on a reused workspace decided and computed as on a fresh one\n", same, no);
  CHECK(same == no);
  for (int c = 0; c < 4; c++) free(Fs[c]);
  free(tt); free(aa);
}

/* The guard's choice of the transient sample (pf__guard_transient_sample: two lanes at a
 * time in blocks) against a plain loop over every sample, on drawn columns: windows of 0
 * to 300 and 5000 samples at odd offsets, plateaus (equal drops: the first counts), drops
 * of 0, NaN samples, slack stretches, either tendon, laminar windows (drops below
 * 1 - xl); and against the product comparison the guard used before (the same samples
 * but where two drops differ by less than 2 ulp). */
static uint64_t lcg(uint64_t *x) {
  *x = *x * 6364136223846793005ULL + 1442695040888963407ULL;
  return *x >> 11;
}
static double unit(uint64_t *x) { return (double)lcg(x) / 9007199254740992.0; }

static void test_transient_scan(void) {
  enum { NMAXS = 5200 };
  static double p1[NMAXS], pm[NMAXS], fx[NMAXS];
  const double pa = 101325.0;
  uint64_t x = 12345;
  int cases = 0, same = 0, same_old = 0, found = 0, laminar = 0;
  for (int r = 0; r < 1500; r++) {
    const size_t len = r % 50 == 49 ? 5000 : (size_t)(lcg(&x) % 301), a = (size_t)(lcg(&x) % 7), b = a + len;
    const int kind = (int)(lcg(&x) % 4); /* 0 wide drops, 1 laminar-small, 2 plateaus, 3 mixed */
    const double xl = r % 3 == 0 ? 0.5 : 0.999;
    for (size_t i = 0; i < b; i++) {
      const double base_p = 4e5 * unit(&x);
      if (kind == 2 && i > 0 && lcg(&x) % 4) { p1[i] = p1[i - 1]; pm[i] = pm[i - 1]; }
      else if (kind == 1 || (kind == 3 && lcg(&x) % 2)) { p1[i] = base_p; pm[i] = base_p * (1 + 4e-4 * (unit(&x) - 0.5)); }
      else { p1[i] = base_p; pm[i] = 4e5 * unit(&x) - 2e4; }
      if (lcg(&x) % 40 == 0) pm[i] = p1[i]; /* a drop of 0 */
      if (lcg(&x) % 500 == 0) p1[i] = NAN;
      fx[i] = (i / 17) % 3 == 0 ? 0.0 : 5.0 * unit(&x); /* slack stretches */
    }
    const double *f = r % 2 ? fx : NULL;
    double q;
    const size_t k = pf__guard_transient_sample(p1, pm, f, a, b, pa, xl, &q);
    /* the plain loop */
    size_t kr = SIZE_MAX, ko = SIZE_MAX;
    double qr = 0.0, dk = 0.0, mk = 1.0;
    for (size_t i = a; i < b; i++) {
      if (f && !(f[i] > 0.0)) continue;
      const double d = fabs(p1[i] - pm[i]), mx = (p1[i] > pm[i] ? p1[i] : pm[i]) + pa;
      if (d / mx > qr) { qr = d / mx; kr = i; }
      if (d * mk > dk * mx) { dk = d; mk = mx; ko = i; }
    }
    if (kr != SIZE_MAX && !(1.0 - qr < xl)) kr = SIZE_MAX, laminar++;
    if (ko != SIZE_MAX && !(1.0 - dk / mk < xl)) ko = SIZE_MAX;
    cases++;
    found += kr != SIZE_MAX;
    same += k == kr && (k == SIZE_MAX || memcmp(&q, &qr, sizeof q) == 0);
    same_old += k == ko;
    if (k != kr) printf("transient scan: window %d [%zu, %zu): %zu, the plain loop %zu\n", r, a, b, k, kr);
  }
  printf("transient scan: %d of %d windows as the plain loop (%d with a sample, %d laminar), %d as the "
         "product comparison\n", same, cases, found, laminar, same_old);
  CHECK(same == cases && same_old == cases && found > cases / 3 && laminar > cases / 20);
}

int main(void) {
  pf_error err;
  fixture F;
  memset(&F, 0, sizeof F);
  CHECK(pf_run_read(PF_SOURCE_DIR "/datasets/paper_free_motion.csv", &F.pfm, &err) == PF_OK);
  CHECK(pf_run_read(PF_SOURCE_DIR "/datasets/steps.csv", &F.stp, &err) == PF_OK);
  const size_t n = F.pfm.n > F.stp.n ? F.pfm.n : F.stp.n;
  F.s = pf_sim_create(n, &err), F.sr = pf_sim_create(n, &err), F.s2 = pf_sim_create(n, &err);
  F.F1 = malloc(n * sizeof *F.F1);
  CHECK(F.s && F.sr && F.s2 && F.F1);
  test_reference(&F);
  test_loops(&F);
  test_transients(&F);
  test_slack_middles(&F);
  test_budget(&F);
  test_memo(&F);
  test_transient_scan();
  free(F.F1);
  pf_sim_destroy(F.s);
  pf_sim_destroy(F.sr);
  pf_sim_destroy(F.s2);
  pf_run_free(&F.pfm);
  pf_run_free(&F.stp);
  PF_TEST_END();
}
