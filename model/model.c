/*
 * model.c: the immutable pf_model and the algebraic part of the plant (docs/model.md sections
 * 1-4 and 7): closed-form four-bar pose with the assembly-mode rule, the 3x3 coupler
 * statics, muscle geometry and force (n_i-corrected eq. 14), and the bidirectional
 * ISO 6358 flow with its laminar branch. Everything here is a pure function of the
 * model and its arguments, so a model may be shared by any number of threads.
 */
#include "model_internal.h"
#include "pf_math.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>


static double cross2(const double a[2], const double b[2]) { return a[0] * b[1] - a[1] * b[0]; }
static double dot2(const double a[2], const double b[2]) { return a[0] * b[0] + a[1] * b[1]; }

/* The vectors of docs/model.md section 1 at one a1. */
typedef struct lgeo {
  double ua[2], A[2], B[2], u1[2], u[2], n[2], w[2], X1[2], ub[2], l5;
} lgeo;

/* Closed-form positions: B is the intersection of the circle (O2, l1) with the circle
 * (A, c), c = |A - B| = hypot(l2, h2), on the side the assembly mode selects.
 * PF_ERR_ASSEMBLY where the circles do not meet. */
static int linkage_geo(const pf_params *p, double a1, lgeo *g) {
  const double l1 = p->linkage.l1, l2 = p->linkage.l2, h2 = p->linkage.h2, h0 = p->linkage.h0;
  const double c2 = l2 * l2 + h2 * h2;
  g->ua[0] = cos(a1);
  g->ua[1] = sin(a1);
  g->A[0] = p->linkage.l4 * g->ua[0];
  g->A[1] = p->linkage.l4 * g->ua[1];
  const double dx = g->A[0], dy = g->A[1] - h0;
  const double D2 = dx * dx + dy * dy, D = sqrt(D2);
  const double a = (l1 * l1 - c2 + D2) / (2.0 * D);
  const double hh2 = l1 * l1 - a * a;
  if (!(hh2 >= 0.0) || !(D > 0.0) || !(c2 > 0.0)) return PF_ERR_ASSEMBLY;
  const double hh = sqrt(hh2);
  const double ex = dx / D, ey = dy / D; /* unit O2 -> A; its normal is (-ey, ex) */
  /* cross(B - O2, A - B) = -s hh D for B = M + s hh n: assembly +1 needs s = -1. */
  const double s = -p->linkage.assembly;
  g->B[0] = a * ex - s * hh * ey;
  g->B[1] = h0 + a * ey + s * hh * ex;
  /* A - B = R(u2) with R = [[l2, -h2], [h2, l2]]: invert the 2x2 rotation-scale. */
  g->w[0] = g->A[0] - g->B[0];
  g->w[1] = g->A[1] - g->B[1];
  g->u[0] = (l2 * g->w[0] + h2 * g->w[1]) / c2;
  g->u[1] = (-h2 * g->w[0] + l2 * g->w[1]) / c2;
  g->n[0] = -g->u[1];
  g->n[1] = g->u[0];
  g->u1[0] = g->B[0] / l1;
  g->u1[1] = (g->B[1] - h0) / l1;
  const double hx1 = p->linkage.hx1;
  g->X1[0] = g->B[0] + l2 * g->u[0] - hx1 * g->n[0];
  g->X1[1] = g->B[1] + l2 * g->u[1] - hx1 * g->n[1];
  g->l5 = pf_tendon_length(p, g->X1, NULL);
  g->ub[0] = g->X1[0] / g->l5;
  g->ub[1] = (g->X1[1] + p->linkage.hx) / g->l5;
  return PF_OK;
}

/* Inputs of the coupler statics: unit vectors u1 (link 1), ua (rocker), n2, ub (tendon),
 * offsets from B of A, P, X1, G (m), and l1 (m, the scale of the singularity test). */
typedef struct statics_in {
  double u1[2], ua[2], n[2], ub[2], rA[2], rP[2], rX1[2], rG[2], l1;
} statics_in;

static void statics_from_geo(const pf_params *p, const lgeo *g, statics_in *in) {
  const double Ld = p->linkage.l2 + p->linkage.d2, Lg = p->linkage.l2 + p->linkage.g2;
  for (int i = 0; i < 2; i++) {
    in->u1[i] = g->u1[i];
    in->ua[i] = g->ua[i];
    in->n[i] = g->n[i];
    in->ub[i] = g->ub[i];
    in->rA[i] = g->w[i];
    in->rP[i] = Ld * g->u[i];
    in->rX1[i] = g->X1[i] - g->B[i];
    in->rG[i] = Lg * g->u[i];
  }
  in->l1 = p->linkage.l1;
}

/* The coupler statics of docs/model.md section 2, the project's only solve of it, for
 * both right-hand sides at once (tendon q per unit F_x, weight w per newton of weight
 * m_c g): unknowns x = (F_B, F_A, F) = xq F_x + m_c g xw. Cramer's rule with the column cross products:
 * det = c1 . (c2 x c3), x_i = r . k_i / det with k_1 = c2 x c3, k_2 = c3 x c1,
 * k_3 = c1 x c2. all = 0 solves only the F row (all the RHS needs). PF_ERR_DOMAIN at a
 * toggle (|det| <= 1e-12 l1; det is in m). */
static int coupler_statics(const statics_in *in, int all, double xq[3], double xw[3]) {
  const double c1[3] = {-in->u1[0], -in->u1[1], 0.0};
  const double c2[3] = {in->ua[0], in->ua[1], cross2(in->rA, in->ua)};
  const double c3[3] = {in->n[0], in->n[1], cross2(in->rP, in->n)};
  const double q[3] = {in->ub[0], in->ub[1], cross2(in->rX1, in->ub)};
  const double w[3] = {0.0, -1.0, -in->rG[0]}; /* -W and -cross(r_G, W) per newton */
  const double *cols[3][2] = {{c2, c3}, {c3, c1}, {c1, c2}};
  double k[3][3];
  for (int i = all ? 0 : 2; i < 3; i++) {
    const double *a = cols[i][0], *b = cols[i][1];
    k[i][0] = a[1] * b[2] - a[2] * b[1];
    k[i][1] = a[2] * b[0] - a[0] * b[2];
    k[i][2] = a[0] * b[1] - a[1] * b[0];
  }
  /* det = c1 . (c2 x c3) = c3 . (c1 x c2): the F row's k is always available */
  const double det = c3[0] * k[2][0] + c3[1] * k[2][1] + c3[2] * k[2][2];
  if (!(fabs(det) > 1e-12 * in->l1)) return PF_ERR_DOMAIN;
  for (int i = all ? 0 : 2; i < 3; i++) {
    xq[i] = (q[0] * k[i][0] + q[1] * k[i][1] + q[2] * k[i][2]) / det;
    xw[i] = (w[0] * k[i][0] + w[1] * k[i][1] + w[2] * k[i][2]) / det;
  }
  return PF_OK;
}

/* Velocity and acceleration of a coupler point at offset r = Q - B. */
static void coupler_point_d(const double Bd[2], const double Bdd[2], double t2d, double t2dd,
                            const double r[2], double Qd[2], double Qdd[2]) {
  Qd[0] = Bd[0] - t2d * r[1];
  Qd[1] = Bd[1] + t2d * r[0];
  if (Qdd) {
    Qdd[0] = Bdd[0] - t2dd * r[1] - t2d * t2d * r[0];
    Qdd[1] = Bdd[1] + t2dd * r[0] - t2d * t2d * r[1];
  }
}

/* a1-derivatives of the pose. Velocity: A' = l4 perp(ua) = B' + t2' perp(w) with
 * B' = l1 t1' perp(u1), i.e. l1 t1' u1 + t2' w = l4 ua (crossed with w and with u1).
 * Acceleration: l1 t1'' u1 + t2'' w = perp^-1(-l4 ua + l1 t1'^2 u1 + t2'^2 w), the same
 * 2x2 matrix. kF' and kW' differentiate the virtual-work form kF = l5'/s, kW = -m g G_y'/s
 * with s = n2 . P'. PF_ERR_DOMAIN where cross(u1, w) or s vanishes (toggle). */
static int pose_deriv(const pf_params *p, const lgeo *g, const pf_pose *ps, double mg, double kW,
                      pf_pose_deriv *d) {
  const double l1 = p->linkage.l1, l4 = p->linkage.l4, l2 = p->linkage.l2;
  const double cw = cross2(g->u1, g->w);
  if (!(fabs(cw) > 1e-12 * l1)) return PF_ERR_DOMAIN;
  const double t1d = l4 * cross2(g->ua, g->w) / (l1 * cw);
  const double t2d = l4 * cross2(g->u1, g->ua) / cw;
  const double R[2] = {-l4 * g->ua[0] + l1 * t1d * t1d * g->u1[0] + t2d * t2d * g->w[0],
                       -l4 * g->ua[1] + l1 * t1d * t1d * g->u1[1] + t2d * t2d * g->w[1]};
  const double S[2] = {R[1], -R[0]};
  const double t1dd = cross2(S, g->w) / (l1 * cw), t2dd = cross2(g->u1, S) / cw;
  const double Bd[2] = {-l1 * t1d * g->u1[1], l1 * t1d * g->u1[0]};
  const double Bdd[2] = {l1 * (-t1dd * g->u1[1] - t1d * t1d * g->u1[0]),
                         l1 * (t1dd * g->u1[0] - t1d * t1d * g->u1[1])};
  const double Ld = l2 + p->linkage.d2, Lg = l2 + p->linkage.g2, hx1 = p->linkage.hx1;
  const double rP[2] = {Ld * g->u[0], Ld * g->u[1]}, rG[2] = {Lg * g->u[0], Lg * g->u[1]};
  const double rX[2] = {l2 * g->u[0] - hx1 * g->n[0], l2 * g->u[1] - hx1 * g->n[1]};
  double Pdd[2], Gdd[2], Xdd[2];
  d->theta1 = t1d;
  d->theta2 = t2d;
  memcpy(d->B, Bd, sizeof Bd);
  d->A[0] = -l4 * g->ua[1];
  d->A[1] = l4 * g->ua[0];
  coupler_point_d(Bd, Bdd, t2d, t2dd, rP, d->P, Pdd);
  coupler_point_d(Bd, Bdd, t2d, t2dd, rG, d->G, Gdd);
  coupler_point_d(Bd, Bdd, t2d, t2dd, rX, d->X1, Xdd);
  const double l5d = dot2(g->ub, d->X1);
  const double ubd[2] = {(d->X1[0] - l5d * g->ub[0]) / g->l5, (d->X1[1] - l5d * g->ub[1]) / g->l5};
  const double l5dd = dot2(ubd, d->X1) + dot2(g->ub, Xdd);
  d->beta = cross2(g->ub, d->X1) / g->l5;
  d->l5 = l5d;
  d->C_att = -l5d;
  d->l = l5d;
  const double sv = dot2(g->n, d->P);
  if (!(fabs(sv) > 1e-12 * l1)) return PF_ERR_DOMAIN;
  const double nd[2] = {-t2d * g->u[0], -t2d * g->u[1]};
  const double svd = dot2(nd, d->P) + dot2(g->n, Pdd);
  d->kF = (l5dd - ps->kF * svd) / sv;
  d->kW = (-mg * Gdd[1] - kW * svd) / sv;
  return PF_OK;
}

/* The single pose evaluation behind pf__kin, pf__kin_geo, pf_linkage_pose and pf_pose_eval.
 * dk (with pose): the a1-derivatives of kF, kW1 (per newton of weight) and l5 into dk,
 * *dk_st their status. */
static int kin_params(const pf_params *p, double a1, pf_kin *k, pf_pose *pose, pf_pose_deriv *dp,
                      pf_pose_deriv *dk, int *dk_st) {
  lgeo g;
  int st = linkage_geo(p, a1, &g);
  if (st != PF_OK) return st;
  statics_in in;
  statics_from_geo(p, &g, &in);
  double xq[3], xw[3];
  if ((st = coupler_statics(&in, pose != NULL, xq, xw)) != PF_OK) return st;
  const double mg = p->linkage.m_c * p->environment.g;
  const double C_att = pf__stroke(p, g.l5);
  if (k) {
    k->kF = xq[2];
    k->kW1 = xw[2];
    k->kW = mg * xw[2];
    k->l5 = g.l5;
    k->l = pf__muscle_length(p, C_att);
  }
  if (!pose) return PF_OK;
  const double Ld = p->linkage.l2 + p->linkage.d2, Lg = p->linkage.l2 + p->linkage.g2;
  pose->a1 = a1;
  pose->theta1 = atan2(g.u1[1], g.u1[0]);
  pose->theta2 = atan2(g.u[1], g.u[0]);
  pose->beta = atan2(g.ub[1], g.ub[0]);
  memcpy(pose->A, g.A, sizeof g.A);
  memcpy(pose->B, g.B, sizeof g.B);
  memcpy(pose->X1, g.X1, sizeof g.X1);
  for (int i = 0; i < 2; i++) {
    pose->P[i] = g.B[i] + Ld * g.u[i];
    pose->G[i] = g.B[i] + Lg * g.u[i];
  }
  pose->l5 = g.l5;
  pose->C_att = C_att;
  pose->l = pf__muscle_length(p, C_att);
  pose->kFB = xq[0]; pose->kWB = mg * xw[0];
  pose->kFA = xq[1]; pose->kWA = mg * xw[1];
  pose->kF = xq[2]; pose->kW = mg * xw[2];
  if (dk) *dk_st = pose_deriv(p, &g, pose, 1.0, xw[2], dk); /* per newton of weight */
  return dp ? pose_deriv(p, &g, pose, mg, pose->kW, dp) : PF_OK;
}

pf_status pf__kin(const pf_model *m, double a1, pf_kin *k, pf_pose *pose) {
  return kin_params(&m->p, a1, k, pose, NULL, NULL, NULL);
}

pf_status pf__kin_geo(const pf_model *m, double a1, pf_kin *k, pf_pose *pose, pf_pose_deriv *dk, int *dk_st) {
  return kin_params(&m->p, a1, k, pose, NULL, dk, dk_st);
}

static int pose_msg(int st, double a1, const pf_model *m, pf_error *err) {
  if (st == PF_ERR_ASSEMBLY && m)
    return pf_seterr(err, st,
                     "alpha1 = %.6g deg: the linkage cannot be assembled (assemblable range "
                     "%.4f to %.4f deg)",
                     PF_RAD2DEG(a1), PF_RAD2DEG(m->alo), PF_RAD2DEG(m->ahi));
  if (st == PF_ERR_ASSEMBLY)
    return pf_seterr(err, st, "alpha1 = %.6g deg: the linkage cannot be assembled", PF_RAD2DEG(a1));
  if (st == PF_ERR_DOMAIN)
    return pf_seterr(err, st, "alpha1 = %.6g deg: toggle position (singular coupler statics "
                     "or velocity analysis)", PF_RAD2DEG(a1));
  return st;
}

pf_status pf_linkage_pose(const pf_params *p, double a1, pf_pose *pose, pf_pose_deriv *dpose,
                    pf_error *err) {
  if (!p || !pose) return pf_seterr(err, PF_ERR_INVALID, "pf_linkage_pose: NULL argument");
  if (!isfinite(a1)) return pf_seterr(err, PF_ERR_INVALID, "alpha1 is not a finite number");
  /* the divisions of the closed form; pf_params_validate checks these and more */
  if (!(p->linkage.l1 > 0.0) || !(p->linkage.l4 > 0.0))
    return pf_seterr(err, PF_ERR_INVALID, "linkage.l1 = %g m and linkage.l4 = %g m must be > 0",
                     p->linkage.l1, p->linkage.l4);
  return pose_msg(kin_params(p, a1, NULL, pose, dpose, NULL, NULL), a1, NULL, err);
}

pf_status pf_pose_eval(const pf_model *m, double a1, pf_pose *pose, pf_error *err) {
  if (!m || !pose) return pf_seterr(err, PF_ERR_INVALID, "pf_pose_eval: NULL argument");
  if (!isfinite(a1)) return pf_seterr(err, PF_ERR_INVALID, "alpha1 is not a finite number");
  return pose_msg(kin_params(&m->p, a1, NULL, pose, NULL, NULL, NULL), a1, m, err);
}

pf_status pf_statics(const pf_model *m, const pf_pose *ps, double Fx, double out[3]) {
  if (!m || !ps || !out) return PF_ERR_INVALID;
  statics_in in;
  const double u[2] = {cos(ps->theta2), sin(ps->theta2)};
  in.u1[0] = cos(ps->theta1); in.u1[1] = sin(ps->theta1);
  in.ua[0] = cos(ps->a1); in.ua[1] = sin(ps->a1);
  in.n[0] = -u[1]; in.n[1] = u[0];
  in.ub[0] = cos(ps->beta); in.ub[1] = sin(ps->beta);
  for (int i = 0; i < 2; i++) {
    in.rA[i] = ps->A[i] - ps->B[i];
    in.rP[i] = ps->P[i] - ps->B[i];
    in.rX1[i] = ps->X1[i] - ps->B[i];
    in.rG[i] = ps->G[i] - ps->B[i];
  }
  in.l1 = m->p.linkage.l1;
  double xq[3], xw[3];
  const int st = coupler_statics(&in, 1, xq, xw);
  if (st != PF_OK) return st;
  for (int i = 0; i < 3; i++) out[i] = xq[i] * Fx + m->mg * xw[i];
  return PF_OK;
}

double pf_tendon_length(const pf_params *p, const double X1[2], double *beta) {
  const double tx = X1[0], ty = X1[1] + p->linkage.hx;
  if (beta) *beta = atan2(ty, tx);
  return sqrt(tx * tx + ty * ty); /* the hypot form of eq. 4; lengths ~0.1 m cannot overflow */
}

double pf_stroke(const pf_params *p, double l5) { return pf__stroke(p, l5); }

double pf_muscle_length(const pf_params *p, double C_att) { return pf__muscle_length(p, C_att); }

void pf__muscle_consts(const pf_params *p, pf__muscle_k *k) {
  const double n = p->muscle.n_i;
  k->h = p->muscle.h;
  k->h2sq = p->muscle.h * p->muscle.h;
  k->l_i = p->muscle.l_i;
  k->r_i = p->muscle.r_i;
  k->inv_2pin = 1.0 / (2.0 * PF_PI * n);
  k->inv_4pin2 = 1.0 / (4.0 * PF_PI * n * n);
  k->inv_n = 1.0 / n;
  k->elastic0 = p->muscle.E * 2.0 * PF_PI * p->muscle.r_i * p->muscle.s_i / p->muscle.l_i;
  k->Esi_ri = p->muscle.E * p->muscle.s_i / p->muscle.r_i;
  k->dFp_a = k->inv_n * k->inv_2pin + k->inv_4pin2;
  k->dFp_b = k->h2sq * k->inv_4pin2;
  k->Fq1 = k->inv_n * k->Esi_ri * k->inv_2pin;
  k->Fq2 = p->muscle.E * p->muscle.s_i * k->inv_n;
}

void pf__flow_consts(const pf_params *p, pf__flow_k *k) {
  k->b = p->flow.b;
  k->x_lam = p->flow.laminar_ratio;
  k->inv_1mb = 1.0 / (1.0 - p->flow.b);
  const double z = (k->x_lam - k->b) * k->inv_1mb;
  k->lam_slope = sqrt(1.0 - z * z) / (1.0 - k->x_lam);
  k->rho0_C = p->environment.rho0 * p->flow.C;
}

pf_status pf_muscle_eval(const pf_params *p, double l, double pg, pf_muscle_out *o, pf_error *err) {
  if (!p || !o) return pf_seterr(err, PF_ERR_INVALID, "pf_muscle_eval: NULL argument");
  if (!(p->muscle.n_i > 0.0) || !(p->muscle.l_i > 0.0) || !(p->muscle.r_i > 0.0))
    return pf_seterr(err, PF_ERR_INVALID,
                     "muscle.n_i = %g, muscle.l_i = %g m and muscle.r_i = %g m must be > 0",
                     p->muscle.n_i, p->muscle.l_i, p->muscle.r_i);
  if (!(l > 0.0 && l < p->muscle.h))
    return pf_seterr(err, PF_ERR_DOMAIN, "muscle length l = %.3f mm is outside (0, h = %.3f mm)",
                     l * 1e3, p->muscle.h * 1e3);
  pf__muscle_k k;
  pf__muscle_consts(p, &k);
  const double F0 = pf__muscle_terms(&k, l, &o->dF_dp, &o->r, &o->V); /* F is affine in p */
  o->F = pf__muscle_at(F0, o->dF_dp, pg);
  const double s2 = k.h2sq - l * l, s = sqrt(s2);
  /* d/dl of each term of pf__muscle_core; d(1/s)/dl = l / s^3 */
  o->dF_dl = 2.0 * pg * l * k.inv_4pin2 + k.elastic0 +
             2.0 * l * k.inv_n * (pg * k.inv_2pin - k.Esi_ri * (k.inv_2pin - k.r_i / s)) +
             l * l * k.inv_n * k.Esi_ri * k.r_i * l / (s2 * s);
  o->dV_dl = pf__muscle_dV_dl(&k, l);
  return PF_OK;
}

double pf_muscle_force(const pf_model *m, double l, double pg, double *r_out, double *V_out) {
  return pf__muscle_force(m, l, pg, r_out, V_out);
}

double pf_tendon_tension(const pf_params *p, double Fmu, double C_att) {
  return pf__tendon_tension(p, Fmu, C_att);
}

pf_status pf_static_force(const pf_params *p, double a1, double pg, pf_static_out *out, pf_pose *pose,
                    pf_error *err) {
  if (!p || !out) return pf_seterr(err, PF_ERR_INVALID, "pf_static_force: NULL argument");
  pf_pose ps;
  pf_pose_deriv d;
  int st = pf_linkage_pose(p, a1, &ps, &d, err);
  if (st != PF_OK) return st;
  pf_muscle_out mo;
  if ((st = pf_muscle_eval(p, ps.l, pg, &mo, err)) != PF_OK) return st;
  out->Fmu = mo.F;
  out->Fx = pf__tendon_tension(p, mo.F, ps.C_att);
  out->slack = p->linkage.tendon == PF_TENDON_UNILATERAL &&
               mo.F - (p->spring.k_m * ps.C_att + p->spring.F_m0) < 0.0;
  out->F = ps.kF * out->Fx + ps.kW;
  out->dF_dp = out->slack ? 0.0 : ps.kF * mo.dF_dp;
  /* dF_x/da1 = dF_mu/dl l' - k_m C_att' with l' = -C_att' = l5' */
  const double dFx = out->slack ? 0.0 : (mo.dF_dl + p->spring.k_m) * d.l5;
  out->dF_da = d.kF * out->Fx + ps.kF * dFx + d.kW;
  if (pose) *pose = ps;
  return PF_OK;
}

pf_status pf_loop_gain(const pf_params *p, double a1, double pg, double *gain, pf_error *err) {
  if (!gain) return pf_seterr(err, PF_ERR_INVALID, "pf_loop_gain: NULL argument");
  pf_static_out so = {0};
  int st = pf_static_force(p, a1, pg, &so, NULL, err);
  if (st != PF_OK) return st;
  *gain = p->controller.Kp * p->valve.K_V * so.dF_dp;
  return PF_OK;
}

double pf_flow_rate(const pf_params *p, double P1, double Pmu) {
  pf__flow_k k;
  pf__flow_consts(p, &k);
  return pf__flow_k_eval(&k, P1, Pmu);
}

double pf_flow_phi_at(const pf_params *p, double x) {
  pf__flow_k k;
  pf__flow_consts(p, &k);
  return pf__flow_phi_k(&k, x);
}

double pf_flow_phi(const pf_model *m, double x) { return pf__flow_phi_k(&m->fk, x); }

double pf_flow(const pf_model *m, double P1, double Pmu) { return pf__flow(m, P1, Pmu); }

double pf_pressure_rate(const pf_params *p, double G, double V, double Pmu, double dV_dt) {
  return pf__pressure_rate(p->environment.R * p->environment.T, p->muscle.volume_change, G, V,
                           Pmu, dV_dt);
}

static int assemblable(const pf_model *m, double a) {
  pf_kin k;
  return pf__kin(m, a, &k, NULL) == PF_OK;
}

/* Edge of the assemblable set between a good angle and a bad one, by bisection. */
static double bisect_edge(const pf_model *m, double good, double bad) {
  for (int i = 0; i < 200 && fabs(bad - good) > 1e-13; i++) {
    double mid = 0.5 * (good + bad);
    if (assemblable(m, mid)) good = mid; else bad = mid;
  }
  return good;
}

/* Scans outward from the working range in steps small enough (0.25 deg) not to jump a
 * gap, then refines each edge; never wider than one turn. */
static int find_range(pf_model *m) {
  const double a0 = m->p.linkage.alpha_min, a1 = m->p.linkage.alpha_max;
  const double step = PF_DEG2RAD(0.25);
  if (!assemblable(m, a0)) return PF_ERR_ASSEMBLY;
  double lo = a0, hi = a0;
  while (hi < a0 + 2.0 * PF_PI && assemblable(m, hi + step)) hi += step;
  if (hi < a0 + 2.0 * PF_PI) hi = bisect_edge(m, hi, hi + step);
  while (lo > a1 - 2.0 * PF_PI && assemblable(m, lo - step)) lo -= step;
  if (lo > a1 - 2.0 * PF_PI) lo = bisect_edge(m, lo, lo - step);
  m->alo = lo;
  m->ahi = hi;
  return PF_OK;
}

pf_status pf_assembly_range(const pf_model *m, double *lo, double *hi) {
  if (!m) return PF_ERR_INVALID;
  if (lo) *lo = m->alo;
  if (hi) *hi = m->ahi;
  return PF_OK;
}

pf_model *pf_model_create(const pf_params *p, pf_error *err) {
  if (!p) {
    pf_seterr(err, PF_ERR_INVALID, "pf_model_create: NULL parameters");
    return NULL;
  }
  if (pf_params_validate(p, err) != PF_OK) return NULL;
  pf_model *m = calloc(1, sizeof *m);
  if (!m) {
    pf_seterr(err, PF_ERR_NOMEM, "out of memory creating the model");
    return NULL;
  }
  m->p = *p;
  pf__muscle_consts(p, &m->mk);
  pf__flow_consts(p, &m->fk);
  m->RT = p->environment.R * p->environment.T;
  m->inv_Tf = 1.0 / p->controller.Tf;
  m->p1_max = p->valve.K_V * p->valve.V_max;
  m->wn2 = p->valve.omega_n * p->valve.omega_n;
  m->two_zwn = 2.0 * p->valve.zeta * p->valve.omega_n;
  m->mg = p->linkage.m_c * p->environment.g;
  m->Fx_lo = pf__tendon_floor(p);
  m->zero = 0.0;
  if (!(p->linkage.l2 * p->linkage.l2 + p->linkage.h2 * p->linkage.h2 > 0.0)) {
    pf_seterr(err, PF_ERR_INVALID, "linkage.l2 and linkage.h2 are both zero: the coupler has no length");
    free(m);
    return NULL;
  }
  if (find_range(m) != PF_OK) {
    pf_seterr(err, PF_ERR_ASSEMBLY,
              "the linkage cannot be assembled at linkage.alpha_min = %.4f deg (check l1, l2, "
              "h2, l4, h0 and linkage.assembly)",
              PF_RAD2DEG(p->linkage.alpha_min));
    free(m);
    return NULL;
  }
  return m;
}

void pf_model_destroy(pf_model *m) { free(m); }

const pf_params *pf_model_params(const pf_model *m) { return m ? &m->p : NULL; }
