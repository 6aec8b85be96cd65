/*
 * test_simulate.c: the dynamic model and its integrator. Checks: the a1 interpolant is
 * GSL's Steffen spline (slopes and end slopes included); the integrator converges
 * (F at rtol 1e-6 within 1e-4 N of F at rtol 1e-11 on both reference inputs); the cached
 * Hermite kinematics agree with the closed form; open-loop replay of the controller's own
 * V_ref reproduces the closed loop; the right-hand side's time cubics are used on smooth
 * segments and not where a1(t) bends sharply, and agree with the closed form; the trace's
 * outputs (computed after the run, two samples at a time) are bit for bit those of the
 * plant's outputs at each sample's state; two threads give bit-identical traces; failures name
 * the time and the quantity (unassemblable a1, muscle length, step budget).
 */
#include "pf_model.h"
#include "plant_rhs.h" /* test hooks: pf_sim_set_exact_kinematics, pf__sim_rhs, pf_sim.tseg_ok,
                         pf__plant_sample and the state the run stored at the samples */
#include "pf_math.h"
#include "../pf_test.h"

#include <gsl/gsl_errno.h>
#include <gsl/gsl_interp.h>
#include <math.h>
#include <pthread.h>
#include <stdlib.h>
#include <string.h>

#define RAD(d) ((d) * PF_PI / 180.0)
#define N 8001

static double T[N], A_FREE[N], A_STEPS[N];

/* The reference inputs of docs/model.md section 9 (same formulas as datasets/make_datasets.c). */
static void make_inputs(void) {
  pf_test_reference_inputs(N, T, A_FREE, A_STEPS);
}

static int run(const pf_params *p, const double *a1, const double *vref, double *F, pf_error *err) {
  pf_model *m = pf_model_create(p, err);
  if (!m) return err->status;
  pf_sim *s = pf_sim_create(N, err);
  int st = s ? pf_sim_set_input(s, N, T, a1, vref, err) : PF_ERR_NOMEM;
  if (st == PF_OK) st = pf_simulate(m, s, err);
  if (st == PF_OK && F) memcpy(F, pf_sim_trace(s)->F_N, sizeof(double) * N);
  pf_sim_destroy(s);
  pf_model_destroy(m);
  return st;
}

static double maxdiff(const double *a, const double *b) {
  double w = 0;
  for (int i = 0; i < N; i++) w = fmax(w, fabs(a[i] - b[i]));
  return w;
}

typedef struct job { const pf_model *m; const double *a1; double *F; int st; } job;
static void *thread_main(void *u) {
  job *j = u;
  pf_error err;
  pf_sim *s = pf_sim_create(N, &err);
  j->st = s ? pf_sim_set_input(s, N, T, j->a1, NULL, &err) : PF_ERR_NOMEM;
  for (int r = 0; r < 3 && j->st == PF_OK; r++) j->st = pf_simulate(j->m, s, &err);
  if (j->st == PF_OK) memcpy(j->F, pf_sim_trace(s)->F_N, sizeof(double) * N);
  pf_sim_destroy(s);
  return NULL;
}

/* Steffen: our interpolant equals GSL's on an irregular, non-monotone sample set */
static void test_steffen(void) {
  pf_error err;
  enum { M = 40 };
  double t[M], a[M];
  for (int i = 0; i < M; i++) {
    t[i] = 0.01 * i + 0.003 * sin(i);
    a[i] = 0.5 + 0.3 * sin(0.7 * i) + (i % 7 == 0 ? 0.2 : 0.0);
  }
  gsl_interp *gi = gsl_interp_alloc(gsl_interp_steffen, M);
  gsl_interp_init(gi, t, a, M);
  pf_sim *s = pf_sim_create(M, &err);
  CHECK(pf_sim_set_input(s, M, t, a, NULL, &err) == PF_OK);
  double w = 0;
  for (int i = 0; i <= 2000; i++) {
    const double x = t[0] + (t[M - 1] - t[0]) * i / 2000.0;
    double mine;
    CHECK(pf_sim_input_at(s, PF_INTERP_STEFFEN, x, &mine, NULL) == PF_OK);
    w = fmax(w, fabs(mine - gsl_interp_eval(gi, t, a, x, NULL)));
  }
  printf("Steffen vs GSL: max |diff| = %.3g rad\n", w);
  CHECK(w < 1e-14);
  double lin;
  pf_sim_input_at(s, PF_INTERP_LINEAR, 0.5 * (t[3] + t[4]), &lin, NULL);
  CHECK_NEAR(lin, 0.5 * (a[3] + a[4]), 1e-15);
  /* never extrapolate */
  double before;
  pf_sim_input_at(s, PF_INTERP_STEFFEN, t[0] - 1.0, &before, NULL);
  CHECK(before == a[0]);
  gsl_interp_free(gi);
  pf_sim_destroy(s);
}

/* convergence on both reference inputs */
static void test_convergence(const pf_params *base) {
  const pf_params p = *base;
  pf_error err;
  static double F6[N], F11[N], Fx[N];
  const double *inputs[2] = {A_FREE, A_STEPS};
  const char *names[2] = {"paper_free_motion", "steps"};
  for (int k = 0; k < 2; k++) {
    pf_params q = p;
    CHECK(run(&q, inputs[k], NULL, F6, &err) == PF_OK);
    q.solver.rtol = 1e-11;
    q.solver.atol = 1e-11;
    CHECK(run(&q, inputs[k], NULL, F11, &err) == PF_OK);
    const double d = maxdiff(F6, F11);
    printf("%s: max |F(rtol 1e-6) - F(rtol 1e-11)| = %.3g N\n", names[k], d);
    CHECK(d < 1e-4);
    /* DP54 at tight tolerance agrees with BS32 at tight tolerance */
    q.solver.method = PF_METHOD_DP54;
    CHECK(run(&q, inputs[k], NULL, Fx, &err) == PF_OK);
    CHECK(maxdiff(Fx, F11) < 1e-6);
    /* the force follows the reference with the P-control lag (docs/model.md section 11) */
    double fmax_ = -1e9;
    for (int i = 0; i < N; i++) fmax_ = fmax(fmax_, F11[i]);
    CHECK(fmax_ > 2.0 && fmax_ < 5.0);
  }
}

/* cached Hermite kinematics vs the closed form in every RHS call */
static void test_hermite_and_replay(const pf_params *base) {
  const pf_params p = *base;
  pf_error err;
  static double Fx[N], Fr[N];
  pf_params q = p;
  q.solver.rtol = q.solver.atol = 1e-10;
  pf_model *m = pf_model_create(&q, &err);
  pf_sim *s = pf_sim_create(N, &err);
  pf_sim_set_input(s, N, T, A_STEPS, NULL, &err);
  CHECK(pf_simulate(m, s, &err) == PF_OK);
  memcpy(Fx, pf_sim_trace(s)->F_N, sizeof Fx);
  pf_sim_set_exact_kinematics(s, 1);
  CHECK(pf_simulate(m, s, &err) == PF_OK);
  const double d = maxdiff(Fx, pf_sim_trace(s)->F_N);
  printf("Hermite vs closed-form kinematics: max |dF| = %.3g N\n", d);
  CHECK(d < 1e-7);

  /* replay of the controller's own V_ref reproduces the closed loop (linear
   * interpolation of V_ref between 1 kHz samples is the only difference) */
  static double vref[N];
  pf_sim_set_exact_kinematics(s, 0);
  CHECK(pf_simulate(m, s, &err) == PF_OK);
  memcpy(vref, pf_sim_trace(s)->vref_V, sizeof vref);
  memcpy(Fx, pf_sim_trace(s)->F_N, sizeof Fx);
  CHECK(run(&q, A_STEPS, vref, Fr, &err) == PF_OK);
  const double dr = maxdiff(Fx, Fr);
  printf("open-loop replay vs closed loop: max |dF| = %.3g N\n", dr);
  CHECK(dr < 0.05);
  pf_sim_destroy(s);
  pf_model_destroy(m);
}

/* The time cubics of the right-hand side (pf_tseg): a rest, a 0.02 rad step over one
 * 10 ms segment (Steffen's slopes are 0 at both of its ends, so a1(t) bends sharply:
 * a cubic in t of kF(a1(t)) through the end values and slopes is off by about
 * kF'' da^2 / 8 there), a rest, then a slow ramp. The bent segment must take the
 * a1-Hermite (its right-hand side then agrees with the closed form to the Hermite's
 * da^4 error, 1e-8 relative here), the ramp the cubic (1e-12); a rest is a constant. */
static void test_time_cubic(const pf_params *base) {
  enum { NS = 9 };
  double t[NS], a[NS];
  for (int i = 0; i < NS; i++) {
    t[i] = 0.01 * i;
    a[i] = i < 3 ? 0.5 : (i < 5 ? 0.519 : 0.519 + 0.002 * (i - 4));
  }
  pf_error err;
  pf_model *m = pf_model_create(base, &err);
  pf_sim *s = pf_sim_create(NS, &err);
  CHECK(m && s && pf_sim_set_input(s, NS, t, a, NULL, &err) == PF_OK);
  const double y[5] = {2e4, 1e5, base->environment.p_atm + 3e4, 0.0, 0.1};
  const double tm[3] = {0.025, 0.065, 0.015}; /* bent, ramp, rest */
  for (int k = 0; k < 3; k++) {
    double f[5], fx[5];
    pf_sim_set_exact_kinematics(s, 0);
    CHECK(pf__sim_rhs(m, s, tm[k], y, f, NULL, NULL, &err) == PF_OK);
    const size_t seg = (size_t)(tm[k] / 0.01);
    CHECK(s->tseg_use && s->tseg_ok[seg] == (k != 0));
    pf_sim_set_exact_kinematics(s, 1);
    CHECK(pf__sim_rhs(m, s, tm[k], y, fx, NULL, NULL, &err) == PF_OK);
    double d = 0.0;
    for (int i = 0; i < 5; i++) d = fmax(d, fabs(f[i] - fx[i]) / fmax(1.0, fabs(fx[i])));
    printf("time cubic, %s segment: used %d, rhs vs closed form %.3g (relative)\n",
           k == 0 ? "bent" : (k == 1 ? "ramp" : "rest"), s->tseg_ok[seg], d);
    CHECK(d < (k == 0 ? 1e-6 : 1e-10)); /* the bent segment's a1-Hermite: 1e-8; its cubic in t: 6e-5 */
  }
  pf_sim_destroy(s);
  pf_model_destroy(m);
}

/* muscle.volume_change = on: the -P dV/dt / V term changes F a little, not wildly */
static void test_volume_change_and_tendon(const pf_params *base) {
  const pf_params p = *base;
  pf_error err;
  static double F6[N], Fx[N];
  pf_params q = p;
  CHECK(run(&q, A_FREE, NULL, F6, &err) == PF_OK);
  q.muscle.volume_change = 1;
  CHECK(run(&q, A_FREE, NULL, Fx, &err) == PF_OK);
  const double d = maxdiff(F6, Fx);
  printf("volume_change on vs off: max |dF| = %.3g N\n", d);
  CHECK(d > 1e-3 && d < 1.0);
  { /* the interpolated dl/da1 agrees with the closed form's central difference */
    pf_model *mv = pf_model_create(&q, &err);
    pf_sim *sv = pf_sim_create(N, &err);
    pf_sim_set_input(sv, N, T, A_FREE, NULL, &err);
    pf_sim_set_exact_kinematics(sv, 1);
    CHECK(pf_simulate(mv, sv, &err) == PF_OK);
    CHECK(maxdiff(Fx, pf_sim_trace(sv)->F_N) < 1e-4);
    pf_sim_destroy(sv);
    pf_model_destroy(mv);
  }
  /* bilateral tendon: F goes below the slack-tendon weight force at low pressure */
  q = p;
  q.linkage.tendon = PF_TENDON_BILATERAL;
  CHECK(run(&q, A_FREE, NULL, Fx, &err) == PF_OK);
  double fmin_ = 1e9, fmin_u = 1e9;
  for (int i = 0; i < N; i++) { fmin_ = fmin(fmin_, Fx[i]); fmin_u = fmin(fmin_u, F6[i]); }
  CHECK(fmin_u > -0.45);
  CHECK(fmin_ < fmin_u - 1.0);
}

/* Every output of the trace is bit for bit pf__plant_sample's at the state the run stored
 * at that sample (outputs() takes two samples at a time, in vector lanes, and the last
 * one of an odd count alone); while sliding, V_ref is the valve limit. The cases take
 * every branch of the outputs: slack and taut tendon, contact and none, both valve
 * limits, replay, sliding, a bilateral tendon, PID, an odd and an even number of samples.
 * Adds the branch counts (slack, contact, below V_min, above V_max, held) into cnt and
 * returns the number of samples with an output that differs. The cases cover each
 * specialisation of the outputs (rhs_flags: P, PI(D), replay). */
static long isa_bad; /* outputs_match's runs: differences between the instruction sets */
static long isa_match(const pf_model *m, const pf_sim *s, size_t n, const double *a1, const double *vref,
                      int np, const int *idx);

static long outputs_match(const pf_params *p, size_t n, const double *a1, const double *vref, long cnt[5]) {
  pf_error err;
  pf_model *m = pf_model_create(p, &err);
  pf_sim *s = pf_sim_create(n, &err);
  CHECK(m && s && pf_sim_set_input(s, n, T, a1, vref, &err) == PF_OK);
  /* one run, without the accuracy guard: a check run of the guard (docs/model.md section
   * 9) leaves its own state at the samples, the first run's trace */
  CHECK(pf__sim_run(m, s, &err) == PF_OK);
  isa_bad += isa_match(m, s, n, a1, vref, 0, NULL);
  const pf_trace *tr = pf_sim_trace(s);
  ctx c = {m, s, isnan(p->object.alpha_contact) ? a1[0] : p->object.alpha_contact, 0, 0, 0, 0, 0, 0};
  long bad = 0;
  for (size_t k = 0; k < n; k++) {
    const double y[NY] = {tr->p1_Pa[k], 0.0, s->ys.Pmu[k], s->ys.zI[k], s->ys.zD[k]};
    lin L;
    if (pf__plant_sample(&c, k, y, &L) != PF_OK) {
      bad++;
      continue;
    }
    const double v = s->held[k] ? (s->held[k] < 0 ? p->valve.V_min : p->valve.V_max) : L.vref;
    const double want[7] = {L.F, L.Fref, L.e, v, L.pg, L.Fmu, L.Fx};
    const double got[7] = {tr->F_N[k], tr->Fref_N[k], tr->e_N[k], tr->vref_V[k], tr->pmu_Pa[k], tr->Fmu_N[k], tr->Fx_N[k]};
    bad += memcmp(want, got, sizeof want) != 0;
    cnt[0] += !L.taut;
    cnt[1] += L.contact;
    cnt[2] += L.usat < 0;
    cnt[3] += L.usat > 0;
    cnt[4] += s->held[k] != 0 && p->controller.Ki > 0.0;
  }
  pf_sim_destroy(s);
  pf_model_destroy(m);
  return bad;
}

/* The baseline (SSE2) and the AVX instance of pf__sim_run's hot path (simulate.c,
 * PF_SIM_AVX) on the run in s: every trace column, the stored state and the counts bit
 * for bit. Returns the number of differences (0 also where the CPU has no AVX: then both
 * runs take the baseline). */
static long isa_match(const pf_model *m, const pf_sim *s, size_t n, const double *a1, const double *vref,
                      int np, const int *idx) {
  pf_error err;
  pf_sim *b = pf_sim_create(n, &err);
  CHECK(b && pf_sim_set_input(b, n, T, a1, vref, &err) == PF_OK);
  if (np) CHECK(pf_sim_set_sensitivities(b, np, idx, &err) == PF_OK);
  pf__sim_set_baseline_isa(1);
  CHECK(pf__sim_run(m, b, &err) == PF_OK);
  pf__sim_set_baseline_isa(0);
  const pf_trace *ta = pf_sim_trace(s), *tb = pf_sim_trace(b);
  long bad = 0;
  for (int c = 0; c < pf_trace_ncols(); c++)
    bad += memcmp(pf_trace_col(ta, c), pf_trace_col(tb, c), n * sizeof(double)) != 0;
  bad += memcmp(s->ys.Pmu, b->ys.Pmu, n * sizeof(double)) != 0;
  bad += memcmp(s->ys.zI, b->ys.zI, n * sizeof(double)) != 0;
  bad += memcmp(s->ys.zD, b->ys.zD, n * sizeof(double)) != 0;
  for (int o = 0; o < 3; o++)
    for (int j = 0; j < np; j++) {
      const double *x = pf_sim_sensitivity(s, o, j), *y = pf_sim_sensitivity(b, o, j);
      bad += !x || !y || memcmp(x, y, n * sizeof(double)) != 0;
    }
  const pf_sim_stats *sa = pf_sim_get_stats(s), *sb = pf_sim_get_stats(b);
  bad += sa->rhs_evals != sb->rhs_evals || sa->steps != sb->steps || sa->rejected != sb->rejected ||
         sa->kinks != sb->kinks || sa->slides != sb->slides;
  pf_sim_destroy(b);
  return bad;
}

static void test_outputs(const pf_params *base) {
  long cnt[5] = {0}, bad = 0;
  pf_params q = *base;
  bad += outputs_match(&q, N, A_FREE, NULL, cnt);     /* slack tendon, contact */
  bad += outputs_match(&q, N - 1, A_STEPS, NULL, cnt); /* even count */
  q.controller.Kp = 4.0;                               /* both valve limits */
  bad += outputs_match(&q, N, A_STEPS, NULL, cnt);
  static double v[N];
  for (int i = 0; i < N; i++) v[i] = 12.0 * sin(0.01 * i) - 1.0; /* replay beyond both limits */
  q = *base;
  bad += outputs_match(&q, N, A_STEPS, v, cnt);
  q.controller.Ki = 20.0; /* slides along V_min (test_slide) */
  bad += outputs_match(&q, N, A_STEPS, NULL, cnt);
  q = *base;
  q.linkage.tendon = PF_TENDON_BILATERAL; /* pushes: F_x < 0 is not clipped */
  bad += outputs_match(&q, N, A_FREE, NULL, cnt);
  q = *base; /* PID with a filtered derivative: u = Kp e + (Ki z_I + Kd de), alg_at's order */
  q.controller.Ki = 2.0;
  q.controller.Kd = 0.004;
  q.controller.Tf = 0.01;
  bad += outputs_match(&q, N, A_STEPS, NULL, cnt);
  printf("outputs vs pf__plant_sample: %ld samples differ; %ld slack, %ld in contact, %ld below "
         "V_min, %ld above V_max, %ld held while sliding\n", bad, cnt[0], cnt[1], cnt[2], cnt[3], cnt[4]);
  CHECK(bad == 0);
  for (int i = 0; i < 5; i++) CHECK(cnt[i] > 0);
  /* the paths off the hot one, in the same functions: Dormand-Prince, sensitivities (with
   * the accuracy guard's reruns through pf_simulate), the a1 path with the volume change,
   * a linear interpolant */
  pf_error err;
  const int idx[2] = {pf_param_index("controller.Kp"), pf_param_index("muscle.E")};
  for (int k = 0; k < 4; k++) {
    q = *base;
    if (k == 0) q.solver.method = PF_METHOD_DP54;
    if (k == 2) q.muscle.volume_change = 1;
    if (k == 3) q.input.interp = PF_INTERP_LINEAR;
    pf_model *m = pf_model_create(&q, &err);
    pf_sim *s = pf_sim_create(N, &err);
    CHECK(m && s && pf_sim_set_input(s, N, T, k % 2 ? A_FREE : A_STEPS, NULL, &err) == PF_OK);
    if (k == 1) CHECK(pf_sim_set_sensitivities(s, 2, idx, &err) == PF_OK);
    CHECK(pf__sim_run(m, s, &err) == PF_OK);
    isa_bad += isa_match(m, s, N, k % 2 ? A_FREE : A_STEPS, NULL, k == 1 ? 2 : 0, idx);
    pf_sim_destroy(s);
    pf_model_destroy(m);
  }
  const int avx = pf__sim_set_baseline_isa(0);
  printf("those runs and four more (Dormand-Prince, sensitivities, volume change, linear input) on "
         "the baseline (SSE2) instruction set against %s: %ld differences\n",
         avx ? "AVX" : "the baseline again (this CPU has no AVX)", isa_bad);
  CHECK(isa_bad == 0);
}

/* thread safety: two threads on one model give bit-identical traces */
static void test_threads(const pf_params *base) {
  const pf_params p = *base;
  pf_error err;
  pf_model *m = pf_model_create(&p, &err);
  static double F1[N], F2[N], F0[N];
  job j1 = {m, A_STEPS, F1, -1}, j2 = {m, A_STEPS, F2, -1}, j0 = {m, A_STEPS, F0, -1};
  thread_main(&j0);
  pthread_t t1, t2;
  pthread_create(&t1, NULL, thread_main, &j1);
  pthread_create(&t2, NULL, thread_main, &j2);
  pthread_join(t1, NULL);
  pthread_join(t2, NULL);
  CHECK(j0.st == PF_OK && j1.st == PF_OK && j2.st == PF_OK);
  CHECK(memcmp(F0, F1, sizeof F0) == 0);
  CHECK(memcmp(F0, F2, sizeof F0) == 0);
  pf_model_destroy(m);
}

/* failures name the time and the quantity */
static void test_failures(const pf_params *base) {
  const pf_params p = *base;
  pf_error err;
  static double bad[N];
  memcpy(bad, A_FREE, sizeof bad);
  for (int i = 3000; i < N; i++) bad[i] = RAD(200); /* beyond the assemblable range */
  CHECK(run(&p, bad, NULL, NULL, &err) == PF_ERR_ASSEMBLY);
  CHECK_STR_CONTAINS(err.msg, "t = 3 s");
  CHECK_STR_CONTAINS(err.msg, "alpha1 = 200 deg");
  pf_params q = p;
  q.muscle.l0 = 0.030; /* l = l0 - C_att < 0 at low angles */
  CHECK(run(&q, A_FREE, NULL, NULL, &err) == PF_ERR_DOMAIN);
  CHECK_STR_CONTAINS(err.msg, "muscle length");
  CHECK_STR_CONTAINS(err.msg, "t = 0 s");
  q = p;
  q.solver.max_steps = 50;
  CHECK(run(&q, A_STEPS, NULL, NULL, &err) == PF_ERR_INTEGRATOR);
  CHECK_STR_CONTAINS(err.msg, "solver.max_steps");
  double t2[2] = {0.0, 0.0}, a2[2] = {0.3, 0.3};
  pf_sim *s = pf_sim_create(2, &err);
  CHECK(pf_sim_set_input(s, 2, t2, a2, NULL, &err) == PF_ERR_INVALID);
  CHECK_STR_CONTAINS(err.msg, "increase strictly");
  pf_sim_destroy(s);
}

/* leaving [alpha_min, alpha_max] while assemblable: reported, not an error */
static void test_outside_range(const pf_params *base) {
  const pf_params p = *base;
  pf_error err;
  static double wide[N];
  for (int i = 0; i < N; i++) wide[i] = A_FREE[i] + RAD(6.0 * i / (N - 1));
  pf_model *m = pf_model_create(&p, &err);
  pf_sim *s = pf_sim_create(N, &err);
  pf_sim_set_input(s, N, T, wide, NULL, &err);
  CHECK(pf_simulate(m, s, &err) == PF_OK);
  CHECK(isfinite(pf_sim_get_stats(s)->first_outside_t));
  pf_sim_destroy(s);
  pf_model_destroy(m);
}
int main(void) {
  gsl_set_error_handler_off();
  make_inputs();
  pf_params p;
  pf_default_params(&p);
  p.object.alpha_contact = RAD(20);
  test_steffen();
  test_convergence(&p);
  test_hermite_and_replay(&p);
  test_time_cubic(&p);
  test_volume_change_and_tendon(&p);
  test_outputs(&p);
  test_threads(&p);
  test_failures(&p);
  test_outside_range(&p);
  PF_TEST_END();
}
