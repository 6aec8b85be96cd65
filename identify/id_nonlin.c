/*
 * id_nonlin.c: does the linearised interval hold at its own scale? The intervals come
 * from the local quadratic model of the cost (Gauss-Newton, A = J^T J). Where the cost,
 * profiled over the other parameters, rises much more slowly towards an interval's end
 * than that model says, the interval is confident and wrong: on 8-s runs of 0.25-Hz
 * motion the flow parameters C and b trade off along a curved valley over half their
 * range, and the 95 % interval of b came out as 0.936 +- 0.047 while b at the truth 0.35
 * cost only 1.5 more once the others were re-fitted (z = 25; docs/identify.md, Coverage).
 *
 * For each fitted parameter j this probes both ends of its interval, x_j -+ t se_j, along
 * the quadratic model's profile path (the other parameters follow A^-1 e_j), where that
 * model predicts a rise of 1/2 (t se_j)^2 / (A^-1)_jj. Where the simulated rise exceeds
 * nonlin_refine x the prediction the path has left a curved valley: up to NONLIN_GN_STEPS
 * Gauss-Newton steps of the other parameters (x_j held; the estimate's Jacobian as a chord,
 * so a step costs one plain simulation, not a sensitivity run) move back towards the
 * profile, and the lowest cost counts. The lower ratio of the two ends is
 * res->nonlin[j] (res->nonlin_end[j] says what decided it, res->nonlin_at[j] where);
 * below options.nonlin_limit id_diag.c flags the parameter (PF_ID_FLAG_NONLIN): the data
 * allow values beyond that end of the interval. A probe that leaves the bounds is
 * shortened to the bound (the prediction with it); one shortened to less than one
 * standard error is not taken (its predicted rise, < 1/2, is of the order of the cost
 * noise of the coarse simulations over t^2: at 1e-3 of the interval a ratio of -400 was
 * noise, and the bound is the limit there). A probe the model cannot simulate is a ratio
 * of 0 (PF_ID_PROBE_NOSIM: the interval reaches where the model fails); a cost below the
 * estimate's is a negative ratio (PF_ID_PROBE_BELOW: not a minimum along that path).
 *
 * Cost: 2n plain simulations (plus one per profile step) at the
 * coarse tolerance (fit_rtol without a coarse phase), against a reference simulation of
 * the estimate at the same tolerance: the integration's cost noise there (~1e-3) is far
 * below the rise being measured (t^2/2 ~ 1.9).
 *
 * Assumptions: res holds the covariance (cov_ok) in SI; x is the estimate (scaled); J
 * the weighted Jacobian there. Uses worker 0 of lane L; deterministic. Nothing prints.
 */
#include "id_internal.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#define NONLIN_GN_STEPS 4 /* at most this many profile steps per end: the slow-motion C-b
                             valley needs 2-4 to reach its floor */

typedef struct probe {
  id_lane *L;
  const double *x;  /* estimate */
  double *r;        /* m residuals at a probe */
  const double *J;  /* m x n weighted Jacobian at the estimate (the profile steps' chord) */
  double c0;        /* cost at the estimate (same tolerance) */
} probe;

/* 1/2 sum r^2 at x (lane worker 0); the evaluation's status (non-zero: not simulated). */
static int cost_at(probe *pr, const double *x, double *cost) {
  const int st = id_eval(pr->L, 0, x, pr->r, NULL);
  if (st) return st;
  double s = 0;
  for (long i = 0; i < pr->L->P->m; i++) s += pr->r[i] * pr->r[i];
  *cost = 0.5 * s;
  return PF_OK;
}

/* The largest f in [0, 1] with x + f d inside the bounds. */
static double inside_fraction(const id_prob *P, const double *x, const double *d) {
  double f = 1;
  for (int j = 0; j < P->n; j++) {
    if (x[j] + d[j] > P->xhi[j] && d[j] > 0) f = fmin(f, (P->xhi[j] - x[j]) / d[j]);
    if (x[j] + d[j] < P->xlo[j] && d[j] < 0) f = fmin(f, (P->xlo[j] - x[j]) / d[j]);
  }
  return fmax(f, 0);
}

/* One Gauss-Newton step of every parameter but j from xp (x_j held) with the estimate's
 * Jacobian (a chord step: the valley's direction changes little over an interval, and a
 * Jacobian at the probe cost a sensitivity simulation, 40 % of a fit's time), clipped to
 * the bounds: xp moves there and *cost is its cost; non-zero if the step or the
 * simulation failed (then xp and *cost are untouched). */
static int refine(probe *pr, int j, double *xp, double *cost) {
  const id_prob *P = pr->L->P;
  const int n = P->n, k = n - 1;
  if (k < 1) return 1; /* pr->r holds the residuals at xp (its cost was just taken) */
  double N[PF_ID_MAXP * PF_ID_MAXP] = {0}, g[PF_ID_MAXP] = {0};
  int o[PF_ID_MAXP];
  for (int a = 0, c = 0; a < n; a++)
    if (a != j) o[c++] = a;
  for (long i = 0; i < P->m; i++) {
    const double *row = pr->J + i * n;
    for (int a = 0; a < k; a++) {
      g[a] -= row[o[a]] * pr->r[i];
      for (int b = 0; b <= a; b++) N[a * k + b] += row[o[a]] * row[o[b]];
    }
  }
  if (id_chol(N, k) != 0) return 1;
  id_chol_solve(N, k, g);
  double xq[PF_ID_MAXP];
  memcpy(xq, xp, (size_t)n * sizeof *xq);
  for (int a = 0; a < k; a++) xq[o[a]] = fmin(fmax(xp[o[a]] + g[a], P->xlo[o[a]]), P->xhi[o[a]]);
  const int st = cost_at(pr, xq, cost);
  if (!st) memcpy(xp, xq, (size_t)n * sizeof *xp);
  return st;
}

/* The lower profile ratio of the two ends of parameter j's interval into *ratio (NaN if
 * neither end could be probed); PF_OK or PF_ERR_NOMEM. */
static int probe_param(probe *pr, int j, const double *Ai, pf_id_result *res, double *ratio) {
  const id_prob *P = pr->L->P;
  const int n = P->n;
  const double dj = id_dpdx(P, j, pr->x[j]);
  const double cjj = res->cov[j * n + j] / (dj * dj), ajj = Ai[j * n + j];
  *ratio = NAN;
  res->nonlin_end[j] = PF_ID_PROBE_RISE;
  res->nonlin_at[j] = NAN;
  if (!(cjj > 0) || !(ajj > 0)) return PF_OK;
  const double h = res->tcrit * sqrt(cjj); /* half-width of the interval in x_j */
  for (int side = -1; side <= 1; side += 2) {
    double d[PF_ID_MAXP], xp[PF_ID_MAXP];
    for (int i = 0; i < n; i++) d[i] = side * h * Ai[i * n + j] / ajj;
    const double f = inside_fraction(P, pr->x, d);
    const double pred = 0.5 * (f * h) * (f * h) / ajj;
    if (!(f * res->tcrit >= 1) || !(pred > 0)) continue; /* a bound within one s.e. */
    for (int i = 0; i < n; i++) xp[i] = pr->x[i] + f * d[i];
    double c = 0;
    int st = cost_at(pr, xp, &c);
    if (st == PF_ERR_NOMEM || pr->L->nomem) return PF_ERR_NOMEM;
    double q = st ? 0.0 : (c - pr->c0) / pred, cr;
    /* Gauss-Newton steps of the others towards the profile while they still gain */
    for (int it = 0; !st && q > P->o->nonlin_refine && it < NONLIN_GN_STEPS; it++) {
      const int rs = refine(pr, j, xp, &cr); /* its simulations' NOMEM reaches no callback flag */
      if (rs == PF_ERR_NOMEM) return PF_ERR_NOMEM;
      if (rs != 0 || !((cr - pr->c0) / pred < q)) break;
      q = (cr - pr->c0) / pred;
    }
    if (pr->L->nomem) return PF_ERR_NOMEM;
    if (isnan(*ratio) || q < *ratio) {
      *ratio = q;
      res->nonlin_end[j] = st ? PF_ID_PROBE_NOSIM : q < 0 ? PF_ID_PROBE_BELOW : PF_ID_PROBE_RISE;
      res->nonlin_at[j] = id_to_phys(P, j, xp[j]);
    }
  }
  return PF_OK;
}

pf_status id_nonlinearity(const id_prob *P, id_lane *L, const double *x, const double *J,
                          const double *Ai, pf_id_result *res, pf_error *err) {
  const int n = P->n;
  const long m = P->m;
  for (int j = 0; j < n; j++) res->nonlin[j] = NAN;
  /* Ai = A^-1 of the weighted Jacobian at the estimate (id_covariance's): the quadratic
   * model's profile paths */
  if (!res->cov_ok || !Ai || !(P->o->nonlin_limit > 0)) return PF_OK;
  probe pr = {L, x, malloc((size_t)m * sizeof(double)), J, 0};
  if (!pr.r) {
    return pf_seterr(err, PF_ERR_NOMEM, "out of memory for the interval probes");
  }
  const double rtol_fit = L->rtol;
  L->rtol = P->coarse_rtol > 0 ? P->coarse_rtol : 0; /* 0: the runs' fit tolerance */
  int st = cost_at(&pr, x, &pr.c0);
  if (st == PF_ERR_NOMEM) st = pf_seterr(err, st, "out of memory for the interval probes");
  else if (st) st = -1; /* the estimate did not simulate at this tolerance: no probes */
  /* a rise is a difference of costs: every probe repeats the estimate's accuracy guard
   * decision (a probe refined where the estimate was not would add the refinement's
   * change of F to the rise) */
  if (!st) id_pin_guard(L, 1);
  for (int j = 0; !st && j < n; j++)
    if (probe_param(&pr, j, Ai, res, &res->nonlin[j]) != PF_OK)
      st = pf_seterr(err, PF_ERR_NOMEM, "out of memory for the interval probes");
  id_pin_guard(L, 0);
  L->rtol = rtol_fit;
  free(pr.r);
  return st < 0 ? PF_OK : st;
}
