/*
 * slide.c: the sliding mode of the PI anti-windup switch (docs/model.md section 5):
 * the right-hand side while the command slides along a valve limit, the conditions for
 * entering and leaving it, and the projection of the integrator state onto the
 * constraint. The integrator (simulate.c) decides when to call them.
 *
 * The switch freezes z_I when u > V_max with Ki e > 0 or u < V_min with Ki e < 0. With
 * sigma = -1 at V_min and +1 at V_max, "outside" is sigma (u - V_lim) > 0, and
 * du_f = du/dt with z_I frozen (the Kp and filtered Kd terms moving along the flow)
 * depends on (t, y) alone, not on the side or the mode (it does not read z_I or V_ref:
 * F moves with P_mu and a1 only). Both sides push
 * into the limit when
 *
 *     h0 = -sigma du_f > 0              (frozen, outside: u returns to the limit)
 *     h1 =  sigma (du_f + Ki e) > 0     (integrating, inside: u leaves through it)
 *
 * and the Filippov solution slides: u = V_lim, V_ref = V_lim exactly, and
 * dz_I/dt = lambda e with lambda = h0 / (h0 + h1) in [0, 1], which makes du/dt = 0.
 * No other state reads z_I while V_ref is held, so z_I is algebraic during sliding:
 * the integrator carries it unchanged through a step (dz_I/dt = 0 in the stages) and it
 * is projected onto Kp e + Ki z_I + Kd de_f = V_lim at the end of every step, and its
 * sensitivities likewise onto the derivative of that constraint. That cannot drift
 * from the constraint (there is no integrated rate to go wrong) and costs one extra
 * evaluation per step; the error control sees the other states only. Sliding ends
 * where h0 (lambda -> 0: the frozen side turns outwards, u leaves into saturation with
 * z_I frozen) or h1 (lambda -> 1: the integrating side turns inwards, u returns to the
 * linear range) changes sign; while sliding they are the switching functions g[2] and
 * g[3], so the kink logic of the integrator locates the exit like any other kink.
 *
 * Where the command crosses a limit without sliding, z_I's rate jumps between e and 0
 * and its sensitivities jump by (f- - f+) dtau/dtheta, the event time's derivative
 * (pf__freeze_jump); the other states' rates are continuous there.
 */
#include "plant_rhs.h"

#include <math.h>

/* The valve limit nearer the command u: its side sigma (-1 V_min, +1 V_max) into *sigma,
 * the limit returned. */
static double nearest_limit(const pf_params *p, double u, int *sigma) {
  *sigma = fabs(u - p->valve.V_min) <= fabs(u - p->valve.V_max) ? -1 : 1;
  return *sigma < 0 ? p->valve.V_min : p->valve.V_max;
}

/* The limit the command slides along. */
static double slide_vlim(const ctx *c) {
  return c->slide < 0 ? c->m->p.valve.V_min : c->m->p.valve.V_max;
}

/* a1-derivatives of kF, kW1, l5 at L's a1 from the same interpolant the right-hand side
 * used (kin_at): the Hermite cubic's derivative, 0 on a constant segment (a1 does not
 * move there), else the closed form's central differences (0 at a toggle). */
static void kin_slope(ctx *c, const lin *L, geo_dir *g) {
  pf_sim *s = c->s;
  const pf_geo *g0 = &s->geo[s->seg];
  g->kF = g->kW1 = g->l5 = g->dl5_da = 0.0;
  if (!s->exact_kin && g0->herm == 2) return;
  if (!s->exact_kin && g0->herm == 1) {
    const double th = (L->a1 - s->a1[s->seg]) * g0->inv_da;
    double *v[3] = {&g->kF, &g->kW1, &g->l5};
    for (int q = 0; q < 3; q++)
      *v[q] = (g0->pc[q][0] + th * (2 * g0->pc[q][1] + th * 3 * g0->pc[q][2])) * g0->inv_da;
    return;
  }
  pf_kin d;
  if (pf__kin_deriv(c->m, L->a1, &d)) { g->kF = d.kF; g->kW1 = d.kW1; g->l5 = d.l5; }
}

/* da1/dt at L and, into g, the time derivatives of kF, kW1, l5 from the interpolant the
 * right-hand side used there: the segment's time cubic (pf_tseg) or kin_slope times da1/dt. */
static double kin_rates(ctx *c, const lin *L, geo_dir *g) {
  pf_sim *s = c->s;
  double rate;
  pf__input_a1(s, c->m->p.input.interp, L->t, &rate); /* also finds the segment */
  const pf_tseg *T = &s->tseg[s->seg];
  if (s->tseg_use && s->tseg_ok[s->seg]) {
    const double dx = pf__input_clamp(s, L->t) - s->t[s->seg];
    double *v[3] = {&g->kF, &g->kW1, &g->l5};
    for (int q = 1; q <= 3; q++) *v[q - 1] = T->q[1][q] + dx * (2 * T->q[2][q] + dx * 3 * T->q[3][q]);
    g->dl5_da = 0.0;
    return rate;
  }
  kin_slope(c, L, g);
  g->kF *= rate; g->kW1 *= rate; g->l5 *= rate;
  return rate;
}

/* du/dt with z_I frozen at the point L just evaluated with its state derivative dy:
 * Kp de/dt + Kd d(de_f)/dt, de/dt = dF_ref/dt - dF/dt, dF/dt = dF/dP_mu dP_mu/dt +
 * dF/da1 da1/dt (the chain of plant.c along the direction (dy, da1/dt)). Linearizes L. */
static double du_frozen(ctx *c, lin *L, const double *dy) {
  const pf_model *m = c->m;
  const pf_params *p = &m->p;
  pf__linearize(m, L);
  geo_dir g;
  const double rate = kin_rates(c, L, &g);
  const double dF = pf__tangent(c, L, SP_ALPHA1, &g, dy, NULL, NULL);
  const double de = (L->contact ? p->object.K_obj * rate : 0.0) - dF;
  const double dde = (de - dy[4]) * m->inv_Tf;
  return p->controller.Kp * de + p->controller.Kd * dde;
}

/* h0 and h1 of the header on side sigma at L (after pf__plant with dy). */
static void slide_h(ctx *c, int sigma, lin *L, const double *dy, double *h0, double *h1) {
  const double du = du_frozen(c, L, dy);
  *h0 = -sigma * du;
  *h1 = sigma * (du + c->m->p.controller.Ki * L->e);
}

pf_status pf__slide_eval(ctx *c, double t, const double *y, double *dy, const double *S,
                         double *dS, double *g) {
  const pf_model *m = c->m;
  pf_sim *s = c->s;
  lin L;
  int st = pf__plant(c, t, y, dy, g, NULL, &L);
  if (st != PF_OK) return st;
  /* the command is held at the limit: the valve follows V_lim (and its parameter) only */
  const double vl = slide_vlim(c);
  L.vref = vl;
  L.usat = c->slide;
  L.vlin = 0;
  L.active = 0;
  dy[1] = m->wn2 * (m->p.valve.K_V * vl - y[0]) - m->two_zwn * y[1];
  dy[3] = 0.0; /* z_I is algebraic: projected after the step */
  if (g) slide_h(c, c->slide, &L, dy, &g[2], &g[3]);
  return s->np ? pf__sens_rhs(c, &L, S, dS) : PF_OK;
}

int pf__slide_entry(ctx *c, double t, const double *y, double dp_tol) {
  const pf_params *p = &c->m->p;
  if (c->s->has_vref || p->controller.Ki == 0.0) return 0;
  lin L;
  double dy[NY], h0, h1;
  if (pf__plant(c, t, y, dy, NULL, NULL, &L) != PF_OK) return 0;
  int sigma;
  const double vl = nearest_limit(p, L.u, &sigma);
  slide_h(c, sigma, &L, dy, &h0, &h1);
  if (!(h0 > 0.0 && h1 > 0.0)) return 0;
  /* Near enough: the command, du away from the limit, reaches it along its own side's
   * flow (frozen outside, integrating inside; both point at the limit here) in
   * dt = du / |du/dt|. Holding V_ref = V_lim from now moves the valve pressure by at most
   * K_V du (omega_n dt)^2 / 2 in that time (the second-order valve's initial response
   * to a step); that must stay within the pressure tolerance. (z_I's projection does
   * not matter: nothing reads z_I while sliding.) */
  const double du = fabs(L.u - vl);
  const double rate = sigma * (L.u - vl) > 0.0 ? h0 : h1, dt = du / rate, wdt = p->valve.omega_n * dt;
  if (!(0.5 * p->valve.K_V * du * wdt * wdt <= dp_tol)) return 0;
  return sigma;
}

pf_status pf__freeze_jump(ctx *c, double t, const double *y, double *S) {
  const pf_model *m = c->m;
  const pf_params *p = &m->p;
  pf_sim *s = c->s;
  const double Ki = p->controller.Ki;
  lin L;
  double dy[NY];
  int st = pf__plant(c, t, y, dy, NULL, NULL, &L);
  if (st != PF_OK) return st;
  int sigma;
  const double vl = nearest_limit(p, L.u, &sigma);
  if (!(sigma * Ki * L.e > 0.0)) return PF_OK; /* integrating on both sides: no switch */
  const double du = du_frozen(c, &L, dy);
  /* crossed outwards: integrating before, frozen after (f- - f+ = e in z_I); inwards:
   * the reverse. The rate of g = u - V_lim on the side before the event: */
  const int out = sigma * (L.u - vl) > 0.0;
  const double rate = out ? du + Ki * L.e : du, fjump = out ? L.e : -L.e;
  if (!(rate != 0.0)) return PF_OK;
  if ((st = pf__geo_dirs_at(c, &L, 0)) != PF_OK) return st;
  const sp_id lim = sigma < 0 ? SP_VMIN : SP_VMAX;
  for (int j = 0; j < s->np; j++) { /* dtau/dtheta = -(dg/dtheta + grad g . S) / (grad g . f-) */
    const sp_id id = s->sp[j].id;
    double *Sj = S + NY * j;
    const double dg = pf__tangent_u(c, &L, id, id == SP_GEO ? &s->gd[j] : NULL, Sj) - (id == lim ? 1.0 : 0.0);
    Sj[3] += fjump * (-dg / rate);
  }
  return PF_OK;
}

pf_status pf__slide_project(ctx *c, double t, double *y, double *S, pf__slide_obs *o) {
  const pf_model *m = c->m;
  const pf_params *p = &m->p;
  pf_sim *s = c->s;
  const double Ki = p->controller.Ki, vl = slide_vlim(c);
  lin L;
  double dy[NY];
  int st = pf__plant(c, t, y, S ? dy : NULL, NULL, NULL, &L);
  if (st != PF_OK) return st;
  y[3] = L.y[3] = (vl - p->controller.Kp * L.e - p->controller.Kd * L.de) / Ki;
  if (o) {
    o->t = t; o->vlim = vl; o->zI = y[3]; o->e = L.e; o->side = c->slide; o->lambda = NAN; o->last = 0;
    o->u = p->controller.Kp * L.e + Ki * y[3] + p->controller.Kd * L.de;
  }
  if (!S || !s->np) return PF_OK;
  /* d/dtheta (Kp e + Ki z_I + Kd de_f) = dV_lim/dtheta: du is linear in S_zI with
   * coefficient Ki, so one correction puts each S_j on the constraint */
  pf__linearize(m, &L);
  if ((st = pf__geo_dirs_at(c, &L, 0)) != PF_OK) return st;
  const sp_id lim = c->slide < 0 ? SP_VMIN : SP_VMAX;
  for (int j = 0; j < s->np; j++) {
    const sp_id id = s->sp[j].id;
    double *Sj = S + NY * j;
    const double du = pf__tangent_u(c, &L, id, id == SP_GEO ? &s->gd[j] : NULL, Sj);
    Sj[3] += ((id == lim ? 1.0 : 0.0) - du) / Ki;
  }
  return PF_OK;
}

double pf__slide_vref(const ctx *c) { return slide_vlim(c); }
