/*
 * test_accuracy_silent.c: runs of the wide accuracy sweep (bench/sweep_accuracy.c) that
 * were outside the 1e-4 N promise at default settings without the accuracy guard's
 * warning (docs/model.md section 9), each for its own reason, and the workspace's state
 * after a guard's side run. Every case is a drawn parameter set (SI, as sweep_accuracy
 * --params prints it) on its drawn input, compared with Dormand-Prince at rtol = atol =
 * 1e-11 with exact kinematics:
 * - seed 3 case 1356, a PID loop on a linear interpolant sliding along V_min: at a knot the
 *   slope of a1 jumps, and the sliding mode's exit was decided on the slope before it, a
 *   fraction of a step late (1.1e-3 N off after refinement, error of first order in the
 *   step: 1.1e-3 N still at rtol = atol = 1e-8);
 * - seed 3 case 1551, a chirp sampled at 250 Hz on a drawn linkage: the cubic Hermite in a1
 *   of the cached kinematics missed kF by 3e-6 of its size on its widest segments, an
 *   error of 1.7e-4 N no tolerance reduces (the check run could not see it);
 * - seed 1 case 950, a P loop on a valve with zeta = 0.23: refined, its error shrank 59
 *   times (not 100) from rtol 1e-6 to 1e-8, so the change over 99 said 6.1e-5 N where the
 *   refined run was off by 1.04e-4 N;
 * - seed 1 case 3, a run the guard checks and clears: after it the workspace's state at
 *   the samples (what pf_simulate's outputs were computed from) is the returned run's, not
 *   the check run's.
 */
#include "pf_model.h"
#include "plant_rhs.h" /* pf_sim.ys, pf_sim_set_exact_kinematics, pf__sim_set_guard */
#include "guard_run.h"
#include "pf_math.h"
#include "../pf_test.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define F_TOL 1e-4 /* N: the promise */

typedef struct scase {
  const char *name;
  int kind;         /* sweep_accuracy's input kind: 0 flexion, 1 steps, 3 chirp, 12 ramps */
  double fs, dur;   /* sampling rate (Hz) and length (s) */
  double c[10];     /* the input's drawn constants (deg, s) */
  const char *par;  /* the parameters */
} scase;

static const scase cases[4] = {
    {"seed 3 case 1356", 1, 2000, 2, {34.082923834657549, 10.962743903360806, 2.5432287453235078, 0.077024354806442374, 27.775492096084296, 18.175985826345148, 36.233014745614739, 23.573530574490313, 35.332811430559843, 16.266221497476877},
     "linkage.l1=0.05473382799154012 linkage.l2=0.0050000000000000001 "
     "linkage.d2=0.023381973150894162 linkage.g2=0.010915992727774892 "
     "linkage.h2=0.0070000000000000001 linkage.l4=0.063346122849762279 linkage.l5max=0.0814 "
     "linkage.h0=0.014610993440471436 linkage.hx=0 linkage.hx1=0.018396019111690677 "
     "linkage.m_c=0.047714725810243254 linkage.assembly=+1 linkage.tendon=bilateral "
     "linkage.alpha_min=0.26179938779914941 linkage.alpha_max=0.92502450355699462 "
     "muscle.l0=0.16139233006792095 muscle.l_i=0.10883532943113712 muscle.r_i=0.0099599346066393691 "
     "muscle.s_i=0.0010873701725863988 muscle.n_i=1.3779430303042293 muscle.h=0.1775135730133936 "
     "muscle.E=746128.99602916639 muscle.p_mu0=0 muscle.volume_change=off "
     "spring.k_m=278.62819393426201 spring.F_m0=16.434821958519816 "
     "spring.C_att1=0.019766725714147636 controller.Kp=0.12373662803508881 "
     "controller.Ki=8.7619619268293913 controller.Kd=0.0011417919012008037 "
     "controller.Tf=0.004507581517067278 object.K_obj=5.2096744064919198 "
     "object.alpha_contact=0.3490658503988659 valve.K_V=105385.73483660608 "
     "valve.zeta=1.8899453108469784 valve.omega_n=183.99581131434283 valve.V_min=0 valve.V_max=10 "
     "flow.C=3.740811006537624e-09 flow.b=0.40703736396692763 flow.laminar_ratio=0.999 "
     "environment.T=290.11748143539035 environment.p_atm=101325 environment.R=287.19999999999999 "
     "environment.rho0=1.1799999999999999 environment.g=9.8100000000000005 input.interp=linear"},
    {"seed 3 case 1551", 3, 250, 2, {28.416179418720301, 16.612813565862965, 1.8422842319679416, 0.02670373941077632, 30.608295918064933, 46.275089031291643, 26.672911966175036, 48.185496665757952, 48.532337184504136, 18.640031036348311},
     "linkage.l1=0.054479849230284524 linkage.l2=0.0050000000000000001 "
     "linkage.d2=0.025020099663258258 linkage.g2=0.010575397636396405 "
     "linkage.h2=0.0070000000000000001 linkage.l4=0.063487346831868907 linkage.l5max=0.0814 "
     "linkage.h0=0.016383746923406078 linkage.hx=0 linkage.hx1=0.019346191103088377 "
     "linkage.m_c=0.074387115079473876 linkage.assembly=+1 linkage.tendon=bilateral "
     "linkage.alpha_min=0.26179938779914941 linkage.alpha_max=0.92502450355699462 "
     "muscle.l0=0.16223799225750696 muscle.l_i=0.11126035191577056 muscle.r_i=0.0086237973414057794 "
     "muscle.s_i=0.00071145362551044901 muscle.n_i=1.4225328295483122 muscle.h=0.17723787429747101 "
     "muscle.E=546764.00855987065 muscle.p_mu0=0 muscle.volume_change=off "
     "spring.k_m=252.98812019344635 spring.F_m0=14.341868776977385 "
     "spring.C_att1=0.019862479564707474 controller.Kp=0.29111012818141757 "
     "controller.Ki=0.62747687765767146 controller.Kd=0.0007335804533183225 "
     "controller.Tf=0.0076147167346267992 object.K_obj=7.4712874373690408 "
     "object.alpha_contact=0.3490658503988659 valve.K_V=107300.60440508231 "
     "valve.zeta=2.0163922551094045 valve.omega_n=162.29257215976099 valve.V_min=0 valve.V_max=10 "
     "flow.C=1.3930663730955054e-07 flow.b=0.23559461024918762 flow.laminar_ratio=0.999 "
     "environment.T=289.4146488355978 environment.p_atm=101325 environment.R=287.19999999999999 "
     "environment.rho0=1.1799999999999999 environment.g=9.8100000000000005 input.interp=steffen"},
    {"seed 1 case 950", 0, 250, 2, {34.856045959060985, 13.110427218558801, 3.8421237599109963, 0.061314304795176619, 40.56580587401502, 21.542021424194164, 45.03502726039558, 33.185932388590651, 47.422465282798164, 35.43482408517086},
     "linkage.l1=0.054481615542979672 linkage.l2=0.0050000000000000001 "
     "linkage.d2=0.029475407555533309 linkage.g2=0.011143411415651203 "
     "linkage.h2=0.0070000000000000001 linkage.l4=0.064471604619848563 linkage.l5max=0.0814 "
     "linkage.h0=0.016428293484980473 linkage.hx=0 linkage.hx1=0.016206819757753801 "
     "linkage.m_c=0.061414384176795379 linkage.assembly=+1 linkage.tendon=unilateral "
     "linkage.alpha_min=0.26179938779914941 linkage.alpha_max=0.92502450355699462 "
     "muscle.l0=0.16212922366389929 muscle.l_i=0.10859489207749394 muscle.r_i=0.0094304556860907059 "
     "muscle.s_i=0.0007779056490355451 muscle.n_i=1.6476676032857633 muscle.h=0.17929034819790043 "
     "muscle.E=1573607.4258145897 muscle.p_mu0=0 muscle.volume_change=off "
     "spring.k_m=74.122255073823496 spring.F_m0=15.159570010074317 "
     "spring.C_att1=0.020033198354249378 controller.Kp=0.47605723666688032 controller.Ki=0 "
     "controller.Kd=0 controller.Tf=0.0050000000000000001 object.K_obj=22.31025037231618 "
     "object.alpha_contact=0.3490658503988659 valve.K_V=83849.252175228423 "
     "valve.zeta=0.22878216653510491 valve.omega_n=98.443255521745129 valve.V_min=0 valve.V_max=10 "
     "flow.C=9.1265097603106968e-09 flow.b=0.31594729640099328 flow.laminar_ratio=0.999 "
     "environment.T=285.88477135246228 environment.p_atm=101325 environment.R=287.19999999999999 "
     "environment.rho0=1.1799999999999999 environment.g=9.8100000000000005 input.interp=steffen"},
    {"seed 1 case 3", 12, 1000, 2, {28.620503801229329, 9.4456883199368047, 1.1483266153666478, 0.02855700640295334, 40.720101705082925, 18.10467293327747, 19.070197559654162, 21.8573860020845, 21.528027384515028, 34.001565416924151},
     "linkage.l1=0.055328641702529387 linkage.l2=0.0050000000000000001 "
     "linkage.d2=0.028419393656589232 linkage.g2=0.01356040266048681 "
     "linkage.h2=0.0070000000000000001 linkage.l4=0.0638093187357925 linkage.l5max=0.0814 "
     "linkage.h0=0.016110753687341068 linkage.hx=0 linkage.hx1=0.016601601404444898 "
     "linkage.m_c=0.027355276992063693 linkage.assembly=+1 linkage.tendon=bilateral "
     "linkage.alpha_min=0.26179938779914941 linkage.alpha_max=0.92502450355699462 "
     "muscle.l0=0.16131356881311065 muscle.l_i=0.11168015094844851 muscle.r_i=0.011369262421005159 "
     "muscle.s_i=0.00070051355794438562 muscle.n_i=1.6160878967485623 muscle.h=0.17845271716506833 "
     "muscle.E=1521542.9622504425 muscle.p_mu0=48260.150090365947 muscle.volume_change=off "
     "spring.k_m=83.671358675781306 spring.F_m0=14.437825800921832 spring.C_att1=0.01952383421132849 "
     "controller.Kp=0.17843895081366182 controller.Ki=0 controller.Kd=0 "
     "controller.Tf=0.0050000000000000001 object.K_obj=20.648213395186094 "
     "object.alpha_contact=0.3490658503988659 valve.K_V=87331.659458462062 "
     "valve.zeta=2.6092405770334222 valve.omega_n=143.05691293984034 valve.V_min=0 valve.V_max=10 "
     "flow.C=5.7913787611308835e-09 flow.b=0.36077641340959482 flow.laminar_ratio=0.999 "
     "environment.T=294.92316571673388 environment.p_atm=101325 environment.R=287.19999999999999 "
     "environment.rho0=1.1799999999999999 environment.g=9.8100000000000005 input.interp=steffen"},
};

/* sweep_accuracy's input_deg for the kinds used here. */
static double input_deg(const scase *k, double t) {
  const double *c = k->c;
  switch (k->kind) {
  case 0: return c[0] - c[1] * cos(2 * PF_PI * t / c[2]);
  case 3: return c[0] + c[1] * sin(2 * PF_PI * (0.5 + 3.0 * t / k->dur * 2) * t);
  default: { /* 1 steps with ramps, 12 ramps between levels */
    const double per = k->dur / 6;
    int j = (int)(t / per);
    if (j > 5) j = 5;
    const double tt = t - j * per, ramp = k->kind == 12 ? per : c[3];
    return (j >= 1 && tt < ramp) ? c[4 + j - 1] + (c[4 + j] - c[4 + j - 1]) * tt / ramp : c[4 + j];
  }
  }
}

static double max_diff(const double *a, const double *b, size_t n) {
  double w = 0;
  for (size_t i = 0; i < n; i++) w = fmax(w, fabs(a[i] - b[i]));
  return w;
}

typedef struct fixture {
  double *t, *a, *Fr; /* the input and the reference's F */
  size_t n;
  pf_sim *s, *sr;
} fixture;

/* Case k's parameters into p and its input into f. */
static void setup(int k, fixture *f, pf_params *p) {
  pf_default_params(p);
  char buf[4096];
  snprintf(buf, sizeof buf, "%s", cases[k].par);
  for (char *tok = strtok(buf, " "); tok; tok = strtok(NULL, " ")) {
    pf_error err;
    const pf_status st = pf_params_set_text(p, tok, NULL, &err);
    if (st != PF_OK) fprintf(stderr, "%s: %s\n", tok, err.msg);
    CHECK(st == PF_OK);
  }
  f->n = (size_t)(cases[k].dur * cases[k].fs) + 1;
  for (size_t i = 0; i < f->n; i++) {
    f->t[i] = (double)i / cases[k].fs;
    f->a[i] = PF_DEG2RAD(input_deg(&cases[k], f->t[i]));
  }
}

/* One run of p on f's input into s: exact kinematics or not, the guard's refinement on or
 * off (pf__sim_set_guard). */
static int run(const pf_params *p, fixture *f, pf_sim *s, int exact, int guard) {
  return pf_test_guard_run(p, f->n, f->t, f->a, s, exact, guard);
}

/* The reference of p into f->Fr. */
static void reference(const pf_params *p, fixture *f) {
  pf_params q = *p;
  q.solver.method = PF_METHOD_DP54;
  q.solver.rtol = q.solver.atol = 1e-11;
  q.solver.max_steps = 1e8;
  CHECK(run(&q, f, f->sr, 1, 0) == PF_OK);
  memcpy(f->Fr, pf_sim_trace(f->sr)->F_N, f->n * sizeof *f->Fr);
}

/* The default run of case k (guarded): within the promise, no warning, and an estimate of
 * its own error of the right size where it was refined. Returns its statistics. */
static pf_sim_stats guarded(int k, const pf_params *p, fixture *f) {
  CHECK(run(p, f, f->s, 0, 1) == PF_OK);
  const pf_sim_stats g = *pf_sim_get_stats(f->s);
  const double e = max_diff(pf_sim_trace(f->s)->F_N, f->Fr, f->n);
  printf("%s: default %.2e N (bits %d, refined to rtol %g, estimated %.2e N, %ld + %ld evaluations)\n",
         cases[k].name, e, g.guard, g.guard_rtol, g.guard_error_N, g.rhs_evals, g.guard_evals);
  CHECK(e <= F_TOL && !(g.guard & PF_GUARD_WARN));
  if (g.guard & PF_GUARD_REFINED) CHECK(e <= fmax(10 * g.guard_error_N, 1e-6));
  return g;
}

/* The unguarded run of p at rtol = atol = tol: its error (N). */
static double at_tol(const pf_params *p, fixture *f, double tol) {
  pf_params q = *p;
  q.solver.rtol = q.solver.atol = tol;
  q.solver.max_steps = 1e8;
  CHECK(run(&q, f, f->s, 0, 0) == PF_OK);
  return max_diff(pf_sim_trace(f->s)->F_N, f->Fr, f->n);
}

int main(void) {
  fixture f;
  pf_error err;
  const size_t nmax = 4001;
  f.t = malloc(nmax * sizeof *f.t);
  f.a = malloc(nmax * sizeof *f.a);
  f.Fr = malloc(nmax * sizeof *f.Fr);
  f.s = pf_sim_create(nmax, &err);
  f.sr = pf_sim_create(nmax, &err);
  CHECK(f.t && f.a && f.Fr && f.s && f.sr);
  if (!(f.t && f.a && f.Fr && f.s && f.sr)) return 1;
  pf_params p;

  /* the sliding exit at a knot of the linear interpolant: converges with the tolerance */
  setup(0, &f, &p);
  CHECK(p.input.interp == PF_INTERP_LINEAR && p.controller.Ki > 0.0);
  reference(&p, &f);
  const double e8 = at_tol(&p, &f, 1e-8);
  CHECK(pf_sim_get_stats(f.s)->slides > 0);
  printf("%s: at rtol = atol = 1e-8 %.2e N\n", cases[0].name, e8);
  CHECK(e8 <= 1e-6);
  guarded(0, &p, &f);

  /* the kinematics' interpolation: no floor under the solver's error */
  setup(1, &f, &p);
  reference(&p, &f);
  const double e10 = at_tol(&p, &f, 1e-10);
  printf("%s: at rtol = atol = 1e-10 %.2e N\n", cases[1].name, e10);
  CHECK(e10 <= 1e-6);
  guarded(1, &p, &f);

  /* a refinement whose error shrank less than the tolerance: refined once more */
  setup(2, &f, &p);
  reference(&p, &f);
  const pf_sim_stats g2 = guarded(2, &p, &f);
  CHECK((g2.guard & PF_GUARD_REFINED) && (g2.guard & PF_GUARD_REFINED2));
  CHECK(g2.guard_rtol == p.solver.rtol / (PF_GUARD_FACTOR * PF_GUARD_FACTOR));
  CHECK(pf_guard_decision(&g2) == PF_GUARD_PIN_REFINED2);
  {
    const size_t n = f.n;
    double *F1 = malloc(n * sizeof *F1);
    CHECK(F1 != NULL);
    if (F1) { /* the pinned run repeats it to the bit */
      memcpy(F1, pf_sim_trace(f.s)->F_N, n * sizeof *F1);
      CHECK(pf_sim_pin_guard(f.s, PF_GUARD_PIN_REFINED2, &err) == PF_OK);
      CHECK(run(&p, &f, f.s, 0, 1) == PF_OK);
      CHECK(memcmp(F1, pf_sim_trace(f.s)->F_N, n * sizeof *F1) == 0);
      CHECK(pf_sim_get_stats(f.s)->guard == (PF_GUARD_PINNED | PF_GUARD_REFINED | PF_GUARD_REFINED2));
      CHECK(pf_sim_pin_guard(f.s, PF_GUARD_PIN_NONE, &err) == PF_OK);
      free(F1);
    }
  }

  /* a checked run the check clears: the state the outputs came from is the returned run's */
  setup(3, &f, &p);
  reference(&p, &f);
  const pf_sim_stats g3 = guarded(3, &p, &f);
  CHECK((g3.guard & PF_GUARD_CHECKED) && !(g3.guard & PF_GUARD_REFINED));
  size_t off = 0;
  for (size_t k = 0; k < f.n; k++)
    off += pf_sim_trace(f.s)->pmu_Pa[k] != f.s->ys.Pmu[k] - p.environment.p_atm;
  printf("%s: %zu of %zu samples whose p_mu is not the workspace's state\n", cases[3].name, off, f.n);
  CHECK(off == 0);

  pf_sim_destroy(f.s);
  pf_sim_destroy(f.sr);
  free(f.t); free(f.a); free(f.Fr);
  PF_TEST_END();
}
