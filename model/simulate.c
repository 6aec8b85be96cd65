/*
 * simulate.c: the integration of the dynamic plant (docs/model.md sections 3-9), the
 * simulation workspace pf_sim and the forward sensitivities.
 *
 * State y = [p1, q1, P_mu, z_I, z_D] (Pa, Pa/s, Pa absolute, N s, N). The input a1(t)
 * is interpolated with Steffen's monotone cubic, with exactly GSL's slopes and end slopes
 * (the coefficients are computed here so that evaluation can use a cached segment index
 * instead of a binary search per call), or linearly. A replayed V_ref(t) is linear.
 *
 * Integration: an embedded explicit Runge-Kutta pair with error control and dense
 * output, Bogacki-Shampine 3(2) (default) or Dormand-Prince 5(4), stepping across the
 * input knots and interpolating the state at the sample times. The per-sample geometry
 * (a function of a1 and the linkage only) is cached in the pf_sim and reused while the
 * linkage and the input are unchanged, which is the common case in fits and sweeps; so
 * are, per sample, the state-independent terms of the outputs (muscle-force terms, spring
 * force; keyed on the muscle and spring parameters as well) and the trace columns that
 * depend on the input and the geometry only.
 * A closed loop with an integral term can slide along a valve limit (the anti-windup
 * switch, docs/model.md section 5): the step loop then switches to the sliding mode of
 * slide.c and back (slide_update); it is compiled separately for loops without an
 * integral term, which carry none of it.
 *
 * Forward sensitivities (pf_sim_set_sensitivities): S_j = dy/dtheta_j obeys
 * dS_j/dt = df/dy S_j + df/dtheta_j (plant.c) and is integrated with the same stages and
 * steps as the state; the error control looks at the state only, so the state, and
 * every output, is bit-identical with and without sensitivities. Since the same explicit
 * Runge-Kutta formulas are applied to the linear sensitivity system, S_j is the exact
 * derivative of the discrete solution for the accepted step sequence (while sliding,
 * z_I's sensitivities are projected onto the sliding constraint, as z_I itself).
 *
 * All mutable state lives in the pf_sim; the pf_model is only read.
 */
#include "plant_rhs.h"
#include "pf_math.h"

#include <math.h>
#include <stddef.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>


/* Nominal magnitudes of the state components: the absolute tolerance of component i is
 * solver.atol * nominal[i]. Pressures ~1 bar, q1 ~ 1 bar * omega_n is set per model. */
/* The relative tolerance acts on a state's size only up to the change of it that moves F
 * by this many newtons (error_scales). Uncapped, rtol |y| grows with the pressures: at
 * 3-10 bar gauge (forces of 40-240 N, a stiff object, an underdamped valve) the per-step
 * allowance reached 1e-4 N and the run missed the 1e-4 N promise by up to 6x. 3 N keeps
 * the steps of the reference inputs within 1 % (paper_free_motion) and 5 % (steps) of
 * the uncapped ones; 1 N costs 4 % and 12 %. */
#define PF_RTOL_SPAN_N 3.0
/* Kinks: at most this many shortened retries of one step; a shortened step ends this
 * fraction of its length past the estimated kink. */
#define PF_KINK_TRIES 3
#define PF_KINK_EPS 1e-3
/* NY rounded up to even: the integrator's rows (rk_run) are 16-byte aligned, so that
 * their pairs of lanes load as aligned operands of the arithmetic; the padding lane is 0
 * in every row (pf__sim_run clears the rows, and only NY lanes are ever written). */
#define NYP 6
_Static_assert(NYP == NY + 1 && NYP % 2 == 0, "NYP: NY rounded up to even");

/* The state components, for messages. */
static const char *const state_names[NY] = {
    "valve output pressure p1", "rate of the valve output pressure dp1/dt",
    "muscle pressure p_mu", "integral of the force error", "filtered force error"};

/* fmin and fmax with their NaN rule (a NaN argument gives the other one), inline: the
 * library calls are not inlined without -ffinite-math-only, and the step control calls
 * them several times a step. */
static inline double min2(double a, double b) { return (a < b || b != b) ? a : b; }
static inline double max2(double a, double b) { return (a > b || b != b) ? a : b; }

/* ---------------------------------------------------------------- error scales */

/* The largest dF/dP_mu over the input (N/Pa): kF times the pressure term of the muscle
 * force, at the ends of the muscle-length range (dF_mu/dp is monotone in l). */
static double force_per_pressure(const pf_model *m, const pf_sim *s) {
  const pf_params *p = &m->p;
  double d = 0.0;
  for (int k = 0; k < 2; k++) {
    const double l5 = k ? s->geo_l5_hi : s->geo_l5_lo;
    d = fmax(d, fabs(pf__dFmu_dpg(m, pf__muscle_length(p, pf__stroke(p, l5)))));
  }
  return d * s->geo_kF_max;
}

/* The error of each state is measured in units of fingertip force, the output the
 * accuracy promise is about: atol_i = solver.atol * nominal_i with nominal_i the change
 * of state i that moves F by about 1 N. Pressures: P_N = 1 N / max dF/dP_mu (a few kPa;
 * never more than 1 bar). q1 = dp1/dt reaches F only through p1: under the valve
 * dynamics an error dq in q1 shifts the integral of p1 by dq / omega_n^2, an error dp in
 * p1 by dp 2 zeta / omega_n, so q1's nominal is P_N 2 zeta omega_n (P_N omega_n for an
 * underdamped valve, zeta < 1/2, where the peak of the p1 response sets it). z_I: the
 * integral that moves the valve command by P_N / K_V (P_N / (K_V Ki)), z_D likewise
 * through Kd / Tf (at most 1 in their own units). The relative part acts on gauge
 * pressures (off = p_atm for P_mu) and is capped in force units too: it grows with
 * |y_i - off_i| only up to cap_i = PF_RTOL_SPAN_N nominal_i (see there). z_I has no
 * relative part when it drives the command (Ki > 0, cap 0): its size is the offset the
 * controller has built up, not a scale of its error, and a strong integral loop
 * amplifies what a relative part allows (datasets/steps.csv with Ki = 20 V/(N s): F off
 * by 1.3e-4 N with it, 7e-5 N without). */
static void error_scales(const pf_model *m, const pf_sim *s, double *atol, double *off, double *cap) {
  const pf_params *p = &m->p;
  const double dFdP = force_per_pressure(m, s);
  double PN = dFdP > 0.0 ? 1.0 / dFdP : 1e5;
  if (!(PN <= 1e5)) PN = 1e5;
  const double KV = p->valve.K_V, Ki = p->controller.Ki, Kd = p->controller.Kd;
  const double zeta2 = 2.0 * p->valve.zeta;
  const double nominal[NY] = {PN, PN * p->valve.omega_n * (zeta2 > 1.0 ? zeta2 : 1.0), PN,
                              Ki > 0.0 ? fmin(1.0, PN / (KV * Ki)) : 1.0,
                              Kd > 0.0 ? fmin(1.0, PN * p->controller.Tf / (KV * Kd)) : 1.0};
  for (int i = 0; i < NY; i++) {
    atol[i] = p->solver.atol * nominal[i];
    off[i] = i == 2 ? p->environment.p_atm : 0.0;
    cap[i] = i == 3 && Ki > 0.0 ? 0.0 : PF_RTOL_SPAN_N * nominal[i];
  }
  for (int i = NY; i < NYP; i++) { /* the padding lane of rk_error_bs32: |0| / (1 + 0) */
    atol[i] = 1.0;
    off[i] = cap[i] = 0.0;
  }
}

/* ---------------------------------------------------------------- input */

static void steffen_coeffs(pf_sim *s) {
  const size_t n = s->n;
  const double *x = s->t, *y = s->a1;
  double *yp = s->cc; /* slopes = c coefficients */
  yp[0] = (y[1] - y[0]) / (x[1] - x[0]);
  for (size_t i = 1; i + 1 < n; i++) {
    const double hi = x[i + 1] - x[i], him1 = x[i] - x[i - 1];
    const double si = (y[i + 1] - y[i]) / hi, sim1 = (y[i] - y[i - 1]) / him1;
    const double pi = (sim1 * hi + si * him1) / (him1 + hi);
    const double sg1 = sim1 < 0 ? -1.0 : 1.0, sg2 = si < 0 ? -1.0 : 1.0;
    yp[i] = (sg1 + sg2) * min2(fabs(sim1), min2(fabs(si), 0.5 * fabs(pi)));
  }
  yp[n - 1] = (y[n - 1] - y[n - 2]) / (x[n - 1] - x[n - 2]);
  for (size_t i = 0; i + 1 < n; i++) {
    const double hi = x[i + 1] - x[i], si = (y[i + 1] - y[i]) / hi;
    s->ca[i] = (yp[i] + yp[i + 1] - 2 * si) / hi / hi;
    s->cb[i] = (3 * si - 2 * yp[i] - yp[i + 1]) / hi;
  }
}

/* The turns of a Steffen input: the interior samples where the sampled a1 changes
 * direction or starts or stops moving (the secants on the two sides differ in sign, or
 * one of them is 0 and the other not). Steffen's slope there is 0, and a step that
 * straddles such a sample can step over a whole excursion of a1 that lasts one or two
 * sample intervals (a quantisation blip of a recorded angle: no stage falls inside it,
 * and with muscle.volume_change its pressure pulse, 0.1 N on the fingertip, was lost);
 * steps end on the turns instead (pf_simulate). A smooth motion has a few turns per
 * period; a noisy one has many, and needs the steps. */
static void input_turns(pf_sim *s) {
  s->nturn = 0;
  for (size_t i = 1; i + 1 < s->n; i++) {
    const double d0 = s->a1[i] - s->a1[i - 1], d1 = s->a1[i + 1] - s->a1[i];
    if (d0 * d1 < 0.0 || ((d0 == 0.0) != (d1 == 0.0))) s->turn[s->nturn++] = i;
  }
}

/* The time of the first turn after t (INFINITY if none); *k is the search hint. */
static inline double next_turn(const pf_sim *s, double t, size_t *k) {
  while (*k < s->nturn && s->t[s->turn[*k]] <= t) ++*k;
  return *k < s->nturn ? s->t[s->turn[*k]] : INFINITY;
}

/* ---------------------------------------------------------------- Runge-Kutta pairs */

typedef struct rk_tab {
  int stages, order_low;
  double c[7], a[7][7], b[7], e[7]; /* e = b - b_hat */
} rk_tab;

static const rk_tab BS32 = {
    4, 2,
    {0, 0.5, 0.75, 1.0},
    {{0}, {0.5}, {0, 0.75}, {2.0 / 9, 1.0 / 3, 4.0 / 9}},
    {2.0 / 9, 1.0 / 3, 4.0 / 9, 0},
    {2.0 / 9 - 7.0 / 24, 1.0 / 3 - 0.25, 4.0 / 9 - 1.0 / 3, -0.125}};

static const rk_tab DP54 = {
    7, 4,
    {0, 0.2, 0.3, 0.8, 8.0 / 9, 1.0, 1.0},
    {{0},
     {0.2},
     {3.0 / 40, 9.0 / 40},
     {44.0 / 45, -56.0 / 15, 32.0 / 9},
     {19372.0 / 6561, -25360.0 / 2187, 64448.0 / 6561, -212.0 / 729},
     {9017.0 / 3168, -355.0 / 33, 46732.0 / 5247, 49.0 / 176, -5103.0 / 18656},
     {35.0 / 384, 0, 500.0 / 1113, 125.0 / 192, -2187.0 / 6784, 11.0 / 84}},
    {35.0 / 384, 0, 500.0 / 1113, 125.0 / 192, -2187.0 / 6784, 11.0 / 84, 0},
    {71.0 / 57600, 0, -71.0 / 16695, 71.0 / 1920, -17253.0 / 339200, 22.0 / 525, -1.0 / 40}};

/* Dense output at theta in [0,1] of a step of size h from y0 to y1 for n components,
 * with stage derivatives K (stage l, component i at K[l * ks + i]). BS32: cubic Hermite
 * (order 3, uses the FSAL stage). DP54: Hairer's 4th-order continuous extension (dopri5
 * contd5). */
static void dense(const rk_tab *tb, double th, double h, int n, const double *y0,
                  const double *y1, const double *K, int ks, double *out) {
  if (tb == &BS32) {
    const double t2 = th * th, t3 = t2 * th;
    const double h00 = 2 * t3 - 3 * t2 + 1, h10 = (t3 - 2 * t2 + th) * h, h01 = -2 * t3 + 3 * t2,
                 h11 = (t3 - t2) * h;
    for (int i = 0; i < n; i++)
      out[i] = h00 * y0[i] + h10 * K[i] + h01 * y1[i] + h11 * K[3 * ks + i];
    return;
  }
  static const double d1 = -12715105075.0 / 11282082432.0, d3 = 87487479700.0 / 32700410799.0,
                      d4 = -10690763975.0 / 1880347072.0, d5 = 701980252875.0 / 199316789632.0,
                      d6 = -1453857185.0 / 822651844.0, d7 = 69997945.0 / 29380423.0;
  const double th1 = 1.0 - th;
  for (int i = 0; i < n; i++) {
    const double r2 = y1[i] - y0[i];
    const double r3 = h * K[i] - r2;
    const double r4 = r2 - h * K[6 * ks + i] - r3;
    const double r5 = h * (d1 * K[i] + d3 * K[2 * ks + i] + d4 * K[3 * ks + i] + d5 * K[4 * ks + i] +
                           d6 * K[5 * ks + i] + d7 * K[6 * ks + i]);
    out[i] = y0[i] + th * (r2 + th1 * (r3 + th * (r4 + th1 * r5)));
  }
}

/* The state the outputs at sample k read (p1, P_mu, z_I, z_D; not q1): p1 into its trace
 * column, the others into the workspace's ys. */
static inline __attribute__((always_inline)) void put_state(pf_sim *s, size_t k, double p1, double Pmu,
                                                            double zI, double zD) {
  s->tr.p1_Pa[k] = p1;
  s->ys.Pmu[k] = Pmu;
  s->ys.zI[k] = zI;
  s->ys.zD[k] = zD;
}

/* The four columns put_state writes, in restrict locals for a loop over samples (a store
 * through them does not make the compiler reload the workspace's pointers). */
typedef struct state_cols {
  double *restrict p1, *restrict Pmu, *restrict zI, *restrict zD;
} state_cols;

static inline __attribute__((always_inline)) void put_cols(const state_cols *o, size_t k, double p1, double Pmu,
                                                           double zI, double zD) {
  o->p1[k] = p1;
  o->Pmu[k] = Pmu;
  o->zI[k] = zI;
  o->zD[k] = zD;
}

/* The state's cubic Hermite on a step of size h from (y0, f0) to (y1, f1) in powers of th:
 * out_i = y0_i + th (c1_i + th (c2_i + th c3_i)) with c1 = h f0, c2 = 3 d - 2 h f0 - h f1,
 * c3 = h f0 + h f1 - 2 d, d = y1 - y0 (the interpolant of dense(), in the form that costs
 * least per sample: the coefficients once per step), for the components the outputs read
 * (all but q1), in two pairs: (P_mu, z_I) and (p1, z_D). */
typedef struct herm4 {
  v2d y0[2], c1[2], c2[2], c3[2];
} herm4;

static inline v2d v2_pair(const double *x, int i, int j) { return (v2d){x[i], x[j]}; }

static inline __attribute__((always_inline)) void hermite_coeffs(double h, const double *restrict y0,
                                                                 const double *restrict y1,
                                                                 const double *restrict f0,
                                                                 const double *restrict f1, herm4 *H) {
  for (int j = 0; j < 2; j++) {
    const v2d a = j ? v2_pair(y0, 0, 4) : v2_ld(y0 + 2), d = (j ? v2_pair(y1, 0, 4) : v2_ld(y1 + 2)) - a;
    const v2d hf0 = h * (j ? v2_pair(f0, 0, 4) : v2_ld(f0 + 2)), hf1 = h * (j ? v2_pair(f1, 0, 4) : v2_ld(f1 + 2));
    H->y0[j] = a;
    H->c1[j] = hf0;
    H->c2[j] = 3 * d - 2 * hf0 - hf1;
    H->c3[j] = hf0 + hf1 - 2 * d;
  }
}

/* Component i of the same interpolant, by itself (the same numbers as a lane of
 * hermite_coeffs and hermite_put). */
static inline double hermite_comp(double th, double h, double y0, double y1, double f0, double f1) {
  const double d = y1 - y0, hf0 = h * f0, hf1 = h * f1;
  return y0 + th * (hf0 + th * ((3 * d - 2 * hf0 - hf1) + th * (hf0 + hf1 - 2 * d)));
}

/* The state at th from hermite_coeffs, into sample k (put_state). */
static inline __attribute__((always_inline)) void hermite_put(double th, const herm4 *H, const state_cols *o,
                                                              size_t k) {
  v2d v[2];
  for (int j = 0; j < 2; j++) v[j] = H->y0[j] + th * (H->c1[j] + th * (H->c2[j] + th * H->c3[j]));
  put_cols(o, k, v[1][0], v[0][0], v[0][1], v[1][1]);
}

/* Where, as a fraction of the step, the first switching function changes sign (linear
 * interpolation between the step's ends); 2 if none does. A value within a rounding-size
 * band of zero has no side: an input that rests exactly on the contact angle, or a step
 * that already ends at a kink, needs no retry. Bands: N, rad, V, V (h0, h1 in V/s while
 * sliding), Pa, Pa, ratio. */
static inline __attribute__((always_inline)) double kink_fraction(const double *g0, const double *g1) {
  static const double band[NG] = {1e-9, 1e-12, 1e-12, 1e-12, 1e-6, 1e-6, 1e-12};
  /* most steps change no sign: one branch-free test of the products, in pairs */
  v2d pm = {0.0, 0.0};
  for (int k = 0; k + 1 < NG; k += 2) {
    const v2d pk = v2_ld(g0 + k) * v2_ld(g1 + k);
    pm = v2_min(pk, pm);
  }
  const double plast = (NG % 2) ? g0[NG - 1] * g1[NG - 1] : 0.0;
  if (!(pm[0] < 0.0 || pm[1] < 0.0 || plast < 0.0)) return 2.0;
  double th = 2.0;
  for (int k = 0; k < NG; k++)
    if (g0[k] * g1[k] < 0.0 && fabs(g0[k]) > band[k] && fabs(g1[k]) > band[k]) {
      const double f = g0[k] / (g0[k] - g1[k]);
      th = min2(th, f > 0.0 ? f : 0.0);
    }
  return th;
}

/* A step that ends near a valve limit (g[2] = u - V_min, g[3] = u - V_max), where the
 * anti-windup switch of docs/model.md section 5 sits and a sliding mode may start
 * (slide_update): 2 if it crossed it, 1 if the command is at most this step's change
 * of it away from the limit, else 0. The error estimate rejects most attempts whose stages straddle the
 * switch (z_I's rate jumps there), so a sliding solution shows up as accepted steps
 * that approach the limit without crossing it, as well as steps that cross it. */
static int near_valve_limit(const double *g0, const double *g1) {
  if (g0[2] * g1[2] < 0.0 || g0[3] * g1[3] < 0.0) return 2; /* crossed */
  return fabs(g1[2]) <= fabs(g1[2] - g0[2]) || fabs(g1[3]) <= fabs(g1[3] - g0[3]);
}

/* The smallest step at time t: about 45 ulp of t; a step across the anti-windup switch
 * (z_I's rate jumps there) must be shorter than atol_zI / |e|, a few 1e-13 s at
 * rtol = atol = 1e-10. */
static inline double hmin_at(double t) { return 1e-14 * max2(1.0, fabs(t)); }

/* en^(-1/3) for en in (0, 1e10]: a bit-level first guess (within 4 %) refined by two
 * Newton steps (relative error below 2e-5; the step factor needs a few digits, and cbrt
 * costs ~70 instructions a call). */
static double inv_cbrt(double en) {
  uint64_t i;
  double y;
  memcpy(&i, &en, sizeof i);
  i = 0x553ef0ff289dd796ULL - i / 3;
  memcpy(&y, &i, sizeof y);
  for (int k = 0; k < 2; k++) y *= (4.0 - en * y * y * y) * (1.0 / 3);
  return y;
}

/* en^(-1/(q+1)): inv_cbrt for the 3(2) pair (much cheaper than pow), pow otherwise. */
static double errfac(const rk_tab *tb, double en, double expo) {
  return tb->order_low == 2 ? inv_cbrt(en) : pow(en, -expo);
}

/* ---------------------------------------------------------------- sensitivities */

#define LK(f) offsetof(pf_params, linkage.f)
/* How each parameter of the table enters the right-hand side; entries not listed
 * (solver settings, word options, the assembly mode) have no sensitivity. */
static const struct sp_name { const char *name; sp_id id; size_t off; } sp_names[] = {
    {"linkage.l1", SP_GEO, LK(l1)}, {"linkage.l2", SP_GEO, LK(l2)}, {"linkage.d2", SP_GEO, LK(d2)},
    {"linkage.g2", SP_GEO, LK(g2)}, {"linkage.h2", SP_GEO, LK(h2)}, {"linkage.l4", SP_GEO, LK(l4)},
    {"linkage.h0", SP_GEO, LK(h0)}, {"linkage.hx", SP_GEO, LK(hx)}, {"linkage.hx1", SP_GEO, LK(hx1)},
    {"linkage.l5max", SP_L5MAX, 0}, {"linkage.m_c", SP_MC, 0}, {"linkage.alpha_min", SP_NONE, 0},
    {"linkage.alpha_max", SP_NONE, 0}, {"muscle.l0", SP_L0, 0}, {"muscle.l_i", SP_LI, 0},
    {"muscle.r_i", SP_RI, 0}, {"muscle.s_i", SP_SI, 0}, {"muscle.n_i", SP_NI, 0},
    {"muscle.h", SP_H, 0}, {"muscle.E", SP_E, 0}, {"muscle.p_mu0", SP_PMU0, 0},
    {"spring.k_m", SP_KM, 0}, {"spring.F_m0", SP_FM0, 0}, {"spring.C_att1", SP_CATT1, 0},
    {"controller.Kp", SP_KP, 0}, {"controller.Ki", SP_KI, 0}, {"controller.Kd", SP_KD, 0},
    {"controller.Tf", SP_TF, 0}, {"object.K_obj", SP_KOBJ, 0}, {"object.alpha_contact", SP_AC, 0},
    {"valve.K_V", SP_KV, 0}, {"valve.zeta", SP_ZETA, 0}, {"valve.omega_n", SP_WN, 0},
    {"valve.V_min", SP_VMIN, 0}, {"valve.V_max", SP_VMAX, 0}, {"flow.C", SP_C, 0},
    {"flow.b", SP_B, 0}, {"flow.laminar_ratio", SP_XL, 0}, {"environment.T", SP_T, 0},
    {"environment.p_atm", SP_PATM, 0}, {"environment.R", SP_R, 0},
    {"environment.rho0", SP_RHO0, 0}, {"environment.g", SP_G, 0},
};

static void sens_free(pf_sim *s) {
  free(s->sp); free(s->mgeo); free(s->geo_h); free(s->gd); free(s->sens); free(s->swork);
  s->sp = NULL; s->mgeo = NULL; s->geo_h = NULL; s->gd = NULL; s->sens = NULL; s->swork = NULL;
  s->np = s->ngeo = 0;
  s->sens_valid = 0;
}

/* The entry of sp_names for table index i, or NULL with a message. */
static const struct sp_name *sp_lookup(int i, pf_error *err) {
  const pf_param_desc *d = pf_param_info(i);
  if (!d) {
    pf_seterr(err, PF_ERR_INVALID, "sensitivities: %d is not a parameter-table index (0 to %d)", i,
              pf_param_count() - 1);
    return NULL;
  }
  for (size_t k = 0; k < sizeof sp_names / sizeof sp_names[0]; k++)
    if (strcmp(sp_names[k].name, d->name) == 0) return &sp_names[k];
  const char *why = d->kind == PF_PARAM_WORD            ? "a word option"
                    : strncmp(d->name, "solver.", 7) == 0 ? "a solver setting"
                                                          : "a discrete choice";
  pf_seterr(err, PF_ERR_INVALID,
            "sensitivities: %s is %s, not a real physical parameter (sensitivities exist for "
            "the real parameters of the linkage, muscle, spring, controller, object, valve, "
            "flow and environment)",
            d->name, why);
  return NULL;
}

pf_status pf_sim_set_sensitivities(pf_sim *s, int np, const int *param_idx, pf_error *err) {
  if (!s) return pf_seterr(err, PF_ERR_INVALID, "pf_sim_set_sensitivities: NULL workspace");
  if (np < 0 || (np > 0 && !param_idx))
    return pf_seterr(err, PF_ERR_INVALID, "pf_sim_set_sensitivities: need np >= 0 and %s",
                     np < 0 ? "a non-negative count" : "a parameter index list");
  if (np > PF_SENS_MAX)
    return pf_seterr(err, PF_ERR_INVALID, "pf_sim_set_sensitivities: at most %d parameters, got %d",
                     PF_SENS_MAX, np);
  const struct sp_name *found[PF_SENS_MAX];
  for (int j = 0; j < np; j++)
    if (!(found[j] = sp_lookup(param_idx[j], err))) return err ? err->status : PF_ERR_INVALID;
  sens_free(s);
  s->tr.n = 0;
  if (np == 0) return PF_OK;
  const size_t nS = (size_t)np * NY;
  s->sp = calloc((size_t)np, sizeof *s->sp);
  s->mgeo = malloc(2 * (size_t)np * sizeof *s->mgeo);
  s->geo_h = calloc((size_t)np, sizeof *s->geo_h);
  s->gd = calloc((size_t)np, sizeof *s->gd);
  s->sens = malloc(3 * (size_t)(np + 1) * s->nmax * sizeof *s->sens);
  s->swork = malloc(11 * nS * sizeof *s->swork);
  if (!s->sp || !s->mgeo || !s->geo_h || !s->gd || !s->sens || !s->swork) {
    sens_free(s);
    return pf_seterr(err, PF_ERR_NOMEM, "out of memory for %d sensitivities of %zu samples", np, s->nmax);
  }
  for (int j = 0; j < np; j++) {
    s->sp[j].table_idx = param_idx[j];
    s->sp[j].id = found[j]->id;
    s->sp[j].geo_off = found[j]->off;
    s->ngeo += found[j]->id == SP_GEO;
  }
  s->np = np;
  return PF_OK;
}

const double *pf_sim_sensitivity(const pf_sim *s, int output, int j) {
  if (!s || !s->sens_valid || s->tr.n == 0 || output < 0 || output > 2 || j < PF_SENS_ALPHA1 || j >= s->np)
    return NULL;
  return s->sens + ((size_t)output * (size_t)(s->np + 1) + (size_t)(j + 1)) * s->nmax;
}

/* The models with one linkage dimension moved by -/+ its step, for the geometric
 * directions (pf__kin reads the dimensions from the parameters alone). */
static void prepare_geo_models(const pf_model *m, pf_sim *s) {
  for (int j = 0; j < s->np; j++) {
    if (s->sp[j].id != SP_GEO) continue;
    const double v = *(const double *)((const char *)&m->p + s->sp[j].geo_off);
    s->geo_h[j] = 4e-6 * (fabs(v) + m->p.linkage.l4); /* relative to the linkage's size */
    for (int k = 0; k < 2; k++) {
      pf_model *mk = &s->mgeo[2 * j + k];
      *mk = *m;
      *(double *)((char *)&mk->p + s->sp[j].geo_off) = v + (k ? 1 : -1) * s->geo_h[j];
    }
  }
}

/* dS/dt for every sensitivity at the point L just evaluated by pf__plant (plant.c: the
 * sliding mode's right-hand side shares it). */
static int sens_rhs(ctx *c, lin *L, const double *S, double *dS) {
  return (int)pf__sens_rhs(c, L, S, dS);
}

/* Right-hand side of the state and, with sensitivities on, of every S_j. */
static inline __attribute__((always_inline)) int eval(ctx *c, const int fl, double t, const double *y,
                                                      double *dy, const double *S, double *dS,
                                                      double *g) {
  if (!c->s->np) return pf__rhs(c, fl, t, y, dy, g);
  lin L;
  const int st = pf__plant(c, t, y, dy, g, NULL, &L);
  if (st != PF_OK) return st;
  return sens_rhs(c, &L, S, dS);
}

/* eval, or the sliding mode's right-hand side while the command slides along a limit. */
static int eval_mode(ctx *c, double t, const double *y, double *dy, const double *S, double *dS,
                     double *g) {
  return c->slide ? (int)pf__slide_eval(c, t, y, dy, S, dS, g) : eval(c, c->s->rhs_fl, t, y, dy, S, dS, g);
}

/* Output sensitivities at sample k from the point L (outputs evaluated there). */
static int store_sens(ctx *c, size_t k, lin *L, const double *S) {
  pf_sim *s = c->s;
  const size_t nm = s->nmax, np1 = (size_t)s->np + 1;
  double *F = s->sens, *PM = s->sens + np1 * nm, *P1 = s->sens + 2 * np1 * nm;
  pf__linearize(c->m, L);
  const pf_status st = pf__geo_dirs_at(c, L, 0); /* L is at the sample: t[k], a1[k] */
  if (st != PF_OK) return st;
  double dF[PF_SENS_MAX];
  pf__tangents(c, L, S, NULL, dF);
  for (int j = 0; j < s->np; j++) {
    const size_t at = (size_t)(j + 1) * nm + k;
    const sp_id id = s->sp[j].id;
    F[at] = dF[j];
    PM[at] = S[NY * j + 2] - (id == SP_PATM ? 1.0 : 0.0);
    P1[at] = S[NY * j];
  }
  geo_dir ga;
  pf__alpha_dir(c->m, s, k, &ga);
  F[k] = pf__tangent(c, L, SP_ALPHA1, &ga, NULL, NULL, NULL);
  PM[k] = P1[k] = 0.0; /* pressures are states: no direct dependence on alpha_1 */
  return PF_OK;
}

/* ---------------------------------------------------------------- pf_sim */

pf_sim *pf_sim_create(size_t n_max, pf_error *err) {
  if (n_max < 2) {
    pf_seterr(err, PF_ERR_INVALID, "pf_sim_create: need room for at least 2 samples");
    return NULL;
  }
  pf_sim *s = calloc(1, sizeof *s);
  const int nc = 15; /* trace columns, in pf_trace field order */
  if (s) {
    s->nmax = n_max;
    s->t = malloc(n_max * sizeof(double));
    s->a1 = malloc(n_max * sizeof(double));
    s->vref = malloc(n_max * sizeof(double));
    s->ca = malloc(n_max * sizeof(double));
    s->cb = malloc(n_max * sizeof(double));
    s->cc = malloc(n_max * sizeof(double));
    s->turn = malloc(n_max * sizeof(size_t));
    s->geo = malloc(n_max * sizeof(pf_geo));
    s->samp_buf = malloc(7 * n_max * sizeof(double));
    if (s->samp_buf) {
      double **cols[] = {&s->samp.kF, &s->samp.kW1, &s->samp.Fmu0, &s->samp.dFmu, &s->samp.A0, &s->samp.l,
                         &s->samp.iV};
      for (int c = 0; c < 7; c++) *cols[c] = s->samp_buf + (size_t)c * n_max;
    }
    s->tseg = malloc(n_max * sizeof(pf_tseg));
    s->tseg_ok = malloc(n_max);
    s->tkin = malloc(n_max * sizeof(pf_tkin));
    s->tnode = malloc(n_max * sizeof(pf_tnode));
    s->buf = malloc(n_max * (size_t)nc * sizeof(double));
    s->ys.Pmu = malloc(3 * n_max * sizeof(double));
    s->ys.zI = s->ys.Pmu ? s->ys.Pmu + n_max : NULL;
    s->ys.zD = s->ys.Pmu ? s->ys.Pmu + 2 * n_max : NULL;
    s->held = calloc(n_max, 1);
  }
  if (!s || !s->t || !s->a1 || !s->vref || !s->ca || !s->cb || !s->cc || !s->turn || !s->geo || !s->samp_buf ||
      !s->tseg || !s->tseg_ok || !s->tkin || !s->tnode || !s->buf || !s->ys.Pmu || !s->held) {
    pf_sim_destroy(s);
    pf_seterr(err, PF_ERR_NOMEM, "out of memory for a simulation of %zu samples", n_max);
    return NULL;
  }
  double **cols[] = {&s->tr.time_s, &s->tr.alpha1_rad, &s->tr.F_N, &s->tr.Fref_N, &s->tr.e_N,
                     &s->tr.vref_V, &s->tr.p1_Pa, &s->tr.pmu_Pa, &s->tr.Fmu_N, &s->tr.Fx_N,
                     &s->tr.l5_m, &s->tr.stroke_m, &s->tr.theta1_rad, &s->tr.theta2_rad,
                     &s->tr.beta_rad};
  for (int c = 0; c < nc && c < (int)(sizeof cols / sizeof cols[0]); c++) *cols[c] = s->buf + (size_t)c * n_max;
  return s;
}

void pf_sim_destroy(pf_sim *s) {
  if (!s) return;
  sens_free(s);
  free(s->t); free(s->a1); free(s->vref); free(s->ca); free(s->cb); free(s->cc); free(s->turn);
  free(s->geo); free(s->samp_buf); free(s->tseg); free(s->tseg_ok); free(s->tkin); free(s->tnode); free(s->buf);
  free(s->ys.Pmu); free(s->held); free(s->guard_F); free(s->guard_held);
  free(s);
}

pf_status pf_sim_set_input(pf_sim *s, size_t n, const double *t, const double *a1, const double *vref,
                     pf_error *err) {
  if (!s || !t || !a1) return pf_seterr(err, PF_ERR_INVALID, "pf_sim_set_input: NULL argument");
  if (n < 2) return pf_seterr(err, PF_ERR_INVALID, "the input needs at least 2 samples, got %zu", n);
  if (n > s->nmax)
    return pf_seterr(err, PF_ERR_INVALID, "the input has %zu samples, the workspace holds %zu", n, s->nmax);
  for (size_t i = 0; i < n; i++) {
    if (!isfinite(t[i]) || !isfinite(a1[i]) || (vref && !isfinite(vref[i])))
      return pf_seterr(err, PF_ERR_NONFINITE, "input sample %zu (t = %g s) is not finite", i, t[i]);
    if (i > 0 && !(t[i] > t[i - 1]))
      return pf_seterr(err, PF_ERR_INVALID,
                       "input time must increase strictly: sample %zu has t = %.17g s after %.17g s",
                       i, t[i], t[i - 1]);
  }
  s->n = n;
  memcpy(s->t, t, n * sizeof(double));
  s->t0 = t[0];
  s->tn = t[n - 1];
  memcpy(s->a1, a1, n * sizeof(double));
  s->has_vref = vref != NULL;
  if (vref) memcpy(s->vref, vref, n * sizeof(double));
  steffen_coeffs(s);
  input_turns(s);
  s->seg = 0;
  s->geo_valid = 0;
  s->tr.n = 0;
  /* each term of the interpolant must stay finite over its segment: an angle such as
   * 1e306 rad is finite but its slope is not, and would reach the model as NaN */
  for (size_t i = 0; i + 1 < n; i++) {
    const double h = t[i + 1] - t[i];
    if (isfinite(s->ca[i] * h * h * h) && isfinite(s->cb[i] * h * h) && isfinite(s->cc[i] * h) &&
        isfinite(s->cc[i + 1] * h))
      continue;
    s->n = 0;
    return pf_seterr(err, PF_ERR_NONFINITE,
                     "input samples %zu and %zu (t = %.6g s and %.6g s): alpha1 goes from %.6g to "
                     "%.6g rad, too steep to interpolate (the slope is not finite)",
                     i, i + 1, t[i], t[i + 1], a1[i], a1[i + 1]);
  }
  return PF_OK;
}

pf_status pf_sim_input_at(const pf_sim *s, int interp, double t, double *a1, double *vref) {
  if (!s || s->n < 2 || !a1) return PF_ERR_INVALID;
  pf_sim tmp = *s; /* shallow copy: find_seg only moves the copy's segment hint */
  tmp.seg = 0;
  size_t lo = 0, hi = s->n - 1; /* binary search for a good starting hint */
  while (hi - lo > 1) {
    size_t mid = (lo + hi) / 2;
    if (s->t[mid] <= t) lo = mid; else hi = mid;
  }
  tmp.seg = lo < s->n - 1 ? lo : s->n - 2;
  *a1 = pf__input_a1(&tmp, interp, t, NULL);
  if (vref) *vref = s->has_vref ? pf__input_vref(&tmp, t) : NAN;
  return PF_OK;
}

void pf_sim_set_exact_kinematics(pf_sim *s, int exact) {
  if (s) s->exact_kin = exact != 0;
}

void pf_sim_set_cancel(pf_sim *s, pf_sim_cancel_fn cancel, void *user) {
  if (!s) return;
  s->cancel = cancel;
  s->cancel_user = user;
}

const pf_trace *pf_sim_trace(const pf_sim *s) { return s ? &s->pub : NULL; }
const pf_sim_stats *pf_sim_get_stats(const pf_sim *s) { return s ? &s->st : NULL; }

/* After the geometry cache was filled for the linkage s->geo_key: how the right-hand side
 * evaluates each of its segments, the trace columns of the input and the geometry (time,
 * alpha1, l5, angles; written here once, not per run), the first sample outside the
 * working range (part of the key), and the output cache, which depends on it, is stale. */
static void geo_segments(pf_sim *s) {
  pf__trace_w *tr = &s->tr;
  const double lo = s->geo_key.alpha_min - 1e-12, hi = s->geo_key.alpha_max + 1e-12;
  s->geo_outside = s->n;
  for (size_t i = 0; i < s->n; i++) {
    if (s->geo_outside == s->n && (s->a1[i] < lo || s->a1[i] > hi)) s->geo_outside = i;
    const pf_geo *g = &s->geo[i];
    tr->time_s[i] = s->t[i];
    tr->alpha1_rad[i] = s->a1[i];
    tr->l5_m[i] = g->l5;
    tr->theta1_rad[i] = g->th1; tr->theta2_rad[i] = g->th2; tr->beta_rad[i] = g->beta;
  }
  s->samp_valid = 0;
  s->tkin_valid = 0;
  s->tseg_valid = 0;
  for (size_t i = 0; i + 1 < s->n; i++) {
    pf_geo *g = &s->geo[i];
    const double da = s->a1[i + 1] - s->a1[i];
    g->inv_da = 0.0;
    g->herm = da == 0.0 ? 2 : (fabs(da) <= PF_HERMITE_MAX_DA && g->dstate == 1 && g[1].dstate == 1 && !g->hfail);
    if (g->herm == 1) {
      g->inv_da = 1.0 / da;
      const double v0[3] = {g->kF, g->kW1, g->l5}, v1[3] = {g[1].kF, g[1].kW1, g[1].l5};
      const double d0[3] = {g->dkF * da, g->dkW1 * da, g->dl5 * da};
      const double d1[3] = {g[1].dkF * da, g[1].dkW1 * da, g[1].dl5 * da};
      for (int q = 0; q < 3; q++) { /* the cubic Hermite in powers of th */
        g->pc[q][0] = d0[q];
        g->pc[q][1] = 3 * (v1[q] - v0[q]) - 2 * d0[q] - d1[q];
        g->pc[q][2] = 2 * (v0[q] - v1[q]) + d0[q] + d1[q];
      }
    }
  }
  s->geo[s->n - 1].herm = 0;
}

/* Whether each segment's cubic Hermite in a1 (geo_segments) would miss the closed form at
 * its midpoint by more than PF_HERMITE_REL of a quantity's largest magnitude over the
 * input (sim_internal.h): pf_geo.hfail, so that the segment takes the closed form. Only
 * segments wider than PF_HERMITE_CHECK_DA that could keep a Hermite are evaluated. */
static void hermite_check(const pf_model *m, pf_sim *s) {
  double mx[3] = {0.0, 0.0, 0.0};
  for (size_t i = 0; i < s->n; i++) {
    const pf_geo *g = &s->geo[i];
    const double v[3] = {g->kF, g->kW1, g->l5};
    for (int q = 0; q < 3; q++) mx[q] = fmax(mx[q], fabs(v[q]));
  }
  const double tol[3] = {PF_HERMITE_REL_KF * mx[0], PF_HERMITE_REL_KW1 * mx[1], PF_HERMITE_REL_L5 * mx[2]};
  for (size_t i = 0; i < s->n; i++) {
    pf_geo *g = &s->geo[i];
    g->hfail = 0;
    if (i + 1 == s->n) break;
    const double da = s->a1[i + 1] - s->a1[i];
    if (!(fabs(da) > PF_HERMITE_CHECK_DA && fabs(da) <= PF_HERMITE_MAX_DA && g->dstate == 1 && g[1].dstate == 1))
      continue;
    pf_kin k;
    if (pf__kin(m, s->a1[i] + 0.5 * da, &k, NULL) != PF_OK) { g->hfail = 1; continue; }
    const double v0[3] = {g->kF, g->kW1, g->l5}, v1[3] = {g[1].kF, g[1].kW1, g[1].l5};
    const double d0[3] = {g->dkF, g->dkW1, g->dl5}, d1[3] = {g[1].dkF, g[1].dkW1, g[1].dl5};
    const double ex[3] = {k.kF, k.kW1, k.l5};
    for (int q = 0; q < 3; q++) /* the Hermite at th = 1/2: the mean and da (v0' - v1') / 8 */
      if (!(fabs(0.5 * (v0[q] + v1[q]) + 0.125 * da * (d0[q] - d1[q]) - ex[q]) <= tol[q])) g->hfail = 1;
  }
}

/* The cache (pf_geo) depends on the input and on pf_params.linkage, compared whole and
 * bitwise (padding included: a spurious miss only costs a refill, a hit implies equal
 * values). */
static int fill_geo(const pf_model *m, pf_sim *s, pf_error *err) {
  const pf_params *p = &m->p;
  if (s->geo_valid && memcmp(&s->geo_key, &p->linkage, sizeof s->geo_key) == 0) return PF_OK;
  s->geo_valid = 0; /* a fill that fails half-way must not leave a valid-looking cache */
  double lo, hi;
  pf_assembly_range(m, &lo, &hi);
  s->geo_alo = lo;
  s->geo_ahi = hi;
  for (size_t i = 0; i < s->n; i++) {
    pf_pose ps;
    pf_kin k;
    pf_pose_deriv dk;
    int dst = PF_ERR_DOMAIN;
    int st = pf__kin_geo(m, s->a1[i], &k, &ps, &dk, &dst);
    if (st == PF_ERR_ASSEMBLY)
      return pf_seterr(err, st,
                       "t = %.6g s: alpha1 = %.6g deg cannot be assembled by this linkage "
                       "(assemblable range %.4f to %.4f deg)",
                       s->t[i], PF_RAD2DEG(s->a1[i]), PF_RAD2DEG(lo), PF_RAD2DEG(hi));
    if (st != PF_OK)
      return pf_seterr(err, st, "t = %.6g s: alpha1 = %.6g deg is a toggle position (singular statics)",
                       s->t[i], PF_RAD2DEG(s->a1[i]));
    pf_geo *g = &s->geo[i];
    s->geo_kF_max = i ? max2(s->geo_kF_max, fabs(k.kF)) : fabs(k.kF);
    s->geo_l5_lo = i ? min2(s->geo_l5_lo, k.l5) : k.l5;
    s->geo_l5_hi = i ? max2(s->geo_l5_hi, k.l5) : k.l5;
    g->kF = k.kF; g->kW1 = k.kW1; g->l5 = k.l5;
    g->th1 = ps.theta1; g->th2 = ps.theta2; g->beta = ps.beta;
    g->dstate = dst == PF_OK ? 1 : -1;
    if (g->dstate == 1) {
      g->dkF = dk.kF; g->dkW1 = dk.kW; g->dl5 = dk.l5;
      g->dth1 = dk.theta1; g->dth2 = dk.theta2; g->dbeta = dk.beta;
    }
  }
  hermite_check(m, s);
  memcpy(&s->geo_key, &p->linkage, sizeof s->geo_key);
  geo_segments(s);
  s->geo_valid = 1;
  return PF_OK;
}

pf_status pf_sim_set_input_near(pf_sim *s, const pf_sim *ref, const double *a1, double max_da_rad,
                                pf_error *err) {
  if (!s || !ref || !a1 || s == ref)
    return pf_seterr(err, PF_ERR_INVALID, "pf_sim_set_input_near: NULL argument or s == ref");
  if (ref->n < 2) return pf_seterr(err, PF_ERR_INVALID, "pf_sim_set_input_near: ref has no input");
  if (!(max_da_rad >= 0 && max_da_rad <= PF_NEAR_MAX_DA))
    return pf_seterr(err, PF_ERR_INVALID, "pf_sim_set_input_near: max_da_rad = %g: expected in [0, %g] rad",
                     max_da_rad, PF_NEAR_MAX_DA);
  const pf_status st = pf_sim_set_input(s, ref->n, ref->t, a1, ref->has_vref ? ref->vref : NULL, err);
  if (st != PF_OK || !ref->geo_valid) return st;
  for (size_t i = 0; i < s->n; i++) /* else pf_simulate computes the closed form */
    if (!(fabs(a1[i] - ref->a1[i]) <= max_da_rad) || ref->geo[i].dstate != 1 ||
        !(a1[i] > ref->geo_alo && a1[i] < ref->geo_ahi))
      return PF_OK;
  for (size_t i = 0; i < s->n; i++) {
    const pf_geo *r = &ref->geo[i];
    pf_geo *g = &s->geo[i];
    const double d = a1[i] - ref->a1[i];
    *g = *r; /* the derivatives stay those at ref's angle: an O(d) change of a slope */
    g->kF = r->kF + r->dkF * d; g->kW1 = r->kW1 + r->dkW1 * d; g->l5 = r->l5 + r->dl5 * d;
    g->th1 = r->th1 + r->dth1 * d; g->th2 = r->th2 + r->dth2 * d; g->beta = r->beta + r->dbeta * d;
    s->geo_kF_max = i ? max2(s->geo_kF_max, fabs(g->kF)) : fabs(g->kF);
    s->geo_l5_lo = i ? min2(s->geo_l5_lo, g->l5) : g->l5;
    s->geo_l5_hi = i ? max2(s->geo_l5_hi, g->l5) : g->l5;
  }
  s->geo_key = ref->geo_key;
  geo_segments(s);
  s->geo_alo = ref->geo_alo;
  s->geo_ahi = ref->geo_ahi;
  s->geo_valid = 1;
  return PF_OK;
}

static int fail_msg(const ctx *c, pf_error *err) {
  const pf_params *p = &c->m->p;
  switch (c->err_what) {
  case PF_ERR_ASSEMBLY:
    return pf_seterr(err, PF_ERR_ASSEMBLY, "t = %.6g s: alpha1 = %.6g deg cannot be assembled",
                     c->err_t, PF_RAD2DEG(c->err_a1));
  case PF_ERR_DOMAIN:
    if (isfinite(c->err_l) && c->err_l != 0.0)
      return pf_seterr(err, PF_ERR_DOMAIN,
                       "t = %.6g s: muscle length l = %.3f mm is outside (0, h = %.3f mm) at "
                       "alpha1 = %.6g deg (check muscle.l0, linkage.l5max, spring.C_att1)",
                       c->err_t, c->err_l * 1e3, p->muscle.h * 1e3, PF_RAD2DEG(c->err_a1));
    return pf_seterr(err, PF_ERR_DOMAIN, "t = %.6g s: singular coupler statics at alpha1 = %.6g deg",
                     c->err_t, PF_RAD2DEG(c->err_a1));
  default:
    return pf_seterr(err, c->err_what, "t = %.6g s: %s", c->err_t, pf_strerror(c->err_what));
  }
}

/* The cubic Hermite in dx = t - t_i (pf_tseg's column) of one quantity on a segment of
 * 1 / h = ih, from its values v0, v1 and a1-derivatives d0, d1 at the two samples and the
 * interpolant's slopes r0, r1 there, into c[j] (of dx^j); herm = 2 (a1 does not move:
 * r0 = r1 = 0, v1 = v0) gives the sample's value. */
static inline void herm_t(double v0, double d0, double v1, double d1, double r0, double r1, double ih,
                          int herm, double c[4]) {
  const double m0 = d0 * r0, m1 = d1 * r1, sl = herm == 2 ? 0.0 : (v1 - v0) * ih;
  c[0] = v0;
  c[1] = m0;
  c[2] = (3 * sl - 2 * m0 - m1) * ih;
  c[3] = (m0 + m1 - 2 * sl) * ih * ih;
}

/* That cubic at the segment's midpoint, (v0 + v1) / 2 + h (m0 - m1) / 8 (e8 = h / 8). Both
 * interpolants (it and the a1 path) match the values and the time derivatives at the two
 * ends, so their difference has a double zero at each end and its size shows there. */
static inline double mid_t(double v0, double d0, double v1, double d1, double r0, double r1, double e8) {
  return 0.5 * (v0 + v1) + e8 * (d0 * r0 - d1 * r1);
}

static void tseg_put(pf_tseg *T, int col, const double c[4]) {
  for (int j = 0; j < 4; j++) pf__tseg_set(T, j, col, c[j]);
}

/* The kinematic level of the time cubics (sim_internal.h) for segment i: pf_tkin and the
 * a1, kF, kW1, l5 columns of its pf_tseg, from the geometry cache (the a1 path's own
 * numbers at the samples, pf_geo, and at the midpoint, its a1-Hermite) and the input's
 * interpolant. Segments that cannot keep a cubic (herm 0) get only their herm. */
static void tkin_seg(pf_sim *s, int interp, size_t i) {
  static const int col[3] = {TS_KF, TS_KW1, TS_L5};
  const pf_geo *g = &s->geo[i], *g1 = g + 1;
  pf_tkin *K = &s->tkin[i];
  K->herm = g->herm;
  if (g->herm != 1 && g->herm != 2) return;
  const double h = s->t[i + 1] - s->t[i];
  K->e8 = 0.125 * h;
  K->ih = 1.0 / h;
  const double v0[3] = {g->kF, g->kW1, g->l5}, v1[3] = {g1->kF, g1->kW1, g1->l5};
  double d0[3] = {0.0, 0.0, 0.0}, d1[3] = {0.0, 0.0, 0.0};
  if (g->dstate == 1) { d0[0] = g->dkF; d0[1] = g->dkW1; d0[2] = g->dl5; }
  if (g1->dstate == 1) { d1[0] = g1->dkF; d1[1] = g1->dkW1; d1[2] = g1->dl5; }
  double r0 = 0.0, r1 = 0.0, B = 0.0;
  if (g->herm == 1) {
    pf__input_a1_seg(s, interp, i, 0.0, &r0);
    pf__input_a1_seg(s, interp, i, h, &r1);
    const double th = (pf__input_a1_seg(s, interp, i, 0.5 * h, NULL) - s->a1[i]) * g->inv_da;
    double va[3];
    for (int q = 0; q < 3; q++) {
      va[q] = v0[q] + th * (g->pc[q][0] + th * (g->pc[q][1] + th * g->pc[q][2]));
      K->dev[q] = fabs(va[q] - mid_t(v0[q], d0[q], v1[q], d1[q], r0, r1, K->e8));
    }
    K->l5m = va[2];
    /* |th| <= T over the segment (the interpolant's coefficients bound a1 - a1_i), so
     * |l5 - l5_i| <= sum_j |pc_j| T^(j+1) (the a1-Hermite of l5) */
    const double da = interp == PF_INTERP_LINEAR
                          ? fabs(s->a1[i + 1] - s->a1[i])
                          : h * (fabs(s->cc[i]) + h * (fabs(s->cb[i]) + h * fabs(s->ca[i])));
    const double Tb = da * fabs(g->inv_da);
    B = Tb * (fabs(g->pc[2][0]) + Tb * (fabs(g->pc[2][1]) + Tb * fabs(g->pc[2][2])));
  }
  K->r0 = r0;
  K->r1 = r1;
  K->B = B;
  pf_tseg *T = &s->tseg[i];
  double c[4] = {s->a1[i], 0.0, 0.0, 0.0}; /* a1: the interpolant's own polynomial */
  if (interp == PF_INTERP_LINEAR) {
    c[1] = (s->a1[i + 1] - s->a1[i]) / h; /* pf__input_a1_seg's slope */
  } else {
    c[1] = s->cc[i]; c[2] = s->cb[i]; c[3] = s->ca[i];
  }
  tseg_put(T, TS_A1, c);
  for (int q = 0; q < 3; q++) {
    herm_t(v0[q], d0[q], v1[q], d1[q], r0, r1, K->ih, g->herm, c);
    tseg_put(T, col[q], c);
  }
  const double z[4] = {0.0, 0.0, 0.0, 0.0};
  tseg_put(T, TS_SPARE, z);
}

/* The kinematic level for the whole input, and the largest |kF|, |kW1|, |l5| over it. */
static void fill_tkin(pf_sim *s, int interp) {
  double mx[3] = {0.0, 0.0, 0.0};
  for (size_t i = 0; i < s->n; i++) {
    const pf_geo *g = &s->geo[i];
    const double v[3] = {g->kF, g->kW1, g->l5};
    for (int q = 0; q < 3; q++) mx[q] = fabs(v[q]) > mx[q] ? fabs(v[q]) : mx[q]; /* inline: fmax is a call */
  }
  memcpy(s->tkin_mx, mx, sizeof mx);
  for (size_t i = 0; i + 1 < s->n; i++) tkin_seg(s, interp, i);
}

/* The muscle level's node at sample i (pf_tnode): A0, dF_mu/dp and 1/V there, the a1 path's
 * own numbers (chain_at of the cached l5, which the output cache o holds for the same
 * muscle and spring parameters: fill_samp runs first), and their analytic a1-derivatives
 * (when the geometry cache has them). */
static void tmus_node(const pf_model *m, const pf_geo *g, const pf_samp *o, size_t i, pf_tnode *N) {
  const double l = o->l[i];
  N->ok = pf__muscle_in_domain(&m->p, l); /* chain_at's test */
  N->l = l;
  for (int j = 0; j < 3; j++) N->v[j] = N->d[j] = 0.0;
  if (!N->ok) return;
  const double iV = o->iV[i];
  N->v[0] = o->A0[i]; N->v[1] = o->dFmu[i]; N->v[2] = iV;
  if (g->dstate != 1) return;
  /* dl/dl5 = 1 (l = l0 - l5max - C_att1 + l5), dFs/dl5 = -k_m, d(1/V)/dl = -V'/V^2 */
  double dd;
  const double dF0 = pf__muscle_terms_dl(&m->mk, l, &dd);
  N->d[0] = (dF0 + m->p.spring.k_m) * g->dl5;
  N->d[1] = dd * g->dl5;
  N->d[2] = -pf__muscle_dV_dl(&m->mk, l) * iV * iV * g->dl5;
}

/* The muscle level of segment i: whether it keeps its cubic (its flag in tseg_ok), and if
 * so the A0, dF_mu/dp, 1/V columns of T. It keeps it when both samples' muscle lengths are
 * inside (0, h), a bound of the muscle length over it stays 1e-6 h inside (0, h) (the
 * cubic path has no domain check), and each column agrees at the midpoint with the a1
 * path it replaces (the a1-Hermite of kF, kW1, l5, then chain_at) within tol[] (kF, kW1,
 * l5, A0, dF_mu/dp, 1/V). */
static int tmus_seg(const pf_model *m, const pf_tkin *K, const pf_tnode *N0, const pf_tnode *N1,
                    const double tol[6], pf_tseg *T) {
  static const int col[3] = {TS_A0, TS_DFMU, TS_IV};
  const double mu = m->p.muscle.h, margin = 1e-6 * mu;
  if (!N0->ok || !N1->ok || (K->herm != 1 && K->herm != 2)) return 0;
  if (!(N0->l - K->B > margin && N0->l + K->B < mu - margin)) return 0;
  if (K->herm == 1) {
    for (int q = 0; q < 3; q++)
      if (!(K->dev[q] <= tol[q])) return 0;
    chain_pt q;
    if (!chain_at(m, K->l5m, &q)) return 0;
    const double va[3] = {q.A0, q.dFmu, q.iV};
    for (int j = 0; j < 3; j++)
      if (!(fabs(va[j] - mid_t(N0->v[j], N0->d[j], N1->v[j], N1->d[j], K->r0, K->r1, K->e8)) <= tol[3 + j]))
        return 0;
  }
  for (int j = 0; j < 3; j++) {
    double c[4];
    herm_t(N0->v[j], N0->d[j], N1->v[j], N1->d[j], K->r0, K->r1, K->ih, K->herm, c);
    tseg_put(T, col[j], c);
  }
  return 1;
}

/* The muscle level for the whole input over a valid kinematic level and an output cache
 * valid for the same muscle and spring parameters (its nodes' values). The tolerances are
 * PF_TSEG_REL of each quantity's largest magnitude over the samples whose muscle length
 * is inside (0, h). */
static void fill_samp(const pf_model *m, pf_sim *s);
static void fill_tmus(const pf_model *m, pf_sim *s) {
  fill_samp(m, s); /* valid already after sim_prepare's own call */
  double mx[6] = {0.0, 0.0, 0.0, 0.0, 0.0, 0.0};
  int all = 1;
  for (size_t i = 0; i < s->n; i++) {
    pf_tnode *N = &s->tnode[i];
    tmus_node(m, &s->geo[i], &s->samp, i, N);
    all &= N->ok;
    for (int q = 0; q < 3 && N->ok; q++) mx[3 + q] = fabs(N->v[q]) > mx[3 + q] ? fabs(N->v[q]) : mx[3 + q];
  }
  if (all) {
    memcpy(mx, s->tkin_mx, sizeof s->tkin_mx);
  } else {
    for (size_t i = 0; i < s->n; i++) {
      const pf_geo *g = &s->geo[i];
      const double v[3] = {g->kF, g->kW1, g->l5};
      for (int q = 0; q < 3 && s->tnode[i].ok; q++) mx[q] = fabs(v[q]) > mx[q] ? fabs(v[q]) : mx[q];
    }
  }
  double tol[6];
  for (int q = 0; q < 6; q++) tol[q] = PF_TSEG_REL * mx[q];
  for (size_t i = 0; i + 1 < s->n; i++)
    s->tseg_ok[i] = (unsigned char)tmus_seg(m, &s->tkin[i], &s->tnode[i], &s->tnode[i + 1], tol, &s->tseg[i]);
}

/* The time cubics (pf_tseg) for this run, each level unless it is valid for its key (the
 * kinematic one for this input rule, the muscle one for these muscle and spring
 * parameters), whether the right-hand side uses them (not with the closed-form
 * kinematics, a test hook, and not with the volume change, whose rate term takes dl5/da1
 * and da1/dt from the a1 path), and the run's rhs_flags. */
static void fill_tseg(const pf_model *m, pf_sim *s) {
  const pf_params *p = &m->p;
  s->rhs_fl = rhs_flags(m, s);
  s->tseg_use = !s->exact_kin && !p->muscle.volume_change;
  if (!s->tseg_use) return;
  if (!s->tkin_valid || memcmp(&s->tkin_key, &p->input, sizeof s->tkin_key) != 0) {
    s->tseg_valid = 0; /* the muscle level reads this one */
    fill_tkin(s, p->input.interp);
    memcpy(&s->tkin_key, &p->input, sizeof s->tkin_key);
    s->tkin_valid = 1;
  }
  if (s->tseg_valid && memcmp(&s->tseg_km, &p->muscle, sizeof s->tseg_km) == 0 &&
      memcmp(&s->tseg_ks, &p->spring, sizeof s->tseg_ks) == 0)
    return;
  fill_tmus(m, s);
  memcpy(&s->tseg_km, &p->muscle, sizeof s->tseg_km);
  memcpy(&s->tseg_ks, &p->spring, sizeof s->tseg_ks);
  s->tseg_valid = 1;
}

/* The per-sample output cache (pf_samp) and the trace's stroke column from the geometry
 * cache, unless they are valid for these muscle and spring parameters. A sample whose
 * muscle length is outside (0, h) keeps NaN terms: its output reports the domain error. */
static void fill_samp(const pf_model *m, pf_sim *s) {
  const pf_params *p = &m->p;
  if (s->samp_valid && memcmp(&s->samp_km, &p->muscle, sizeof s->samp_km) == 0 &&
      memcmp(&s->samp_ks, &p->spring, sizeof s->samp_ks) == 0)
    return;
  s->samp_bad = s->n;
  for (size_t i = 0; i < s->n; i++) {
    const pf_geo *g = &s->geo[i];
    pf_samp *o = &s->samp;
    chain_pt q;
    o->kF[i] = g->kF; o->kW1[i] = g->kW1;
    if (chain_at(m, g->l5, &q)) {
      o->Fmu0[i] = q.Fmu0; o->dFmu[i] = q.dFmu; o->A0[i] = q.A0; o->iV[i] = q.iV;
    } else
      o->Fmu0[i] = o->dFmu[i] = o->A0[i] = o->iV[i] = NAN;
    o->l[i] = q.l;
    if (s->samp_bad == s->n && !pf__muscle_in_domain(p, q.l)) s->samp_bad = i;
    s->tr.stroke_m[i] = q.C_att;
  }
  memcpy(&s->samp_km, &p->muscle, sizeof s->samp_km);
  memcpy(&s->samp_ks, &p->spring, sizeof s->samp_ks);
  s->samp_valid = 1;
}

/* The domain error of the first sample whose muscle length is outside (0, h). */
static int samp_bad_err(ctx *c, pf_error *err) {
  const pf_sim *s = c->s;
  domain_err(c, s->t[s->samp_bad], s->a1[s->samp_bad], s->samp.l[s->samp_bad]);
  return fail_msg(c, err);
}

/* The state at sample k (put_state) and, with sensitivities, their sensitivities. */
static int store(ctx *c, size_t k, const double *y, const double *S, pf_error *err) {
  put_state(c->s, k, y[0], y[2], y[3], y[4]);
  if (c->s->np) {
    lin L;
    if (pf__plant_sample(c, k, y, &L) != PF_OK || store_sens(c, k, &L, S) != PF_OK) return fail_msg(c, err);
  }
  return PF_OK;
}

/* outputs() for samples 0 to 2 floor(n / 2) - 1, two at a time: alg_at's chain (the
 * outputs' part) with a sample in each lane, the same operations in the same order (the
 * tendon's clip, the contact and the saturation as maxpd/minpd with alg_at's operand
 * order, so the same NaN and signed-zero results; V_min < V_max); fl: rhs_flags, a
 * constant at each call. Returns the first sample not done. tests/model/test_simulate.c
 * compares every sample with pf__plant_sample. */
static inline __attribute__((always_inline)) size_t outputs_pairs(const ctx *c, const int fl) {
  pf_sim *s = c->s;
  const pf_model *m = c->m;
  const pf_params *p = &m->p;
  pf__trace_w *tr = &s->tr;
  const pf_samp *o = &s->samp;
  const size_t n2 = s->n & ~(size_t)1;
#define V2_SET1(x) ((v2d){(x), (x)})
  const v2d zero = V2_SET1(m->zero), patm = V2_SET1(p->environment.p_atm), mg = V2_SET1(m->mg);
  const v2d ac = V2_SET1(c->ac), Kobj = V2_SET1(p->object.K_obj), iTf = V2_SET1(m->inv_Tf);
  const v2d Kp = V2_SET1(p->controller.Kp), Ki = V2_SET1(p->controller.Ki), Kd = V2_SET1(p->controller.Kd);
  const v2d Vmin = V2_SET1(p->valve.V_min), Vmax = V2_SET1(p->valve.V_max), Fx_lo = V2_SET1(m->Fx_lo);
#undef V2_SET1
  /* the columns in locals: the vector stores may alias anything, the workspace's pointers too */
  const double *restrict Pmu = s->ys.Pmu, *restrict zI = s->ys.zI, *restrict zD = s->ys.zD;
  const double *restrict Fmu0 = o->Fmu0, *restrict dFmu = o->dFmu, *restrict A0 = o->A0;
  const double *restrict kF = o->kF, *restrict kW1 = o->kW1, *restrict a1 = s->a1, *restrict vr = s->vref;
  double *restrict oF = tr->F_N, *restrict oFref = tr->Fref_N, *restrict oe = tr->e_N;
  double *restrict ov = tr->vref_V, *restrict opg = tr->pmu_Pa, *restrict oFmu = tr->Fmu_N;
  double *restrict oFx = tr->Fx_N;
  for (size_t k = 0; k < n2; k += 2) {
    const v2d pg = v2_ld(Pmu + k) - patm, dF = v2_ld(dFmu + k);
    const v2d Fx0 = v2_ld(A0 + k) + dF * pg;
    const v2d Fx = v2_max(Fx_lo, Fx0); /* pf__tendon_clip_lo */
    const v2d F = v2_ld(kF + k) * Fx + mg * v2_ld(kW1 + k);
    const v2d dac = v2_ld(a1 + k) - ac;
    const v2d Fref = Kobj * v2_max(dac, zero); /* zero < dac ? dac : zero */
    const v2d e = Fref - F;
    const v2d de = (e - v2_ld(zD + k)) * iTf;
    v2d u = Kp * e;
    if (fl & RF_PID) u += Ki * v2_ld(zI + k) + Kd * de;
    const v2d vin = (fl & RF_VREF) ? v2_ld(vr + k) : u;
    const v2d vref = v2_min(Vmax, v2_max(Vmin, vin)); /* sat_ordered */
    const v2d Fmu = v2_ld(Fmu0 + k) + dF * pg; /* pf__muscle_at */
    memcpy(oF + k, &F, sizeof F);
    memcpy(oFref + k, &Fref, sizeof F);
    memcpy(oe + k, &e, sizeof F);
    memcpy(ov + k, &vref, sizeof F);
    memcpy(opg + k, &pg, sizeof F);
    memcpy(oFmu + k, &Fmu, sizeof F);
    memcpy(oFx + k, &Fx, sizeof F);
  }
  return n2;
}

/* The trace columns that depend on the state, at every sample, from the state the run
 * stored (put_state) and the output cache: the same numbers as pf__plant_sample. One pass
 * after the run instead of a call per sample inside the step loop (where every output
 * value was spilled around the stages); outputs_held then sets the samples at which the
 * command was held at a valve limit while sliding. */
static inline __attribute__((always_inline)) void outputs(const ctx *c) {
  pf_sim *s = c->s;
  pf__trace_w *tr = &s->tr;
  const pf_samp *o = &s->samp;
  const size_t n = s->n;
  const int fl = s->rhs_fl;
  size_t k = fl == 0 ? outputs_pairs(c, 0) : fl == RF_VREF ? outputs_pairs(c, RF_VREF) : outputs_pairs(c, RF_PID);
  for (; k < n; k++) {
    const double y[NY] = {tr->p1_Pa[k], 0.0, s->ys.Pmu[k], s->ys.zI[k], s->ys.zD[k]};
    alg_pt A;
    alg_at(c, fl, s->a1[k], o->kF[k], o->kW1[k], o->A0[k], o->dFmu[k], y, s->has_vref ? s->vref[k] : 0.0, &A);
    tr->F_N[k] = A.F; tr->Fref_N[k] = A.Fref; tr->e_N[k] = A.e; tr->vref_V[k] = A.vref;
    tr->pmu_Pa[k] = A.pg;
    tr->Fmu_N[k] = pf__muscle_at(o->Fmu0[k], o->dFmu[k], A.pg); tr->Fx_N[k] = A.Fx;
  }
}

/* After outputs() of a run that slid along a valve limit: the command at the samples
 * stored while sliding is that limit (z_I was projected onto it only after each step). */
static void outputs_held(const ctx *c) {
  pf_sim *s = c->s;
  ctx h = *c;
  for (size_t k = 0; k < s->n; k++)
    if (s->held[k]) {
      h.slide = s->held[k];
      s->tr.vref_V[k] = pf__slide_vref(&h);
    }
}

/* Integrator state of one run. S, Stmp, S1, So and KS (7 stages) hold the
 * sensitivities (nS = NY np components each) in the workspace's swork. */
typedef struct rk_run {
  _Alignas(16) double y[NYP], ytmp[NYP], y1[NYP], yo[NYP], K[7][NYP];
  const rk_tab *tb;
  double t, h;
  int nS;
  double *S, *Stmp, *S1, *So, *KS;
  double g0[NG], g1[NG]; /* switching functions at the start and the end of the step */
} rk_run;

/* Checks and resets for a run: geometry cache, working-range warning, the models of the
 * geometric sensitivity directions. */
static int sim_prepare(const pf_model *m, pf_sim *s, pf_error *err) {
  s->tr.n = 0;
  s->sens_valid = 0;
  memset(&s->st, 0, sizeof s->st);
  s->st.first_outside_t = NAN;
  s->st.outside_a1 = NAN;
  if (s->held_dirty) { /* a previous run slid: its marks go (calloc'ed, kept clear otherwise) */
    memset(s->held, 0, s->nmax);
    s->held_dirty = 0;
  }
  const int st = fill_geo(m, s, err);
  if (st != PF_OK) return st;
  fill_samp(m, s);
  fill_tseg(m, s);
  if (s->geo_outside < s->n) {
    s->st.first_outside_t = s->t[s->geo_outside];
    s->st.outside_a1 = s->a1[s->geo_outside];
  }
  if (s->ngeo) prepare_geo_models(m, s);
  return PF_OK;
}

/* y(t0) = [0, 0, p_atm + p_mu0, 0, e(t0)] and its sensitivities; K[0] = f(t0, y0). */
static int sim_init(ctx *c, rk_run *R, pf_error *err) {
  pf_sim *s = c->s;
  const pf_params *p = &c->m->p;
  const double y0[NY] = {0.0, 0.0, p->environment.p_atm + p->muscle.p_mu0, 0.0, 0.0};
  memcpy(R->y, y0, sizeof y0);
  lin L;
  s->seg = 0;
  /* z_D(0) = e(0): e does not depend on z_D */
  if (pf__plant_sample(c, 0, R->y, &L) != PF_OK) return fail_msg(c, err);
  R->y[4] = L.e;
  if (R->nS) {
    memset(R->S, 0, sizeof(double) * (size_t)R->nS);
    pf__linearize(c->m, &L);
    if (pf__geo_dirs_at(c, &L, 0) != PF_OK) return fail_msg(c, err);
    for (int j = 0; j < s->np; j++) {
      double *Sj = R->S + NY * j, de;
      const sp_id id = s->sp[j].id;
      Sj[2] = (id == SP_PMU0 || id == SP_PATM) ? 1.0 : 0.0;
      pf__tangent(c, &L, id, id == SP_GEO ? &s->gd[j] : NULL, Sj, NULL, &de);
      Sj[4] = de;
    }
  }
  s->seg = 0;
  if (eval(c, s->rhs_fl, s->t[0], R->y, R->K[0], R->S, R->KS, R->g0) != PF_OK) return fail_msg(c, err);
  return store(c, 0, R->y, R->S, err); /* a bad sample 0 failed in pf__plant_sample above */
}

/* The sensitivity part of stage j: Stmp = S + h sum_l a[j][l] KS_l. */
static void sens_stage(const rk_tab *tb, rk_run *R, int j) {
  const int nS = R->nS;
  const double h = R->h, *KS = R->KS;
  if (tb == &BS32) /* the same numbers as the loop below, 3x cheaper */
    for (int i = 0; i < nS; i++)
      R->Stmp[i] = R->S[i] + h * (j == 1   ? 0.5 * KS[i]
                                  : j == 2 ? 0.75 * KS[nS + i]
                                           : (2.0 / 9) * KS[i] + (1.0 / 3) * KS[nS + i] +
                                                 (4.0 / 9) * KS[2 * nS + i]);
  else
    for (int i = 0; i < nS; i++) {
      double acc = 0.0;
      for (int l = 0; l < j; l++) acc += tb->a[j][l] * KS[l * nS + i];
      R->Stmp[i] = R->S[i] + h * acc;
    }
}

/* Bogacki-Shampine 3(2) stages written out (the hot path: no coefficient loops), with the
 * right-hand side specialised on fl (rhs_flags) and sens (with or without sensitivities):
 * constants at each instance, so that the version without sensitivities carries no test
 * of them. */
static inline __attribute__((always_inline)) int bs32_stages(ctx *c, rk_run *R, const int fl, const int sens) {
  const double h = R->h, t = R->t;
  const double *y = R->y, *K0 = R->K[0], *K1 = R->K[1], *K2 = R->K[2];
  double *yt = R->ytmp;
  const int nS = sens ? R->nS : 0;
  int st;
#define BS32_EVAL(tt, yy, j, g) \
  (sens ? eval(c, fl, tt, yy, R->K[j], R->Stmp, R->KS + (j) * nS, g) : (int)pf__rhs(c, fl, tt, yy, R->K[j], g))
  for (int i = 0; i < NY; i++) yt[i] = y[i] + h * (0.5 * K0[i]);
  if (sens) sens_stage(&BS32, R, 1);
  if ((st = BS32_EVAL(t + 0.5 * h, yt, 1, NULL)) != PF_OK) return st;
  for (int i = 0; i < NY; i++) yt[i] = y[i] + h * (0.75 * K1[i]);
  if (sens) sens_stage(&BS32, R, 2);
  if ((st = BS32_EVAL(t + 0.75 * h, yt, 2, NULL)) != PF_OK) return st;
  for (int i = 0; i < NY; i++)
    R->y1[i] = y[i] + h * ((2.0 / 9) * K0[i] + (1.0 / 3) * K1[i] + (4.0 / 9) * K2[i]);
  if (sens) sens_stage(&BS32, R, 3);
  /* FSAL: the last stage is evaluated at y1 */
  if ((st = BS32_EVAL(t + h, R->y1, 3, R->g1)) != PF_OK) return st;
#undef BS32_EVAL
  if (sens) memcpy(R->S1, R->Stmp, sizeof(double) * (size_t)nS);
  return PF_OK;
}

/* The stages of one step of size h from (t, y) with any pair, in either mode (sliding:
 * eval_mode): y1 = y(t + h) into R, stage derivatives into K / KS. PF_OK or the status
 * of a stage that left the model's domain. */
static int rk_stages_any(ctx *c, rk_run *R) {
  const rk_tab *tb = R->tb;
  const double h = R->h;
  for (int j = 1; j < tb->stages; j++) {
    for (int i = 0; i < NY; i++) {
      double acc = 0.0;
      for (int l = 0; l < j; l++) acc += tb->a[j][l] * R->K[l][i];
      R->ytmp[i] = R->y[i] + h * acc;
    }
    if (R->nS) sens_stage(tb, R, j);
    const int st = eval_mode(c, R->t + tb->c[j] * h, R->ytmp, R->K[j], R->Stmp, R->KS + j * R->nS,
                             j == tb->stages - 1 ? R->g1 : NULL);
    if (st != PF_OK) return st;
  }
  /* FSAL: the last stage is evaluated at y1 */
  memcpy(R->y1, R->ytmp, sizeof(double) * NY);
  if (R->nS) memcpy(R->S1, R->Stmp, sizeof(double) * (size_t)R->nS);
  return PF_OK;
}

/* The hot path (pf__sim_run, the 3(2) stages below) is compiled twice on x86-64: for the
 * baseline instruction set (SSE2) and for CPUs with AVX, chosen at run time
 * (pf__sim_run). AVX has no fused multiply-add, so both compile the same IEEE operations
 * in the same order and give the same numbers bit for bit (tests/model/test_simulate.c
 * compares them); AVX's three-operand forms only save the register copies that SSE2's
 * two-operand arithmetic needs (about 13 % of the instructions of a run). */
#if defined(__x86_64__) && defined(__GNUC__)
#define PF_SIM_AVX 1
#define PF_TARGET_AVX __attribute__((target("avx")))
#else
#define PF_SIM_AVX 0
#define PF_TARGET_AVX
#endif

/* One instance of the 3(2) stages without sensitivities per value of rhs_flags (and per
 * instruction set, PF_SIM_AVX), and one with them (eval takes the full right-hand side
 * pf__plant then, whatever fl). */
#define PF_BS32_INSTANCE(fl) \
  static __attribute__((noinline)) int bs32_stages_##fl(ctx *c, rk_run *R) { return bs32_stages(c, R, fl, 0); }
#define PF_BS32_INSTANCE_AVX(fl)                                                  \
  static __attribute__((noinline)) PF_TARGET_AVX int bs32_stages_##fl##_avx(ctx *c, rk_run *R) { \
    return bs32_stages(c, R, fl, 0);                                              \
  }
PF_BS32_INSTANCE(0)
PF_BS32_INSTANCE(1)
PF_BS32_INSTANCE(2)
#if PF_SIM_AVX
PF_BS32_INSTANCE_AVX(0)
PF_BS32_INSTANCE_AVX(1)
PF_BS32_INSTANCE_AVX(2)
#endif
_Static_assert(RF_VREF == 1 && RF_PID == 2, "the instances above are rhs_flags' values");
static int bs32_stages_sens(ctx *c, rk_run *R) { return bs32_stages(c, R, c->s->rhs_fl, 1); }

/* The 3(2) stages without sensitivities for the run's rhs_flags (RF_VREF excludes
 * RF_PID: 3 does not occur); avx: a constant, the AVX instances (PF_SIM_AVX). */
static inline __attribute__((always_inline)) int bs32_stages_hot(ctx *c, rk_run *R, const int avx) {
#if PF_SIM_AVX
  if (avx) switch (c->s->rhs_fl) {
    case 0: return bs32_stages_0_avx(c, R);
    case RF_VREF: return bs32_stages_1_avx(c, R);
    default: return bs32_stages_2_avx(c, R);
    }
#else
  (void)avx;
#endif
  switch (c->s->rhs_fl) {
  case 0: return bs32_stages_0(c, R);
  case RF_VREF: return bs32_stages_1(c, R);
  default: return bs32_stages_2(c, R);
  }
}

/* rk_stages_any outside the sliding mode, with the 3(2) pair written out. */
static int rk_stages(ctx *c, rk_run *R) {
  return R->tb != &BS32 ? rk_stages_any(c, R) : R->nS ? bs32_stages_sens(c, R) : bs32_stages_hot(c, R, 0);
}

/* Weighted max norm of the embedded error estimate of the state: each component over its
 * tolerance atol_i + rtol min(max(|y_i - off_i|, |y1_i - off_i|), cap_i). */
static double rk_error(const rk_run *R, const double *atol, const double *off, const double *cap,
                       double rtol) {
  const rk_tab *tb = R->tb;
  double en = 0.0, E[NY];
  for (int i = 0; i < NY; i++) {
    E[i] = 0.0;
    for (int l = 0; l < tb->stages; l++) E[i] += tb->e[l] * R->K[l][i];
  }
  for (int i = 0; i < NY; i++) {
    const double e = E[i] * R->h;
    const double a0 = fabs(R->y[i] - off[i]), a1 = fabs(R->y1[i] - off[i]);
    const double a = a0 > a1 ? a0 : a1; /* not fmin: a libm call on the hot path */
    const double sc = atol[i] + rtol * (a < cap[i] ? a : cap[i]);
    const double r = fabs(e) / sc;
    if (r > en) en = r;
  }
  return en < 1e10 ? en : 1e10; /* NaN too */
}

/* rk_error for Bogacki-Shampine (the hot path), the components in three pairs of lanes
 * (the sixth, padding, lane is 0 in every row and has atol 1, off and cap 0, so its
 * ratio is 0): the same numbers. */
_Static_assert(NY == 5, "rk_error_bs32 and hermite_put are written for 5 states");
static inline __attribute__((always_inline)) double rk_error_bs32(const rk_run *R, const double *atol,
                                                                  const double *off, const double *cap,
                                                                  double rtol) {
  const double e0 = BS32.e[0], e1 = BS32.e[1], e2 = BS32.e[2], e3 = BS32.e[3], h = R->h;
  v2d en2 = {0.0, 0.0};
  for (int i = 0; i < NYP; i += 2) { /* the padding lane (0 in every row) adds 0 */
    const v2d E = e0 * v2_ld(&R->K[0][i]) + e1 * v2_ld(&R->K[1][i]) + e2 * v2_ld(&R->K[2][i]) +
                  e3 * v2_ld(&R->K[3][i]);
    const v2d o = v2_ld(off + i);
    const v2d a0 = v2_abs(v2_ld(R->y + i) - o), a1 = v2_abs(v2_ld(R->y1 + i) - o);
    const v2d a = v2_max(a0, a1), cp = v2_ld(cap + i);
    const v2d sc = v2_ld(atol + i) + rtol * v2_min(a, cp);
    const v2d r = v2_abs(E * h) / sc;
    en2 = v2_max(r, en2);
  }
  const double en = en2[1] > en2[0] ? en2[1] : en2[0];
  return en < 1e10 ? en : 1e10; /* NaN too */
}

/* After an accepted step to t + h: the outputs at the samples it covers, then the step
 * becomes the new starting point. hot: a constant, 1 for Bogacki-Shampine without
 * sensitivities (integrate). */
static inline __attribute__((always_inline)) int rk_accept(ctx *c, rk_run *R, size_t *next,
                                                           const int hot, pf_error *err) {
  pf_sim *s = c->s;
  const rk_tab *tb = hot ? &BS32 : R->tb;
  const double tn = R->t + R->h, tlim = tn + 1e-12 * fabs(tn);
  const int nS = hot ? 0 : R->nS;
  size_t k = *next;
  if (k < s->n && s->t[k] <= tlim) { /* the step covers samples */
    if (s->samp_bad < s->n && s->t[s->samp_bad] <= tlim) {
      *next = s->samp_bad; /* the samples come in order: none before it was bad */
      return samp_bad_err(c, err);
    }
    if (tb == &BS32 && !nS) { /* the hot path: the state the outputs read, by its Hermite */
      herm4 hc;
      hermite_coeffs(R->h, R->y, R->y1, R->K[0], R->K[3], &hc);
      const state_cols o = {s->tr.p1_Pa, s->ys.Pmu, s->ys.zI, s->ys.zD};
      const double *restrict ts = s->t, t0 = R->t, h = R->h;
      const size_t n = s->n;
      do {
        const double th = (ts[k] - t0) / h;
        if (th >= 1.0)
          put_cols(&o, k, R->y1[0], R->y1[2], R->y1[3], R->y1[4]);
        else
          hermite_put(th, &hc, &o, k);
      } while (++k < n && ts[k] <= tlim);
    } else {
      do {
        const double th = (s->t[k] - R->t) / R->h;
        if (th >= 1.0) {
          memcpy(R->yo, R->y1, sizeof(double) * NY);
          if (nS) memcpy(R->So, R->S1, sizeof(double) * (size_t)nS);
        } else {
          if (tb == &BS32) /* the numbers of the hot path above: the state does not depend on nS */
            for (int i = 0; i < NY; i++) R->yo[i] = hermite_comp(th, R->h, R->y[i], R->y1[i], R->K[0][i], R->K[3][i]);
          else
            dense(tb, th, R->h, NY, R->y, R->y1, &R->K[0][0], NYP, R->yo);
          if (nS) dense(tb, th, R->h, nS, R->S, R->S1, R->KS, nS, R->So);
        }
        const int st = store(c, k, R->yo, R->So, err);
        if (st != PF_OK) {
          *next = k;
          return st;
        }
      } while (++k < s->n && s->t[k] <= tlim);
    }
  }
  *next = k;
  /* one test for the common case: a sum of finite states is finite (they are far from
   * overflow), a non-finite one makes it non-finite */
  if (!isfinite(R->y1[0] + R->y1[1] + R->y1[2] + R->y1[3] + R->y1[4]))
    for (int i = 0; i < NY; i++)
      if (!isfinite(R->y1[i]))
        return pf_seterr(err, PF_ERR_NONFINITE,
                         "t = %.6g s: the %s is not finite (check the parameters' magnitudes)", tn,
                         state_names[i]);
  R->t = (*next >= s->n) ? s->t[s->n - 1] : tn;
  memcpy(R->y, R->y1, sizeof(double) * NY);
  memcpy(R->K[0], R->K[hot ? 3 : tb->stages - 1], sizeof(double) * NY);
  memcpy(R->g0, R->g1, sizeof R->g0);
  if (nS) {
    memcpy(R->S, R->S1, sizeof(double) * (size_t)nS);
    memcpy(R->KS, R->KS + (tb->stages - 1) * nS, sizeof(double) * (size_t)nS);
  }
  return PF_OK;
}

/* After an accepted step to R->t (of length R->h, storing samples k0 to k1 - 1): the sliding mode of the anti-windup
 * switch (slide.c). While sliding, z_I and its sensitivities are projected onto the
 * constraint, and the mode ends where h0 or h1 (the step's end switching functions)
 * is no longer positive. Otherwise, when the step ended near a valve limit (near),
 * sliding starts where both sides of the switch push into it and the limit is within
 * reach (dp_tol: the valve pressure tolerance, Pa); a step that crossed the limit
 * without sliding (near = 2) makes z_I's sensitivities jump (pf__freeze_jump). A change of mode re-evaluates the
 * first stage and the switching functions at the step's end in the new mode.
 * knot: the step ended exactly on input sample k1 - 1 of a linear interpolant, whose slope
 * jumps there; h0 and h1 read da1/dt, and the step's last stage took the slope of the
 * segment before. The decisions are made with the segment after it (the one the next step
 * integrates): while sliding, the switching functions are evaluated again there first.
 * Decided on the old slope, a mode that must end at the knot went on into the next step,
 * whose secant search for the sign change cannot find a jump at its start: the exit came
 * a fraction of a step late, an error of first order in the step (so 100 times tighter
 * tolerances reduced it only 4-5 times) and out of the accuracy guard's sight: up to
 * 1e-3 N on the sweep's linear-interpolant PI and PID runs. */
static __attribute__((noinline, cold)) int slide_update(ctx *c, rk_run *R, int near, int knot, size_t k0,
                                                        size_t k1, double dp_tol, pf_error *err) {
  pf_sim *s = c->s;
  if (knot) s->seg = k1 - 1; /* pf__seg_at keeps it at t = t[k1 - 1]: the segment after the knot */
  if (c->slide) {
    pf__slide_obs o;
    /* the samples this step stored: the command was held at the limit (outputs() would
     * compute it from z_I, which is projected only now) */
    for (size_t k = k0; k < k1; k++) s->held[k] = (signed char)c->slide;
    s->held_dirty = 1;
    if (pf__slide_project(c, R->t, R->y, R->nS ? R->S : NULL, &o) != PF_OK) return fail_msg(c, err);
    if (knot && eval_mode(c, R->t, R->y, R->K[0], R->S, R->KS, R->g0) != PF_OK) return fail_msg(c, err);
    s->st.slide_s += R->h;
    const double h0 = R->g0[2], h1 = R->g0[3];
    o.lambda = h0 / (h0 + h1);
    o.last = !(h0 > 0.0 && h1 > 0.0);
    if (s->slide_hook) s->slide_hook(&o, s->slide_user);
    if (!o.last) return PF_OK;
    c->slide = 0;
  } else {
    if (!near) return PF_OK;
    if (!(c->slide = pf__slide_entry(c, R->t, R->y, dp_tol))) /* no sliding: a crossing? */
      return near == 2 && R->nS && pf__freeze_jump(c, R->t, R->y, R->S) != PF_OK ? fail_msg(c, err) : PF_OK;
    s->st.slides++;
    if (pf__slide_project(c, R->t, R->y, R->nS ? R->S : NULL, NULL) != PF_OK) return fail_msg(c, err);
  }
  if (eval_mode(c, R->t, R->y, R->K[0], R->S, R->KS, R->g0) != PF_OK) return fail_msg(c, err);
  return PF_OK;
}

void pf__sim_set_slide_hook(pf_sim *s, pf__slide_fn fn, void *user) {
  if (!s) return;
  s->slide_hook = fn;
  s->slide_user = user;
}

/* The step loop of pf_simulate from the initial state in R to the last sample. ai: the
 * anti-windup switch exists (closed loop with an integral term), so that the command
 * may slide along a valve limit; hot: Bogacki-Shampine without sensitivities (the
 * common case); avx: the hot path calls the stages' AVX instances (PF_SIM_AVX); constants
 * at each call, so that each loop carries only what it uses (without ai no trace of the
 * sliding mode). */
static inline __attribute__((always_inline)) int integrate(ctx *c, rk_run *R, const double *atol,
                                                           const double *off, const double *cap,
                                                           const int ai, const int hot, const int avx,
                                                           pf_error *err) {
  pf_sim *s = c->s;
  const pf_params *p = &c->m->p;
  const double rtol = p->solver.rtol;
  const double hmax = p->solver.h_max > 0 ? p->solver.h_max : INFINITY;
  const long max_steps = (long)p->solver.max_steps;
  const double expo = 1.0 / (R->tb->order_low + 1);
  size_t next = 1;
  R->t = s->t[0];
  const double tend = s->t[s->n - 1];
  R->h = min2(hmax, 0.1 * (s->t[1] - s->t[0]));
  int rejected_last = 0, kink_tries = 0, st;
  double h_plan = R->h;
  /* A linear interpolant (a replayed V_ref, input.interp = linear) has a kink at every
   * sample: steps end on the samples instead of straddling them. */
  const int knots = s->has_vref || p->input.interp == PF_INTERP_LINEAR;
  size_t kt = 0; /* the next turn of the input (pf_sim.turn) */
  double t_turn = -INFINITY; /* its time, once found (next_turn) */
  const double tend_tol = 1e-12 * fabs(tend);
  const double hmin_run = max2(hmin_at(s->t[0]), hmin_at(tend)); /* the largest hmin_at of the run */
  /* every pass of the loop counts one of steps, rejected, kinks: attempts is their sum */
  long attempts = s->st.steps + s->st.rejected + s->st.kinks;
  while (next < s->n) {
    if (attempts++ >= max_steps)
      return pf_seterr(err, PF_ERR_INTEGRATOR, "t = %.6g s: step budget solver.max_steps = %ld exhausted",
                       R->t, max_steps);
    if (R->t + R->h > tend || tend - (R->t + R->h) < tend_tol) R->h = tend - R->t;
    double h_knot = 0.0; /* the step planned before it was cut at a sample (0: not cut) */
    if (!knots && !(t_turn > R->t)) t_turn = next_turn(s, R->t, &kt); /* the first turn after R->t */
    const double t_cut = knots ? s->t[next] : t_turn;
    if (R->t + R->h > t_cut) {
      h_knot = R->h;
      R->h = t_cut - R->t;
    }
    /* the smallest step (hmin_at; hmin_run bounds it over the run, one test in the common case) */
    if (R->h < hmin_run && R->h < hmin_at(R->t))
      return pf_seterr(err, PF_ERR_INTEGRATOR,
                       "t = %.9g s: step size underflow (h = %.3g s) at alpha1 = %.6g deg, "
                       "p_mu = %.1f Pa: the dynamics are too stiff or discontinuous here",
                       R->t, R->h, PF_RAD2DEG(pf__input_a1(s, p->input.interp, R->t, NULL)),
                       R->y[2] - p->environment.p_atm);
    if ((ai && c->slide ? rk_stages_any(c, R) : hot ? bs32_stages_hot(c, R, avx) : rk_stages(c, R)) != PF_OK) {
      /* A stage left the model's domain: a shorter step may stay inside; if the failure
       * persists down to hmin the error is reported with its time and quantity. */
      if (R->h <= 4 * hmin_at(R->t)) return fail_msg(c, err);
      R->h *= 0.25;
      s->st.rejected++;
      rejected_last = 1;
      continue;
    }
    const double en = hot || R->tb == &BS32 ? rk_error_bs32(R, atol, off, cap, rtol) : rk_error(R, atol, off, cap, rtol);
    if (en <= 1.0) {
      /* A kink inside the step: end the step just past it instead, so that only the
       * step's last stage (no weight in the solution) lies beyond it and the next step
       * starts on the new branch. The secant estimate is refined by the retries. */
      const double th = kink_fraction(R->g0, R->g1);
      if (th < 1.0 && kink_tries < PF_KINK_TRIES) {
        const double eps = max2(PF_KINK_EPS * R->h, hmin_at(R->t));
        const double hk = th * R->h + eps;
        if (hk < R->h - eps) {
          if (kink_tries++ == 0) h_plan = R->h;
          R->h = hk;
          s->st.kinks++;
          continue;
        }
      }
      const int near = ai && !c->slide ? near_valve_limit(R->g0, R->g1) : 0;
      const size_t k0 = next;
      if ((st = rk_accept(c, R, &next, hot, err)) != PF_OK) return st;
      if (h_knot > 0.0 && next < s->n) R->t = s->t[next - 1]; /* exactly on the sample */
      if (ai && (c->slide || near) && next < s->n &&
          (st = slide_update(c, R, near, knots && h_knot > 0.0, k0, next, atol[0], err)) != PF_OK)
        return st;
      s->st.steps++;
      if (s->cancel && s->cancel(R->t, s->cancel_user))
        return pf_seterr(err, PF_ERR_CANCELLED, "t = %.6g s: cancelled by the caller", R->t);
      double fac = en > 0 ? 0.9 * (hot ? inv_cbrt(en) : errfac(R->tb, en, expo)) : 5.0;
      if (fac > 5.0) fac = 5.0;
      if (rejected_last && fac > 1.0) fac = 1.0;
      R->h = min2(hmax, R->h * fac);
      if (kink_tries) R->h = min2(hmax, max2(R->h, h_plan)); /* resume the step planned before */
      else if (h_knot > 0.0 && fac >= 1.0) R->h = min2(hmax, max2(R->h, h_knot));
      kink_tries = 0;
      rejected_last = 0;
    } else {
      double fac = 0.9 * (hot ? inv_cbrt(en) : errfac(R->tb, en, expo));
      if (fac < 0.2) fac = 0.2;
      R->h *= fac;
      s->st.rejected++;
      rejected_last = 1;
    }
  }
  return PF_OK;
}

/* pf__sim_run for one instruction set (avx: a constant, PF_SIM_AVX). */
static inline __attribute__((always_inline)) pf_status sim_run(const pf_model *m, pf_sim *s, pf_error *err,
                                                               const int avx) {
  const pf_params *p = &m->p;
  int st = sim_prepare(m, s, err);
  if (st != PF_OK) return st;
  ctx c = {m, s, isnan(p->object.alpha_contact) ? s->a1[0] : p->object.alpha_contact, 0, 0, 0, 0, 0, 0};
  rk_run R;
  memset(&R, 0, sizeof R); /* the padding lanes (NYP) stay 0 */
  R.tb = p->solver.method == PF_METHOD_DP54 ? &DP54 : &BS32;
  R.nS = NY * s->np;
  R.S = s->swork; R.Stmp = R.S + R.nS; R.S1 = R.Stmp + R.nS; R.So = R.S1 + R.nS; R.KS = R.So + R.nS;
  _Alignas(16) double atol[NYP], off[NYP], cap[NYP];
  error_scales(m, s, atol, off, cap);
  if ((st = sim_init(&c, &R, err)) != PF_OK) return st;
  const int ai = !s->has_vref && p->controller.Ki > 0.0;
  const int hot = R.tb == &BS32 && R.nS == 0;
  st = hot ? (ai ? integrate(&c, &R, atol, off, cap, 1, 1, avx, err) : integrate(&c, &R, atol, off, cap, 0, 1, avx, err))
           : (ai ? integrate(&c, &R, atol, off, cap, 1, 0, 0, err) : integrate(&c, &R, atol, off, cap, 0, 0, 0, err));
  s->st.rhs_evals = c.nrhs; /* also of a failed run: the accuracy guard counts its reruns' cost */
  if (st != PF_OK) return st;
  outputs(&c);
  if (ai && s->st.slides) outputs_held(&c);
  s->tr.n = s->n;
  s->sens_valid = s->np > 0;
  return PF_OK;
}

static __attribute__((noinline)) pf_status sim_run_base(const pf_model *m, pf_sim *s, pf_error *err) {
  return sim_run(m, s, err, 0);
}
#if PF_SIM_AVX
static __attribute__((noinline)) PF_TARGET_AVX pf_status sim_run_avx(const pf_model *m, pf_sim *s,
                                                                      pf_error *err) {
  return sim_run(m, s, err, 1);
}
#endif

static int isa_baseline; /* pf__sim_set_baseline_isa (tests) */

/* One run at m's tolerances (pf_simulate, model/guard.c, adds the accuracy guard), with
 * the AVX instance of the hot path where the CPU has AVX. */
pf_status pf__sim_run(const pf_model *m, pf_sim *s, pf_error *err) {
  if (!m || !s) return pf_seterr(err, PF_ERR_INVALID, "pf_simulate: NULL argument");
  if (s->n < 2) return pf_seterr(err, PF_ERR_INVALID, "pf_simulate: no input set");
#if PF_SIM_AVX
  if (!isa_baseline && __builtin_cpu_supports("avx")) return sim_run_avx(m, s, err);
#endif
  return sim_run_base(m, s, err);
}

int pf__sim_set_baseline_isa(int on) {
  isa_baseline = on != 0;
#if PF_SIM_AVX
  return !isa_baseline && __builtin_cpu_supports("avx");
#else
  return 0;
#endif
}

/* ---------------------------------------------------------------- for tests */

pf_status pf__sim_rhs(const pf_model *m, pf_sim *s, double t, const double *y, double *f, double *J,
                double *fth, pf_error *err) {
  int st = fill_geo(m, s, err);
  if (st != PF_OK) return st;
  fill_tseg(m, s);
  if (s->ngeo) prepare_geo_models(m, s);
  ctx c = {m, s, isnan(m->p.object.alpha_contact) ? s->a1[0] : m->p.object.alpha_contact, 0, 0, 0, 0, 0, 0};
  lin L;
  s->seg = 0;
  if (pf__plant(&c, t, y, f, NULL, NULL, &L) != PF_OK) return fail_msg(&c, err);
  pf__linearize(m, &L);
  for (int k = 0; k < NY && J; k++) {
    double e[NY] = {0}, col[NY];
    e[k] = 1.0;
    pf__tangent(&c, &L, SP_NONE, NULL, e, col, NULL);
    for (int i = 0; i < NY; i++) J[i * NY + k] = col[i];
  }
  if (pf__geo_dirs_at(&c, &L, m->p.muscle.volume_change) != PF_OK) return fail_msg(&c, err);
  for (int j = 0; j < s->np && fth; j++)
    pf__tangent(&c, &L, s->sp[j].id, s->sp[j].id == SP_GEO ? &s->gd[j] : NULL, NULL, fth + NY * j, NULL);
  return PF_OK;
}
