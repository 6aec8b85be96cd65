/*
 * test_algebra.c: the stateless algebraic plant of pf_model.h (docs/model.md sections
 * 1-8) against identities, on the Table 1 linkage and on 40 perturbed linkages (pf_rng,
 * fixed seed, both assembly modes where they assemble):
 *   - closure of eqs. 1-2 and the statics balance residual of the single 3x3 solve
 *     (relative to the pose's largest force: near a toggle position the forces grow);
 *   - the analytic a1-derivatives of every pose quantity (pf_pose_deriv) against central
 *     differences, and the virtual-work identity with them:
 *       F dot(n2, dP/da1) = F_x dl5/da1 - m_c g dG_y/da1;
 *   - muscle force, radius, volume and derivatives (Chou-Hannaford limit at E = 0,
 *     derivatives against central differences, the (0, h) domain as an error);
 *   - the tendon clip, pf_static_force and the loop gain against the chain by hand, and
 *     the steady P-control error of a simulation against (F_ref - F_0) / (1 + L);
 *   - identical numbers through every path: pf_linkage_pose, pf_pose_eval,
 *     pf_static_force and the simulation trace, bit for bit.
 */
#include "pf_model.h"
#include "model_internal.h" /* test hooks: pf_flow, pf_sim_set_exact_kinematics */
#include "pf_math.h"
#include "pf_random.h"
#include "../pf_test.h"

#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

/* Uniform in (0, 1) from the project's one generator: reproducible, no global state. */
static double urand(pf_rng *s) { return pf_rng_uniform(s); }

/* Pose quantities as a flat vector, so that values and derivatives compare alike. */
#define NQ 17
static void pose_vec(const pf_pose *p, double v[NQ]) {
  const double q[NQ] = {p->theta1, p->theta2, p->beta, p->A[0], p->A[1], p->B[0], p->B[1],
                        p->P[0], p->P[1], p->X1[0], p->X1[1], p->G[0], p->G[1], p->l5,
                        p->l, p->kF, p->kW};
  memcpy(v, q, sizeof q);
}
static void dpose_vec(const pf_pose_deriv *d, double v[NQ]) {
  const double q[NQ] = {d->theta1, d->theta2, d->beta, d->A[0], d->A[1], d->B[0], d->B[1],
                        d->P[0], d->P[1], d->X1[0], d->X1[1], d->G[0], d->G[1], d->l5,
                        d->l, d->kF, d->kW};
  memcpy(v, q, sizeof q);
}
static double wrap(double a) { return atan2(sin(a), cos(a)); }

typedef struct worst {
  double closure, balance, deriv, vw, statics;
  int n;
} worst;

/* Every identity of sections 1-2 at a1 for parameters p; returns 0 if a1 (or a neighbour
 * for the differences) is not usable. */
static int check_pose(const pf_params *p, double a1, worst *w) {
  pf_pose ps, pp, pm, pp2, pm2;
  pf_pose_deriv d;
  const double h = 1e-4;
  if (pf_linkage_pose(p, a1, &ps, &d, NULL) != PF_OK) return 0;
  if (pf_linkage_pose(p, a1 + h, &pp, NULL, NULL) != PF_OK) return 0;
  if (pf_linkage_pose(p, a1 - h, &pm, NULL, NULL) != PF_OK) return 0;
  if (pf_linkage_pose(p, a1 + 2 * h, &pp2, NULL, NULL) != PF_OK) return 0;
  if (pf_linkage_pose(p, a1 - 2 * h, &pm2, NULL, NULL) != PF_OK) return 0;
  const double l1 = p->linkage.l1, l2 = p->linkage.l2, h2 = p->linkage.h2, h0 = p->linkage.h0;
  const double u[2] = {cos(ps.theta2), sin(ps.theta2)}, n[2] = {-u[1], u[0]};
  /* closure: A = B + l2 u2 + h2 n2, |B - O2| = l1, X1, P, G on the coupler */
  double c = 0.0;
  for (int i = 0; i < 2; i++) {
    c = fmax(c, fabs(ps.A[i] - (ps.B[i] + l2 * u[i] + h2 * n[i])));
    c = fmax(c, fabs(ps.P[i] - (ps.B[i] + (l2 + p->linkage.d2) * u[i])));
    c = fmax(c, fabs(ps.G[i] - (ps.B[i] + (l2 + p->linkage.g2) * u[i])));
    c = fmax(c, fabs(ps.X1[i] - (ps.B[i] + l2 * u[i] - p->linkage.hx1 * n[i])));
  }
  c = fmax(c, fabs(hypot(ps.B[0], ps.B[1] - h0) - l1));
  c = fmax(c, fabs(ps.l5 - hypot(ps.X1[0], ps.X1[1] + p->linkage.hx)));
  const double cr = ps.B[0] * (ps.A[1] - ps.B[1]) - (ps.B[1] - h0) * (ps.A[0] - ps.B[0]);
  if (!(cr * p->linkage.assembly > 0)) c = INFINITY; /* the assembly-mode rule */
  w->closure = fmax(w->closure, c);
  /* the 3x3 balance with all three unknowns, and pf_statics on the pose's points */
  const double mg = p->linkage.m_c * p->environment.g;
  const double u1[2] = {cos(ps.theta1), sin(ps.theta1)}, ua[2] = {cos(a1), sin(a1)};
  const double ub[2] = {cos(ps.beta), sin(ps.beta)};
  for (int k = 0; k < 3; k++) {
    const double Fx = 7.0 * k;
    const double FB = ps.kFB * Fx + ps.kWB, FA = ps.kFA * Fx + ps.kWA, F = ps.kF * Fx + ps.kW;
    double r[3];
    r[0] = -FB * u1[0] + FA * ua[0] + F * n[0] - Fx * ub[0];
    r[1] = -FB * u1[1] + FA * ua[1] + F * n[1] - Fx * ub[1] + mg;
#define CR(q, f0, f1) (((q)[0] - ps.B[0]) * (f1) - ((q)[1] - ps.B[1]) * (f0))
    r[2] = FA * CR(ps.A, ua[0], ua[1]) + F * CR(ps.P, n[0], n[1]) -
           Fx * CR(ps.X1, ub[0], ub[1]) + CR(ps.G, 0.0, mg);
#undef CR
    /* residuals relative to the largest force of the pose (at least 1 N): near a toggle
     * position kFB and kFA grow without bound and so does the round-off of the sums */
    const double fs = fmax(1.0, fmax(fabs(FB), fmax(fabs(FA), fmax(fabs(F), fmax(Fx, mg)))));
    w->balance = fmax(w->balance, fmax(fabs(r[0]), fmax(fabs(r[1]), fabs(r[2]) / l1)) / fs);
    double out[3];
    pf_error e;
    pf_model *m = pf_model_create(p, &e);
    if (m) {
      if (pf_statics(m, &ps, Fx, out) == PF_OK)
        w->statics = fmax(w->statics, fmax(fabs(out[0] - FB), fmax(fabs(out[1] - FA), fabs(out[2] - F))) / fs);
      else w->statics = INFINITY;
      pf_model_destroy(m);
    }
    /* virtual work with the analytic derivatives */
    const double lhs = F * (n[0] * d.P[0] + n[1] * d.P[1]);
    w->vw = fmax(w->vw, fabs(lhs - (Fx * d.l5 - mg * d.G[1])));
  }
  /* derivatives against fourth-order central differences (Richardson on steps h and
   * 2h): the error may be 1e-7 of each quantity's scale plus 1 % of the difference of the
   * two second-order estimates (near a toggle position the higher derivatives grow and
   * the differences lose accuracy); w->deriv is the error over that allowance */
  double v[4][NQ], dv[NQ];
  pose_vec(&pp, v[0]); pose_vec(&pm, v[1]); pose_vec(&pp2, v[2]); pose_vec(&pm2, v[3]);
  dpose_vec(&d, dv);
  const double scale[NQ] = {1, 1, 1, l1, l1, l1, l1, l1, l1, l1, l1, l1, l1, l1, l1, 1, 1};
  for (int i = 0; i < NQ; i++) {
    const double d1 = (i < 3 ? wrap(v[0][i] - v[1][i]) : v[0][i] - v[1][i]) / (2 * h);
    const double d2 = (i < 3 ? wrap(v[2][i] - v[3][i]) : v[2][i] - v[3][i]) / (4 * h);
    const double fd = (4 * d1 - d2) / 3.0;
    const double sc = scale[i] * fmax(1.0, fabs(dv[i]) / scale[i]);
    /* |d1 - d2| ~ 3x the truncation error of d1; fd is two orders better */
    w->deriv = fmax(w->deriv, fabs(fd - dv[i]) / (1e-7 * sc + 0.01 * fabs(d1 - d2)));
  }
  CHECK(d.C_att == -d.l5 && d.l == d.l5);
  w->n++;
  return 1;
}

static void test_linkages(void) {
  pf_params p;
  pf_default_params(&p);
  worst w = {0};
  for (int i = 0; i <= 200; i++) check_pose(&p, PF_DEG2RAD(10.0 + 50.0 * i / 200.0), &w);
  CHECK(w.n == 201);
  pf_rng seed;
  pf_rng_seed(&seed, 1, 0);
  int linkages = 0;
  for (int t = 0; t < 40; t++) {
    pf_params q = p;
    double *f[] = {&q.linkage.l1, &q.linkage.l2, &q.linkage.d2, &q.linkage.g2, &q.linkage.h2,
                   &q.linkage.l4, &q.linkage.h0, &q.linkage.hx1, &q.linkage.hx};
    for (int k = 0; k < 9; k++) *f[k] *= 0.8 + 0.4 * urand(&seed);
    q.linkage.hx += 0.005 * urand(&seed);
    q.linkage.assembly = urand(&seed) < 0.25 ? -1 : 1;
    const int before = w.n;
    for (int i = 0; i <= 60; i++) check_pose(&q, PF_DEG2RAD(-30.0 + 150.0 * i / 60.0), &w);
    if (w.n > before) linkages++;
  }
  printf("linkage identities at %d poses (%d perturbed linkages): closure %.3g m, balance %.3g, "
         "d/da1 vs central differences %.3g of the allowance, virtual work %.3g N m, pf_statics %.3g "
         "(balance and statics relative to the largest force, >= 1 N)\n",
         w.n, linkages, w.closure, w.balance, w.deriv, w.vw, w.statics);
  CHECK(linkages >= 30);
  CHECK(w.closure < 1e-14);
  CHECK(w.balance < 1e-12);
  CHECK(w.deriv < 1.0);
  CHECK(w.vw < 1e-12);
  CHECK(w.statics < 1e-11);
  /* errors: a NULL pose, a non-finite angle, an angle that cannot be assembled */
  pf_pose ps;
  pf_error err;
  CHECK(pf_linkage_pose(&p, 0.5, NULL, NULL, &err) == PF_ERR_INVALID);
  CHECK(pf_linkage_pose(&p, NAN, &ps, NULL, &err) == PF_ERR_INVALID);
  CHECK(pf_linkage_pose(&p, PF_DEG2RAD(180), &ps, NULL, &err) == PF_ERR_ASSEMBLY);
  CHECK_STR_CONTAINS(err.msg, "alpha1 = 180 deg");
  pf_params z = p;
  z.linkage.l1 = 0.0;
  CHECK(pf_linkage_pose(&z, 0.5, &ps, NULL, &err) == PF_ERR_INVALID);
  CHECK_STR_CONTAINS(err.msg, "linkage.l1");
}

static void test_muscle(void) {
  pf_params p;
  pf_default_params(&p);
  pf_error err;
  double worst_ch = 0.0, worst_d = 0.0;
  for (int i = 1; i < 40; i++) {
    const double l = p.muscle.h * i / 40.0;
    for (int j = 0; j < 4; j++) {
      const double pg = -0.5e5 + 1e5 * j;
      pf_params q = p;
      q.muscle.E = 0.0;
      pf_muscle_out o, op, om;
      CHECK(pf_muscle_eval(&q, l, pg, &o, &err) == PF_OK);
      const double nn = p.muscle.n_i;
      const double ch = pg * (3 * l * l - p.muscle.h * p.muscle.h) / (4 * PF_PI * nn * nn);
      worst_ch = fmax(worst_ch, fabs(o.F - ch) / fmax(1.0, fabs(ch)));
      /* derivatives of the full force (E on) */
      const double dl = 1e-6 * p.muscle.h, dp = 1.0;
      CHECK(pf_muscle_eval(&p, l, pg, &o, &err) == PF_OK);
      CHECK_NEAR(o.V, PF_PI * o.r * o.r * l, 1e-18);
      CHECK_NEAR(o.r, sqrt(p.muscle.h * p.muscle.h - l * l) / (2 * PF_PI * nn), 1e-15);
      if (i < 39) {
        pf_muscle_eval(&p, l + dl, pg, &op, &err);
        pf_muscle_eval(&p, l - dl, pg, &om, &err);
        const double fdl = (op.F - om.F) / (2 * dl), fdv = (op.V - om.V) / (2 * dl);
        worst_d = fmax(worst_d, fabs(fdl - o.dF_dl) / fmax(1.0, fabs(o.dF_dl)));
        worst_d = fmax(worst_d, fabs(fdv - o.dV_dl) / 1e-3);
      }
      pf_muscle_eval(&p, l, pg + dp, &op, &err);
      pf_muscle_eval(&p, l, pg - dp, &om, &err);
      worst_d = fmax(worst_d, fabs((op.F - om.F) / (2 * dp) - o.dF_dp) / 1e-4);
    }
  }
  printf("muscle: Chou-Hannaford limit %.3g (relative), derivatives vs central differences %.3g\n",
         worst_ch, worst_d);
  CHECK(worst_ch < 1e-12);
  CHECK(worst_d < 1e-6);
  pf_muscle_out o;
  CHECK(pf_muscle_eval(&p, 0.0, 1e5, &o, &err) == PF_ERR_DOMAIN);
  CHECK(pf_muscle_eval(&p, p.muscle.h, 1e5, &o, &err) == PF_ERR_DOMAIN);
  CHECK_STR_CONTAINS(err.msg, "178.000 mm");
  CHECK(pf_muscle_eval(&p, 0.13, 1e5, NULL, &err) == PF_ERR_INVALID);
  pf_params z = p;
  z.muscle.n_i = 0.0;
  CHECK(pf_muscle_eval(&z, 0.13, 1e5, &o, &err) == PF_ERR_INVALID);
  CHECK_STR_CONTAINS(err.msg, "muscle.n_i");
}

static void test_chain(void) {
  pf_params p;
  pf_default_params(&p);
  pf_error err;
  /* the clip: unilateral never pushes, bilateral is the literal eq. 15 */
  CHECK(pf_tendon_tension(&p, 1.0, 0.03) == 0.0);
  CHECK(pf_tendon_tension(&p, 30.0, 0.03) == 30.0 - (p.spring.k_m * 0.03 + p.spring.F_m0));
  pf_params b = p;
  b.linkage.tendon = PF_TENDON_BILATERAL;
  CHECK(pf_tendon_tension(&b, 1.0, 0.03) == 1.0 - (p.spring.k_m * 0.03 + p.spring.F_m0));
  CHECK_NEAR(pf_stroke(&p, 0.0814), p.spring.C_att1, 1e-15);
  CHECK_NEAR(pf_muscle_length(&p, 0.02), p.muscle.l0 - 0.02, 0.0);
  /* pf_static_force = the chain by hand, and dF/dp by central differences */
  double worst_da = 0.0;
  int n_da = 0;
  for (int i = 0; i < 8; i++) {
    const double a1 = PF_DEG2RAD(18.0 + 5.0 * i), pg = 0.3e5 + 0.2e5 * i;
    pf_static_out so, sp, sm;
    pf_pose ps;
    CHECK(pf_static_force(&p, a1, pg, &so, &ps, &err) == PF_OK);
    pf_muscle_out mo;
    CHECK(pf_muscle_eval(&p, ps.l, pg, &mo, &err) == PF_OK);
    const double Fx = pf_tendon_tension(&p, mo.F, ps.C_att);
    CHECK(so.Fmu == mo.F && so.Fx == Fx && so.F == ps.kF * Fx + ps.kW);
    CHECK(so.slack == (Fx == 0.0));
    pf_static_force(&b, a1, pg + 1.0, &sp, NULL, &err);
    pf_static_force(&b, a1, pg - 1.0, &sm, NULL, &err);
    if (!so.slack) CHECK_NEAR(so.dF_dp, (sp.F - sm.F) / 2.0, 1e-12);
    else CHECK(so.dF_dp == 0.0);
    /* dF/da1 at fixed pressure against a central difference, both tendon modes (away from
     * the slack/taut kink, where the one-sided derivatives differ) */
    for (int t = 0; t < 2; t++) {
      const pf_params *q = t ? &b : &p;
      const double da = 1e-5;
      pf_static_out s0, s1, s2;
      CHECK(pf_static_force(q, a1, pg, &s0, NULL, &err) == PF_OK);
      pf_static_force(q, a1 + da, pg, &s1, NULL, &err);
      pf_static_force(q, a1 - da, pg, &s2, NULL, &err);
      if (s1.slack != s2.slack) continue;
      const double fd = (s1.F - s2.F) / (2 * da);
      worst_da = fmax(worst_da, fabs(fd - s0.dF_da) / fmax(1.0, fabs(fd)));
      n_da++;
    }
    double L;
    CHECK(pf_loop_gain(&p, a1, pg, &L, &err) == PF_OK);
    CHECK(L == p.controller.Kp * p.valve.K_V * so.dF_dp);
  }
  printf("static force: dF/da1 at fixed pressure vs central differences %.3g (relative, %d cases)\n",
         worst_da, n_da);
  CHECK(n_da >= 12);
  CHECK(worst_da < 1e-7);
  pf_static_out so;
  CHECK(pf_static_force(&p, PF_DEG2RAD(180), 1e5, &so, NULL, &err) == PF_ERR_ASSEMBLY);
  pf_params s = p;
  s.muscle.l0 = 0.3; /* longer than h = 178 mm: outside the muscle's domain */
  CHECK(pf_static_force(&s, PF_DEG2RAD(30), 1e5, &so, NULL, &err) == PF_ERR_DOMAIN);
}

/* Steady P control at a fixed a1: the valve output equals the muscle pressure
 * p = Kp K_V e and F is affine in p while taut, so e = (F_ref - F_0) / (1 + L) exactly. */
static void test_loop_gain_steady(void) {
  pf_params p;
  pf_default_params(&p);
  pf_error err;
  const double a1 = PF_DEG2RAD(45), ac = PF_DEG2RAD(20);
  p.object.alpha_contact = ac;
  p.object.K_obj = 20.0;
  pf_model *m = pf_model_create(&p, &err);
  CHECK(m != NULL);
  if (!m) return;
  enum { N = 301 };
  static double t[N], a[N];
  for (int i = 0; i < N; i++) { t[i] = 3.0 * i / (N - 1); a[i] = a1; }
  pf_sim *s = pf_sim_create(N, &err);
  CHECK(s && pf_sim_set_input(s, N, t, a, NULL, &err) == PF_OK);
  CHECK(pf_simulate(m, s, &err) == PF_OK);
  const pf_trace *tr = pf_sim_trace(s);
  const double e_sim = tr->e_N[N - 1], pmu = tr->pmu_Pa[N - 1];
  double L;
  pf_static_out s0;
  CHECK(pf_loop_gain(&p, a1, pmu, &L, &err) == PF_OK);
  pf_params bil = p;
  bil.linkage.tendon = PF_TENDON_BILATERAL; /* the affine extension to p = 0 */
  CHECK(pf_static_force(&bil, a1, 0.0, &s0, NULL, &err) == PF_OK);
  const double Fref = p.object.K_obj * (a1 - ac);
  const double e_pred = (Fref - s0.F) / (1.0 + L);
  printf("steady P error at 45 deg: simulated %.6f N, (F_ref - F_0)/(1 + L) = %.6f N, L = %.4f\n",
         e_sim, e_pred, L);
  CHECK(tr->Fx_N[N - 1] > 0.0);
  CHECK_NEAR(e_sim, e_pred, 1e-4);
  CHECK(L > 1.0);
  /* identical numbers through every path: trace, pf_pose_eval, pf_linkage_pose, statics */
  int same = 1;
  for (size_t i = 0; i < tr->n; i += 50) {
    pf_pose p1, p2, p3;
    pf_static_out so;
    pf_pose_eval(m, tr->alpha1_rad[i], &p1, &err);
    pf_linkage_pose(&p, tr->alpha1_rad[i], &p2, NULL, &err);
    pf_static_force(&p, tr->alpha1_rad[i], tr->pmu_Pa[i], &so, &p3, &err);
    same &= memcmp(&p1, &p2, sizeof p1) == 0 && memcmp(&p1, &p3, sizeof p1) == 0;
    same &= tr->l5_m[i] == p1.l5 && tr->stroke_m[i] == p1.C_att && tr->theta1_rad[i] == p1.theta1 &&
            tr->theta2_rad[i] == p1.theta2 && tr->beta_rad[i] == p1.beta;
    same &= tr->Fmu_N[i] == so.Fmu && tr->F_N[i] == p1.kF * tr->Fx_N[i] + p1.kW;
    same &= fabs(tr->Fx_N[i] - so.Fx) <= 1e-12 && fabs(tr->F_N[i] - so.F) <= 1e-12;
  }
  CHECK(same);
  pf_sim_destroy(s);
  pf_model_destroy(m);
}

static void test_flow(void) {
  pf_params p;
  pf_default_params(&p);
  pf_error err;
  pf_model *m = pf_model_create(&p, &err);
  CHECK(m != NULL);
  if (!m) return;
  int same = 1;
  double asym = 0.0;
  for (int i = 0; i <= 50; i++) {
    const double x = i / 50.0, P1 = 1e5 + 4e3 * i, P2 = 3e5 - 3.9e3 * i;
    same &= pf_flow_phi_at(&p, x) == pf_flow_phi(m, x);
    same &= pf_flow_rate(&p, P1, P2) == pf_flow(m, P1, P2);
    asym = fmax(asym, fabs(pf_flow_rate(&p, P1, P2) + pf_flow_rate(&p, P2, P1)));
  }
  CHECK(same);
  CHECK(asym == 0.0);
  CHECK(pf_flow_rate(&p, 2e5, 1e5) > 0.0 && pf_flow_rate(&p, 1e5, 2e5) < 0.0);
  CHECK_NEAR(pf_flow_rate(&p, 5e5, 1e5), p.environment.rho0 * p.flow.C * 5e5, 1e-20);
  /* section 8: R T G / V, and the volume term with the option on */
  const double G = 1e-5, V = 2e-5, Pmu = 2e5, dV = 1e-6;
  CHECK_NEAR(pf_pressure_rate(&p, G, V, Pmu, dV), p.environment.R * p.environment.T * G / V,
             4e-16 * p.environment.R * p.environment.T * G / V); /* R T G (1/V): rounding */
  p.muscle.volume_change = 1;
  CHECK_NEAR(pf_pressure_rate(&p, G, V, Pmu, dV),
             p.environment.R * p.environment.T * G / V - Pmu * dV / V, 1e-6);
  pf_model_destroy(m);
}

int main(void) {
  test_linkages();
  test_muscle();
  test_chain();
  test_loop_gain_steady();
  test_flow();
  PF_TEST_END();
}
