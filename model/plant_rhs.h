/*
 * plant_rhs.h: the right-hand side of the dynamic plant (docs/model.md sections 3-9) and
 * the outputs at a sample, as inline functions for the integrator (simulate.c includes
 * this, and slide.c for the sliding mode): the hot path pays no call, and the compiler sees the constant
 * arguments (no switching functions wanted, no record escaping). The derivatives for the
 * forward sensitivities stay in plant.c. Not installed, not public.
 *
 * The a1-only quantities (kF, kW1 per newton of weight, tendon length l5) come from the
 * workspace's per-sample cache, interpolated in a1 by cubic Hermite on short segments, or
 * from the closed form.
 */
#ifndef PF_PLANT_RHS_H
#define PF_PLANT_RHS_H

#include "sim_internal.h"

#include <math.h>
#include <string.h>

/* kF, kW1, l5 (and dl5/da1 when want_rate) at a1 = a1(t) into L. */
static inline __attribute__((always_inline)) int kin_at(ctx *c, const pf_geo *geo, int want_rate, lin *L) {
  const pf_model *m = c->m;
  pf_sim *s = c->s;
  const double a1 = L->a1;
  const size_t sg = s->seg;
  L->dl5_da = 0.0;
  if (geo) {
    L->kF = geo->kF; L->kW1 = geo->kW1; L->l5 = geo->l5;
    return PF_OK;
  }
  const pf_geo *g0 = &s->geo[sg];
  if (!s->exact_kin && g0->herm == 2) {
    L->kF = g0->kF; L->kW1 = g0->kW1; L->l5 = g0->l5;
    return PF_OK;
  }
  if (!s->exact_kin && g0->herm == 1) {
    const double th = (a1 - s->a1[sg]) * g0->inv_da;
    const double(*pc)[3] = g0->pc;
    L->kF = g0->kF + th * (pc[0][0] + th * (pc[0][1] + th * pc[0][2]));
    L->kW1 = g0->kW1 + th * (pc[1][0] + th * (pc[1][1] + th * pc[1][2]));
    L->l5 = g0->l5 + th * (pc[2][0] + th * (pc[2][1] + th * pc[2][2]));
    if (want_rate) /* derivative of the same interpolant, d th/d a1 = 1/da */
      L->dl5_da = (pc[2][0] + th * (2 * pc[2][1] + th * 3 * pc[2][2])) * g0->inv_da;
    return PF_OK;
  }
  pf_kin k;
  const int st = pf__kin(m, a1, &k, NULL);
  if (st != PF_OK) {
    c->err_t = L->t; c->err_a1 = a1; c->err_what = st;
    return st;
  }
  L->kF = k.kF; L->kW1 = k.kW1; L->l5 = k.l5;
  pf_kin d;
  if (want_rate && pf__kin_deriv(m, a1, &d)) L->dl5_da = d.l5;
  return PF_OK;
}

static inline double sat(double v, double lo, double hi) { return v < lo ? lo : (v > hi ? hi : v); }
static inline int sat_side(double v, double lo, double hi) { return v < lo ? -1 : (v > hi ? 1 : 0); }

/* The algebraic chain of docs/model.md sections 3-5 from L's a1, kF, kW1, l5 and the
 * state y to the valve command (vin: the replayed command, ignored in closed loop): the
 * outputs at a sample and the first half of the right-hand side. */
static inline __attribute__((always_inline)) int plant_alg(ctx *c, const double *y, double vin, lin *L) {
  const pf_model *m = c->m;
  const pf_params *p = &m->p;
  memcpy(L->y, y, sizeof L->y);
  L->C_att = pf__stroke(p, L->l5);
  const double l = L->l = pf__muscle_length(p, L->C_att);
  if (!(l > 0.0 && l < p->muscle.h)) {
    c->err_t = L->t; c->err_a1 = L->a1; c->err_l = l; c->err_what = PF_ERR_DOMAIN;
    return PF_ERR_DOMAIN;
  }
  L->pg = y[2] - p->environment.p_atm;
  L->Fmu = pf__muscle_force(m, l, L->pg, &L->r, &L->V);
  L->Fx = pf__tendon_tension(p, L->Fmu, L->C_att);
  L->g[0] = p->linkage.tendon == PF_TENDON_UNILATERAL ? L->Fmu - pf__spring_force(p, L->C_att) : 1.0;
  L->taut = p->linkage.tendon != PF_TENDON_UNILATERAL || L->Fx > 0.0; /* 0: slack side */
  L->F = L->kF * L->Fx + m->mg * L->kW1;
  const double dac = L->a1 - c->ac;
  L->g[1] = dac;
  L->contact = dac > 0.0;
  L->Fref = p->object.K_obj * (L->contact ? dac : 0.0);
  L->e = L->Fref - L->F;
  L->de = (L->e - y[4]) * m->inv_Tf;
  L->u = p->controller.Kp * L->e + p->controller.Ki * y[3] + p->controller.Kd * L->de;
  if (!c->s->has_vref) vin = L->u;
  L->usat = sat_side(vin, p->valve.V_min, p->valve.V_max);
  L->vlin = L->usat == 0 && !c->s->has_vref;
  L->g[2] = vin - p->valve.V_min;
  L->g[3] = vin - p->valve.V_max;
  L->vref = sat(vin, p->valve.V_min, p->valve.V_max);
  return PF_OK;
}

/* The outputs (no state derivative) at input sample k: a1, the kinematics and a replayed
 * command are the sample's own values, not the interpolants'. */
static inline pf_status pf__plant_sample(ctx *c, size_t k, const double *y, lin *L) {
  pf_sim *s = c->s;
  const pf_geo *g = &s->geo[k];
  L->t = s->t[k];
  L->rate = 0.0;
  L->a1 = s->a1[k]; /* the interpolant passes through the sample */
  L->dl5_da = 0.0;
  L->kF = g->kF; L->kW1 = g->kW1; L->l5 = g->l5;
  return plant_alg(c, y, s->has_vref ? s->vref[k] : 0.0, L);
}

/* The right-hand side: pf__plant (the record L escapes, for the sensitivities) and
 * pf__rhs (a local record: the compiler drops the stores nobody reads) are this one
 * function, so both give the same numbers. */
static inline __attribute__((always_inline)) int plant_core(ctx *c, double t, const double *y,
                                                            double *dy, const pf_geo *geo, lin *L) {
  const pf_model *m = c->m;
  const pf_params *p = &m->p;
  pf_sim *s = c->s;
  const int vc = p->muscle.volume_change && dy;
  L->t = t;
  L->rate = 0.0;
  L->a1 = pf__input_a1(s, p->input.interp, t, vc ? &L->rate : NULL);
  int st = kin_at(c, geo, vc, L);
  if (st != PF_OK) return st;
  if ((st = plant_alg(c, y, s->has_vref ? pf__input_vref(s, t) : 0.0, L)) != PF_OK) return st;
  if (!dy) return PF_OK;
  c->nrhs++;
  dy[0] = y[1];
  dy[1] = m->wn2 * (p->valve.K_V * L->vref - y[0]) - m->two_zwn * y[1];
  L->p1clamp = sat_side(y[0], 0.0, m->p1_max);
  L->P1 = sat(y[0], 0.0, m->p1_max) + p->environment.p_atm;
  double x; /* the ratio the flow used: downstream over upstream */
  L->G = pf__flow_x(&m->fk, L->P1, y[2], &x);
  L->g[4] = y[0];
  L->g[5] = y[0] - m->p1_max;
  L->g[6] = x - m->fk.x_lam;
  double dV_dt = 0.0;
  L->volterm = 0.0;
  if (vc) { /* dV/dl dl/da1 da1/dt; volterm for the tangent */
    dV_dt = pf__muscle_dV_dl(&m->mk, L->l) * L->dl5_da * L->rate;
    L->volterm = y[2] * dV_dt / L->V;
  }
  dy[2] = pf__pressure_rate(m->RT, vc, L->G, L->V, y[2], dV_dt);
  const double Ki = p->controller.Ki;
  const int frozen = (L->u > p->valve.V_max && Ki * L->e > 0) || (L->u < p->valve.V_min && Ki * L->e < 0);
  L->active = !(frozen || s->has_vref);
  dy[3] = L->active ? L->e : 0.0;
  dy[4] = L->de;
  return PF_OK;
}

/* Outputs and state derivative at (t, y). dy may be NULL (outputs only). geo supplies the
 * a1-only part at a sample time (NULL: from the interpolant or the closed form). L is
 * filled with what was used. PF_OK or a status recorded in c. */
static inline pf_status pf__plant(ctx *c, double t, const double *y, double *dy, const pf_geo *geo, lin *L) {
  return plant_core(c, t, y, dy, geo, L);
}

/* The state derivative alone (the same numbers as pf__plant) and, when g != NULL, the NG
 * switching functions: the integrator's hot path without sensitivities. */
static inline __attribute__((always_inline)) pf_status pf__rhs(ctx *c, double t, const double *y, double *dy, double *g) {
  lin L;
  const int st = plant_core(c, t, y, dy, NULL, &L);
  if (st == PF_OK && g) memcpy(g, L.g, sizeof L.g);
  return st;
}

#endif
