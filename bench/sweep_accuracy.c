/*
 * sweep_accuracy.c: the wide accuracy sweep of docs/model.md section 13 (not a test:
 * it takes minutes; tests/model/test_accuracy.c and test_accuracy_guard.c are the fast,
 * asserted subsets). Each case draws a parameter set and an input from its own stream
 * of a seeded generator (so a case is the same whatever the filter or the case count),
 * runs the default solver settings, and compares F at every sample with a converged
 * reference (Dormand-Prince 5(4) at rtol = atol = 1e-11, closed-form kinematics).
 * Cases go through 26 categories in turn (case k is category k mod 26), reaching the
 * edges of the parameter table: both tendons, the volume change, p_mu0 up to 3 bar, the
 * linear interpolant, replay, P/PI/PID with V_min = 0 or below, alpha_contact auto,
 * K_obj 0-1e4 N/rad, zeta 0.02-50, omega_n to 2e4 rad/s, C 1e-10 to 1e-6, a wide draw
 * of every plant parameter; inputs: the two shipped ones, steps, ramps, sums of sines to
 * 16 Hz, chirps to 40 Hz, holds at the joint limits, noisy quantised angles, 100 Hz to
 * 10 kHz sampling, 0.2 to 30 s.
 *
 * Output: one row per case (case, category, a summary of the draw, err_N = max |F -
 * F_ref|, the accuracy guard's decay rate and predicted errors (settled, and trans_N at
 * the trace's own state), the check run's estimate chk_N, the evaluations of all runs,
 * flags: S sliding intervals, C the guard made a check run, R it refined the run, 2 it
 * refined it twice, W it warned, E a run failed) and a summary with the count
 * outside the promise (1e-4 N) per category. Usage:
 *   sweep_accuracy [--seed S] [--cases N] [--first K] [--category NAME] [--tight]
 *                  [--misses] [--no-guard] [--tol X] [--trace FILE] [--params]
 * --tight also reports the error at rtol = atol = 1e-8 (err8_N); --misses prints only
 * the rows outside the promise (and failures); --trace writes t, a1, F, p1, p_mu and V_ref
 * of the reference and of the default run of the last case run (use it with --first K
 * --cases 1: where in time an error arises and which state carries it); --no-guard: the
 * guard predicts (and warns) but makes no extra run: the unguarded default; --tol X runs
 * the cases at rtol = atol = X instead of the defaults (how an error scales with the
 * tolerance; the promise line stays 1e-4 N); --params prints the last case's parameters
 * (SI, "# section.key=value" lines). Exit code 0 when it ran (whatever the
 * counts), 2 on a usage error.
 */
#include "pf_model.h"
#include "model_internal.h" /* pf_sim_set_exact_kinematics */
#include "pf_math.h"
#include "pf_random.h"
#include "../tests/model/plant_draw.h" /* test_accuracy.c's plant draw */

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define NCAT 26
#define F_TOL 1e-4 /* N: the promise */
#define NMAX 300001

static const char *const cat_name[NCAT] = {
    "general", "bilateral", "volume",   "pmu0",    "linear",  "replay",   "replay_hi",
    "P",       "PI",        "PI_strong", "PID",    "vmin_neg", "contact_auto", "kobj",
    "zeta_low", "zeta_high", "omega_hi", "C_wide", "wide",    "sines16",  "chirp40",
    "limits",  "noisy",     "rates",    "long",    "shipped"};

typedef struct draw {
  int cat, ctl, kind, replay;
  double fs, dur;
  pf_params p;
} draw;

static double urand(pf_rng *r, double a, double b) { return a + (b - a) * pf_rng_uniform(r); }
static double lurand(pf_rng *r, double a, double b) { return exp(urand(r, log(a), log(b))); }

/* Input kinds: 0 slow flexion, 1 steps with ramps, 2 sum of 3 sines, 3 chirp to ~6 Hz,
 * 4 hold then step, 5 noisy quantised flexion, 6 chirp in extension, 7 sum of sines to
 * 16 Hz, 8 chirp to 10-40 Hz, 9 holds at the joint limits, 10 paper_free_motion,
 * 11 steps (the shipped data sets' formulas), 12 ramps between random levels. */
static const char *const kind_name[13] = {"flexion", "steps", "sines", "chirp", "hold-step",
                                          "noisy", "chirp-ext", "sines16", "chirp40", "limits",
                                          "paper_free", "steps8", "ramps"};

static double input_deg(pf_rng *r, int kind, double ti, double dur, const double *c) {
  /* c: the case's constants drawn once (see make_input) */
  switch (kind) {
  case 0: return c[0] - c[1] * cos(2 * PF_PI * ti / c[2]);
  case 1: case 9: case 12: {
    const double per = dur / 6;
    int k = (int)(ti / per);
    if (k > 5) k = 5;
    const double tt = ti - k * per, ramp = kind == 12 ? per : c[3];
    return (k >= 1 && tt < ramp) ? c[4 + k - 1] + (c[4 + k] - c[4 + k - 1]) * tt / ramp : c[4 + k];
  }
  case 2: return c[0] + c[1] / 3 * (sin(c[10] * ti + c[13]) + sin(c[11] * ti + c[14]) + sin(c[12] * ti + c[15]));
  case 3: return c[0] + c[1] * sin(2 * PF_PI * (0.5 + 3.0 * ti / dur * 2) * ti);
  case 5: {
    const double q = 360.0 / 1024;
    const double noise = 0.1 * sqrt(-2 * log(urand(r, 0, 1))) * cos(urand(r, 0, 2 * PF_PI));
    return q * floor((c[0] - c[1] * cos(2 * PF_PI * ti / c[2]) + noise) / q + 0.5);
  }
  case 6: return 22.5 + 7.5 * sin(2 * PF_PI * (c[2] / 4 + 2.0 * ti) * ti);
  case 7: { /* 5 sines, 0.2-16 Hz, amplitude ~ 1/f (the rate stays physical) */
    double d = c[0];
    for (int k = 0; k < 5; k++) d += c[16 + k] * sin(2 * PF_PI * c[21 + k] * ti + c[26 + k]);
    return d;
  }
  case 8: { /* linear chirp from 0.5 Hz to c[3] Hz over the run, 2-6 deg */
    const double f1 = c[31];
    return c[0] + c[32] * sin(2 * PF_PI * (0.5 + 0.5 * (f1 - 0.5) * ti / dur) * ti);
  }
  case 10: return 32.5 - 17.5 * cos(2 * PF_PI * ti / 4.0);
  case 11: {
    static const double lv[8] = {15, 45, 25, 50, 30, 40, 20, 48};
    int k = (int)(ti / (dur / 8));
    if (k > 7) k = 7;
    const double tt = ti - k * (dur / 8), ramp = 0.08 * dur / 8;
    return (k >= 1 && tt < ramp) ? lv[k - 1] + (lv[k] - lv[k - 1]) * tt / ramp : lv[k];
  }
  default: return ti < 0.35 * dur ? 20.0 : (ti < 0.4 * dur ? 20.0 + 25.0 * (ti - 0.35 * dur) / (0.05 * dur) : 45.0);
  }
}

static size_t make_input(pf_rng *r, int kind, double fs, double dur, double *t, double *a) {
  size_t n = (size_t)(dur * fs) + 1;
  if (n > NMAX) n = NMAX;
  double c[40];
  c[0] = urand(r, 28, 36); c[1] = urand(r, 8, 17); c[2] = urand(r, 1.0, 4.0); c[3] = urand(r, 0.02, 0.15);
  for (int k = 0; k < 6; k++) c[4 + k] = urand(r, 15, 50);
  if (kind == 9) /* holds at the working range's ends (15 and 53 deg) and in between */
    for (int k = 0; k < 6; k++) {
      const double u = urand(r, 0, 1);
      c[4 + k] = u < 0.4 ? 15.0 : u < 0.8 ? 53.0 : urand(r, 20, 45);
    }
  for (int k = 0; k < 3; k++) { c[10 + k] = urand(r, 1, 15); c[13 + k] = urand(r, 0, 2 * PF_PI); }
  for (int k = 0; k < 5; k++) {
    c[21 + k] = lurand(r, 0.2, 16.0);
    c[16 + k] = fmin(6.0, 1.5 / c[21 + k] * urand(r, 0.5, 3.0));
    c[26 + k] = urand(r, 0, 2 * PF_PI);
  }
  c[31] = urand(r, 10, 40);
  c[32] = urand(r, 2, 6);
  for (size_t i = 0; i < n; i++) {
    t[i] = (double)i / fs;
    a[i] = PF_DEG2RAD(input_deg(r, kind, t[i], dur, c));
  }
  return n;
}

/* The controller by type: 0 P, 1 PI, 2 PID (Ki_lo..Ki_hi log-uniform). */
static void draw_ctl(pf_rng *r, pf_params *p, int ctl, double Ki_lo, double Ki_hi) {
  p->controller.Kp = lurand(r, 0.1, 0.5);
  if (ctl >= 1) p->controller.Ki = lurand(r, Ki_lo, Ki_hi);
  if (ctl >= 2) {
    p->controller.Kd = lurand(r, 3e-4, 4e-3);
    p->controller.Tf = lurand(r, 4e-3, 2e-2);
  }
}

/* The draw of case k of category cat. */
static void draw_case(pf_rng *r, int cat, draw *d) {
  pf_params *p = &d->p;
  pf_default_params(p);
  p->object.alpha_contact = PF_DEG2RAD(20);
  static const double rates[4] = {1000, 500, 2000, 250};
  static const int kinds[6] = {0, 1, 2, 3, 4, 12};
  d->cat = cat;
  d->ctl = (int)pf_rng_below(r, 3);
  d->kind = kinds[pf_rng_below(r, 6)];
  d->fs = rates[pf_rng_below(r, 4)];
  d->dur = 2.0;
  d->replay = 0;
  pf_draw_plant(r, p, cat == 18 ? 3.0 : 1.0);
  draw_ctl(r, p, d->ctl, 0.15, 12.0);
  p->muscle.p_mu0 = urand(r, 0, 1) < 0.3 ? urand(r, 0, 3e4) : 0.0;
  p->linkage.tendon = urand(r, 0, 1) < 0.35 ? PF_TENDON_BILATERAL : PF_TENDON_UNILATERAL;
  switch (cat) {
  case 1: p->linkage.tendon = PF_TENDON_BILATERAL; break;
  case 2: p->muscle.volume_change = 1; break;
  case 3: p->muscle.p_mu0 = urand(r, 0.3e5, 3e5); break;
  case 4: p->input.interp = PF_INTERP_LINEAR; break;
  case 5: case 6: d->replay = cat - 4; break;
  case 7: d->ctl = 0; p->controller.Ki = p->controller.Kd = 0; p->controller.Kp = lurand(r, 0.05, 1.0); break;
  case 8: d->ctl = 1; p->controller.Kd = 0; p->controller.Ki = lurand(r, 0.1, 5.0); break;
  case 9: d->ctl = 1 + (int)pf_rng_below(r, 2); p->controller.Ki = lurand(r, 5.0, 30.0); break;
  case 10: d->ctl = 2; draw_ctl(r, p, 2, 0.15, 12.0); break;
  case 11:
    if (d->ctl == 0) { d->ctl = 1; draw_ctl(r, p, 1, 0.15, 12.0); }
    p->valve.V_min = -urand(r, 0.1, 5.0);
    break;
  case 12: p->object.alpha_contact = NAN; break;
  case 13: p->object.K_obj = urand(r, 0, 1) < 0.15 ? 0.0 : lurand(r, 0.1, 1e4); break;
  case 14: p->valve.zeta = lurand(r, 0.02, 0.3); break;
  case 15: p->valve.zeta = lurand(r, 2.0, 50.0); break;
  case 16: p->valve.omega_n = lurand(r, 300.0, 2e4); break;
  case 17: p->flow.C = lurand(r, 1e-10, 1e-6); break;
  case 19: d->kind = 7; d->fs = 1000 + 1000 * (double)pf_rng_below(r, 3); break;
  case 20: d->kind = 8; d->fs = 2000 + 2000 * (double)pf_rng_below(r, 2); break;
  case 21: d->kind = 9; d->dur = urand(r, 2.0, 6.0); break;
  case 22: d->kind = 5; d->fs = urand(r, 0, 1) < 0.5 ? 5000 : 10000; p->muscle.volume_change = urand(r, 0, 1) < 0.7; break;
  case 23: d->fs = floor(lurand(r, 100, 1e4)); break;
  case 24: d->dur = urand(r, 10, 30); d->fs = 1000; d->kind = urand(r, 0, 1) < 0.5 ? 10 : 0; break;
  case 25: d->kind = 10 + (int)pf_rng_below(r, 2); d->dur = 8.0; d->fs = 1000; break;
  default: break;
  }
  if (cat == 0 && urand(r, 0, 1) < 0.2) d->dur = urand(r, 0.2, 1.0);
}

static double T[NMAX], A[NMAX], V[NMAX], F0[NMAX], Fref[NMAX];
/* --trace: the default run's and the reference's p1, p_mu (gauge) and V_ref */
#define NTR 3
static double TR0[NTR][NMAX], TRref[NTR][NMAX];
static void keep_trace(const pf_trace *tr, size_t n, double (*into)[NMAX]) {
  const double *col[NTR] = {tr->p1_Pa, tr->pmu_Pa, tr->vref_V};
  for (int c = 0; c < NTR; c++) memcpy(into[c], col[c], n * sizeof(double));
}

typedef struct result {
  int ok, ref_ok, slides, flags; /* flags: pf_sim_stats.guard */
  double err, err8, decay, pred, trans, chk, gerr;
  long evals, steps;
  char msg[PF_ERRMSG_LEN];
} result;

/* One run of d's model with the solver settings of q on the input in T, A (V when
 * replayed) into s. */
static int guard_on = 1;
static double run_tol = 0.0; /* --tol: rtol = atol of the default runs (0: the defaults) */

static int run_one(const pf_params *q, const draw *d, size_t n, int exact, pf_sim *s, char *msg) {
  pf_error err;
  pf_model *m = pf_model_create(q, &err);
  int st = m ? pf_sim_set_input(s, n, T, A, d->replay ? V : NULL, &err) : err.status;
  pf_sim_set_exact_kinematics(s, exact);
  pf__sim_set_guard(s, exact ? 0 : guard_on); /* the references are converged runs */
  if (st == PF_OK) st = pf_simulate(m, s, &err);
  if (st != PF_OK && msg) memcpy(msg, err.msg, sizeof err.msg);
  pf_model_destroy(m);
  return st;
}

static double max_diff(const double *a, const double *b, size_t n) {
  double w = 0;
  for (size_t i = 0; i < n; i++) w = fmax(w, fabs(a[i] - b[i]));
  return w;
}

/* Case k: the draw (redrawn while the default run fails with an assembly or domain
 * error: a parameter set the input does not fit), the runs and the errors. */
static size_t run_case(unsigned long seed, int k, int tight, pf_sim *s, pf_sim *sr, draw *d, result *res) {
  pf_rng r;
  pf_rng_seed(&r, seed, (unsigned long)k);
  memset(res, 0, sizeof *res);
  size_t n = 0;
  int st = PF_ERR_INVALID;
  for (int tries = 0; tries < 20; tries++) {
    draw_case(&r, k % NCAT, d);
    n = make_input(&r, d->kind, d->fs, d->dur, T, A);
    const double vtop = urand(&r, 4.0, 10.0), fv = lurand(&r, 0.5, 10.0);
    for (size_t i = 0; i < n; i++)
      V[i] = d->replay == 2 ? vtop * (0.5 + 0.5 * sin(2 * PF_PI * fv * T[i]))
                            : floor(T[i] * 4) * urand(&r, 0.9, 1.0) + urand(&r, 0, 0.01);
    pf_params q0 = d->p;
    if (run_tol > 0) q0.solver.rtol = q0.solver.atol = run_tol;
    st = run_one(&q0, d, n, 0, s, res->msg);
    if (st != PF_ERR_ASSEMBLY && st != PF_ERR_DOMAIN) break;
  }
  if (st != PF_OK) return n;
  res->ok = 1;
  const pf_sim_stats *ss = pf_sim_get_stats(s);
  res->slides = (int)ss->slides;
  res->evals = ss->rhs_evals;
  res->steps = ss->steps;
  res->flags = ss->guard;
  res->decay = ss->guard_decay_per_s;
  res->pred = ss->guard_predicted_N;
  res->gerr = ss->guard_error_N;
  res->trans = ss->guard_transient_N;
  res->chk = ss->guard_check_N;
  res->evals += ss->guard_evals;
  memcpy(F0, pf_sim_trace(s)->F_N, n * sizeof(double));
  keep_trace(pf_sim_trace(s), n, TR0);
  pf_params q = d->p;
  q.solver.method = PF_METHOD_DP54;
  q.solver.rtol = q.solver.atol = 1e-11;
  q.solver.max_steps = 1e8;
  if (run_one(&q, d, n, 1, sr, res->msg) != PF_OK) return n;
  res->ref_ok = 1;
  res->err = max_diff(F0, pf_sim_trace(sr)->F_N, n);
  res->err8 = NAN;
  memcpy(Fref, pf_sim_trace(sr)->F_N, n * sizeof(double));
  keep_trace(pf_sim_trace(sr), n, TRref);
  if (tight) {
    q = d->p;
    q.solver.rtol = q.solver.atol = 1e-8;
    if (run_one(&q, d, n, 0, sr, NULL) == PF_OK) res->err8 = max_diff(pf_sim_trace(sr)->F_N, Fref, n);
  }
  return n;
}

static void print_row(int k, const draw *d, const result *res) {
  const pf_params *p = &d->p;
  static const char *ctl[3] = {"P", "PI", "PID"};
  char fl[8]; /* S C R 2 W E and the terminator */
  int nf = 0;
  if (res->slides) fl[nf++] = 'S';
  if (res->flags & PF_GUARD_CHECKED) fl[nf++] = 'C';
  if (res->flags & PF_GUARD_REFINED) fl[nf++] = 'R';
  if (res->flags & PF_GUARD_REFINED2) fl[nf++] = '2';
  if (res->flags & PF_GUARD_WARN) fl[nf++] = 'W';
  if (!res->ok || !res->ref_ok) fl[nf++] = 'E';
  if (!nf) fl[nf++] = '-';
  fl[nf] = 0;
  printf("%4d %-12s %-3s Kp=%.3g Ki=%.3g Kd=%.2g zeta=%.3g wn=%.4g Kobj=%.3g C=%.2e Vmin=%.2g %s%s%s%s "
         "%s fs=%.0f T=%.2g | err_N=%.3e",
         k, cat_name[d->cat], d->replay ? "rep" : ctl[d->ctl], p->controller.Kp, p->controller.Ki,
         p->controller.Kd, p->valve.zeta, p->valve.omega_n, p->object.K_obj, p->flow.C, p->valve.V_min,
         p->linkage.tendon ? "bi" : "uni", p->muscle.volume_change ? ",vol" : "",
         p->input.interp ? ",lin" : "", isnan(p->object.alpha_contact) ? ",auto" : "", kind_name[d->kind], d->fs,
         d->dur, res->ref_ok ? res->err : NAN);
  if (!isnan(res->err8)) printf(" err8_N=%.2e", res->err8);
  printf(" decay=%.3g pred_N=%.2e", res->decay, res->pred);
  if (res->trans > 0) printf(" trans_N=%.2e", res->trans);
  if (res->flags & PF_GUARD_CHECKED) printf(" chk_N=%.2e", res->chk);
  if (res->flags & PF_GUARD_REFINED) printf(" est_N=%.2e", res->gerr);
  printf(" evals=%ld flags=%s%s%s\n", res->evals, fl, res->msg[0] ? " " : "", res->msg);
}

int main(int argc, char **argv) {
  unsigned long seed = 1;
  int ncases = 520, first = 0, cat = -1, tight = 0, misses = 0;
  const char *trace = NULL;
  int params = 0;
  draw last;
  memset(&last, 0, sizeof last);
  for (int i = 1; i < argc; i++) {
    const char *a = argv[i], *v = i + 1 < argc ? argv[i + 1] : NULL;
    if (!strcmp(a, "--tight")) tight = 1;
    else if (!strcmp(a, "--no-guard")) guard_on = 0;
    else if (!strcmp(a, "--misses")) misses = 1;
    else if (!strcmp(a, "--params")) params = 1;
    else if (v && !strcmp(a, "--seed")) { seed = strtoul(v, NULL, 10); i++; }
    else if (v && !strcmp(a, "--cases")) { ncases = atoi(v); i++; }
    else if (v && !strcmp(a, "--first")) { first = atoi(v); i++; }
    else if (v && !strcmp(a, "--tol")) {
      run_tol = strtod(v, NULL);
      if (!(run_tol > 0 && run_tol < 1)) { fprintf(stderr, "sweep_accuracy: --tol must lie in (0, 1)\n"); return 2; }
      i++;
    }
    else if (v && !strcmp(a, "--trace")) { trace = v; i++; }
    else if (v && !strcmp(a, "--category")) {
      for (int c = 0; c < NCAT; c++)
        if (!strcmp(v, cat_name[c])) cat = c;
      if (cat < 0) { fprintf(stderr, "sweep_accuracy: unknown category '%s'\n", v); return 2; }
      i++;
    } else {
      fprintf(stderr, "usage: sweep_accuracy [--seed S] [--cases N] [--first K] [--category NAME] "
                      "[--tight] [--misses] [--no-guard] [--tol X] [--trace FILE] [--params]\ncategories:");
      for (int c = 0; c < NCAT; c++) fprintf(stderr, " %s", cat_name[c]);
      fprintf(stderr, "\n");
      return 2;
    }
  }
  pf_error err;
  pf_sim *s = pf_sim_create(NMAX, &err), *sr = pf_sim_create(NMAX, &err);
  if (!s || !sr) { fprintf(stderr, "%s\n", err.msg); return 1; }
  int run = 0, failed = 0, out = 0, slid = 0, refined = 0, refined2 = 0, checked = 0, warned = 0, out_warned = 0;
  int cat_out[NCAT] = {0}, cat_run[NCAT] = {0};
  double worst = 0;
  long evals = 0;
  printf("# sweep_accuracy seed %lu, cases %d-%d%s%s; promise %.0e N\n", seed, first, first + ncases - 1,
         cat >= 0 ? ", category " : "", cat >= 0 ? cat_name[cat] : "", F_TOL);
  size_t n = 0;
  for (int k = first; k < first + ncases; k++) {
    if (cat >= 0 && k % NCAT != cat) continue;
    draw d;
    result res;
    n = run_case(seed, k, tight, s, sr, &d, &res);
    last = d;
    const int bad = res.ref_ok && !(res.err <= F_TOL);
    if (!misses || bad || !res.ok || !res.ref_ok) print_row(k, &d, &res);
    fflush(stdout);
    if (!res.ok || !res.ref_ok) { failed++; continue; }
    run++;
    cat_run[d.cat]++;
    evals += res.evals;
    slid += res.slides > 0;
    refined += (res.flags & PF_GUARD_REFINED) != 0;
    refined2 += (res.flags & PF_GUARD_REFINED2) != 0;
    checked += (res.flags & PF_GUARD_CHECKED) != 0;
    warned += (res.flags & PF_GUARD_WARN) != 0;
    if (bad) { out++; cat_out[d.cat]++; out_warned += (res.flags & PF_GUARD_WARN) != 0; }
    worst = fmax(worst, res.err);
  }
  printf("# %d runs (%d failed), %d sliding; %d outside %.0e N (%d of them with a warning), worst %.3e N; "
         "guard%s: %d checked, %d refined (%d twice), %d warned; %ld evaluations\n",
         run, failed, slid, out, F_TOL, out_warned, worst, guard_on ? "" : " (off: prediction only)", checked,
         refined, refined2, warned, evals);
  printf("# outside per category:");
  for (int c = 0; c < NCAT; c++)
    if (cat_out[c]) printf(" %s %d/%d", cat_name[c], cat_out[c], cat_run[c]);
  printf("\n");
  if (params) /* the last case's parameters, SI, for a test or pamfinger --set */
    for (int i = 0; i < pf_param_count(); i++)
      printf("# %s=%.17g\n", pf_param_info(i)->name, pf_param_get(&last.p, i));
  if (trace) {
    FILE *f = fopen(trace, "w");
    if (f) {
      fprintf(f, "t_s,alpha1_rad,F_ref_N,F_default_N,p1_ref_Pa,p1_default_Pa,pmu_ref_Pa,pmu_default_Pa,"
                 "vref_ref_V,vref_default_V\n");
      for (size_t i = 0; i < n; i++) {
        fprintf(f, "%.6f,%.12g,%.12g,%.12g", T[i], A[i], Fref[i], F0[i]);
        for (int c = 0; c < NTR; c++) fprintf(f, ",%.12g,%.12g", TRref[c][i], TR0[c][i]);
        fprintf(f, "\n");
      }
      fclose(f);
    }
  }
  pf_sim_destroy(s);
  pf_sim_destroy(sr);
  return 0;
}
