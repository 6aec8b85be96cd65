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
 * plant.c) at PF_GUARD_POINTS samples of the trace, takes the slowest decay rate of the
 * modes that reach F, and predicts the error as solver.atol newtons per step times the
 * number of steps it is kept. Where that exceeds the target (the contract: 1e-4 N at the
 * default atol, PF_GUARD_TARGET_ATOL atol in general) the run is repeated at rtol and atol
 * 100 times tighter; the global error of the pair is proportional to the tolerance (the
 * sweep's runs at 1e-6 and 1e-8 differ by a factor of 100 +/- 30), so the change of F
 * between the two runs estimates the default's error, and 1/99 of it the refined run's.
 * If that is still above the target, or the refinement cannot finish (step budget), the
 * result carries PF_GUARD_WARN and the CLI prints the cause and the remedy: a second
 * refinement (10^4 at defaults) costs about 20 times the first run and made the Sobol
 * studies of the sensitivity front end 10 times slower, for the few runs that need it.
 * The refined trace (and its sensitivities) is returned; pf_sim_stats says what was done.
 *
 * Cost where no risk is seen: the linearisations (no extra simulation); the result is
 * bit-identical to the unguarded run. Deterministic: the decision reads only the model,
 * the input and the run's own trace, never a clock or a thread count.
 *
 * The trace holds p1, p_mu, e and V_ref but not q1, z_I, z_D; the Jacobian does not
 * depend on q1 (the valve is linear), and z_I, z_D only through the branch of the
 * controller's output, so they are set to reproduce the trace's V_ref (inside the valve
 * range) or a command 1 V beyond the limit the trace sits at.
 */
#include "plant_rhs.h"

#include <complex.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

/* Samples of the trace at which the closed loop is linearised (evenly spread). */
#define PF_GUARD_POINTS 8
/* Refinement starts where the prediction exceeds this fraction of the target: the
 * prediction is an order-of-magnitude estimate (on the wide sweep the actual error is
 * 0.004-2 times the prediction for nine runs in ten), and the lowest prediction of a run
 * that missed the target was 0.37 of it (a P loop on a linear interpolant); the reference
 * inputs predict 0.02-0.03 of it. */
#define PF_GUARD_MARGIN 0.25
/* Refinement: the refined run divides rtol and atol by this factor (once; see the file
 * comment), never below PF_GUARD_TOL_MIN (steps of ~45 ulp of t underflow there). */
#define PF_GUARD_FACTOR 100.0
#define PF_GUARD_TOL_MIN 1e-12
/* A 1 V margin beyond a valve limit puts the reconstructed command on the saturated
 * branch the trace shows (only the branch matters to the Jacobian). */
#define PF_GUARD_MARGIN_V 1.0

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

/* The state at trace sample k as far as the Jacobian needs it (see the file comment). */
static void state_at(const pf_model *m, const pf_sim *s, size_t k, double *y) {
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
  y[0] = fmin(fmax(tr->pmu_Pa[k], 0.0), m->p1_max);
  y[1] = 0.0;
  y[2] = tr->pmu_Pa[k] + p->environment.p_atm;
  y[3] = 0.0;
  y[4] = e; /* de_f/dt = 0 */
  if (p->controller.Ki > 0.0)
    y[3] = (u - Kp * e) / p->controller.Ki;
  else if (p->controller.Kd > 0.0)
    y[4] = e - p->controller.Tf * (u - Kp * e) / p->controller.Kd;
}

/* Over PF_GUARD_POINTS samples of the trace s just computed with m: the slowest decay
 * rate of the linearised loop (1/s, into *sig: INFINITY if nothing reaches F, NAN if not
 * available) and the longest error memory (s, the return value; see error_memory). */
static double trace_memory(const pf_model *m, pf_sim *s, double *sig) {
  const pf_params *p = &m->p;
  ctx c = {m, s, isnan(p->object.alpha_contact) ? s->a1[0] : p->object.alpha_contact, 0, 0, 0, 0, 0, 0};
  double mem = 0.0;
  *sig = INFINITY;
  for (int j = 0; j < PF_GUARD_POINTS; j++) {
    const size_t k = (size_t)((j + 0.5) * (double)s->n / PF_GUARD_POINTS);
    double y[NY], f[NY], J[NY * NY], wr[NY], wi[NY];
    int keep[NY], nk;
    state_at(m, s, k, y);
    s->seg = k < s->n - 1 ? k : s->n - 2;
    lin L;
    if (pf__plant(&c, s->t[k], y, f, NULL, NULL, &L) != PF_OK) continue;
    pf__linearize(m, &L);
    if (L.cF == 0.0) continue; /* F does not see the state here (slack tendon) */
    for (int q = 0; q < NY; q++) {
      double dir[NY] = {0}, col[NY];
      dir[q] = 1.0;
      pf__tangent(&c, &L, SP_NONE, NULL, dir, col, NULL);
      for (int i = 0; i < NY; i++) J[i * NY + q] = col[i];
    }
    const double d = modes(J, keep, &nk, wr, wi);
    if (isnan(d)) { *sig = NAN; return INFINITY; }
    *sig = fmin(*sig, d);
    mem = fmax(mem, d > 0.0 ? error_memory(J, keep, nk, wi) : INFINITY);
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

/* The refinement run (the first run's trace is in s): its guard fields into g. */
static pf_status refine(const pf_model *m, pf_sim *s, pf_sim_stats *g, pf_error *err) {
  const size_t n = s->n;
  if (m->p.solver.rtol / PF_GUARD_FACTOR < PF_GUARD_TOL_MIN) {
    g->guard |= PF_GUARD_WARN;
    return PF_OK;
  }
  if (s->guard_cap < n) {
    double *b = realloc(s->guard_F, n * sizeof *b);
    if (!b) return pf_seterr(err, PF_ERR_NOMEM, "accuracy guard: out of memory for %zu samples", n);
    s->guard_F = b;
    s->guard_cap = n;
  }
  memcpy(s->guard_F, s->tr.F_N, n * sizeof(double));
  g->guard_evals = s->st.rhs_evals; /* the first run's, not returned */
  pf_model mt;
  tightened(m, PF_GUARD_FACTOR, &mt);
  pf_error e2;
  const pf_status st = pf__sim_run(&mt, s, &e2);
  if (st == PF_ERR_CANCELLED || st == PF_ERR_NOMEM) {
    if (err) *err = e2;
    return st;
  }
  if (st != PF_OK) { /* restore the first run (the same numbers again) */
    g->guard |= PF_GUARD_WARN | PF_GUARD_BUDGET;
    g->guard_evals += s->st.rhs_evals; /* the failed rerun's, up to where it stopped */
    return pf__sim_run(m, s, err);
  }
  g->guard |= PF_GUARD_REFINED;
  g->guard_rtol = mt.p.solver.rtol;
  g->guard_change_N = max_change(s->guard_F, s->tr.F_N, n);
  g->guard_error_N = g->guard_change_N / (PF_GUARD_FACTOR - 1.0);
  if (g->guard_error_N > PF_GUARD_TARGET_ATOL * m->p.solver.atol) g->guard |= PF_GUARD_WARN;
  return PF_OK;
}

pf_status pf_simulate(const pf_model *m, pf_sim *s, pf_error *err) {
  pf_status st = pf__sim_run(m, s, err);
  if (st != PF_OK) return st;
  pf_sim_stats g = {0}; /* only its guard_* members are used */
  const double mem = trace_memory(m, s, &g.guard_decay_per_s);
  g.guard_predicted_N = predicted_error(m, s, mem);
  g.guard_rtol = m->p.solver.rtol;
  if (g.guard_predicted_N > PF_GUARD_MARGIN * PF_GUARD_TARGET_ATOL * m->p.solver.atol) {
    g.guard = PF_GUARD_RISK | PF_GUARD_SLOW;
    if (s->guard_off) g.guard |= PF_GUARD_WARN;
    else if ((st = refine(m, s, &g, err)) != PF_OK) return st;
  }
  /* the run returned keeps its own statistics; the guard's are added */
  s->st.guard = g.guard;
  s->st.guard_decay_per_s = g.guard_decay_per_s;
  s->st.guard_predicted_N = g.guard_predicted_N;
  s->st.guard_rtol = g.guard_rtol;
  s->st.guard_change_N = g.guard_change_N;
  s->st.guard_error_N = g.guard_error_N;
  s->st.guard_evals = g.guard_evals;
  return PF_OK;
}

void pf__sim_set_guard(pf_sim *s, int refine) {
  if (s) s->guard_off = !refine;
}
