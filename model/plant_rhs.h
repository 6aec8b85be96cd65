/*
 * plant_rhs.h: the right-hand side of the dynamic plant (docs/model.md sections 3-9) and
 * the outputs at a sample, as inline functions for the integrator (simulate.c includes
 * this, and slide.c for the sliding mode): the hot path pays no call, and the compiler
 * sees the constant arguments (no switching functions wanted, no record wanted). The derivatives for the
 * forward sensitivities stay in plant.c. Not installed, not public.
 *
 * The a1-only quantities (kF, kW1 per newton of weight, tendon length l5) come from the
 * workspace's per-sample cache, interpolated in a1 by cubic Hermite on short segments, or
 * from the closed form. The outputs at an input sample take the sample's own a1 and the
 * per-sample output cache (pf_samp), whose values are those the chain below computes
 * from the sample's l5: the same numbers by one code path.
 */
#ifndef PF_PLANT_RHS_H
#define PF_PLANT_RHS_H

#include "sim_internal.h"

#include <math.h>
#include <string.h>

/* The a1-only part at one evaluation. */
typedef struct kin_pt {
  double kF, kW1, l5, dl5_da;
} kin_pt;

/* kF, kW1, l5 (and dl5/da1 when want_rate, else 0) at a1 = a1(t) into k. */
static inline __attribute__((always_inline)) int kin_at(ctx *c, const pf_geo *geo, double t,
                                                        double a1, int want_rate, kin_pt *k) {
  pf_sim *s = c->s;
  const size_t sg = s->seg;
  k->dl5_da = 0.0;
  if (geo) {
    k->kF = geo->kF; k->kW1 = geo->kW1; k->l5 = geo->l5;
    return PF_OK;
  }
  const pf_geo *g0 = &s->geo[sg];
  const int herm = s->exact_kin ? 0 : g0->herm;
  if (herm == 1) {
    const double th = (a1 - s->a1[sg]) * g0->inv_da;
    const double(*pc)[3] = g0->pc;
    k->kF = g0->kF + th * (pc[0][0] + th * (pc[0][1] + th * pc[0][2]));
    k->kW1 = g0->kW1 + th * (pc[1][0] + th * (pc[1][1] + th * pc[1][2]));
    k->l5 = g0->l5 + th * (pc[2][0] + th * (pc[2][1] + th * pc[2][2]));
    if (want_rate) /* derivative of the same interpolant, d th/d a1 = 1/da */
      k->dl5_da = (pc[2][0] + th * (2 * pc[2][1] + th * 3 * pc[2][2])) * g0->inv_da;
    return PF_OK;
  }
  if (herm == 2) {
    k->kF = g0->kF; k->kW1 = g0->kW1; k->l5 = g0->l5;
    return PF_OK;
  }
  pf_kin kk;
  const int st = pf__kin(c->m, a1, &kk, NULL);
  if (__builtin_expect(st != PF_OK, 0)) return pf__fail_at(c, t, a1, NAN, st);
  k->kF = kk.kF; k->kW1 = kk.kW1; k->l5 = kk.l5;
  pf_kin d;
  if (want_rate && pf__kin_deriv(c->m, a1, &d)) k->dl5_da = d.l5;
  return PF_OK;
}

static inline double sat(double v, double lo, double hi) { return v < lo ? lo : (v > hi ? hi : v); }
/* sat for lo < hi (the valve's setpoint range), written as a max and a min: the same value
 * (a NaN v stays NaN) without a branch. */
static inline double sat_ordered(double v, double lo, double hi) {
  v = lo > v ? lo : v;
  return v > hi ? hi : v;
}
static inline int sat_side(double v, double lo, double hi) { return v < lo ? -1 : (v > hi ? 1 : 0); }

/* What the right-hand side is specialised on: per-run constants, so that the hot loop
 * carries no branch for an absent feature (simulate.c instantiates the stages for each
 * value; every other caller passes rhs_flags at run time, the same code). RF_VREF: a
 * replayed command (no controller output in the state derivative); RF_PID: Ki or Kd
 * nonzero (else u = Kp e, the same number as Kp e + 0 z_I + 0 de, and z_I never
 * freezes). The tendon mode costs no branch (pf__tendon_clip_lo) and is not one of them. */
enum { RF_VREF = 1, RF_PID = 2 };
static inline int rhs_flags(const pf_model *m, const pf_sim *s) {
  const pf_params *p = &m->p;
  if (s->has_vref) return RF_VREF;
  return p->controller.Ki != 0.0 || p->controller.Kd != 0.0 ? RF_PID : 0;
}

/* The state-independent links of sections 3-4 at tendon length l5: stroke, muscle length,
 * the muscle force's terms (pf__muscle_terms), r, V, 1/V, the spring force and the tendon
 * tension at zero gauge pressure A0 = F0 - Fs. Returns 0 when the muscle length is
 * outside (0, h) (then only C_att and l are set). */
typedef struct chain_pt {
  double C_att, l, Fmu0, dFmu, r, V, iV, Fs, A0;
} chain_pt;

static inline __attribute__((always_inline)) int chain_at(const pf_model *m, double l5, chain_pt *q) {
  const pf_params *p = &m->p;
  q->C_att = pf__stroke(p, l5);
  q->l = pf__muscle_length(p, q->C_att);
  if (!pf__muscle_in_domain(p, q->l)) return 0;
  q->Fmu0 = pf__muscle_terms(&m->mk, q->l, &q->dFmu, &q->r, &q->V);
  q->iV = 1.0 / q->V;
  q->Fs = pf__spring_force(p, q->C_att);
  q->A0 = q->Fmu0 - q->Fs;
  return 1;
}

/* The state-dependent algebraic chain of sections 3-5: from a1, kF, kW1, the tension at
 * zero gauge pressure A0 (chain_pt), dF_mu/dp and the state to the valve command (vin:
 * the replayed command, ignored in closed loop); fl: rhs_flags. F_mu itself is not
 * formed (pf__muscle_at(F0, dFmu, pg), where an output needs it). */
typedef struct alg_pt {
  double pg, Fx0 /* F_mu - spring force */, Fx, F, dac, Fref, e, de, u, vin, vref;
  int taut, contact, usat;
} alg_pt;

static inline __attribute__((always_inline)) void alg_at(const ctx *c, const int fl, double a1, double kF,
                                                         double kW1, double A0, double dFmu,
                                                         const double *y, double vin, alg_pt *A) {
  const pf_model *m = c->m;
  const pf_params *p = &m->p;
  A->pg = y[2] - p->environment.p_atm;
  A->Fx0 = A0 + dFmu * A->pg;
  A->Fx = pf__tendon_clip_lo(m->Fx_lo, A->Fx0);
  A->taut = p->linkage.tendon != PF_TENDON_UNILATERAL || A->Fx > 0.0; /* 0: slack side */
  A->F = kF * A->Fx + m->mg * kW1;
  A->dac = a1 - c->ac;
  A->contact = A->dac > 0.0;
  A->Fref = p->object.K_obj * (m->zero < A->dac ? A->dac : m->zero); /* contact ? dac : 0 */
  A->e = A->Fref - A->F;
  A->de = (A->e - y[4]) * m->inv_Tf;
  A->u = p->controller.Kp * A->e;
  if (fl & RF_PID) A->u += p->controller.Ki * y[3] + p->controller.Kd * A->de;
  A->vin = (fl & RF_VREF) ? vin : A->u;
  A->usat = sat_side(A->vin, p->valve.V_min, p->valve.V_max);
  A->vref = sat_ordered(A->vin, p->valve.V_min, p->valve.V_max); /* V_min < V_max (params.c) */
}

/* The first four switching functions (NG) from the chain. */
static inline __attribute__((always_inline)) void alg_switch(const pf_params *p, const alg_pt *A, double *g) {
  g[0] = p->linkage.tendon == PF_TENDON_UNILATERAL ? A->Fx0 : 1.0;
  g[1] = A->dac;
  g[2] = A->vin - p->valve.V_min;
  g[3] = A->vin - p->valve.V_max;
}

/* The record of the outputs' part (no state derivative) for the sensitivities. */
static inline void record_alg(const ctx *c, double t, double a1, double rate, const kin_pt *k,
                              const chain_pt *q, const alg_pt *A, const double *y, lin *L) {
  L->t = t; L->a1 = a1; L->rate = rate;
  memcpy(L->y, y, sizeof L->y);
  L->kF = k->kF; L->kW1 = k->kW1; L->l5 = k->l5; L->dl5_da = k->dl5_da;
  L->C_att = q->C_att; L->l = q->l; L->r = q->r; L->V = q->V;
  L->pg = A->pg; L->Fmu = pf__muscle_at(q->Fmu0, q->dFmu, A->pg); L->Fx = A->Fx; L->F = A->F;
  L->Fref = A->Fref;
  L->e = A->e; L->de = A->de; L->u = A->u; L->vref = A->vref;
  L->taut = A->taut; L->contact = A->contact; L->usat = A->usat;
  L->vlin = A->usat == 0 && !c->s->has_vref;
}

/* The domain error of a muscle length outside (0, h). */
static inline int domain_err(ctx *c, double t, double a1, double l) { return pf__fail_at(c, t, a1, l, PF_ERR_DOMAIN); }

/* The outputs (no state derivative) at input sample k into L: a1, the kinematics and a
 * replayed command are the sample's own values, not the interpolants'. */
static inline pf_status pf__plant_sample(ctx *c, size_t k, const double *y, lin *L) {
  pf_sim *s = c->s;
  const pf_geo *g = &s->geo[k];
  const kin_pt kp = {g->kF, g->kW1, g->l5, 0.0}; /* the interpolant passes through the sample */
  chain_pt q;
  if (!chain_at(c->m, kp.l5, &q)) return domain_err(c, s->t[k], s->a1[k], q.l);
  alg_pt A;
  alg_at(c, rhs_flags(c->m, s), s->a1[k], kp.kF, kp.kW1, q.A0, q.dFmu, y, s->has_vref ? s->vref[k] : 0.0, &A);
  record_alg(c, s->t[k], s->a1[k], 0.0, &kp, &q, &A, y, L);
  return PF_OK;
}

/* One pair of columns (TS_*, even) of a segment's time cubic at dx. */
static inline __attribute__((always_inline)) v2d tseg_pair(const pf_tseg *T, int j, double dx) {
  const int c = j >> 1;
  return T->q[0][c] + dx * (T->q[1][c] + dx * (T->q[2][c] + dx * T->q[3][c]));
}

/* plant_core's part after the a1-only quantities (a1, k, A0, dFmu, iV; q when L or on the
 * a1 path): the chain, the record, the state derivative. cubic: a constant at each call
 * (1: the time cubic's values, no volume change term), so that the cubic path carries no
 * test of the a1 path's options. */
static inline __attribute__((always_inline)) int plant_tail(ctx *c, const int fl, const int cubic, double t,
                                                            const double *y, double *dy, double *g, lin *L,
                                                            double a1, double rate, const kin_pt *k,
                                                            const chain_pt *q, double A0, double dFmu,
                                                            double iV) {
  const pf_model *m = c->m;
  const pf_params *p = &m->p;
  pf_sim *s = c->s;
  alg_pt A;
  alg_at(c, fl, a1, k->kF, k->kW1, A0, dFmu, y, (fl & RF_VREF) ? pf__input_vref(s, t) : 0.0, &A);
  if (L) record_alg(c, t, a1, rate, k, q, &A, y, L);
  if (!dy) return PF_OK;
  c->nrhs++;
  dy[0] = y[1];
  dy[1] = m->wn2 * (p->valve.K_V * A.vref - y[0]) - m->two_zwn * y[1];
  const double P1 = sat(y[0], 0.0, m->p1_max) + p->environment.p_atm;
  double x; /* the ratio the flow used: downstream over upstream */
  const double G = pf__flow_x(&m->fk, P1, y[2], &x);
  if (g) {
    alg_switch(p, &A, g);
    g[4] = y[0];
    g[5] = y[0] - m->p1_max;
    g[6] = x - m->fk.x_lam;
  }
  const int vc = !cubic && p->muscle.volume_change;
  double dV_dt = 0.0;
  if (vc) dV_dt = pf__muscle_dV_dl(&m->mk, q->l) * k->dl5_da * rate; /* dV/dl dl/da1 da1/dt */
  dy[2] = pf__pressure_rate_iv(m->RT, vc, G, iV, y[2], dV_dt);
  int active = 0; /* z_I integrates: closed loop, not frozen at a valve limit */
  if (!(fl & RF_VREF)) {
    const double Ki = p->controller.Ki;
    active = !(fl & RF_PID) ||
             !((A.u > p->valve.V_max && Ki * A.e > 0) || (A.u < p->valve.V_min && Ki * A.e < 0));
  }
  dy[3] = active ? A.e : 0.0;
  dy[4] = A.de;
  if (L) {
    L->p1clamp = sat_side(y[0], 0.0, m->p1_max);
    L->P1 = P1;
    L->G = G;
    L->volterm = vc ? y[2] * dV_dt * iV : 0.0; /* for the tangent */
    L->active = active;
  }
  return PF_OK;
}

/* The right-hand side at (t, y): dy (may be NULL: outputs only), the NG switching functions
 * into g (may be NULL; with dy only) and, when L != NULL, the record of everything used
 * (pf__plant, for the sensitivities). pf__plant and pf__rhs (L = NULL: the compiler drops
 * the record) are this one function, so both give the same numbers; fl = rhs_flags (a
 * constant in the integrator's stages). geo supplies the a1-only part at a sample time
 * (NULL: from the segment's time cubic, or the interpolant and kin_at). */
static inline __attribute__((always_inline)) int plant_core(ctx *c, const int fl, double t, const double *y,
                                                            double *dy, double *g, const pf_geo *geo,
                                                            lin *L) {
  const pf_model *m = c->m;
  const pf_params *p = &m->p;
  pf_sim *s = c->s;
  double rate = 0.0;
  kin_pt k;
  chain_pt q;
  if (s->tseg_use && !geo) { /* the segment's time cubic (tseg_use implies no volume change) */
    double tc;
    const size_t i = pf__seg_at(s, t, &tc);
    if (s->tseg_ok[i]) {
      const pf_tseg *T = &s->tseg[i];
      const double dx = tc - s->t[i];
      const v2d v0 = tseg_pair(T, TS_A1, dx), v1 = tseg_pair(T, TS_KW1, dx), v2 = tseg_pair(T, TS_DFMU, dx);
      k.kF = v0[1]; k.kW1 = v1[0];
      if (L) { /* the record's lengths (no domain check here: tseg_fill bounded l) */
        k.dl5_da = 0.0;
        k.l5 = tseg_pair(T, TS_L5, dx)[0];
        if (!chain_at(m, k.l5, &q)) return domain_err(c, t, v0[0], q.l);
      }
      return plant_tail(c, fl, 1, t, y, dy, g, L, v0[0], rate, &k, &q, v1[1], v2[0], v2[1]);
    }
  }
  const double a1 = pf__input_a1(s, p->input.interp, t, dy && p->muscle.volume_change ? &rate : NULL);
  const int st = kin_at(c, geo, t, a1, dy && p->muscle.volume_change, &k);
  if (st != PF_OK) return st;
  if (!chain_at(m, k.l5, &q)) return domain_err(c, t, a1, q.l);
  return plant_tail(c, fl, 0, t, y, dy, g, L, a1, rate, &k, &q, q.A0, q.dFmu, q.iV);
}

/* Outputs and state derivative at (t, y) with the record L (see plant_core). dy and g may
 * be NULL. PF_OK or a status recorded in c. */
static inline pf_status pf__plant(ctx *c, double t, const double *y, double *dy, double *g,
                                  const pf_geo *geo, lin *L) {
  return plant_core(c, rhs_flags(c->m, c->s), t, y, dy, g, geo, L);
}

/* The state derivative alone (the same numbers as pf__plant) and, when g != NULL, the NG
 * switching functions: the integrator's hot path without sensitivities, specialised on
 * fl = rhs_flags (a constant there). */
static inline __attribute__((always_inline)) pf_status pf__rhs(ctx *c, const int fl, double t, const double *y,
                                                               double *dy, double *g) {
  return plant_core(c, fl, t, y, dy, g, NULL, NULL);
}

#endif
