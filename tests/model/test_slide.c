/*
 * test_slide.c: the sliding mode of the PI anti-windup switch (docs/model.md section 5).
 *
 * 1. Runs whose command slides along V_min or V_max (strong integral gain, P-I and
 *    P-I-D) succeed; at every accepted sliding step (test hook) the command recomputed
 *    from the projected state is V_lim, the equivalent control lambda is in [0, 1] and
 *    the trace shows V_ref == V_lim exactly; independently of lambda, z_I moves by a
 *    fraction in [0, 1] of the integral of e over each step (the Filippov convex
 *    combination of "frozen" and "integrating").
 * 2. Accuracy: default settings against a tight reference (Dormand-Prince 5(4) at
 *    rtol = atol = 1e-10, closed-form kinematics) within 1e-4 N on the sliding cases
 *    that are not self-sustained oscillations; on the limit cycle of Ki = 100 V/(N s)
 *    on paper_free_motion the tight solutions converge (1e-9 against 1e-10).
 * 3. Replay: the closed loop's V_ref trace replayed open loop (no controller: a
 *    different code path) gives the same F, within 1e-4 N on a 10 kHz input. Both runs
 *    at tight tolerances, so that what remains is the linear interpolation of the
 *    replayed V_ref between samples, second order in the sample interval: the
 *    difference at 5 kHz is about 4 times that at 10 kHz (a model difference, e.g. a
 *    sliding right-hand side that does not hold the V_ref it reports, would not shrink).
 * 4. Forward sensitivities through sliding intervals, and through the freezing and
 *    resuming of the integrator of a PI loop that saturates without sliding, against
 *    central differences of whole simulations.
 */
#include "sim_internal.h"
#include "pf_math.h"
#include "../pf_test.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#define NREF 8001
#define F_TOL 1e-4 /* N: the accuracy promise */
static double T[NREF], A_FREE[NREF], A_STEPS[NREF];

/* What the hook saw over one run. */
typedef struct seen {
  long steps, entries, bad_u, bad_lambda, bad_dz, sides[2];
  double worst_u, lam_lo, lam_hi, dz_lo, dz_hi;
  int open;          /* inside a sliding interval */
  pf__slide_obs prev; /* the previous sliding step of the interval */
  double t_on[64], t_off[64]; /* the intervals' (first, last) step ends */
  int nint;
} seen;

static void on_slide(const pf__slide_obs *o, void *user) {
  seen *w = user;
  w->steps++;
  w->sides[o->side > 0]++;
  const double du = fabs(o->u - o->vlim);
  w->worst_u = fmax(w->worst_u, du);
  if (!(du <= 1e-12 * (1.0 + fabs(o->vlim)))) w->bad_u++;
  if (!o->last) {
    w->lam_lo = fmin(w->lam_lo, o->lambda);
    w->lam_hi = fmax(w->lam_hi, o->lambda);
    if (!(o->lambda >= 0.0 && o->lambda <= 1.0)) w->bad_lambda++;
  } else if (!(o->lambda > -1e-2 && o->lambda < 1.01)) /* just past 0 or 1 */
    w->bad_lambda++;
  if (w->open) {
    /* dz_I / int e dt over the step (trapezoid): in [0, 1] up to the quadrature error */
    const double ie = 0.5 * (o->e + w->prev.e) * (o->t - w->prev.t);
    const double r = (o->zI - w->prev.zI) / ie;
    w->dz_lo = fmin(w->dz_lo, r);
    w->dz_hi = fmax(w->dz_hi, r);
    if (!(r >= -1e-3 && r <= 1.0 + 1e-3)) w->bad_dz++;
  } else {
    w->entries++;
    if (w->nint < 64) w->t_on[w->nint] = o->t;
  }
  if (w->nint < 64) w->t_off[w->nint] = o->t;
  w->prev = *o;
  w->open = !o->last;
  if (o->last) w->nint++;
}

static void seen_init(seen *w) {
  memset(w, 0, sizeof *w);
  w->lam_lo = w->dz_lo = INFINITY;
  w->lam_hi = w->dz_hi = -INFINITY;
}

/* Runs p on (n, a1, vref) in s; NULL model on failure (message printed). */
static int run(const pf_params *p, pf_sim *s, size_t n, const double *t, const double *a1, const double *vref,
               int exact, seen *w) {
  pf_error err;
  pf_model *m = pf_model_create(p, &err);
  int st = m ? pf_sim_set_input(s, n, t, a1, vref, &err) : err.status;
  pf_sim_set_exact_kinematics(s, exact);
  pf__sim_set_slide_hook(s, w ? on_slide : NULL, w);
  pf__sim_set_guard(s, w == NULL); /* the hook watches one run: no refinement runs (guard.c) */
  if (st == PF_OK) st = pf_simulate(m, s, &err);
  if (st != PF_OK) fprintf(stderr, "simulation failed: %s\n", err.msg);
  pf_model_destroy(m);
  return st;
}

static double max_diff(const double *a, const double *b, size_t n, size_t *at) {
  double d = 0;
  for (size_t i = 0; i < n; i++)
    if (fabs(a[i] - b[i]) > d) { d = fabs(a[i] - b[i]); if (at) *at = i; }
  return d;
}

/* Part 1 and 2 for one case. contract: assert the 1e-4 N promise (else convergence of the
 * tight solutions). Returns the number of sliding steps. */
static long slide_case(const char *what, const pf_params *p, size_t n, const double *a1, int contract) {
  pf_sim *s = pf_sim_create(n, NULL), *r = pf_sim_create(n, NULL);
  seen w;
  seen_init(&w);
  CHECK(run(p, s, n, T, a1, NULL, 0, &w) == PF_OK);
  const pf_sim_stats *st = pf_sim_get_stats(s);
  const pf_trace *tr = pf_sim_trace(s);
  printf("%s: %ld sliding intervals, %.4g s (%ld sliding steps on V_min, %ld on V_max), %ld steps in all\n", what,
         st->slides, st->slide_s, w.sides[0], w.sides[1], st->steps);
  printf("  |u - V_lim| <= %.2g V, lambda in [%.4f, %.4f], dz_I / int e dt in [%.5f, %.5f]\n", w.worst_u, w.lam_lo,
         w.lam_hi, w.dz_lo, w.dz_hi);
  CHECK(st->slides > 0 && st->slides == w.entries);
  CHECK(w.bad_u == 0);
  CHECK(w.bad_lambda == 0);
  CHECK(w.bad_dz == 0);
  /* the trace holds V_ref at the limit at every sample inside a sliding interval */
  long held = 0, off = 0;
  for (int k = 0; k < w.nint && k < 64; k++)
    for (size_t i = 0; i < n; i++)
      if (T[i] > w.t_on[k] && T[i] < w.t_off[k]) {
        const double vl = w.sides[1] && fabs(tr->vref_V[i] - p->valve.V_max) < fabs(tr->vref_V[i] - p->valve.V_min)
                              ? p->valve.V_max
                              : p->valve.V_min;
        held++;
        off += tr->vref_V[i] != vl;
      }
  printf("  %ld samples inside sliding intervals, %ld with V_ref != V_lim\n", held, off);
  CHECK(held > 0 && off == 0);
  /* accuracy */
  double *F0 = malloc(n * sizeof(double)), *F1 = malloc(n * sizeof(double));
  memcpy(F0, tr->F_N, n * sizeof(double));
  pf_params q = *p;
  q.solver.method = PF_METHOD_DP54;
  q.solver.rtol = q.solver.atol = 1e-10;
  CHECK(run(&q, r, n, T, a1, NULL, 1, NULL) == PF_OK);
  memcpy(F1, pf_sim_trace(r)->F_N, n * sizeof(double));
  size_t at = 0;
  const double d = max_diff(F0, F1, n, &at);
  printf("  default vs tight: max |dF| = %.3g N at t = %.4f s (promise %.0e N)\n", d, T[at], F_TOL);
  if (contract) {
    CHECK(d <= F_TOL);
  } else {
    q.solver.rtol = q.solver.atol = 1e-9;
    CHECK(run(&q, r, n, T, a1, NULL, 1, NULL) == PF_OK);
    const double d8 = max_diff(pf_sim_trace(r)->F_N, F1, n, &at);
    printf("  tight 1e-9 vs 1e-10: max |dF| = %.3g N at t = %.4f s\n", d8, T[at]);
    CHECK(d8 <= F_TOL);
  }
  free(F0);
  free(F1);
  pf_sim_destroy(s);
  pf_sim_destroy(r);
  return w.steps;
}

/* Part 3: the closed loop's V_ref replayed open loop at fs Hz over 2.5 s; returns the
 * largest difference of F. */
static double replay_diff(const pf_params *p0, int fs) {
  const size_t n = (size_t)(2.5 * fs) + 1;
  double *t = malloc(n * sizeof(double)), *a = malloc(n * sizeof(double)), *v = malloc(n * sizeof(double)),
         *F = malloc(n * sizeof(double));
  static const double lv[3] = {15, 45, 25};
  for (size_t i = 0; i < n; i++) { /* the steps input of pf_test_reference_inputs, sampled finer */
    const double ti = (double)i / fs;
    int k = (int)ti;
    if (k > 2) k = 2;
    const double tt = ti - k;
    t[i] = ti;
    a[i] = PF_DEG2RAD(k >= 1 && tt < 0.08 ? lv[k - 1] + (lv[k] - lv[k - 1]) * tt / 0.08 : lv[k]);
  }
  pf_params p = *p0;
  p.solver.method = PF_METHOD_DP54;
  p.solver.rtol = p.solver.atol = 1e-10;
  pf_sim *s = pf_sim_create(n, NULL);
  CHECK(run(&p, s, n, t, a, NULL, 1, NULL) == PF_OK);
  CHECK(pf_sim_get_stats(s)->slides > 0);
  memcpy(v, pf_sim_trace(s)->vref_V, n * sizeof(double));
  memcpy(F, pf_sim_trace(s)->F_N, n * sizeof(double));
  CHECK(run(&p, s, n, t, a, v, 1, NULL) == PF_OK);
  size_t at = 0;
  const double d = max_diff(F, pf_sim_trace(s)->F_N, n, &at);
  printf("replay of the closed loop's V_ref (%d Hz, tight): max |dF| = %.3g N at t = %.4f s\n", fs, d, t[at]);
  pf_sim_destroy(s);
  free(t); free(a); free(v); free(F);
  return d;
}

/* Part 4: sensitivities of F against central differences of whole simulations. */
static void sens_check(const pf_params *p0, size_t n, const double *a1, int slides) {
  static const char *names[] = {"controller.Kp", "controller.Ki", "valve.V_min", "muscle.E", "valve.zeta",
                                "valve.omega_n", "flow.C", "linkage.l1", "object.K_obj"};
  enum { NP = sizeof names / sizeof names[0] };
  int idx[NP];
  for (int j = 0; j < NP; j++) idx[j] = pf_param_index(names[j]);
  pf_params p = *p0;
  p.solver.rtol = p.solver.atol = 1e-11;
  pf_error err;
  pf_sim *s = pf_sim_create(n, NULL), *s2 = pf_sim_create(n, NULL);
  CHECK(pf_sim_set_sensitivities(s, NP, idx, &err) == PF_OK);
  CHECK(run(&p, s, n, T, a1, NULL, 0, NULL) == PF_OK);
  CHECK((pf_sim_get_stats(s)->slides > 0) == slides);
  double *Fp = malloc(n * sizeof(double));
  for (int j = 0; j < NP; j++) {
    const double *S = pf_sim_sensitivity(s, PF_OUT_F, j);
    CHECK(S != NULL);
    if (!S) continue;
    const double v = pf_param_get(&p, idx[j]);
    const double h = (strncmp(names[j], "linkage.", 8) == 0 ? 1e-6 : 1e-4) * (v != 0 ? fabs(v) : 1.0);
    pf_params q = p;
    CHECK(pf_param_set(&q, idx[j], v + h, NULL) == PF_OK);
    CHECK(run(&q, s2, n, T, a1, NULL, 0, NULL) == PF_OK);
    memcpy(Fp, pf_sim_trace(s2)->F_N, n * sizeof(double));
    q = p;
    CHECK(pf_param_set(&q, idx[j], v - h, NULL) == PF_OK);
    CHECK(run(&q, s2, n, T, a1, NULL, 0, NULL) == PF_OK);
    double dmax = 0, fmax_ = 0;
    size_t at = 0;
    for (size_t i = 0; i < n; i++) {
      const double fd = (Fp[i] - pf_sim_trace(s2)->F_N[i]) / (2 * h);
      if (fabs(S[i] - fd) > dmax) { dmax = fabs(S[i] - fd); at = i; }
      fmax_ = fmax(fmax_, fabs(fd));
    }
    const double rel = dmax / fmax(fmax_, 1e-4 / (v != 0 ? fabs(v) : 1.0));
    printf("  dF/d%s: max |S - FD| = %.3g of max |FD| = %.3g (rel %.3g at t = %.4f s)\n", names[j], dmax, fmax_,
           rel, T[at]);
    CHECK(rel <= 1e-3);
  }
  free(Fp);
  pf_sim_destroy(s);
  pf_sim_destroy(s2);
}

int main(void) {
  pf_test_reference_inputs(NREF, T, A_FREE, A_STEPS);
  pf_params p;
  pf_default_params(&p);
  p.object.alpha_contact = PF_DEG2RAD(20);

  pf_params q = p; /* PI on steps: slides along V_min = 0 V */
  q.controller.Ki = 20.0;
  slide_case("steps, Ki = 20", &q, NREF, A_STEPS, 1);
  pf_params d = q; /* PID */
  d.controller.Kd = 0.002;
  d.controller.Tf = 0.01;
  slide_case("steps, Ki = 20, Kd = 0.002", &d, NREF, A_STEPS, 1);
  pf_params x = q; /* along V_max */
  x.valve.V_max = 0.8;
  slide_case("steps, Ki = 20, V_max = 0.8 V", &x, NREF, A_STEPS, 1);
  pf_params lc = p; /* a limit cycle that slides along V_min = -2 V at every period */
  lc.controller.Ki = 100.0;
  lc.valve.V_min = -2.0;
  slide_case("paper_free_motion, Ki = 100, V_min = -2 V", &lc, NREF, A_FREE, 0);

  /* the replay differs by the linear interpolation of V_ref between samples: second
   * order in the sample interval (a model difference would not shrink with it) */
  const double d5 = replay_diff(&q, 5000), d10 = replay_diff(&q, 10000);
  CHECK(d10 <= F_TOL);
  CHECK(d5 >= 3.0 * d10);
  printf("sensitivities through sliding (steps, Ki = 20, first 2.5 s):\n");
  sens_check(&q, 2501, A_STEPS, 1);
  /* a PI loop that saturates without sliding: z_I's sensitivities jump where the
   * integrator freezes and resumes (pf__freeze_jump; without the jump 0.2-1.3 off) */
  pf_params k2 = p;
  k2.controller.Ki = 2.0;
  printf("sensitivities through the freeze of the integrator (steps, Ki = 2, first 2.5 s):\n");
  sens_check(&k2, 2501, A_STEPS, 0);
  PF_TEST_END();
}
