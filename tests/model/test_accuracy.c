/*
 * test_accuracy.c: the accuracy promise of the default solver settings. On a randomised
 * family of cases (fixed seed; P, PI and PID control with a filtered derivative, both
 * tendon modes, open-loop replay, several kinds of input at several sample rates, every
 * plant parameter varied within a physical range), F from the default settings must lie
 * within 1e-4 N of a tight-tolerance reference (Dormand-Prince 5(4) at
 * rtol = atol = 1e-10, closed-form kinematics) at every sample. The test prints the
 * worst case so that the margin is visible (PF_TEST_VERBOSE=1 prints every case). Inputs
 * last 2 s to keep the test fast. Groups beyond the 60 general cases: high pressure,
 * noisy recorded-like angles, coarsely sampled chirps (see their counts below).
 *
 * The valve range is the real one (V_min = 0 V): the PI and PID loops saturate and
 * their conditional integrator freezes; half of them have a strong integral gain
 * (Ki = 5-10 V/(N s)), whose command often slides along a valve limit (docs/model.md
 * section 5); the test counts the cases that slide and requires some. Not covered:
 * gains that make the loop a self-sustained oscillation (Ki of 20 V/(N s) and more on
 * some of these inputs), whose phase error at default settings grows with the number
 * of periods (docs/model.md section 9).
 */
#include "pf_model.h"
#include "model_internal.h" /* test hooks: pf_flow, pf_sim_set_exact_kinematics */
#include "pf_math.h"
#include "pf_random.h"
#include "../pf_test.h"
#include "plant_draw.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#define NCASE 60
/* and the high-pressure group: replayed sines of valve commands up to the valve's top, an
 * underdamped valve, the muscle's volume change half the time; pressures of several bar,
 * forces of 10-100 N, where a relative tolerance that grows with the pressures (uncapped)
 * missed the promise */
#define NHIGH 18
/* and the noisy group: a recorded-like angle (slow flexion, Gaussian noise, a 1024-count
 * encoder's quantisation) at 5 kHz with the muscle's volume change, where steps that
 * straddled the input's turns stepped over one-sample blips of the angle (up to 0.1 N) */
#define NNOISY 8
/* and the coarse group: a chirp in extension (15-30 deg, to 8-9 Hz) sampled at 100 Hz
 * (up to 0.07 rad per sample), bilateral tendon (the tendon pushes: F to -15 N), where
 * the kinematics' Hermite interpolant over segments up to 0.05 rad wide put 3e-4 N into F */
#define NCOARSE 6
#define NALL (NCASE + NHIGH + NNOISY + NCOARSE)
#define NMAX 10001
#define F_TOL 1e-4 /* N: the promise */

static pf_rng rng = {0x9E3779B97F4A7C15ULL}; /* the project's one generator, fixed state */
static double urand(double a, double b) { return a + (b - a) * pf_rng_uniform(&rng); }
static double lurand(double a, double b) { return exp(urand(log(a), log(b))); }

/* One of seven input families on [0, 2] s at fs Hz: slow flexion, steps with ramps,
 * a sum of sines, a chirp, a hold at the contact angle then a step, and (kind 5) slow
 * flexion as an encoder records it: Gaussian noise, quantised to 360/1024 deg, and (kind 6)
 * a chirp in extension, 15-30 deg. */
static size_t make_input(int kind, double fs, double *t, double *a) {
  const size_t n = (size_t)(2.0 * fs) + 1;
  const double c = urand(28, 36), A = urand(8, 17), P = urand(1.0, 4.0);
  double lv[6], ramp = urand(0.02, 0.15);
  for (int k = 0; k < 6; k++) lv[k] = urand(15, 50);
  double w[3], ph[3];
  for (int k = 0; k < 3; k++) { w[k] = urand(1, 15); ph[k] = urand(0, 2 * PF_PI); }
  for (size_t i = 0; i < n; i++) {
    const double ti = (double)i / fs;
    double d;
    switch (kind) {
    case 0: d = c - A * cos(2 * PF_PI * ti / P); break;
    case 1: {
      const double per = 2.0 / 6;
      int k = (int)(ti / per);
      if (k > 5) k = 5;
      const double tt = ti - k * per;
      d = (k >= 1 && tt < ramp) ? lv[k - 1] + (lv[k] - lv[k - 1]) * tt / ramp : lv[k];
      break;
    }
    case 2: d = c + A / 3 * (sin(w[0] * ti + ph[0]) + sin(w[1] * ti + ph[1]) + sin(w[2] * ti + ph[2])); break;
    case 3: d = c + A * sin(2 * PF_PI * (0.5 + 3.0 * ti) * ti); break;
    case 5: {
      const double q = 360.0 / 1024, noise = 0.1 * sqrt(-2 * log(urand(0, 1))) * cos(urand(0, 2 * PF_PI));
      d = q * floor((c - A * cos(2 * PF_PI * ti / P) + noise) / q + 0.5); /* deg */
      break;
    }
    case 6: d = 22.5 + 7.5 * sin(2 * PF_PI * (P / 4 + 2.0 * ti) * ti); break; /* to 8-9 Hz */
    default: d = ti < 0.7 ? 20.0 : (ti < 0.8 ? 20.0 + 25.0 * (ti - 0.7) / 0.1 : 45.0); break;
    }
    t[i] = ti;
    a[i] = PF_DEG2RAD(d);
  }
  return n;
}

/* The high-pressure group's changes to a draw of draw_params. */
static void draw_high(pf_params *p) {
  p->valve.zeta = lurand(0.3, 1.0);
  p->object.K_obj = lurand(8.0, 100.0);
  p->muscle.volume_change = urand(0, 1) < 0.5;
}

/* Every plant parameter within a physical range around Table 1; the controller by type. */
static void draw_params(pf_params *p, int ctl) {
  pf_default_params(p);
  p->object.alpha_contact = PF_DEG2RAD(20);
  pf_draw_plant(&rng, p, 1.0); /* the family shared with bench/sweep_accuracy */
  p->muscle.p_mu0 = urand(0, 1) < 0.3 ? urand(0, 3e4) : 0.0;
  p->controller.Kp = lurand(0.1, 0.5);
  if (ctl >= 1) /* ordinary and strong integral gains (the strong ones slide) */
    p->controller.Ki = urand(0, 1) < 0.5 ? lurand(0.3, 5.0) : lurand(5.0, 10.0);
  if (ctl >= 2) {
    p->controller.Kd = lurand(3e-4, 4e-3);
    p->controller.Tf = lurand(4e-3, 2e-2);
  }
  p->linkage.tendon = urand(0, 1) < 0.35 ? PF_TENDON_BILATERAL : PF_TENDON_UNILATERAL;
}

static double T[NMAX], A[NMAX], V[NMAX], F0[NMAX];

int main(void) {
  pf_error err;
  double worst = 0;
  int worst_case = -1, run = 0;
  pf_sim *s = pf_sim_create(NMAX, &err), *sr = pf_sim_create(NMAX, &err);
  long evals = 0;
  int slid = 0; /* cases whose command slides along a valve limit */
  for (int c = 0; c < NALL; c++) {
    const int high = c >= NCASE && c < NCASE + NHIGH, noisy = c >= NCASE + NHIGH && c < NALL - NCOARSE;
    const int coarse = c >= NALL - NCOARSE;
    const int ctl = c % 3, kind = noisy ? 5 : coarse ? 6 : (c / 3) % 5;
    const int replay = high || (!noisy && !coarse && c % 7 == 6);
    static const double rates[4] = {1000, 500, 2000, 250};
    const double fs = noisy ? 5000 : coarse ? 100 : rates[(c / 2) % 4];
    pf_params p;
    int st;
    size_t n;
    int tries = 0;
    do { /* redraw the rare parameter sets that leave the muscle's length range */
      draw_params(&p, ctl);
      if (high) draw_high(&p);
      if (noisy) p.muscle.volume_change = 1;
      if (coarse) p.linkage.tendon = PF_TENDON_BILATERAL;
      n = make_input(kind, fs, T, A);
      const double vtop = high ? urand(4.0, 10.0) : 0.0, fv = high ? lurand(0.5, 10.0) : 0.0; /* V, Hz */
      if (replay && high) /* a sine of valve commands between 0 and vtop */
        for (size_t i = 0; i < n; i++) V[i] = vtop * (0.5 + 0.5 * sin(2 * PF_PI * fv * T[i]));
      else if (replay) /* an open-loop staircase of valve commands, 0 to 8 V */
        for (size_t i = 0; i < n; i++) V[i] = floor(T[i] * 4) * 2.0 * urand(0.9, 1.0) * 0.5 + urand(0, 0.01);
      pf_model *m = pf_model_create(&p, &err);
      st = m ? pf_sim_set_input(s, n, T, A, replay ? V : NULL, &err) : err.status;
      if (st == PF_OK) st = pf_simulate(m, s, &err);
      pf_model_destroy(m);
    } while (st != PF_OK && ++tries < 20);
    CHECK(st == PF_OK);
    if (st != PF_OK) { fprintf(stderr, "case %d: %s\n", c, err.msg); continue; }
    memcpy(F0, pf_sim_trace(s)->F_N, n * sizeof(double));
    evals += pf_sim_get_stats(s)->rhs_evals;
    slid += pf_sim_get_stats(s)->slides > 0;
    pf_params q = p;
    q.solver.method = PF_METHOD_DP54;
    q.solver.rtol = q.solver.atol = 1e-10;
    pf_model *mq = pf_model_create(&q, &err);
    pf_sim_set_input(sr, n, T, A, replay ? V : NULL, &err);
    pf_sim_set_exact_kinematics(sr, 1);
    st = mq ? pf_simulate(mq, sr, &err) : err.status;
    if (st != PF_OK) fprintf(stderr, "case %d: reference: %s\n", c, err.msg);
    CHECK(st == PF_OK);
    pf_model_destroy(mq);
    double d = 0;
    size_t at = 0;
    for (size_t i = 0; i < n; i++)
      if (fabs(F0[i] - pf_sim_trace(sr)->F_N[i]) > d) { d = fabs(F0[i] - pf_sim_trace(sr)->F_N[i]); at = i; }
    if (d > worst) { worst = d; worst_case = c; }
    if (!(d <= F_TOL) || getenv("PF_TEST_VERBOSE"))
      fprintf(stderr, "case %d (%s%s, Ki = %.3g, %s tendon, input %d at %.0f Hz%s, %ld sliding): max |F - F_ref| = "
              "%.3g N at t = %.4f s\n",
              c, high ? "high pressure, " : noisy ? "noisy, " : coarse ? "coarse, " : "",
              ctl == 0 ? "P" : ctl == 1 ? "PI" : "PID", p.controller.Ki,
              p.linkage.tendon ? "bilateral" : "unilateral", kind, fs, replay ? ", replay" : "",
              pf_sim_get_stats(s)->slides, d, T[at]);
    CHECK(d <= F_TOL);
    run++;
  }
  printf("%d cases (%d sliding along a valve limit): worst max |F - F_ref| = %.3g N (case %d), promise %.0e N; "
         "%ld RHS evaluations in all\n",
         run, slid, worst, worst_case, F_TOL, evals);
  CHECK(run == NALL);
  CHECK(slid >= 4);
  pf_sim_destroy(s);
  pf_sim_destroy(sr);
  PF_TEST_END();
}
