/*
 * guard.c: the accuracy guard of pf_simulate (docs/model.md section 9): the default
 * solver settings must give F within 1e-4 N of the converged solution on any valid input.
 *
 * The step control keeps each step's local error below the tolerance, but the global
 * error is the sum of the local errors, each carried forward by the closed loop: a mode
 * that decays at rate sigma keeps an error for about 1/sigma, so a run of mean step h
 * collects about min(T, 1/sigma) / h local errors in F (T: the run's length). The loops
 * of the reference data decay at 40 1/s and more (a few steps of memory); a lightly
 * damped valve (zeta of 0.02-0.3), a proportional gain near the loop's stability limit,
 * a strong integral gain, an integrator winding up against a slack tendon (a mode that
 * does not decay at all while F cannot see it) or a limit cycle keep the errors for
 * hundreds to thousands of steps, and at the default tolerance F was off by 1e-4 to
 * 4e-2 N with no sign of it.
 *
 * So after the run, the guard linearises the closed loop (the analytic Jacobian of
 * plant.c) in each of PF_GUARD_POINTS windows of the trace (at its middle sample, or the
 * taut sample nearest to it: where the tendon is slack F does not see the state), takes
 * the error memory of the modes that reach F (error_memory), and predicts the error as solver.atol newtons per step times the
 * number of steps it is kept. Where that exceeds the target (the contract: 1e-4 N at the
 * default atol, PF_GUARD_TARGET_ATOL atol in general) the run is repeated at rtol and atol
 * 100 times tighter; the global error of the pair is proportional to the tolerance (the
 * sweep's runs at 1e-6 and 1e-8 differ by a factor of 100 +/- 30), so the change of F
 * between the two runs estimates the default's error, and 1/99 of it the refined run's.
 * Where the change does not prove the refined run within the target for errors that
 * shrink less than the tolerance (refine: a side run between the two measures how fast
 * they shrink), the run is refined a second time, 100 times tighter again. If the
 * estimate is still above the target, or a refinement cannot finish (step budget), the
 * result carries PF_GUARD_WARN and the CLI prints the cause and the remedy.
 * The refined trace (and its sensitivities) is returned; pf_sim_stats says what was done.
 *
 * That linearisation is of the loop settled at each sample's muscle pressure (the flow on
 * its laminar branch). Away from it the flow's conductance is far lower (at a 4 kPa drop
 * across the valve about a tenth of the laminar one), the pressure mode slower and the
 * loop less damped: after a step onto the object a well-damped P loop (settled decay
 * 72 1/s) rang for 0.3 s at 1-3 N, a nearly neutral oscillation that kept the local
 * errors as phase errors, 14 times the prediction (docs/model.md section 9). So in each
 * of the PF_GUARD_POINTS windows of the trace the guard also linearises the loop at the
 * trace's own state where the valve and muscle pressures are furthest apart (off the
 * laminar branch only). That frozen linearisation of a transient is often pessimistic
 * (choked flow: no decay at all), so when it alone sees a risk the guard does not refine
 * at once but checks: the run repeated at tolerances PF_GUARD_CHECK times looser (about
 * 0.6 of a run's evaluations, no sensitivities, into spare trace columns) changes F by
 * about PF_GUARD_CHECK - 1 times the first run's error, and only where that estimate
 * exceeds the margin is the run refined as above.
 *
 * A workspace can be pinned to a decision instead (pf_sim_pin_guard: one run at the set or
 * at the refined tolerances, nothing else), so that the runs of a difference quotient,
 * whose parameters may straddle the threshold, all use the central run's tolerances.
 *
 * Cost where no risk is seen: the linearisations and one pass over three trace columns
 * (no extra simulation); the result is bit-identical to the unguarded run. What a
 * linearisation's Jacobian gives (its modes, its error memory) is kept in the workspace
 * with the Jacobian as the key, compared whole (pf_guard_memo): the same Jacobian gives
 * the same numbers, so a run that repeats the model and input skips the eigenvalues.
 * Deterministic: the decision reads only the model, the input and the run's own trace,
 * never a clock or a thread count, and the memo cannot change it.
 *
 * The trace holds p1, p_mu, e and V_ref but not q1, z_I, z_D; the Jacobian does not
 * depend on q1 (the valve is linear), and z_I, z_D only through the branch of the
 * controller's output, so they are set to reproduce the trace's V_ref (inside the valve
 * range) or a command 1 V beyond the limit the trace sits at.
 */
#include "plant_rhs.h"

#include <complex.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* The windows of the trace in which the closed loop is linearised: PF_GUARD_POINTS
 * (sim_internal.h, 8), equal and consecutive. */
/* Refinement starts where the prediction exceeds this fraction of the target: the
 * prediction is an order-of-magnitude estimate (on the wide sweep the actual error is
 * 0.004-2 times the prediction for nine runs in ten), and the lowest prediction of a run
 * that missed the target was 0.37 of it (a P loop on a linear interpolant); the reference
 * inputs predict 0.02-0.03 of it. */
#define PF_GUARD_MARGIN 0.25
/* Refinement: the refined run divides rtol and atol by PF_GUARD_FACTOR (pf_model.h; once,
 * see the file comment), never below PF_GUARD_TOL_MIN (steps of ~45 ulp of t underflow
 * there). */
/* A 1 V margin beyond a valve limit puts the reconstructed command on the saturated
 * branch the trace shows (only the branch matters to the Jacobian). */
#define PF_GUARD_MARGIN_V 1.0
/* The check of a risk seen only at the trace's own state: rtol and atol times this factor
 * (the error is proportional to the tolerance: on the wide sweep the error at 1e-5 is
 * 7.9-10.6 times that at 1e-6 for half the runs), not above PF_GUARD_CHECK_TOL_MAX (looser
 * runs reach the contact modes' stability bound and stop scaling): then it refines. */
#define PF_GUARD_CHECK 10.0
#define PF_GUARD_CHECK_TOL_MAX 1e-4
/* The check clears a run when its estimate is below this fraction of the target: the
 * estimate is 0.49-1.27 times the real error for 90 % of the sweep's checked runs, but
 * 3-37 times below it for a few per cent (loose runs whose error does not scale: at
 * 1e-5, 3e-6 and 1e-6 one run's errors were 1.9e-4, 1.1e-4 and 1.2e-4 N), and one run
 * cleared at 0.87 of the margin (2.2e-5 N) was off by 1.2e-4 N. */
#define PF_GUARD_CHECK_CLEAR 0.125
/* The smallest factor by which a refinement's PF_GUARD_FACTOR times tighter tolerances
 * were seen to shrink a run's error (6.0 and 6.8 on sweep seed 1: see refine). */
#define PF_GUARD_RHO_MIN 5.0
/* split_estimate: the largest ratio of the two halves' changes that still measures how
 * the error shrinks (10 where it is proportional to the tolerance; 7.9-10.6 for half the
 * sweep's runs between 1e-5 and 1e-6). One sweep run (a quantised 10 kHz input sliding
 * along a valve limit) had 100: its error fell 7 times from 1e-6 to 1e-7 and then stayed
 * at 2e-4 N. */
#define PF_GUARD_RHO_HALF_MAX 30.0
/* The trace columns a run writes (F_N .. Fx_N of pf__trace_w, in that order); the others
 * depend on the input and the linkage only. */
#define PF_GUARD_RUNCOLS 8

/* The modes of the Jacobian J (NY x NY, row-major) restricted to the states that act on
 * another state (a state whose column is zero off the diagonal, z_I without an integral
 * term or while frozen, z_D without a derivative term, never reaches F): their indices
 * into keep[*n], the eigenvalues into wr + i wi. Returns the slowest decay rate, min of
 * -Re lambda (1/s; INFINITY with no state kept), or NAN if the iteration failed. */
static double modes(const double *J, int *keep, int *n, double *wr, double *wi) {
  *n = 0;
  for (int j = 0; j < NY; j++) {
    int acts = 0;
    for (int i = 0; i < NY; i++) acts |= i != j && J[i * NY + j] != 0.0;
    if (acts) keep[(*n)++] = j;
  }
  if (*n == 0) return INFINITY;
  const int nk = *n;
  double a[NY * NY];
  for (int i = 0; i < nk; i++)
    for (int j = 0; j < nk; j++) a[i * nk + j] = J[keep[i] * NY + keep[j]];
  if (pf__eig_small(a, nk, wr, wi) != 0) return NAN;
  double sig = INFINITY;
  for (int i = 0; i < nk; i++) sig = fmin(sig, -wr[i]);
  return sig;
}

/* How long (s) the loop keeps a local error of the solver, as seen in F: the largest gain
 * |dF(i w) / (rate of error injected)| over the frequencies w = 0 and |Im lambda| of the
 * modes, for an error worth 1 N of F injected into p1 or P_mu (the pressures whose
 * errors the loop carries; q1's error reaches F only through p1, and z_I and z_D are
 * smooth integrals). For a single mode of decay rate sigma that is 1/sigma; a lightly
 * damped pair peaks at its frequency, while the slow mode of an integral term is hardly
 * excited by pressure errors (the loop rejects them at low frequency): with q1 or z_I as
 * channels, or with the slowest decay alone, the guard refined 20-30 % more of the
 * sweep's runs and nearly every PI run of a sensitivity study, most of them needlessly. */
static double error_memory(const double *J, const int *keep, int n, const double *wi) {
  int at[NY]; /* the position of each state in keep, -1 if dropped */
  for (int i = 0; i < NY; i++) at[i] = -1;
  for (int i = 0; i < n; i++) at[keep[i]] = i;
  if (at[2] < 0) return 0.0;
  double mem = 0.0;
  for (int f = -1; f < n; f++) {
    if (f >= 0 && !(wi[f] > 0.0)) continue; /* real modes: w = 0; pairs: once */
    const double w = f < 0 ? 0.0 : wi[f];
    /* LU of (i w I - J) on the kept states, partial pivoting */
    double complex M[NY][NY];
    int piv[NY];
    for (int i = 0; i < n; i++)
      for (int j = 0; j < n; j++) M[i][j] = (i == j ? I * w : 0.0) - J[keep[i] * NY + keep[j]];
    int singular = 0;
    for (int k = 0; k < n && !singular; k++) {
      int p = k;
      for (int i = k + 1; i < n; i++)
        if (cabs(M[i][k]) > cabs(M[p][k])) p = i;
      piv[k] = p;
      if (p != k)
        for (int j = 0; j < n; j++) { const double complex t = M[k][j]; M[k][j] = M[p][j]; M[p][j] = t; }
      if (cabs(M[k][k]) == 0.0) { singular = 1; break; }
      for (int i = k + 1; i < n; i++) {
        const double complex l = M[i][k] / M[k][k];
        M[i][k] = l;
        for (int j = k + 1; j < n; j++) M[i][j] -= l * M[k][j];
      }
    }
    if (singular) return INFINITY;
    static const int chan[2] = {0, 2}; /* p1, P_mu */
    for (int c = 0; c < 2; c++) {
      if (at[chan[c]] < 0) continue;
      double complex x[NY] = {0};
      x[at[chan[c]]] = 1.0;
      for (int k = 0; k < n; k++) { /* the row exchanges (whole rows were swapped) */
        const double complex t = x[piv[k]]; x[piv[k]] = x[k]; x[k] = t;
      }
      for (int k = 0; k < n; k++)
        for (int i = k + 1; i < n; i++) x[i] -= M[i][k] * x[k];
      for (int k = n - 1; k >= 0; k--) {
        for (int j = k + 1; j < n; j++) x[k] -= M[k][j] * x[j];
        x[k] /= M[k][k];
      }
      mem = fmax(mem, cabs(x[at[2]])); /* F = cF dP_mu, the error worth 1 N: 1 / cF */
    }
  }
  return mem;
}

/* The state at trace sample k as far as the Jacobian needs it (see the file comment): the
 * valve settled on the muscle pressure, or with own = 1 the trace's own valve pressure. */
static void state_at(const pf_model *m, const pf_sim *s, size_t k, int own, double *y) {
  const pf_params *p = &m->p;
  const pf_trace *tr = &s->pub;
  const double e = tr->e_N[k], v = tr->vref_V[k], Kp = p->controller.Kp;
  const double lo = p->valve.V_min, hi = p->valve.V_max;
  /* the command to reproduce: V_ref inside the range, else 1 V beyond the limit it is at */
  const double u = v <= lo ? lo - PF_GUARD_MARGIN_V : v >= hi ? hi + PF_GUARD_MARGIN_V : v;
  /* the loop settled at this muscle pressure: no pressure drop across the valve (the
   * flow's laminar branch), where the errors of a step are carried; a transient's frozen
   * linearisation (choked or subsonic flow far from equilibrium) says little about how
   * the trajectory's errors decay */
  y[0] = own ? tr->p1_Pa[k] : fmin(fmax(tr->pmu_Pa[k], 0.0), m->p1_max);
  y[1] = 0.0;
  y[2] = tr->pmu_Pa[k] + p->environment.p_atm;
  y[3] = 0.0;
  y[4] = e; /* de_f/dt = 0 */
  if (p->controller.Ki > 0.0)
    y[3] = (u - Kp * e) / p->controller.Ki;
  else if (p->controller.Kd > 0.0)
    y[4] = e - p->controller.Tf * (u - Kp * e) / p->controller.Kd;
}

/* The error memory (s) of the loop linearised at sample k of the trace s just computed
 * with m (own: at the trace's own valve pressure, else settled; see state_at), 0 where F
 * does not see the state (a slack tendon) or the plant cannot be evaluated; the slowest
 * decay rate into *sig (1/s; INFINITY if nothing reaches F, NAN if the eigenvalues
 * failed: the memory is then INFINITY). */
static double memory_at(const pf_model *m, pf_sim *s, size_t k, int own, pf_guard_memo *memo,
                        double *sig) {
  const pf_params *p = &m->p;
  ctx c = {m, s, isnan(p->object.alpha_contact) ? s->a1[0] : p->object.alpha_contact, 0, 0, 0, 0, 0, 0};
  double y[NY], f[NY], J[NY * NY], wr[NY], wi[NY];
  int keep[NY], nk;
  *sig = INFINITY;
  state_at(m, s, k, own, y);
  s->seg = k < s->n - 1 ? k : s->n - 2;
  lin L;
  if (pf__plant(&c, s->t[k], y, f, NULL, NULL, &L) != PF_OK) return 0.0;
  pf__linearize(m, &L);
  if (L.cF == 0.0) return 0.0; /* F does not see the state here (slack tendon) */
  for (int q = 0; q < NY; q++) {
    double dir[NY] = {0}, col[NY];
    dir[q] = 1.0;
    pf__tangent(&c, &L, SP_NONE, NULL, dir, col, NULL);
    for (int i = 0; i < NY; i++) J[i * NY + q] = col[i];
  }
  if (memo->valid && memcmp(memo->J, J, sizeof J) == 0) { /* the same J: the same modes */
    *sig = memo->sig;
    return memo->mem;
  }
  *sig = modes(J, keep, &nk, wr, wi);
  const double mem = isnan(*sig) ? INFINITY : *sig > 0.0 ? error_memory(J, keep, nk, wi) : INFINITY;
  memcpy(memo->J, J, sizeof J);
  memo->sig = *sig;
  memo->mem = mem;
  memo->valid = 1;
  return mem;
}

/* Whether F sees the state at trace sample k: the tendon carries force (a bilateral one
 * always does; section 4's clip leaves F_x = 0 on the slack side). */
static int taut_at(const pf_model *m, const pf_sim *s, size_t k) {
  return m->p.linkage.tendon != PF_TENDON_UNILATERAL || s->pub.Fx_N[k] > 0.0;
}

/* The taut sample of [a, b) nearest to k (a <= k < b, slack; the later of two as near),
 * b if there is none: a unilateral tendon's F_x above 0 (taut_at). */
static size_t nearest_taut(const pf_sim *s, size_t k, size_t a, size_t b) {
  const double *fx = s->pub.Fx_N;
  const size_t up = b - 1 - k, down = k - a, both = up < down ? up : down;
  size_t d = 1;
  for (; d <= both; d++) {
    if (fx[k + d] > 0.0) return k + d;
    if (fx[k - d] > 0.0) return k - d;
  }
  for (; d <= up; d++)
    if (fx[k + d] > 0.0) return k + d;
  for (; d <= down; d++)
    if (fx[k - d] > 0.0) return k - d;
  return b;
}

/* Window j of PF_GUARD_POINTS equal windows of the trace: samples [*a, *b). */
static void window(const pf_sim *s, int j, size_t *a, size_t *b) {
  *a = (size_t)j * s->n / PF_GUARD_POINTS;
  *b = (size_t)(j + 1) * s->n / PF_GUARD_POINTS;
}

/* The settled linearisation in each window, at its middle sample or, where the tendon is
 * slack there, at the taut sample nearest to it (a window without one is skipped: F does
 * not see the state there, so its errors do not reach F at the samples): the slowest
 * decay rate (1/s, into *sig: INFINITY if nothing reaches F, NAN if not available) and
 * the longest error memory (s, the return value; see error_memory). */
static double trace_memory(const pf_model *m, pf_sim *s, double *sig) {
  double mem = 0.0;
  *sig = INFINITY;
  for (int j = 0; j < PF_GUARD_POINTS; j++) {
    size_t a, b, k = (size_t)((j + 0.5) * (double)s->n / PF_GUARD_POINTS);
    window(s, j, &a, &b);
    if (k < b && !taut_at(m, s, k)) k = nearest_taut(s, k, a, b);
    if (k >= b) continue;
    double d;
    const double mk = memory_at(m, s, k, 0, &s->guard_memo[j], &d);
    if (isnan(d)) { *sig = NAN; return INFINITY; }
    *sig = fmin(*sig, d);
    mem = fmax(mem, mk);
  }
  return mem;
}

/* The relative pressure drop at a sample, |P1 - P_mu| / max(P1, P_mu) with absolute
 * pressures (p1 and pm gauge, pa = p_atm; the pressure ratio is 1 minus it): the scalar
 * twin of drops_max's lanes, the same operations in the same order (the same numbers). */
static inline double drop_at(double p1, double pm, double pa) {
  return fabs(p1 - pm) / ((p1 > pm ? p1 : pm) + pa);
}

/* The largest drop_at over samples [a, b) of the columns p1, pm, counting only the samples
 * where fx > 0 if fx is not NULL (the tendon taut), 0 if there is none (a NaN drop is
 * passed over, as by pf__guard_transient_sample's own search). Two lanes at a time (SSE2 on
 * x86-64), two pairs an iteration. */
static double drops_max(const double *p1, const double *pm, const double *fx, size_t a, size_t b,
                        double pa) {
  const v2d vpa = {pa, pa}, zero = {0.0, 0.0};
  v2d m0 = zero; /* one chain: each maximum lands in the register of its new drops */
  size_t i = a;
  if (fx)
    for (; i + 4 <= b; i += 4) {
      const v2d x0 = v2_ld(p1 + i), y0 = v2_ld(pm + i), x1 = v2_ld(p1 + i + 2), y1 = v2_ld(pm + i + 2);
      const v2d d0 = v2_abs(x0 - y0) / (v2_max(x0, y0) + vpa), d1 = v2_abs(x1 - y1) / (v2_max(x1, y1) + vpa);
      const v2d t0 = (v2d)((v2i)d0 & (v2_ld(fx + i) > zero)), t1 = (v2d)((v2i)d1 & (v2_ld(fx + i + 2) > zero));
      m0 = v2_max(t1, v2_max(t0, m0)); /* a NaN drop keeps m0 */
    }
  else
    for (; i + 4 <= b; i += 4) {
      const v2d x0 = v2_ld(p1 + i), y0 = v2_ld(pm + i), x1 = v2_ld(p1 + i + 2), y1 = v2_ld(pm + i + 2);
      const v2d d0 = v2_abs(x0 - y0) / (v2_max(x0, y0) + vpa), d1 = v2_abs(x1 - y1) / (v2_max(x1, y1) + vpa);
      m0 = v2_max(d1, v2_max(d0, m0));
    }
  double q = m0[0] > m0[1] ? m0[0] : m0[1];
  for (; i < b; i++) {
    const double d = drop_at(p1[i], pm[i], pa);
    if (d > q && (!fx || fx[i] > 0.0)) q = d;
  }
  return q;
}

/* At most this many blocks a window (a stack array): a block is at least
 * PF_GUARD_BLOCK_MIN samples, a multiple of 4 (drops_max's iterations). */
#define PF_GUARD_BLOCKS 16
#define PF_GUARD_BLOCK_MIN 64

/* The taut sample of window [a, b) with the largest drop_at, the first of equal ones
 * (model_internal.h). A window whose largest is on the laminar branch is passed over by
 * transient_memory. The drops of the taut samples are taken two lanes at a time in blocks
 * (one pass over p1, p_mu and F_x), whose maxima then say where the sample is: in the
 * first block of the largest. */
size_t pf__guard_transient_sample(const double *p1, const double *pm, const double *fx, size_t a, size_t b,
                                  double pa, double xl, double *q) {
  *q = 0.0;
  if (b <= a) return SIZE_MAX;
  size_t bs = (b - a + PF_GUARD_BLOCKS - 1) / PF_GUARD_BLOCKS;
  bs = bs < PF_GUARD_BLOCK_MIN ? PF_GUARD_BLOCK_MIN : (bs + 3) / 4 * 4;
  size_t lo = a; /* the first block of the largest */
  for (size_t c = a; c < b; c += bs) {
    const double t = drops_max(p1, pm, fx, c, c + bs < b ? c + bs : b, pa);
    if (t > *q) { *q = t; lo = c; }
  }
  if (!(*q > 0.0) || !(1.0 - *q < xl)) return SIZE_MAX;
  const size_t hi = lo + bs < b ? lo + bs : b;
  for (size_t i = lo; i < hi; i++)
    if (drop_at(p1[i], pm[i], pa) == *q && (!fx || fx[i] > 0.0)) return i;
  *q = 0.0; /* not reached: a block's largest taut drop is one of its samples' */
  return SIZE_MAX;
}

/* The linearisation at the trace's own state in each window, at the taut sample where the
 * valve and muscle pressures are furthest apart (the largest relative drop,
 * pf__guard_transient_sample),
 * if the flow is off its laminar branch there (else the settled linearisation holds): the
 * longest error memory (s). */
static double transient_memory(const pf_model *m, pf_sim *s) {
  const double pa = m->p.environment.p_atm, xl = m->p.flow.laminar_ratio;
  const double *fx = m->p.linkage.tendon == PF_TENDON_UNILATERAL ? s->pub.Fx_N : NULL; /* taut_at */
  double mem = 0.0;
  for (int j = 0; j < PF_GUARD_POINTS; j++) {
    size_t a, b;
    double q, d;
    window(s, j, &a, &b);
    const size_t k = pf__guard_transient_sample(s->pub.p1_Pa, s->pub.pmu_Pa, fx, a, b, pa, xl, &q);
    if (k == SIZE_MAX) continue; /* no taut sample off the laminar branch */
    mem = fmax(mem, memory_at(m, s, k, 1, &s->guard_memo[PF_GUARD_POINTS + j], &d));
  }
  return mem;
}

/* The error the guard predicts for the run in s (N): atol newtons per mean step of the
 * run, kept for the error memory mem (s), at most the run's length (a mode that does not
 * decay keeps every error). */
static double predicted_error(const pf_model *m, const pf_sim *s, double mem) {
  const double T = s->t[s->n - 1] - s->t[0];
  const double h = T / (double)(s->st.steps > 0 ? s->st.steps : 1);
  return m->p.solver.atol * (mem < T ? mem : T) / h;
}

static double max_change(const double *a, const double *b, size_t n) {
  double w = 0.0;
  for (size_t i = 0; i < n; i++) {
    const double d = fabs(a[i] - b[i]);
    if (d > w || d != d) w = d; /* NaN counts as a change */
  }
  return w;
}

/* A copy of m with rtol and atol divided by f. */
static void tightened(const pf_model *m, double f, pf_model *mt) {
  *mt = *m;
  mt->p.solver.rtol /= f;
  mt->p.solver.atol /= f;
}

/* The guard's spare columns in s->guard_F, PF_GUARD_SPARE_COLS of n samples: a side run's
 * trace columns (PF_GUARD_RUNCOLS, F first) and its state columns (the workspace's ys:
 * P_mu, z_I, z_D), then the previous run's F (prev_F); and n_max held marks (s->guard_held). */
#define PF_GUARD_SPARE_COLS (PF_GUARD_RUNCOLS + 4)
static pf_status spare(pf_sim *s, size_t n, pf_error *err) {
  const size_t need = PF_GUARD_SPARE_COLS * n;
  if (s->guard_cap >= need && s->guard_held) return PF_OK;
  double *b = s->guard_cap >= need ? s->guard_F : realloc(s->guard_F, need * sizeof *b);
  if (b) {
    s->guard_F = b;
    s->guard_cap = need > s->guard_cap ? need : s->guard_cap;
  }
  if (b && !s->guard_held) { /* the workspace's n_max, as held (a run clears all of it) */
    s->guard_held = calloc(s->nmax, 1);
    s->guard_held_dirty = 0;
  }
  if (!b || !s->guard_held) return pf_seterr(err, PF_ERR_NOMEM, "accuracy guard: out of memory for %zu samples", n);
  return PF_OK;
}

static double *prev_F(pf_sim *s) { return s->guard_F + (size_t)(PF_GUARD_SPARE_COLS - 1) * s->n; }

/* A side run (the returned run's trace is in s): m at rtol and atol times f, without
 * sensitivities, writing its trace columns, its state at the samples and its held marks
 * into the spare ones, so that the returned run's trace, state, marks, sensitivities and
 * statistics stay as they are (nothing that reads the workspace after pf_simulate sees
 * the side run); its F is then the spare column 0. Its evaluations are added to
 * g->guard_evals. Its status (PF_ERR_CANCELLED / PF_ERR_NOMEM in *err). */
static pf_status side_run(const pf_model *m, pf_sim *s, double f, pf_sim_stats *g, pf_error *err) {
  const size_t n = s->n;
  if (spare(s, n, err) != PF_OK) return PF_ERR_NOMEM;
  double **col[PF_GUARD_RUNCOLS + 3] = {&s->tr.F_N,  &s->tr.Fref_N, &s->tr.e_N,  &s->tr.vref_V,
                                        &s->tr.p1_Pa, &s->tr.pmu_Pa, &s->tr.Fmu_N, &s->tr.Fx_N,
                                        &s->ys.Pmu,   &s->ys.zI,     &s->ys.zD};
  double *own[PF_GUARD_RUNCOLS + 3];
  for (int c = 0; c < PF_GUARD_RUNCOLS + 3; c++) {
    own[c] = *col[c];
    *col[c] = s->guard_F + (size_t)c * n;
  }
  signed char *held = s->held;
  const int dirty = s->held_dirty;
  s->held = s->guard_held;
  s->held_dirty = s->guard_held_dirty;
  const pf_sim_stats st0 = s->st;
  const int np = s->np, ngeo = s->ngeo;
  s->np = s->ngeo = 0; /* a side run needs F only */
  pf_model ml;
  tightened(m, 1.0 / f, &ml);
  pf_error e2;
  const pf_status st = pf__sim_run(&ml, s, &e2);
  g->guard_evals += s->st.rhs_evals;
  /* the spare F stays where the run wrote it: column 0 */
  for (int c = 0; c < PF_GUARD_RUNCOLS + 3; c++) *col[c] = own[c];
  s->guard_held_dirty = s->held_dirty;
  s->held = held;
  s->held_dirty = dirty;
  s->np = np;
  s->ngeo = ngeo;
  s->st = st0;
  s->tr.n = n;
  s->sens_valid = np > 0;
  if ((st == PF_ERR_CANCELLED || st == PF_ERR_NOMEM) && err) *err = e2;
  return st;
}

/* The check run (the first run's trace is in s): a side run at tolerances PF_GUARD_CHECK
 * times looser; its estimate of the first run's error into g->guard_check_N (INFINITY if
 * it did not finish). PF_OK, or PF_ERR_CANCELLED / PF_ERR_NOMEM. */
static pf_status check(const pf_model *m, pf_sim *s, pf_sim_stats *g, pf_error *err) {
  const pf_status st = side_run(m, s, PF_GUARD_CHECK, g, err);
  if (st == PF_ERR_CANCELLED || st == PF_ERR_NOMEM) return st;
  g->guard_check_N = st == PF_OK ? max_change(s->guard_F, s->tr.F_N, s->n) / (PF_GUARD_CHECK - 1.0) : INFINITY;
  return PF_OK;
}

/* One refinement run: m at rtol and atol divided by f, after the trace's F (the previous
 * run's) was copied to prev_F; the largest change of F into *change. The run's status (on
 * a failure the trace is that run's, not the previous one's). */
static pf_status rerun(const pf_model *m, pf_sim *s, double f, double *change, pf_error *err) {
  memcpy(prev_F(s), s->tr.F_N, s->n * sizeof(double));
  pf_model mt;
  tightened(m, f, &mt);
  const pf_status st = pf__sim_run(&mt, s, err);
  if (st == PF_OK) *change = max_change(prev_F(s), s->tr.F_N, s->n);
  return st;
}

/* The refined run's error (s holds it, prev_F the first run's F; d1 the change between
 * them) where d1 alone does not prove it within the target: a side run between the two,
 * sqrt(PF_GUARD_FACTOR) times tighter than the first, splits d1 into the change of each
 * half, da and db, whose ratio rho = da / db is the factor by which the error shrinks per
 * half (about 10 where the error is proportional to the tolerance), and db / (rho - 1)
 * estimates the refined run's error (at least d1 / 99, the estimate for rho = 10). A rho
 * above PF_GUARD_RHO_HALF_MAX (db far below da: the error stopped shrinking in the second
 * half, a decision of the run that changed once and no more) proves nothing: INFINITY,
 * as when the side run fails. PF_OK, or PF_ERR_CANCELLED / PF_ERR_NOMEM. */
static pf_status split_estimate(const pf_model *m, pf_sim *s, double d1, pf_sim_stats *g, double *est,
                                pf_error *err) {
  const double q = sqrt(PF_GUARD_FACTOR);
  *est = INFINITY;
  const pf_status st = side_run(m, s, 1.0 / q, g, err);
  if (st == PF_ERR_CANCELLED || st == PF_ERR_NOMEM) return st;
  if (st != PF_OK) return PF_OK;
  const double da = max_change(prev_F(s), s->guard_F, s->n), db = max_change(s->guard_F, s->tr.F_N, s->n);
  const double rho = db > 0.0 ? da / db : INFINITY;
  if (rho > 1.0 && rho <= PF_GUARD_RHO_HALF_MAX) *est = fmax(d1 / (PF_GUARD_FACTOR - 1.0), db / (fmin(rho, q) - 1.0));
  return PF_OK;
}

/* The refinement (the first run's trace is in s): its guard fields into g. The change d1
 * between the first run and the one PF_GUARD_FACTOR times tighter is (rho - 1) times the
 * refined run's error, rho the factor by which the error shrank: about PF_GUARD_FACTOR
 * (the error is proportional to the tolerance: on the sweep rho is 100 +/- 30 for most
 * runs), so d1 / 99 estimates it. But some runs' errors shrink far less (rho of 6-7 on
 * the sweep: a loop in a limit cycle whose errors went as the tolerance to the power 0.4,
 * a quantised 10 kHz input sliding along a valve limit every few samples), and for them
 * d1 / 99 was 14 times below the truth. So where the refined run's error could exceed the
 * target for a rho down to PF_GUARD_RHO_MIN, split_estimate measures rho with a side run
 * between the two; and where that estimate exceeds the target, the run is refined a
 * second time, PF_GUARD_FACTOR tighter again: the ratio of the two changes, d1 / d2,
 * measures rho, and d2 / (rho - 1) (rho at most PF_GUARD_FACTOR) estimates the error of
 * the run returned, whose trace it then is (PF_GUARD_REFINED2). Where a step is not
 * possible (PF_GUARD_TOL_MIN) or does not finish, the run at the last level that finished
 * is returned; PF_GUARD_WARN wherever the estimate of the run returned exceeds the target. */
static pf_status refine(const pf_model *m, pf_sim *s, pf_sim_stats *g, pf_error *err) {
  const double rtol = m->p.solver.rtol, F = PF_GUARD_FACTOR;
  const double target = PF_GUARD_TARGET_ATOL * m->p.solver.atol;
  if (rtol / F < PF_GUARD_TOL_MIN) {
    g->guard |= PF_GUARD_WARN;
    return PF_OK;
  }
  if (spare(s, s->n, err) != PF_OK) return PF_ERR_NOMEM;
  double d1 = 0.0, d2 = 0.0;
  for (int level = 1; level <= 2; level++) {
    g->guard_evals += s->st.rhs_evals; /* the previous run's, not returned */
    pf_error e2;
    pf_status st = rerun(m, s, level == 1 ? F : F * F, level == 1 ? &d1 : &d2, &e2);
    if (st == PF_ERR_CANCELLED || st == PF_ERR_NOMEM) {
      if (err) *err = e2;
      return st;
    }
    if (st != PF_OK) { /* restore the last run that finished (the same numbers again) */
      g->guard |= PF_GUARD_WARN | PF_GUARD_BUDGET;
      g->guard_evals += s->st.rhs_evals; /* the failed rerun's, up to where it stopped */
      pf_model mt;
      tightened(m, level == 1 ? 1.0 : F, &mt);
      return pf__sim_run(&mt, s, err);
    }
    g->guard |= level == 1 ? PF_GUARD_REFINED : PF_GUARD_REFINED2;
    g->guard_rtol = rtol / (level == 1 ? F : F * F);
    if (level == 2) {
      const double rho = d2 > 0.0 ? d1 / d2 : F;
      g->guard_change_N = d2;
      g->guard_error_N = rho > 1.0 ? d2 / (fmin(rho, F) - 1.0) : INFINITY;
      break;
    }
    g->guard_change_N = d1;
    g->guard_error_N = d1 / (F - 1.0);
    if (!(d1 / (PF_GUARD_RHO_MIN - 1.0) > target)) break;
    if (g->guard_error_N <= target && (st = split_estimate(m, s, d1, g, &g->guard_error_N, err)) != PF_OK)
      return st;
    if (g->guard_error_N <= target || rtol / (F * F) < PF_GUARD_TOL_MIN) break;
    /* the second refinement takes about F^(1 / (q + 1)) times the steps (q: the lower order
     * of the pair; 4.5-4.7 times on the sweep): a run that would exhaust the step budget is
     * not started (on paper_free_motion at rtol 1e-10 such runs cost 4 M evaluations and
     * then warned) */
    const double grow = pow(F, m->p.solver.method == PF_METHOD_DP54 ? 0.2 : 1.0 / 3.0);
    if ((double)(s->st.steps + s->st.rejected + s->st.kinks) * grow > m->p.solver.max_steps) {
      g->guard |= PF_GUARD_BUDGET;
      break;
    }
  }
  if (!(g->guard_error_N <= target)) g->guard |= PF_GUARD_WARN;
  return PF_OK;
}

/* A run with the decision pinned (pf_sim_pin_guard): one run, at the refined tolerances
 * of the pinned level (1: PF_GUARD_PIN_REFINED, 2: PF_GUARD_PIN_REFINED2) where the guard
 * could refine that far, else at the deepest level it could reach, with PF_GUARD_WARN. */
static pf_status pinned(const pf_model *m, pf_sim *s, pf_error *err) {
  const int want = s->guard_pin == PF_GUARD_PIN_REFINED2 ? 2 : s->guard_pin == PF_GUARD_PIN_REFINED;
  int level = 0;
  double f = 1.0;
  while (level < want && m->p.solver.rtol / (f * PF_GUARD_FACTOR) >= PF_GUARD_TOL_MIN) {
    level++;
    f *= PF_GUARD_FACTOR;
  }
  pf_model mt;
  tightened(m, f, &mt);
  const pf_status st = pf__sim_run(&mt, s, err);
  if (st != PF_OK) return st;
  s->st.guard = PF_GUARD_PINNED | (level >= 1 ? PF_GUARD_REFINED : 0) | (level == 2 ? PF_GUARD_REFINED2 : 0) |
                (level < want ? PF_GUARD_WARN : 0);
  s->st.guard_rtol = mt.p.solver.rtol;
  return PF_OK;
}

pf_status pf_simulate(const pf_model *m, pf_sim *s, pf_error *err) {
  if (m && s && s->guard_pin != PF_GUARD_PIN_NONE) return pinned(m, s, err);
  pf_status st = pf__sim_run(m, s, err);
  if (st != PF_OK) return st;
  const pf_params *p = &m->p;
  pf_sim_stats g = {0}; /* only its guard_* members are used */
  const double lim = PF_GUARD_MARGIN * PF_GUARD_TARGET_ATOL * p->solver.atol;
  const double mem = trace_memory(m, s, &g.guard_decay_per_s);
  g.guard_predicted_N = predicted_error(m, s, mem);
  g.guard_rtol = p->solver.rtol;
  int risk = g.guard_predicted_N > lim;
  if (risk)
    g.guard = PF_GUARD_SLOW;
  else if ((g.guard_transient_N = predicted_error(m, s, transient_memory(m, s))) > lim) {
    g.guard = PF_GUARD_TRANSIENT;
    risk = 1; /* unless the check clears it */
    if (!s->guard_off && p->solver.rtol * PF_GUARD_CHECK <= PF_GUARD_CHECK_TOL_MAX &&
        p->solver.atol * PF_GUARD_CHECK <= PF_GUARD_CHECK_TOL_MAX) {
      if ((st = check(m, s, &g, err)) != PF_OK) return st;
      g.guard |= PF_GUARD_CHECKED;
      risk = !(g.guard_check_N <= PF_GUARD_CHECK_CLEAR * PF_GUARD_TARGET_ATOL * p->solver.atol);
    }
  }
  if (risk) {
    g.guard |= PF_GUARD_RISK;
    if (s->guard_off) g.guard |= PF_GUARD_WARN;
    else if ((st = refine(m, s, &g, err)) != PF_OK) return st;
  }
  /* the run returned keeps its own statistics; the guard's are added */
  s->st.guard = g.guard;
  s->st.guard_decay_per_s = g.guard_decay_per_s;
  s->st.guard_predicted_N = g.guard_predicted_N;
  s->st.guard_transient_N = g.guard_transient_N;
  s->st.guard_check_N = g.guard_check_N;
  s->st.guard_rtol = g.guard_rtol;
  s->st.guard_change_N = g.guard_change_N;
  s->st.guard_error_N = g.guard_error_N;
  s->st.guard_evals = g.guard_evals;
  return PF_OK;
}

void pf__sim_set_guard(pf_sim *s, int refine) {
  if (s) s->guard_off = !refine;
}

pf_guard_pin pf_guard_decision(const pf_sim_stats *st) {
  if (!st) return PF_GUARD_PIN_NONE;
  return (st->guard & PF_GUARD_REFINED2) ? PF_GUARD_PIN_REFINED2
         : (st->guard & PF_GUARD_REFINED) ? PF_GUARD_PIN_REFINED
                                          : PF_GUARD_PIN_SET;
}

pf_status pf_sim_pin_guard(pf_sim *s, pf_guard_pin pin, pf_error *err) {
  if (!s) return pf_seterr(err, PF_ERR_INVALID, "pf_sim_pin_guard: NULL workspace");
  if (pin != PF_GUARD_PIN_NONE && pin != PF_GUARD_PIN_SET && pin != PF_GUARD_PIN_REFINED &&
      pin != PF_GUARD_PIN_REFINED2)
    return pf_seterr(err, PF_ERR_INVALID,
                     "pf_sim_pin_guard: pin %d: expected 0 (none), 1 (set), 2 (refined) or 3 (refined twice)",
                     (int)pin);
  s->guard_pin = pin;
  return PF_OK;
}

void pf_guard_warning(const pf_sim_stats *st, double target_N, char *buf, size_t len) {
  if (!buf || len == 0) return;
  buf[0] = '\0';
  if (!st || !(st->guard & PF_GUARD_WARN)) return;
  const int g = st->guard;
  const char *why = (g & PF_GUARD_BUDGET) ? "a refinement run did not or would not finish (step budget solver.max_steps)"
                    : (g & PF_GUARD_REFINED) ? "the refined runs still differ by more than that"
                                             : "no refinement was possible at this tolerance";
  const char *cause = (g & PF_GUARD_TRANSIENT)
                          ? "a transient far from the settled loop, where the flow's conductance is low and "
                            "the loop less damped"
                          : "a slowly decaying mode of the closed loop: a lightly damped valve or loop, a "
                            "strong integral gain or a limit cycle";
  snprintf(buf, len,
           "F may be off by more than %.0e N at these solver settings: %s (%s; docs/model.md section 9); "
           "check with --set solver.rtol=1e-8 --set solver.atol=1e-8 or tighter",
           target_N, why, cause);
}
