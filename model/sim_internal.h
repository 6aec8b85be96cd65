/*
 * sim_internal.h: private layout of pf_sim and the pieces shared by the integrator
 * (simulate.c) and the plant's right-hand side with its forward sensitivities (plant.c).
 * Not installed, not public.
 *
 * The right-hand side is evaluated in two layers: plant() computes the state derivative
 * and, while doing so, records the values and branch choices it used in a `lin` record
 * (the linearisation point); sens_rhs() then gives, for each parameter theta_j whose
 * sensitivity S_j = dy/dtheta_j is integrated, dS_j/dt = df/dy S_j + df/dtheta_j by
 * propagating the direction (S_j, e_j) through the same chain of equations with
 * hand-derived partial derivatives (forward mode by hand). The kinks of the model
 * (slack tendon, contact, saturation, p1 clamp, flow branches, conditional integration)
 * are taken as the branch the state itself took.
 */
#ifndef PF_SIM_INTERNAL_H
#define PF_SIM_INTERNAL_H

#include "model_internal.h"

#include <math.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#define NY 5 /* state: p1, q1, P_mu, z_I, z_D */
/* Switching functions of the right-hand side's kinks (pf__plant and pf__rhs fill g; a kink lies
 * where one changes sign): tendon tension before clipping (unilateral), a1 - alpha_contact,
 * controller output (or replayed command) - V_min and - V_max, p1 and p1 - K_V V_max (the
 * clamp), pressure ratio - x_lam (the laminar branch). */
#define NG 7

/* Per-sample geometry cache. Every member is a function of a1 and of the linkage
 * parameters (pf_params.linkage) alone, so that the cache key is that one sub-struct,
 * compared whole: the weight term is stored per newton of weight and the tendon length
 * instead of the muscle length (m_c g, l0 and C_att1 are applied in the right-hand side). */
typedef struct pf_geo {
  double kF, kW1, l5;    /* RHS kinematics at the sample */
  double dkF, dkW1, dl5; /* their analytic derivatives w.r.t. a1, per rad (dstate = 1) */
  double inv_da;         /* 1 / (a1[i+1] - a1[i]) on a Hermite segment (herm = 1) */
  double pc[3][3];       /* herm = 1: the Hermite cubic of kF, kW1, l5 on [i, i+1] in powers of
                            th = (a1 - a1[i]) / (a1[i+1] - a1[i]): v = v_i + th (c1 + th (c2 + th c3)) */
  int dstate;            /* derivatives: 1 ready, -1 unavailable (toggle) */
  int herm;              /* segment [i, i+1]: 2 constant a1 (cached values exact), 1 cubic
                            Hermite in a1, 0 closed form (wide segment, no derivatives, or
                            hfail) */
  int hfail;             /* segment [i, i+1]: the Hermite missed the closed form at the
                            midpoint (fill_geo; PF_HERMITE_CHECK_DA, PF_HERMITE_REL) */
  double th1, th2, beta;  /* pose angles for the trace */
  double dth1, dth2, dbeta; /* and their a1-derivatives (dstate = 1) */
} pf_geo;

/* Per-sample output cache: what the outputs at input sample k need besides the state,
 * functions of the cached geometry (pf_geo) and of the muscle and spring parameters alone
 * (the key: pf_params.muscle and .spring, compared whole, with a valid geometry). The
 * muscle force there is pf__muscle_at(Fmu0, dFmu, pg), the tendon tension before the
 * clip A0 + dFmu pg (alg_at). */
typedef struct pf_samp { /* one column per quantity (the outputs take two samples at once) */
  double *kF, *kW1;    /* the pf_geo values at the sample */
  double *Fmu0, *dFmu; /* pf__muscle_terms at the sample's muscle length */
  double *A0;          /* tension at zero gauge pressure Fmu0 - spring force, N (chain_pt) */
  double *l;           /* muscle length, m (the outputs check its domain) */
  double *iV;          /* 1 / V there, 1/m^3 (the time cubics' nodes read it, not the outputs) */
} pf_samp;

/* Per-segment time cubic (the hot path of the right-hand side): on input segment
 * [t_i, t_i+1] what the right-hand side needs of a1 alone, as cubics in dx = t - t_i,
 * v = q[0] + dx (q[1] + dx (q[2] + dx q[3])) with q[j][TS_*]: a1, kF, kW1, the tendon
 * tension at zero gauge pressure A0 = F_0 - spring force (F_x = A0 + dF_mu/dp p_g before
 * the clip), dF_mu/dp, 1/V, and l5 (for the sensitivities' record only). The a1 column is
 * the input interpolant's own polynomial (the same numbers as pf__input_a1); the others
 * are the cubic Hermite in t of the composite f(a1(t)), from the values at the two
 * samples (the a1 path's own numbers there: chain_at of the cached l5), their analytic
 * a1-derivatives and the interpolant's slopes. Its flag (pf_sim.tseg_ok, kept apart for a
 * power-of-two stride) is 1 when each column agrees with the a1 path it replaces (the
 * a1-Hermite of pf_geo, then chain_at) to PF_TSEG_REL of that quantity's largest
 * magnitude over the input at the segment's midpoint, and a bound of the muscle length
 * over the segment stays inside (0, h), so that the right-hand side can skip the domain
 * check; else (a wide segment, a sharp bend of a1(t), no derivatives, a muscle length
 * near 0 or h) the right-hand side takes the a1 path. Functions of the input, the
 * linkage (through pf_geo), input.interp and the muscle and spring parameters, filled in
 * the two levels below. */
/* The time cubics are filled in two levels, so that a new muscle or spring parameter set
 * (every simulation of a fit of E or n_i) refills only what it changes:
 * - the kinematic level (pf_tkin per segment, and the a1, kF, kW1, l5 columns of pf_tseg):
 *   functions of the input, the linkage (through pf_geo) and input.interp; keyed on
 *   pf_params.input, compared whole, with a valid geometry;
 * - the muscle level (pf_tnode per sample, the A0, dF_mu/dp, 1/V columns and tseg_ok):
 *   functions of that and of the muscle and spring parameters; keyed on pf_params.muscle
 *   and .spring, compared whole, with a valid kinematic level.
 * A segment's midpoint test and the muscle length's bound read both: the kinematic level
 * keeps what it can compute alone (the interpolant's slopes, l5 on the a1 path at the
 * midpoint, the deviations of kF, kW1, l5 there, the bound of l5's excursion), the
 * muscle level compares them with the tolerances, which depend on which samples lie in
 * the muscle's domain. */
typedef struct pf_tkin {
  double r0, r1; /* da1/dt of the interpolant at the segment's two ends (0 when herm = 2) */
  double e8, ih; /* h / 8 and 1 / h, h the segment's length */
  double l5m;    /* l5 at the midpoint on the a1 path (the a1-Hermite; herm = 1) */
  double B;      /* bound of |l5 - l5_i| over the segment (0 when herm = 2) */
  double dev[3]; /* |a1 path - cubic in t| of kF, kW1, l5 at the midpoint (herm = 1) */
  int herm;      /* pf_geo.herm of the segment: 1 or 2 can keep a cubic */
} pf_tkin;
/* Per sample, the muscle level's node: A0, dF_mu/dp, 1/V there (chain_at of the cached l5)
 * and their a1-derivatives, the muscle length, and whether it is inside (0, h). */
typedef struct pf_tnode {
  double v[3], d[3], l;
  int ok;
} pf_tnode;

/* Two lanes of doubles (GCC/Clang vector extension; SSE2 on x86-64, emulated elsewhere):
 * each lane does the scalar operations in the same order, so the results are the same. */
typedef double v2d __attribute__((vector_size(16)));
typedef long long v2i __attribute__((vector_size(16)));
static inline v2d v2_ld(const double *p) {
  v2d v;
  memcpy(&v, p, sizeof v);
  return v;
}
static inline v2d v2_abs(v2d x) {
  const v2i m = {INT64_MAX, INT64_MAX};
  return (v2d)((v2i)x & m);
}
static inline v2d v2_sel(v2i mask, v2d a, v2d b) { return (v2d)((mask & (v2i)a) | (~mask & (v2i)b)); }
/* a > b ? a : b and a < b ? a : b in each lane (so a NaN in either gives b): SSE2's maxpd
 * and minpd are exactly these (GCC does not find them in v2_sel's masks). */
static inline v2d v2_max(v2d a, v2d b) {
#if defined(__SSE2__)
  return __builtin_ia32_maxpd(a, b);
#else
  return v2_sel(a > b, a, b);
#endif
}
static inline v2d v2_min(v2d a, v2d b) {
#if defined(__SSE2__)
  return __builtin_ia32_minpd(a, b);
#else
  return v2_sel(a < b, a, b);
#endif
}

/* The columns are stored as aligned pairs of lanes (q[j][c / 2][c % 2]: the right-hand side
 * loads each pair with one aligned load that the arithmetic can take as its operand). */
enum { TS_A1, TS_KF, TS_KW1, TS_A0, TS_DFMU, TS_IV, TS_L5, TS_SPARE, TS_NQ };
typedef struct pf_tseg {
  v2d q[4][TS_NQ / 2];
} pf_tseg;
/* Coefficient j (of dx^j) of column c. */
static inline double pf__tseg_c(const pf_tseg *T, int j, int c) { return T->q[j][c >> 1][c & 1]; }
static inline void pf__tseg_set(pf_tseg *T, int j, int c, double v) { T->q[j][c >> 1][c & 1] = v; }
#define PF_TSEG_REL 1e-12


/* Largest a1 change across one input segment for which the RHS kinematics are taken
 * from the cubic Hermite interpolant of the cached sample values instead of the closed
 * form; wider segments use the exact closed form. The interpolation error is below
 * da^4/384 times the largest fourth a1-derivative and matters where the tendon force is
 * large (bilateral, pushing: F = kF F_x with |F_x| ~ 20 N): measured on a chirp in
 * extension sampled at 100 Hz, 0.05 rad put 2-3e-4 N into F, 0.02 rad 1.7e-5 N. Only
 * fast motions sampled slowly have such segments: the shipped 1 kHz inputs move at most
 * 0.008 rad per sample. */
#define PF_HERMITE_MAX_DA 0.02
/* That interpolation error depends on the linkage as well: on a drawn one (the sweep's
 * C_wide case 1551 of seed 3, a chirp at 250 Hz) segments of 0.018 rad missed kF by
 * 3e-6 of its size and F by 1.7e-4 N, an error no solver tolerance reduces (so the
 * accuracy guard's runs at other tolerances could not see it). So each segment wider
 * than PF_HERMITE_CHECK_DA compares its Hermite with the closed form at its midpoint
 * (where the error of a cubic Hermite, th^2 (1 - th)^2 times a smooth factor, is
 * largest) and takes the closed form where kF, kW1 or l5 miss by more than
 * PF_HERMITE_REL times the quantity's largest magnitude over the input: kF and l5 to
 * 1e-8 (F = kF F_x with |F_x| up to ~240 N, and 1e-8 of l5 is 1e-9 m, a few 1e-6 N
 * through a stiff muscle), kW1 to 1e-7 (its weight term m_c g kW1 is below ~1 N). The
 * shipped inputs pass (steps: 6e-9, 2.6e-8 and 2e-9 at its widest segments of 0.0065
 * rad). Below PF_HERMITE_CHECK_DA the error (as da^4) is 1e-4 times the case above. */
#define PF_HERMITE_CHECK_DA 1e-3
#define PF_HERMITE_REL_KF 1e-8
#define PF_HERMITE_REL_KW1 1e-7
#define PF_HERMITE_REL_L5 1e-8

/* What a sensitivity parameter is to the right-hand side. SP_GEO: a dimension of the
 * linkage, entering through kF, kW1 and l5 (differentiated by central differences of the
 * closed-form kinematics); SP_NONE: no effect on the simulation (the working range). */
typedef enum {
  SP_NONE, SP_GEO, SP_L5MAX, SP_MC, SP_L0, SP_LI, SP_RI, SP_SI, SP_NI, SP_H, SP_E, SP_PMU0,
  SP_KM, SP_FM0, SP_CATT1, SP_KP, SP_KI, SP_KD, SP_TF, SP_KOBJ, SP_AC, SP_KV, SP_ZETA, SP_WN,
  SP_VMIN, SP_VMAX, SP_C, SP_B, SP_XL, SP_T, SP_PATM, SP_R, SP_RHO0, SP_G,
  SP_ALPHA1 /* not a parameter: the measured angle at fixed state (output partials) */
} sp_id;

typedef struct sens_par {
  int table_idx; /* pf_param_* index */
  sp_id id;
  size_t geo_off; /* SP_GEO: byte offset of the field inside pf_params */
} sens_par;

/* Derivatives of the a1-only quantities along one direction. */
typedef struct geo_dir {
  double kF, kW1, l5, dl5_da;
} geo_dir;

/* What the test hook (pf__sim_set_slide_hook) sees after every accepted step that slides
 * along a valve limit: the end of the step, the side (-1 V_min, +1 V_max) and its limit,
 * the command recomputed from the projected state, z_I, e, and the equivalent control
 * lambda = h0 / (h0 + h1) there; last = 1 on the step that ends the sliding (lambda is
 * then just outside [0, 1]). */
typedef struct pf__slide_obs {
  double t, vlim, u, zI, e, lambda;
  int side, last;
} pf__slide_obs;
typedef void (*pf__slide_fn)(const pf__slide_obs *o, void *user);

/* The trace with writable columns: the same fields as the public pf_trace, whose arrays
 * are const. Both are members of one union in pf_sim: a pointer to double and one to
 * const double have the same representation and alignment (C11 6.2.5), so the layouts
 * match (checked below). */
typedef struct pf__trace_w {
  size_t n;
  double *time_s, *alpha1_rad, *F_N, *Fref_N, *e_N, *vref_V, *p1_Pa, *pmu_Pa, *Fmu_N,
      *Fx_N, *l5_m, *stroke_m, *theta1_rad, *theta2_rad, *beta_rad;
} pf__trace_w;
_Static_assert(sizeof(pf__trace_w) == sizeof(pf_trace) &&
                   offsetof(pf__trace_w, beta_rad) == offsetof(pf_trace, beta_rad) &&
                   offsetof(pf__trace_w, time_s) == offsetof(pf_trace, time_s),
               "pf__trace_w and pf_trace differ in layout");

/* The accuracy guard (guard.c) linearises the loop in PF_GUARD_POINTS windows of the
 * trace, at two samples each. What it derives from a Jacobian J (the slowest decay and the
 * error memory) is a function of J alone, so each of the 2 PF_GUARD_POINTS slots keeps its
 * last J (the key, compared whole) with those results: a run that repeats one (the same
 * model and input) skips the eigenvalues and the frequency responses. */
#define PF_GUARD_POINTS 8
typedef struct pf_guard_memo {
  double J[NY * NY];
  double sig, mem;
  int valid;
} pf_guard_memo;

struct pf_sim {
  size_t nmax, n;
  double *t, *a1, *vref; /* input (copies) */
  int has_vref;
  double *ca, *cb, *cc; /* Steffen coefficients per segment (d = a1[i]) */
  double t0, tn;        /* t[0] and t[n - 1] (the clamps of the hot path) */
  size_t *turn, nturn;  /* the input's turns (simulate.c input_turns), ascending */
  size_t seg;           /* cached segment index for the interpolant */
  pf_geo *geo;          /* per-sample geometry */
  int geo_valid;
  int exact_kin;                    /* 1: always the closed form in the RHS (tests, benchmark) */
  struct pf_linkage_params geo_key; /* linkage the cache was computed with */
  double geo_kF_max, geo_l5_lo, geo_l5_hi; /* max |kF| and the l5 range over the samples */
  double geo_alo, geo_ahi;          /* the assemblable a1 range of the cached linkage, rad */
  size_t geo_outside;               /* first sample outside [alpha_min, alpha_max], n if none */
  pf_tseg *tseg;                    /* per-segment time cubics (n - 1 entries) */
  unsigned char *tseg_ok;           /* and whether each is used */
  pf_tkin *tkin;                    /* their kinematic level (n - 1 entries) */
  pf_tnode *tnode;                  /* the muscle level's nodes (n entries) */
  int tkin_valid;                   /* 0 after any change of the geometry cache */
  struct pf_input_params tkin_key;  /* its key */
  double tkin_mx[3];                /* max |kF|, |kW1|, |l5| over the samples */
  int tseg_valid;                   /* the muscle level: 0 after a kinematic refill */
  struct pf_muscle_params tseg_km;  /* its key, with: */
  struct pf_spring_params tseg_ks;
  int rhs_fl;                       /* this run's specialisation of the right-hand side
                                       (plant_rhs.h rhs_flags, set with the cubics) */
  int tseg_use;                     /* this run's right-hand side uses them (sim_prepare) */
  pf_samp samp;                     /* per-sample output cache (columns in samp_buf) */
  double *samp_buf;
  int samp_valid;                   /* 0 after any change of the geometry cache */
  size_t samp_bad;                  /* the first sample whose muscle length is outside (0, h), n if none */
  struct pf_muscle_params samp_km;  /* its key */
  struct pf_spring_params samp_ks;
  double *buf;                      /* trace storage; the columns that depend on the input
                                       and the parameters only (time, alpha1, l5, stroke,
                                       angles) are written when a cache is filled */
  struct { double *Pmu, *zI, *zD; } ys; /* P_mu, z_I and z_D at the samples: the step loop
                                       stores the state there (p1 in its trace column) and
                                       the outputs are computed from it after the run */
  signed char *held;                /* per sample: the valve limit (-1, +1) the command was
                                       held at while sliding, else 0 */
  int held_dirty;                   /* 1: some held[k] is not 0 (cleared by the next run) */
  union {
    pf__trace_w tr; /* the simulation writes through this view */
    pf_trace pub;   /* and pf_sim_trace hands out this read-only one */
  };
  pf_sim_stats st;
  /* forward sensitivities (np = 0: off) */
  int np;
  sens_par *sp;     /* np entries */
  int ngeo;         /* how many of them are SP_GEO */
  pf_model *mgeo;   /* 2 per parameter: the model with theta_j -/+ its step (SP_GEO only) */
  double *geo_h;    /* np: the central-difference step of SP_GEO parameters */
  geo_dir *gd;      /* np: the geometric directions at the current RHS call */
  double *sens;     /* output sensitivities: 3 outputs x (np + 1) x nmax */
  double *swork;    /* integrator work vectors for the sensitivities */
  int sens_valid;
  pf_sim_cancel_fn cancel; /* may be NULL: asked after every accepted step */
  void *cancel_user;
  pf__slide_fn slide_hook; /* tests: may be NULL (pf__sim_set_slide_hook) */
  void *slide_user;
  double *guard_F;  /* the accuracy guard's (guard.c) spare columns: a side run's trace
                       columns and state (ys), the previous run's F */
  size_t guard_cap; /* its length */
  signed char *guard_held; /* a side run's held marks (nmax) */
  int guard_held_dirty;    /* 1: some guard_held[k] is not 0 */
  int guard_off;    /* 1: no refinement runs (pf__sim_set_guard) */
  pf_guard_memo guard_memo[2 * PF_GUARD_POINTS]; /* window j settled, PF_GUARD_POINTS + j own */
  int guard_pin;    /* pf_guard_pin: the decision pinned (pf_sim_pin_guard), 0: none */
};

/* Everything plant() used at one evaluation: values, branch choices and the partial
 * derivatives that do not depend on the direction. */
typedef struct lin {
  double t, a1, rate, y[NY];
  double kF, kW1, l5, dl5_da, l, C_att, s2, s, pg, V, r;
  double Fmu, Fx, F, Fref, e, de, u, vref;
  double P1, G, dV_dl, volterm;
  int taut, contact, usat /* -1, 0, +1 */, p1clamp /* -1, 0, +1 */, active, branch /* flow */;
  int fwd, flowing;
  double x, up, phi, dphi;
  /* partials along the chain (filled by linearize) */
  double dFmu_dpg, dFmu_dl, Qp, QE1, QE2, El;
  double dG_dP1, dG_dPmu;
  /* the state part of every tangent: dF = cF dP_mu; d(dq1/dt) = wKl du + ...;
   * d(dP_mu/dt) = a20 dp1 + a22 dP_mu + ... (filled by linearize) */
  int vlin; /* the valve follows the controller output (not saturated, not replayed) */
  double cF, wKl, a20, a22;
} lin;

typedef struct ctx {
  const pf_model *m;
  pf_sim *s;
  double ac;    /* alpha_contact in use, rad */
  double err_t; /* time of the failure */
  double err_a1;
  double err_l;
  int err_what;
  long nrhs;
  int slide; /* sliding along a valve limit (slide.c): -1 V_min, +1 V_max, 0 not */
} ctx;

/* Records a failure of the right-hand side in c (the time, the angle, the muscle length l:
 * NAN where it has none, and the status what, for the run's message) and returns what. */
static inline int pf__fail_at(ctx *c, double t, double a1, double l, int what) {
  c->err_t = t; c->err_a1 = a1; c->err_l = l; c->err_what = what;
  return what;
}

/* The sliding mode of the anti-windup switch (slide.c; docs/model.md section 5), for
 * the integrator; the side is c->slide. pf__slide_eval: the right-hand side (and the
 * sensitivities', and with g != NULL the switching functions, whose g[2], g[3] are
 * then h0, h1: sliding lasts while both are positive). pf__slide_project: z_I (y[3])
 * and its sensitivities (S may be NULL) onto the constraint u = V_lim; o (may be NULL)
 * receives all of pf__slide_obs but lambda, u recomputed from the result. Both return
 * PF_OK or a status recorded in c. */
pf_status pf__slide_eval(ctx *c, double t, const double *y, double *dy, const double *S, double *dS,
                         double *g);
pf_status pf__slide_project(ctx *c, double t, double *y, double *S, pf__slide_obs *o);
/* The side (-1 V_min, +1 V_max) on which (t, y) slides, or
 * 0 (also where the plant cannot be evaluated); (t, y) must be close enough to the
 * limit that holding V_ref there moves the valve pressure by at most dp_tol (Pa). */
int pf__slide_entry(ctx *c, double t, const double *y, double dp_tol);
/* The jump of z_I's sensitivities (S, np blocks of NY) where the command at (t, y), just
 * past a valve limit, crossed it without sliding and the anti-windup switch changed
 * z_I's rate there (frozen <-> integrating). PF_OK or a status recorded in c. */
pf_status pf__freeze_jump(ctx *c, double t, const double *y, double *S);
/* The limit V_lim of side c->slide, V. */
double pf__slide_vref(const ctx *c);

/* One simulation at m's tolerances, without the accuracy guard (simulate.c; pf_simulate
 * in guard.c is this plus the guard). */
pf_status pf__sim_run(const pf_model *m, pf_sim *s, pf_error *err);
/* Tests: on = 1 makes pf__sim_run take the baseline (SSE2) instance of its hot path even
 * on a CPU with AVX (simulate.c, PF_SIM_AVX), 0 the default; process-wide, set it only
 * while no simulation runs. Returns 1 if runs now take the AVX instance. */
int pf__sim_set_baseline_isa(int on);

/* pf__plant, pf__rhs, pf__plant_sample: the right-hand side and the outputs at a sample,
 * inline in plant_rhs.h (included by simulate.c). */
/* dF_mu/dp at muscle length l (m^2): the pressure term of the muscle force. */
double pf__dFmu_dpg(const pf_model *m, double l);
/* Adds the chain partials to L (after pf__plant), needed by the tangents below. */
void pf__linearize(const pf_model *m, lin *L);
/* Directional derivative of the right-hand side along (S, e_id) at L: df = J S + df/dtheta
 * (S and df of length NY; S may be NULL = 0, df may be NULL). g: the geometric direction
 * (SP_GEO, SP_ALPHA1), else NULL. Returns the derivative of F; *de_out (may be NULL)
 * receives that of e. */
double pf__tangent(const ctx *c, const lin *L, sp_id id, const geo_dir *g, const double *S,
                   double *df, double *de_out);
/* The derivative of the controller output u along (S, e_id) at L (the du inside
 * pf__tangent), for the projection onto a sliding constraint. */
double pf__tangent_u(const ctx *c, const lin *L, sp_id id, const geo_dir *g, const double *S);
/* pf__tangent for every sensitivity set on c->s at once (S_j at S + NY j): dS (may be
 * NULL) receives df, dF (may be NULL, np entries) the derivatives of F. */
void pf__tangents(const ctx *c, const lin *L, const double *restrict S, double *restrict dS,
                  double *restrict dF);
/* The geometric directions of the SP_GEO parameters at a1 (closed form, central
 * differences) into s->gd. PF_OK or PF_ERR_ASSEMBLY / PF_ERR_DOMAIN. */
pf_status pf__geo_dirs(const pf_model *m, pf_sim *s, double a1, int need_rate);
/* pf__geo_dirs at the point L of c's run (nothing without SP_GEO parameters); a failure
 * is recorded in c (pf__fail_at, as every failure of the right-hand side) and returned.
 * Inline: the outputs call it at every sample. */
static inline pf_status pf__geo_dirs_at(ctx *c, const lin *L, int need_rate) {
  if (!c->s->ngeo) return PF_OK;
  const pf_status st = pf__geo_dirs(c->m, c->s, L->a1, need_rate);
  if (__builtin_expect(st == PF_OK, 1)) return PF_OK;
  return (pf_status)pf__fail_at(c, L->t, L->a1, NAN, st);
}
/* dS/dt for every sensitivity at the point L just evaluated by pf__plant: linearises L,
 * the geometric directions (pf__geo_dirs_at), the tangents. Shared by the integrator's
 * right-hand side and the sliding mode's (slide.c). PF_OK or pf__geo_dirs's status. */
pf_status pf__sens_rhs(ctx *c, lin *L, const double *S, double *dS);
/* The a1-derivatives of kF, kW1, l5 at sample k (cached central differences; one-sided
 * where a neighbour does not assemble) into g (dl5_da = 0). */
void pf__alpha_dir(const pf_model *m, pf_sim *s, size_t k, geo_dir *g);
/* For tests: f(t, y), J = df/dy (row-major NY x NY) and df/dtheta_j (np x NY, j-major) for
 * the sensitivities set on s, with s's input and geometry. J and fth may be NULL. */
pf_status pf__sim_rhs(const pf_model *m, pf_sim *s, double t, const double *y, double *f, double *J,
                double *fth, pf_error *err);
/* For tests: fn (NULL: off) is called with user after every accepted sliding step. */
void pf__sim_set_slide_hook(pf_sim *s, pf__slide_fn fn, void *user);
/* a1-derivatives of the RHS kinematics at a1 by central differences. Returns 1, or 0 if a
 * neighbour does not assemble (d is then not usable). */
int pf__kin_deriv(const pf_model *m, double a1, pf_kin *d);

/* ---------------------------------------------------------------- input */

/* Segment index i with t[i] <= t <= t[i+1], starting from the cached one. */
static inline size_t pf__find_seg(pf_sim *s, double t) {
  const double *T = s->t;
  const size_t last = s->n - 2; /* the last segment (n >= 2) */
  size_t i = s->seg;
  if (t >= T[i]) /* the common case: the same or a later segment */
    while (i < last && t > T[i + 1]) i++;
  else
    while (i > 0 && t < T[i]) i--;
  s->seg = i;
  return i;
}

/* The segment of t clamped to the sampled interval (pf__input_clamp, pf__find_seg) into
 * *tc: the common case, t inside the cached segment, needs no clamp. */
static inline size_t pf__seg_at(pf_sim *s, double t, double *tc);

/* t clamped to the sampled interval (never extrapolate; written so that each clamp is one
 * max or min instruction, a NaN t stays NaN). */
static inline double pf__input_clamp(const pf_sim *s, double t) {
  const double t0 = s->t0, tn = s->tn;
  t = t < t0 ? t0 : t;
  return t > tn ? tn : t;
}

static inline size_t pf__seg_at(pf_sim *s, double t, double *tc) {
  const double *T = s->t;
  size_t i = s->seg;
  if (t >= T[i]) { /* >= t0: only the upper clamp can act, and the search goes forward */
    if (t <= T[i + 1]) {
      *tc = t;
      return i;
    }
    const double u = t > s->tn ? s->tn : t;
    *tc = u;
    /* no bound test: T[n - 1] = tn >= u stops the search at segment n - 2 at the latest
     * (and a NaN u at once) */
    while (u > T[i + 1]) i++;
    s->seg = i;
    return i;
  }
  *tc = pf__input_clamp(s, t);
  return pf__find_seg(s, *tc);
}

/* a1 and da1/dt at dx = t - t_i on segment i. */
static inline double pf__input_a1_seg(const pf_sim *s, int interp, size_t i, double dx, double *rate) {
  if (interp == PF_INTERP_LINEAR) {
    const double sl = (s->a1[i + 1] - s->a1[i]) / (s->t[i + 1] - s->t[i]);
    if (rate) *rate = sl;
    return s->a1[i] + sl * dx;
  }
  const double a = s->ca[i], b = s->cb[i], c = s->cc[i];
  if (rate) *rate = c + dx * (2 * b + 3 * a * dx);
  return s->a1[i] + dx * (c + dx * (b + dx * a));
}

/* a1(t) and da1/dt, t clamped to the sampled interval. */
static inline double pf__input_a1(pf_sim *s, int interp, double t, double *rate) {
  t = pf__input_clamp(s, t);
  const size_t i = pf__find_seg(s, t);
  return pf__input_a1_seg(s, interp, i, t - s->t[i], rate);
}

static inline double pf__input_vref(pf_sim *s, double t) {
  if (t <= s->t[0]) return s->vref[0];
  if (t >= s->t[s->n - 1]) return s->vref[s->n - 1];
  const size_t i = pf__find_seg(s, t);
  const double w = (t - s->t[i]) / (s->t[i + 1] - s->t[i]);
  return s->vref[i] + w * (s->vref[i + 1] - s->vref[i]);
}

#endif
