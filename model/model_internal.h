/*
 * model_internal.h: private layout of pf_model and helpers shared by the model's own
 * sources (kinematics, plant right-hand side, simulation). Not installed, not public.
 */
#ifndef PF_MODEL_INTERNAL_H
#define PF_MODEL_INTERNAL_H

#include "pf_model.h"
#include "pf_math.h"

#include <math.h>
#include <stdio.h>
#include <string.h>
#include <sys/types.h>

/* Derived constants of the muscle force (docs/model.md section 3), filled once by
 * pf__muscle_consts from the parameters: the single definition used by pf_model_create
 * (hot path) and by the stateless public pf_muscle_eval. */
typedef struct pf__muscle_k {
  double h, h2sq;    /* fibre length h, m, and h^2, m^2 */
  double l_i, r_i;   /* rest length and radius, m */
  double inv_2pin;   /* 1 / (2 pi n_i) */
  double inv_4pin2;  /* 1 / (4 pi n_i^2) */
  double inv_n;      /* 1 / n_i */
  double elastic0;   /* 2 pi r_i s_i E / l_i: slope of the axial elastic term, N/m */
  double Esi_ri;     /* E s_i / r_i, N/m^2 */
  /* the same constants combined for pf__muscle_terms */
  double dFp_a, dFp_b; /* dF_dp = l^2 dFp_a - dFp_b: 1/(2 pi n_i^2) + 1/(4 pi n_i^2), h^2/(4 pi n_i^2) */
  double Fq1, Fq2;     /* (E s_i / r_i) / (2 pi n_i^2) and E s_i / n_i */
} pf__muscle_k;

/* Derived constants of the ISO 6358 flow (docs/model.md section 7). */
typedef struct pf__flow_k {
  double b, x_lam;   /* critical and laminar pressure ratios */
  double inv_1mb;    /* 1 / (1 - b) */
  double lam_slope;  /* phi(x_lam) / (1 - x_lam) */
  double rho0_C;     /* rho0 C, kg/(s Pa) */
} pf__flow_k;

void pf__muscle_consts(const pf_params *p, pf__muscle_k *k);
void pf__flow_consts(const pf_params *p, pf__flow_k *k);

struct pf_model {
  pf_params p;
  /* derived constants, computed once in pf_model_create */
  pf__muscle_k mk;   /* muscle force constants */
  pf__flow_k fk;     /* flow constants */
  double RT;         /* R T, J/kg */
  double inv_Tf;     /* 1 / Tf, 1/s */
  double p1_max;     /* K_V V_max: clamp of the valve output, Pa (gauge) */
  double wn2, two_zwn; /* omega_n^2 and 2 zeta omega_n */
  double mg;         /* m_c g, N */
  /* Floors of the two clips of the right-hand side, max(x, floor): the tendon's, 0 for a
   * unilateral tendon, -inf for a bilateral one (pf__tendon_clip_lo), and the contact's,
   * 0. Read from the model rather than written as literals so that each max compiles to
   * one instruction (a compiler does not fold a literal 0 into a max, whose result at
   * x = -0 depends on the operand order; here it is x either way). */
  double Fx_lo, zero;
  double ahi, alo;   /* assemblable range containing the working range, rad */
};

/* The a1-dependent part needed by the right-hand side: no angles, no trig beyond a1.
 * kF, kW1 and l5 are functions of a1 and of the linkage parameters alone (the
 * simulation's geometry cache relies on that); kW and l also read m_c g, l0 and C_att1. */
typedef struct pf_kin {
  double kF, kW;     /* F = kF Fx + kW */
  double kW1;        /* kW per newton of coupler weight (kW = m_c g kW1), - */
  double l5;         /* tendon length, m */
  double l;          /* muscle length, m */
} pf_kin;

/* Fills the RHS kinematics at a1 (the same code as pf_linkage_pose, without the angles);
 * full pose when pose != NULL. PF_OK, PF_ERR_ASSEMBLY (circles do not meet) or
 * PF_ERR_DOMAIN (singular statics). No message: callers add the time. */
pf_status pf__kin(const pf_model *m, double a1, pf_kin *k, pf_pose *pose);
/* pf__kin with the full pose and its analytic a1-derivatives (docs/model.md section 1,
 * "Derivatives in a1") into dk, in the same pass, per newton of weight (dk->kW is that of
 * kW1); *dk_st = PF_OK or PF_ERR_DOMAIN at a toggle (then dk is not usable). Returns the
 * status of the pose. */
pf_status pf__kin_geo(const pf_model *m, double a1, pf_kin *k, pf_pose *pose, pf_pose_deriv *dk, int *dk_st);

/* Actuator stroke C_att = l5max - l5 + C_att1 and muscle length l = l0 - C_att (m),
 * docs/model.md sections 1 and 3: the only definitions (public: pf_stroke,
 * pf_muscle_length). */
static inline double pf__stroke(const pf_params *p, double l5) {
  return p->linkage.l5max - l5 + p->spring.C_att1;
}
static inline double pf__muscle_length(const pf_params *p, double C_att) {
  return p->muscle.l0 - C_att;
}

/* Muscle force of docs/model.md section 3 (eq. 14 with n_i), rearranged so that only
 * 1/sqrt(h^2 - l^2) is divided: [p l r - E s_i (l/r_i)(r - r_i)] l / (n_i s) with
 * r = s/(2 pi n_i) equals l^2/n_i [p/(2 pi n_i) - (E s_i / r_i)(1/(2 pi n_i) - r_i/s)].
 * The force is affine in the gauge pressure pg: F_mu = F0 + dF_dp pg with
 * dF_dp = l^2/(2 pi n_i^2) - (h^2 - l^2)/(4 pi n_i^2) (the fibre term minus the end-cap
 * term) and F0 = 2 pi r_i s_i E (l - l_i)/l_i - l^2/n_i (E s_i / r_i)(1/(2 pi n_i) - r_i/s),
 * evaluated as l^2 (Fq2 / s - Fq1) with the constants of pf__muscle_k; V = pi r^2 l =
 * s^2 l / (4 pi n_i^2).
 * pf__muscle_terms gives F0 (returned), dF_dp, r and V at length l; pf__muscle_at forms the
 * force from them. These are the only implementation of the muscle force (the simulation
 * caches the terms per input sample and applies pf__muscle_at to them); inline because the
 * right-hand side calls them in its hot loop. No domain check (the caller ensures
 * 0 < l < h, pf__muscle_in_domain). */
static inline int pf__muscle_in_domain(const pf_params *p, double l) {
  return l > 0.0 && l < p->muscle.h;
}
static inline double pf__muscle_terms(const pf__muscle_k *k, double l, double *dF_dp, double *r_out,
                                      double *V_out) {
  const double ll = l * l, s2 = k->h2sq - ll;
  const double s = sqrt(s2);
  if (r_out) *r_out = s * k->inv_2pin;
  if (V_out) *V_out = s2 * l * k->inv_4pin2;
  *dF_dp = ll * k->dFp_a - k->dFp_b;
  return k->elastic0 * (l - k->l_i) + ll * (k->Fq2 / s - k->Fq1);
}
static inline double pf__muscle_at(double F0, double dF_dp, double pg) { return F0 + dF_dp * pg; }
/* The l-derivatives of pf__muscle_terms' F0 (returned, N/m) and dF_dp (*d_dFdp, m) at
 * length l, for the simulation's time cubics: with s = sqrt(h^2 - l^2), ds/dl = -l/s,
 * dF0/dl = elastic0 + 2 l (Fq2/s - Fq1) + l^3 Fq2 / s^3 and d(dF_dp)/dl = 2 l dFp_a. */
static inline double pf__muscle_terms_dl(const pf__muscle_k *k, double l, double *d_dFdp) {
  const double ll = l * l, s = sqrt(k->h2sq - ll);
  *d_dFdp = 2.0 * l * k->dFp_a;
  return k->elastic0 + 2.0 * l * (k->Fq2 / s - k->Fq1) + ll * l * k->Fq2 / (s * s * s);
}
static inline double pf__muscle_core(const pf__muscle_k *k, double l, double pg, double *r_out,
                                     double *V_out) {
  double dF_dp;
  const double F0 = pf__muscle_terms(k, l, &dF_dp, r_out, V_out);
  return pf__muscle_at(F0, dF_dp, pg);
}

static inline double pf__muscle_force(const pf_model *m, double l, double pg, double *r_out,
                                      double *V_out) {
  return pf__muscle_core(&m->mk, l, pg, r_out, V_out);
}

/* dV/dl of V = pi r^2 l = (h^2 - l^2) l / (4 pi n_i^2), m^2. */
static inline double pf__muscle_dV_dl(const pf__muscle_k *k, double l) {
  return (k->h2sq - 3.0 * l * l) * k->inv_4pin2;
}

/* Tendon tension of docs/model.md section 4: F_x = F_mu - (k_m C_att + F_m0), clipped at
 * zero for a unilateral tendon. The only implementation of the spring/tendon chain. */
static inline double pf__spring_force(const pf_params *p, double C_att) {
  return p->spring.k_m * C_att + p->spring.F_m0;
}
/* F_x from the unclipped Fx0 = F_mu - spring force. */
/* The clip as max(Fx0, lo): lo = 0 (unilateral) or -inf (bilateral), the same values
 * (-0 and NaN stay). */
static inline double pf__tendon_clip_lo(double lo, double Fx0) { return lo > Fx0 ? lo : Fx0; }
static inline double pf__tendon_floor(const pf_params *p) {
  return p->linkage.tendon == PF_TENDON_UNILATERAL ? 0.0 : -INFINITY;
}
static inline double pf__tendon_clip(const pf_params *p, double Fx0) {
  return pf__tendon_clip_lo(pf__tendon_floor(p), Fx0);
}
static inline double pf__tendon_tension(const pf_params *p, double Fmu, double C_att) {
  return pf__tendon_clip(p, Fmu - pf__spring_force(p, C_att));
}

/* phi(x) of docs/model.md section 7: choked, subsonic, laminar near x = 1. */
static inline double pf__flow_phi_k(const pf__flow_k *k, double x) {
  if (x > k->x_lam) return k->lam_slope * (1.0 - x); /* first: the common branch (b < x_lam) */
  if (x <= k->b) return 1.0;
  const double z = (x - k->b) * k->inv_1mb; /* NaN x ends here, NaN as before */
  return sqrt(1.0 - z * z);
}

/* ISO 6358 mass flow into the muscle, kg/s, both directions (docs/model.md section 7);
 * *x (may be NULL) receives the pressure ratio downstream/upstream it used (1 when no
 * pressure is positive). */
static inline double pf__flow_x(const pf__flow_k *k, double P1, double Pmu, double *x) {
  const double up = P1 >= Pmu ? P1 : Pmu, dn = P1 >= Pmu ? Pmu : P1;
  if (!(up > 0.0)) {
    if (x) *x = 1.0;
    return 0.0;
  }
  const double r = dn / up;
  if (x) *x = r;
  const double g = k->rho0_C * up * pf__flow_phi_k(k, r);
  return P1 >= Pmu ? g : -g;
}

static inline double pf__flow_k_eval(const pf__flow_k *k, double P1, double Pmu) {
  return pf__flow_x(k, P1, Pmu, NULL);
}

static inline double pf__flow(const pf_model *m, double P1, double Pmu) {
  return pf__flow_k_eval(&m->fk, P1, Pmu);
}

/* Isothermal muscle pressure rate, Pa/s (docs/model.md section 8): (R T G minus
 * Pmu dV/dt with muscle.volume_change; dV_dt is ignored otherwise) / V, from iV = 1/V
 * (the simulation's time cubics carry 1/V: no division in the right-hand side). */
static inline double pf__pressure_rate_iv(double RT, int volume_change, double G, double iV,
                                          double Pmu, double dV_dt) {
  double r = RT * G;
  if (volume_change) r -= Pmu * dV_dt;
  return r * iV;
}
static inline double pf__pressure_rate(double RT, int volume_change, double G, double V,
                                       double Pmu, double dV_dt) {
  return pf__pressure_rate_iv(RT, volume_change, G, 1.0 / V, Pmu, dV_dt);
}

/* s without its leading blanks and tabs and its trailing blanks, tabs, CR and LF; the
 * trailing ones are cut in place (s must be writable). Shared by the CSV and INI readers. */
static inline char *pf__trim(char *s) {
  while (*s == ' ' || *s == '\t') s++;
  size_t n = strlen(s);
  while (n && (s[n - 1] == ' ' || s[n - 1] == '\t' || s[n - 1] == '\r' || s[n - 1] == '\n'))
    s[--n] = '\0';
  return s;
}

/* Reads one physical line into *buf (grown as needed; free() it), terminator kept: LF,
 * CRLF or a lone CR (classic Mac files), so that line numbers in messages count what an
 * editor shows and two rows never share one line number. A NUL byte ends the line too
 * (kept, followed by an LF; the rest of the physical line stays unread): a text file has
 * none and every reader refuses a line that holds one, so a binary stream without line
 * ends (a device like /dev/zero) stops at its first NUL instead of filling the memory.
 * Returns the length (the NUL counts), -1 at end of file or on a read error (check
 * ferror), -2 out of memory. Shared by the run, table and parameter readers. */
ssize_t pf__getline(char **buf, size_t *cap, FILE *f);

/* 1 if s (after leading blanks) begins with a spelling that strtod reads as infinite or
 * NaN ("inf", "-Infinity", "nan", "nan(0x1)"), which pf_strtod_decimal refuses as no
 * number: the readers then say "non-finite value" rather than "not a number". *end (may
 * be NULL) is set after the spelling (what follows is the caller's: a unit, or nothing);
 * 0 otherwise (*end = s). model/number.c. */
int pf__nonfinite_text(const char *s, char **end);

/* Eigenvalues wr + i wi (length n) of the n x n row-major matrix a, n <= PF_EIG_MAX
 * (eig.c; a is overwritten). Complex pairs are adjacent, the positive imaginary part
 * first. 0, or -1 for n out of range, a non-finite entry or no convergence. */
#define PF_EIG_MAX 8
int pf__eig_small(double *a, int n, double *wr, double *wi);

/* Test and benchmark hooks (not public API: a user has no reason to call them).
 * pf_flow / pf_flow_phi: the flow and phi with the model's cached constants (the same
 * numbers as the public pf_flow_rate / pf_flow_phi_at of a pf_params).
 * pf_sim_set_exact_kinematics: exact = 1 evaluates the closed-form kinematics in every
 * right-hand-side call instead of the cubic Hermite interpolation (in a1) of the values
 * cached at the input samples (default 0; the difference is below 1e-9 relative, see
 * simulate.c). */
double pf_flow(const pf_model *m, double P1, double Pmu);
double pf_flow_phi(const pf_model *m, double x);
void pf_sim_set_exact_kinematics(pf_sim *s, int exact);
/* Tests and the accuracy sweep: refine = 0 keeps the accuracy guard's prediction in
 * pf_sim_stats but makes no refinement run (the unguarded result); 1 (default) refines. */
void pf__sim_set_guard(pf_sim *s, int refine);
/* The accuracy guard's choice of the transient sample in samples [a, b) of the columns p1,
 * pm (gauge pressures, Pa) and fx (the tendon tension, N; NULL: a bilateral tendon, taut
 * throughout): the first sample with fx > 0 where the relative pressure drop
 * |p1 - pm| / (max(p1, pm) + pa) is largest, that drop into *q; SIZE_MAX (and *q = 0) if
 * no such sample has a drop above 0 or the largest is on the laminar branch
 * (1 - drop >= xl). For the guard's test against a plain loop. */
size_t pf__guard_transient_sample(const double *p1, const double *pm, const double *fx, size_t a, size_t b,
                                  double pa, double xl, double *q);

#endif
