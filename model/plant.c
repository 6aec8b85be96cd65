/*
 * plant.c: the derivatives of the right-hand side of the dynamic plant (docs/model.md
 * sections 3-9) for the forward sensitivities.
 *
 * pf__plant (inline, plant_rhs.h) evaluates the outputs (F, F_ref, e, V_ref, ...) and the
 * state derivative at one time, recording what it used in a `lin` record. pf__linearize
 * adds the partial derivatives along the chain of equations (muscle force w.r.t.
 * pressure and length, flow w.r.t. both pressures); pf__tangent then propagates one direction (dy, dtheta)
 * through the same chain: df = df/dy dy + df/dtheta dtheta, derived by hand equation by
 * equation (tests/model/test_sens.c checks every entry against central differences). At
 * a kink the derivative of the branch the state is on is taken.
 *
 * The a1-only quantities (kF, kW1 per newton of weight, tendon length l5) come from the
 * workspace's per-sample cache (plant_rhs.h). Their derivatives with respect to the
 * linkage dimensions are central differences of the closed form (pf__geo_dirs): the kinematics are an algebraic,
 * smooth function of the dimensions, and a relative step of 4e-6 balances truncation and
 * rounding at about 1e-10 relative.
 */
#include "sim_internal.h"

#include <math.h>
#include <string.h>

/* Central-difference step for the cached a1-derivatives: truncation (da^2/6 g''') and
 * rounding (eps/da) are both ~1e-11 relative at 1e-5 rad. */
#define PF_GEO_DA 1e-5

int pf__kin_deriv(const pf_model *m, double a1, pf_kin *d) {
  pf_kin kp, km;
  if (pf__kin(m, a1 + PF_GEO_DA, &kp, NULL) != PF_OK || pf__kin(m, a1 - PF_GEO_DA, &km, NULL) != PF_OK)
    return 0;
  d->kF = (kp.kF - km.kF) / (2 * PF_GEO_DA);
  d->kW1 = (kp.kW1 - km.kW1) / (2 * PF_GEO_DA);
  d->l5 = (kp.l5 - km.l5) / (2 * PF_GEO_DA);
  return 1;
}

/* The cached analytic a1-derivatives at sample i exist (fill_geo computes them). */
static int geo_deriv(const pf_sim *s, size_t i) { return s->geo[i].dstate == 1; }

void pf__alpha_dir(const pf_model *m, pf_sim *s, size_t k, geo_dir *g) {
  g->dl5_da = 0.0;
  if (geo_deriv(s, k)) {
    g->kF = s->geo[k].dkF; g->kW1 = s->geo[k].dkW1; g->l5 = s->geo[k].dl5;
    return;
  }
  /* at the edge of the assemblable range: the one-sided difference that exists */
  const pf_geo *g0 = &s->geo[k];
  pf_kin kn;
  g->kF = g->kW1 = g->l5 = 0.0;
  for (int side = 1; side >= -1; side -= 2)
    if (pf__kin(m, s->a1[k] + side * PF_GEO_DA, &kn, NULL) == PF_OK) {
      g->kF = side * (kn.kF - g0->kF) / PF_GEO_DA;
      g->kW1 = side * (kn.kW1 - g0->kW1) / PF_GEO_DA;
      g->l5 = side * (kn.l5 - g0->l5) / PF_GEO_DA;
      return;
    }
}


double pf__dFmu_dpg(const pf_model *m, double l) {
  double d;
  pf__muscle_terms(&m->mk, l, &d, NULL, NULL);
  return d;
}

/* The coefficients of the state part of every tangent (from the partials in L). */
static void lin_coefficients(const pf_model *m, lin *L) {
  const double RTV = m->RT / L->V;
  L->cF = L->taut ? L->kF * L->dFmu_dpg : 0.0;
  L->wKl = L->vlin ? m->wn2 * m->p.valve.K_V : 0.0;
  L->a20 = L->p1clamp == 0 ? RTV * L->dG_dP1 : 0.0;
  L->a22 = RTV * L->dG_dPmu;
  if (m->p.muscle.volume_change) L->a22 -= L->dV_dl * L->dl5_da * L->rate / L->V;
}

void pf__linearize(const pf_model *m, lin *L) {
  const pf_params *p = &m->p;
  const double l = L->l, pg = L->pg, i2 = m->mk.inv_2pin, i4 = m->mk.inv_4pin2, in = m->mk.inv_n;
  L->s2 = m->mk.h2sq - l * l;
  L->s = sqrt(L->s2);
  /* F_mu = -pg s2 i4 + El + Qp - QE1 + QE2 (the terms of pf__muscle_force) */
  L->El = m->mk.elastic0 * (l - p->muscle.l_i);
  L->Qp = l * l * in * pg * i2;
  L->QE1 = l * l * in * m->mk.Esi_ri * i2;
  L->QE2 = l * l * in * m->mk.Esi_ri * p->muscle.r_i / L->s;
  L->dFmu_dpg = pf__dFmu_dpg(m, l);
  L->dFmu_dl = 2 * l * pg * i4 + m->mk.elastic0 + (2 / l) * (L->Qp - L->QE1) + L->QE2 * (2 / l + l / L->s2);
  L->dV_dl = pf__muscle_dV_dl(&m->mk, l);
  /* ISO 6358 flow: G = sgn rho0 C up phi(dn/up) */
  const double P1 = L->P1, Pmu = L->y[2];
  L->fwd = P1 >= Pmu;
  L->up = L->fwd ? P1 : Pmu;
  const double dn = L->fwd ? Pmu : P1;
  L->flowing = L->up > 0.0;
  L->dG_dP1 = L->dG_dPmu = 0.0;
  lin_coefficients(m, L);
  if (!L->flowing) return;
  const double x = L->x = dn / L->up, b = p->flow.b;
  if (x <= b) {
    L->branch = 0; L->phi = 1.0; L->dphi = 0.0;
  } else if (x <= p->flow.laminar_ratio) {
    const double z = (x - b) * m->fk.inv_1mb;
    L->branch = 1; L->phi = sqrt(1.0 - z * z); L->dphi = -z * m->fk.inv_1mb / L->phi;
  } else {
    L->branch = 2; L->phi = m->fk.lam_slope * (1.0 - x); L->dphi = -m->fk.lam_slope;
  }
  const double k = m->fk.rho0_C;
  const double dGup = k * (L->phi - x * L->dphi), dGdn = k * L->dphi;
  L->dG_dP1 = L->fwd ? dGup : -dGdn;
  L->dG_dPmu = L->fwd ? dGdn : -dGup;
  lin_coefficients(m, L);
}

/* Direct partial of F_mu (at fixed l and pg) with respect to a muscle parameter. */
static double dFmu_direct(const pf_model *m, const lin *L, sp_id id) {
  const pf_params *p = &m->p;
  const double n = p->muscle.n_i, A = -L->pg * L->s2 * m->mk.inv_4pin2;
  switch (id) {
  case SP_E: return (L->El - L->QE1 + L->QE2) / p->muscle.E;   /* E and s_i enter as E s_i */
  case SP_SI: return (L->El - L->QE1 + L->QE2) / p->muscle.s_i;
  case SP_RI: return (L->El + L->QE1) / p->muscle.r_i;          /* El ~ r_i, QE1 ~ 1/r_i */
  case SP_LI: return -m->mk.elastic0 * L->l / p->muscle.l_i;
  case SP_NI: return (-2 * (A + L->Qp - L->QE1) - L->QE2) / n; /* ~n^-2 and QE2 ~ n^-1 */
  case SP_H: return -2 * p->muscle.h * L->pg * m->mk.inv_4pin2 - L->QE2 * p->muscle.h / L->s2;
  default: return 0.0;
  }
}

/* Direct partial of the flow G (at fixed pressures) with respect to a flow parameter. */
static double dG_direct(const pf_model *m, const lin *L, sp_id id) {
  const pf_params *p = &m->p;
  if (!L->flowing) return 0.0;
  const double sgn_up = L->fwd ? L->up : -L->up, k = m->fk.rho0_C;
  const double b = p->flow.b, xl = p->flow.laminar_ratio, omb = 1.0 - b;
  const double phi_lam = m->fk.lam_slope * (1.0 - xl); /* phi(x_lam) */
  switch (id) {
  case SP_RHO0: return p->flow.C * sgn_up * L->phi;
  case SP_C: return p->environment.rho0 * sgn_up * L->phi;
  case SP_B: {
    double dphi_db = 0.0;
    if (L->branch == 1) {
      const double z = (L->x - b) / omb;
      dphi_db = -z / L->phi * (L->x - 1.0) / (omb * omb);
    } else if (L->branch == 2) {
      const double zl = (xl - b) / omb;
      dphi_db = (1.0 - L->x) / (1.0 - xl) * (-zl / phi_lam * (xl - 1.0) / (omb * omb));
    }
    return k * sgn_up * dphi_db;
  }
  case SP_XL: {
    if (L->branch != 2) return 0.0;
    const double zl = (xl - b) / omb, dphil = -zl / (phi_lam * omb);
    const double dslope = (dphil * (1.0 - xl) + phi_lam) / ((1.0 - xl) * (1.0 - xl));
    return k * sgn_up * dslope * (1.0 - L->x);
  }
  default: return 0.0;
  }
}

/* What one direction adds at fixed state (S = 0): its direct change of F and F_ref, of the
 * controller output u and the filtered error's rate, and of the rates of q1 and P_mu.
 * With these six numbers every direction runs through the same chain (pf__tangent). */
typedef struct tan_direct {
  double dF, dFref, du, dde, df1, df2;
} tan_direct;

#define IS(x) (id == (x) ? 1.0 : 0.0)

/* The direct terms of any parameter (and of the alpha_1 / linkage directions g): the
 * chain of equations with S = 0, derived equation by equation; rates = 0: those of F and
 * F_ref only (an output's sensitivity). */
static void direct_any(const ctx *c, const lin *L, sp_id id, const geo_dir *g, int rates, tan_direct *d) {
  const pf_model *m = c->m;
  const pf_params *p = &m->p;
  /* geometry and lengths: C_att = l5max - l5 + C_att1, l = l0 - C_att */
  const double dCatt = IS(SP_L5MAX) + IS(SP_CATT1) - g->l5;
  const double dl = IS(SP_L0) - dCatt;
  const double dFmu = -L->dFmu_dpg * IS(SP_PATM) + L->dFmu_dl * dl + dFmu_direct(m, L, id);
  const double dFm = p->spring.k_m * dCatt + IS(SP_KM) * L->C_att + IS(SP_FM0);
  const double dFx = L->taut ? dFmu - dFm : 0.0;
  const double dmg = IS(SP_MC) * p->environment.g + IS(SP_G) * p->linkage.m_c;
  d->dF = g->kF * L->Fx + L->kF * dFx + dmg * L->kW1 + m->mg * g->kW1;
  d->dFref = IS(SP_KOBJ) * fmax(0.0, L->a1 - c->ac) - (L->contact ? IS(SP_AC) * p->object.K_obj : 0.0);
  if (!rates) return;
  const double iT = m->inv_Tf;
  d->dde = -IS(SP_TF) * (L->e - L->y[4]) * iT * iT;
  d->du = IS(SP_KP) * L->e + IS(SP_KI) * L->y[3] + IS(SP_KD) * L->de;
  /* a saturated (or replayed) command moves only with its limit */
  const double dv_sat = L->vlin ? 0.0 : (L->usat < 0 ? IS(SP_VMIN) : (L->usat > 0 ? IS(SP_VMAX) : 0.0));
  const double wn = p->valve.omega_n, zeta = p->valve.zeta, KV = p->valve.K_V;
  const double dwn2 = IS(SP_WN) * 2 * wn, d2zwn = 2 * (IS(SP_ZETA) * wn + IS(SP_WN) * zeta);
  d->df1 = dwn2 * (KV * L->vref - L->y[0]) + m->wn2 * (IS(SP_KV) * L->vref + KV * dv_sat) - d2zwn * L->y[1];
  double dP1 = L->p1clamp > 0 ? IS(SP_KV) * p->valve.V_max + IS(SP_VMAX) * KV : 0.0;
  dP1 += IS(SP_PATM);
  const double dG = L->dG_dP1 * dP1 + dG_direct(m, L, id);
  const double V = L->V, n = p->muscle.n_i, h = p->muscle.h;
  const double dV = L->dV_dl * dl + IS(SP_H) * 2 * h * L->l * m->mk.inv_4pin2 - IS(SP_NI) * 2 * V / n;
  const double dRT = IS(SP_R) * p->environment.T + IS(SP_T) * p->environment.R;
  double dP = (dRT * L->G + m->RT * dG) / V - m->RT * L->G * dV / (V * V);
  if (p->muscle.volume_change) { /* W = P dV_dl dl5_da rate / V */
    const double ddVdl = -6 * L->l * m->mk.inv_4pin2 * dl + IS(SP_H) * 2 * h * m->mk.inv_4pin2 -
                         IS(SP_NI) * 2 * L->dV_dl / n;
    const double P = L->y[2];
    dP -= (P * ddVdl * L->dl5_da + P * L->dV_dl * g->dl5_da) * L->rate / V - L->volterm * dV / V;
  }
  d->df2 = dP;
}

/* The direct terms: the parameters a fit usually frees by their few nonzero terms (the
 * same numbers as direct_any, which takes every other one). */
static void direct_terms(const ctx *c, const lin *L, sp_id id, const geo_dir *g, int rates, tan_direct *d) {
  const pf_model *m = c->m;
  const pf_params *p = &m->p;
  d->dF = d->dFref = d->du = d->dde = d->df1 = d->df2 = 0.0;
  if (g) {
    direct_any(c, L, id, g, rates, d);
    return;
  }
  switch (id) {
  case SP_NONE: return;
  case SP_E: case SP_SI: case SP_RI: case SP_LI: /* the muscle force alone */
    d->dF = L->taut ? L->kF * dFmu_direct(m, L, id) : 0.0;
    return;
  case SP_NI: { /* the muscle force and its volume V ~ 1/n */
    d->dF = L->taut ? L->kF * dFmu_direct(m, L, id) : 0.0;
    const double V = L->V, n = p->muscle.n_i, dV = -2 * V / n;
    d->df2 = -m->RT * L->G * dV / (V * V);
    if (p->muscle.volume_change)
      d->df2 -= (L->y[2] * (-2 * L->dV_dl / n) * L->dl5_da) * L->rate / V - L->volterm * dV / V;
    return;
  }
  case SP_ZETA: d->df1 = -2 * p->valve.omega_n * L->y[1]; return;
  case SP_WN:
    d->df1 = 2 * p->valve.omega_n * (p->valve.K_V * L->vref - L->y[0]) - 2 * p->valve.zeta * L->y[1];
    return;
  case SP_C: case SP_B: case SP_XL: case SP_RHO0: /* the flow alone */
    d->df2 = m->RT * dG_direct(m, L, id) / L->V;
    return;
  default: {
    static const geo_dir g0 = {0, 0, 0, 0};
    direct_any(c, L, id, &g0, rates, d);
  }
  }
}

#undef IS

/* The controller output's derivative along a direction with error derivative de and
 * filtered-derivative rate dde. */
static inline double tangent_du(const pf_params *p, const tan_direct *d, const double *S, double de,
                                double dde) {
  return p->controller.Kp * de + p->controller.Ki * S[3] + p->controller.Kd * dde + d->du;
}

/* One direction through the chain: the state part through the coefficients pf__linearize
 * computed once for all directions (F moves with P_mu only, the flow with p1 and P_mu),
 * plus the direction's direct terms. */
static inline __attribute__((always_inline)) double tangent(const ctx *c, const lin *L, sp_id id,
                                                            const geo_dir *g, const double *S,
                                                            double *df, double *de_out) {
  const pf_model *m = c->m;
  const pf_params *p = &m->p;
  tan_direct d;
  direct_terms(c, L, id, g, df != NULL, &d);
  const double dF = L->cF * S[2] + d.dF;
  const double de = d.dFref - dF;
  if (de_out) *de_out = de;
  if (!df) return dF;
  const double dde = (de - S[4]) * m->inv_Tf + d.dde;
  const double du = tangent_du(p, &d, S, de, dde);
  df[0] = S[1];
  df[1] = L->wKl * du - m->wn2 * S[0] - m->two_zwn * S[1] + d.df1;
  df[2] = L->a20 * S[0] + L->a22 * S[2] + d.df2;
  df[3] = L->active ? de : 0.0;
  df[4] = dde;
  return dF;
}

double pf__tangent(const ctx *c, const lin *L, sp_id id, const geo_dir *g, const double *S,
                   double *df, double *de_out) {
  static const double zero[NY] = {0};
  return tangent(c, L, id, g, S ? S : zero, df, de_out);
}

double pf__tangent_u(const ctx *c, const lin *L, sp_id id, const geo_dir *g, const double *S) {
  tan_direct d;
  direct_terms(c, L, id, g, 1, &d);
  const double de = d.dFref - (L->cF * S[2] + d.dF);
  return tangent_du(&c->m->p, &d, S, de, (de - S[4]) * c->m->inv_Tf + d.dde);
}

void pf__tangents(const ctx *c, const lin *L, const double *restrict S, double *restrict dS,
                  double *restrict dF) {
  const pf_sim *s = c->s;
  for (int j = 0; j < s->np; j++) {
    const sp_id id = s->sp[j].id;
    const double f = tangent(c, L, id, id == SP_GEO ? &s->gd[j] : NULL, S + NY * j,
                             dS ? dS + NY * j : NULL, NULL);
    if (dF) dF[j] = f;
  }
}

pf_status pf__geo_dirs(const pf_model *m, pf_sim *s, double a1, int need_rate) {
  for (int j = 0; j < s->np; j++) {
    if (s->sp[j].id != SP_GEO) continue;
    const pf_model *mm = &s->mgeo[2 * j], *mp = &s->mgeo[2 * j + 1];
    pf_kin km, kp;
    int st = pf__kin(mm, a1, &km, NULL);
    if (st == PF_OK) st = pf__kin(mp, a1, &kp, NULL);
    if (st != PF_OK) return st;
    const double h2 = 2 * s->geo_h[j];
    geo_dir *g = &s->gd[j];
    g->kF = (kp.kF - km.kF) / h2;
    g->kW1 = (kp.kW1 - km.kW1) / h2;
    g->l5 = (kp.l5 - km.l5) / h2;
    g->dl5_da = 0.0;
    if (need_rate) {
      pf_kin dm, dp;
      if (pf__kin_deriv(mm, a1, &dm) && pf__kin_deriv(mp, a1, &dp)) g->dl5_da = (dp.l5 - dm.l5) / h2;
    }
  }
  (void)m;
  return PF_OK;
}

pf_status pf__sens_rhs(ctx *c, lin *L, const double *S, double *dS) {
  pf__linearize(c->m, L);
  const pf_status st = pf__geo_dirs_at(c, L, c->m->p.muscle.volume_change);
  if (st == PF_OK) pf__tangents(c, L, S, dS, NULL);
  return st;
}
