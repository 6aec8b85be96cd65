/*
 * coverage_identify.c: the identification's stress harness (a benchmark program, not a
 * CTest test: a scenario of 20 recordings takes 5-60 s). It makes rig-like synthetic
 * recordings with the model at chosen true values plus sensor noise
 * (tests/identify/rig_recording.h: truth at rtol 1e-10, encoder quantised, force and
 * muscle-pressure noise, optionally coloured noise, drift, offset or open-loop valve
 * commands), fits them through the public pf_identify API from starts 5-15 % off the
 * truth, and prints for one scenario how often each 95 % interval (robust and classic)
 * (estimate -+ the fit's own t x s.e.) holds the truth, the rms and mean z = (estimate - truth) / s.e., the verdicts, the misfit
 * warnings by test and the parameter flags. docs/identify.md's stress-study table is made
 * with it.
 *
 *   coverage_identify SCENARIO [N=20] [SEED=1] [-j THREADS] [-v] [opt=value]...
 *   coverage_identify list
 *
 * Recording r (0..N-1) uses seed SEED * 1000 + r for its angle, valve commands and noise
 * and its own generator for its start, so a recording is the same for any N or thread
 * count. opt=value overrides an identify option for the study (hac_lag, hac_lag_max_frac, input_draws,
 * autocorr_limit, fit_rtol, coarse_rtol, jacobian=fd, cov=classic, start=truth) or the
 * scenario (enc=DEG, 0 = the exact angle; noise=FACTOR; dur=S; rate=HZ).
 */
#include "pf_identify.h"
#include "pf_math.h"
#include "../tests/identify/rig_recording.h"

#include <gsl/gsl_errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* ---------------------------------------------------------------- angles */

static void steps035(gsl_rng *rng, const double *t, size_t n, double *a) { rig_steps(rng, t, n, 0.35, a); }
static void steps093(gsl_rng *rng, const double *t, size_t n, double *a) { rig_steps(rng, t, n, 0.93, a); }
static void steps015(gsl_rng *rng, const double *t, size_t n, double *a) { rig_steps(rng, t, n, 0.15, a); }

/* a = centre + amp sin(phase(t)) with a random phase offset, deg -> rad */
static void sine_at(gsl_rng *rng, const double *t, size_t n, double centre, double amp, double f0,
                    double f1, double dur, double *a) {
  const double ph = 2 * PF_PI * gsl_rng_uniform(rng);
  for (size_t i = 0; i < n; i++) {
    const double f = f1 > f0 ? f0 + (f1 - f0) * t[i] / (2 * dur) : f0; /* linear chirp */
    a[i] = (centre + amp * sin(2 * PF_PI * f * t[i] + ph)) * PF_PI / 180;
  }
}
static void sine1(gsl_rng *rng, const double *t, size_t n, double *a) { sine_at(rng, t, n, 33, 15, 1, 0, 1, a); }
static void sine3(gsl_rng *rng, const double *t, size_t n, double *a) { sine_at(rng, t, n, 33, 15, 3, 0, 1, a); }
static void chirp(gsl_rng *rng, const double *t, size_t n, double *a) {
  sine_at(rng, t, n, 33, 15, 0.5, 5, t[n - 1], a);
}
/* paper_free_motion: 32.5 - 17.5 cos(2 pi t / 4 s) */
static void slow(gsl_rng *rng, const double *t, size_t n, double *a) {
  (void)rng;
  for (size_t i = 0; i < n; i++) a[i] = (32.5 - 17.5 * cos(2 * PF_PI * t[i] / 4)) * PF_PI / 180;
}
/* constant 35 deg (open-loop valve commands) */
static void hold35(gsl_rng *rng, const double *t, size_t n, double *a) {
  (void)rng, (void)t;
  for (size_t i = 0; i < n; i++) a[i] = 35 * PF_PI / 180;
}

/* ---------------------------------------------------------------- scenarios */

typedef struct scen {
  const char *name, *what;
  const char *truth;   /* "key=value,..." SI, changes from rig_truth */
  const char *fit;     /* NULL = all six */
  rig_angle_fn angle;  /* NULL = steps every 0.35 s */
  double dur_s, rate_Hz, enc_deg, noise, ar_tau_s, drift, offset, vref_hold_s;
  int sigmas_unknown;  /* fit with the default sigmas whatever the noise */
  int replay;          /* fit with the recorded V_ref replayed */
  int no_pmu;
} scen;

static const scen SCEN[] = {
    {.name = "base", .what = "the test's scenario (2 s at 1 kHz, random steps, 0.09 deg, 0.05 N, 500 Pa, all six)"},
    {.name = "E0.6", .what = "E = 0.6 MPa", .truth = "muscle.E=0.6e6"},
    {.name = "E2", .what = "E = 2 MPa", .truth = "muscle.E=2e6"},
    {.name = "zeta0.6", .what = "zeta = 0.6", .truth = "valve.zeta=0.6"},
    {.name = "zeta3", .what = "zeta = 3", .truth = "valve.zeta=3"},
    {.name = "wn60", .what = "omega_n = 60 rad/s", .truth = "valve.omega_n=60"},
    {.name = "wn250", .what = "omega_n = 250 rad/s", .truth = "valve.omega_n=250"},
    {.name = "C2e-9", .what = "C = 2e-9 m^3/(s Pa)", .truth = "flow.C=2e-9"},
    {.name = "C1e-8", .what = "C = 1e-8 m^3/(s Pa)", .truth = "flow.C=1e-8"},
    {.name = "b0.15", .what = "b = 0.15", .truth = "flow.b=0.15"},
    {.name = "b0.6", .what = "b = 0.6", .truth = "flow.b=0.6"},
    {.name = "ni1.3", .what = "n_i = 1.3", .truth = "muscle.n_i=1.3"},
    {.name = "ni1.6", .what = "n_i = 1.6", .truth = "muscle.n_i=1.6"},
    {.name = "ar5", .what = "force noise AR(1) 5 ms, 0.05 N, on top of the white", .ar_tau_s = 0.005},
    {.name = "ar20", .what = "AR(1) force noise, 20 ms", .ar_tau_s = 0.02},
    {.name = "ar50", .what = "AR(1) force noise, 50 ms", .ar_tau_s = 0.05},
    {.name = "drift", .what = "force drift 0.05 N/s", .drift = 0.05},
    {.name = "offset", .what = "force offset 0.05 N", .offset = 0.05},
    {.name = "rate250", .what = "250 Hz", .rate_Hz = 250},
    {.name = "rate5k", .what = "5 kHz", .rate_Hz = 5000},
    {.name = "dur1", .what = "1 s", .dur_s = 1},
    {.name = "dur8", .what = "8 s", .dur_s = 8},
    {.name = "slow", .what = "8 s of 0.25-Hz motion (as paper_free_motion)", .angle = slow, .dur_s = 8},
    {.name = "sine1", .what = "1-Hz sine, +-15 deg (max 94 deg/s)", .angle = sine1},
    {.name = "sine3", .what = "3-Hz sine, +-15 deg", .angle = sine3},
    {.name = "chirp", .what = "4-s chirp 0.5-5 Hz, +-15 deg", .angle = chirp, .dur_s = 4},
    {.name = "steps2", .what = "2 steps in 2 s (0.93-s holds)", .angle = steps093},
    {.name = "steps12", .what = "12 steps in 2 s (0.15-s holds)", .angle = steps015},
    {.name = "replay", .what = "--drive replay of the recorded vref_V", .replay = 1},
    {.name = "openloop", .what = "open loop: vref_V levels (0.5-4 V) every 0.2 s, replayed", .angle = steps035,
     .vref_hold_s = 0.2, .replay = 1},
    {.name = "openloop35", .what = "open loop at a fixed 35 deg: vref_V levels every 0.2 s, replayed",
     .angle = hold35, .vref_hold_s = 0.2, .replay = 1},
    {.name = "olar20", .what = "open loop (as openloop) with AR(1) force noise, 20 ms", .angle = steps035,
     .vref_hold_s = 0.2, .replay = 1, .ar_tau_s = 0.02},
    {.name = "fitEni", .what = "fit E, n_i only (others at the truth)", .fit = "E,n_i"},
    {.name = "fitvalve", .what = "fit zeta, omega_n only", .fit = "zeta,omega_n"},
    {.name = "fitflow", .what = "fit C, b only", .fit = "C,b"},
    {.name = "forceonly", .what = "force only (no pmu_Pa)", .no_pmu = 1},
    {.name = "enc0.36", .what = "encoder 0.36 deg", .enc_deg = 0.36},
    {.name = "noise0.2", .what = "noise x 0.2 (sigmas given)", .noise = 0.2},
    {.name = "noise5", .what = "noise x 5 (sigmas given)", .noise = 5},
    {.name = "noise0.2u", .what = "noise x 0.2, sigmas left at 0.05 N / 500 Pa", .noise = 0.2, .sigmas_unknown = 1},
    {.name = "noise5u", .what = "noise x 5, sigmas left at 0.05 N / 500 Pa", .noise = 5, .sigmas_unknown = 1},
};
#define NSCEN ((int)(sizeof SCEN / sizeof SCEN[0]))

/* ---------------------------------------------------------------- one recording */

typedef struct study {
  const scen *s;
  scen sc;             /* the scenario with the overrides (enc=, noise=, dur=, rate=) */
  int n;
  unsigned long seed;
  pf_params truth;
  pf_id_options o;
  int start_truth;
  /* per recording */
  int *st, *verdict, *misfit, (*flags)[PF_ID_MAXP];
  double (*z)[PF_ID_MAXP], (*zc)[PF_ID_MAXP], (*rse)[PF_ID_MAXP], (*probe)[PF_ID_MAXP], *s2, *s2e, *lag1, *lag1e, *wall;
  int *hac_lag;
  double *tcrit;       /* the interval's t of each fit (res->tcrit: t at the HAC's dof) */
  int np, idx[PF_ID_MAXP]; /* the fit set: set once by main before the workers start */
  char (*msg)[256];
} study;

static int one(size_t r, int thread, void *user) {
  (void)thread;
  study *S = user;
  const scen *s = &S->sc;
  rig_config c;
  rig_config_init(&c, s->angle ? s->angle : steps035, s->dur_s > 0 ? s->dur_s : 2,
                  s->enc_deg > 0 ? s->enc_deg : s->enc_deg < 0 ? 0 : 0.09);
  c.truth = &S->truth;
  if (s->rate_Hz > 0) c.rate_Hz = s->rate_Hz;
  const double k = s->noise > 0 ? s->noise : 1;
  c.sigma_F_N *= k, c.sigma_pmu_Pa = s->no_pmu ? 0 : c.sigma_pmu_Pa * k;
  c.ar_tau_s = s->ar_tau_s, c.ar_sigma_N = s->ar_tau_s > 0 ? 0.05 : 0;
  c.drift_N_s = s->drift, c.offset_N = s->offset;
  c.vref_hold_s = s->vref_hold_s, c.record_vref = s->replay;
  pf_run_data d;
  S->st[r] = -1;
  if (rig_record(&c, S->seed * 1000 + r, s->name, &d)) {
    snprintf(S->msg[r], sizeof S->msg[r], "the truth cannot be simulated");
    pf_run_free(&d);
    return 0;
  }
  pf_id_run run;
  memset(&run, 0, sizeof run);
  run.data = &d;
  run.params = S->truth;
  run.replay = s->replay;
  pf_id_spec spec;
  pf_error err;
  int st = PF_OK;
  gsl_rng *rng = gsl_rng_alloc(gsl_rng_mt19937);
  gsl_rng_set(rng, S->seed * 7919 + r);
  for (int j = 0; !st && j < S->np && !S->start_truth; j++) { /* 5-15 % off, either side */
    const double f = 1 + (gsl_rng_uniform(rng) < 0.5 ? -1 : 1) * (0.05 + 0.1 * gsl_rng_uniform(rng));
    st = pf_param_set(&run.params, S->idx[j], pf_param_get(&run.params, S->idx[j]) * f, &err);
  }
  gsl_rng_free(rng);
  /* the bounds a user gets: identify's defaults for the start values (as the CLI's
   * --fit without --bounds), never from the truth, which a user does not have */
  if (!st) st = pf_id_spec_init(&spec, s->fit, &run.params, &err);
  pf_id_options o = S->o;
  o.alpha1_step_rad = c.enc_deg * PF_PI / 180;
  if (!s->sigmas_unknown) o.sigma_force_N = c.sigma_F_N, o.sigma_pmu_Pa = c.sigma_pmu_Pa > 0 ? c.sigma_pmu_Pa : 500;
  pf_id_result *res = malloc(sizeof *res);
  if (!st) st = res ? pf_identify(&run, 1, &spec, &o, res, &err) : PF_ERR_NOMEM;
  S->st[r] = st;
  if (st) {
    snprintf(S->msg[r], sizeof S->msg[r], "%.250s", err.msg);
  } else {
    S->verdict[r] = res->verdict;
    S->misfit[r] = res->misfit;
    S->s2[r] = res->s2, S->s2e[r] = res->s2_expected, S->lag1[r] = res->mf[0].lag1;
    S->lag1e[r] = res->mf[0].lag1_expected;
    S->wall[r] = res->wall_s;
    S->hac_lag[r] = res->hac_lag;
    S->tcrit[r] = res->tcrit;
    for (int j = 0; j < spec.n; j++) {
      const double tr = pf_param_get(&S->truth, spec.idx[j]), e = res->value[j] - tr;
      S->flags[r][j] = res->flags[j];
      S->z[r][j] = res->cov_ok ? e / res->se[j] : NAN;
      S->zc[r][j] = res->cov_ok ? e / res->se_classic[j] : NAN;
      S->rse[r][j] = res->rse[j], S->probe[r][j] = res->nonlin[j];
    }
    snprintf(S->msg[r], sizeof S->msg[r], "%.250s", res->verdict_msg);
  }
  free(res);
  pf_run_free(&d);
  return 0;
}

/* ---------------------------------------------------------------- main */

static int set_truth(pf_params *p, const char *list) {
  if (!list) return 0;
  char buf[256];
  snprintf(buf, sizeof buf, "%s", list);
  for (char *tok = strtok(buf, ","); tok; tok = strtok(NULL, ",")) {
    pf_error err;
    if (pf_params_set_text(p, tok, NULL, &err)) return fprintf(stderr, "truth %s: %s\n", tok, err.msg), 1;
  }
  return 0;
}

static int set_opt(study *S, const char *kv) {
  const char *v = strchr(kv, '=');
  if (!v) return 1;
  v++;
  if (!strncmp(kv, "hac_lag=", 8)) S->o.hac_lag = atoi(v);
  else if (!strncmp(kv, "input_draws=", 12)) S->o.input_draws = atoi(v);
  else if (!strncmp(kv, "hac_lag_max_frac=", 17)) S->o.hac_lag_max_frac = atof(v);
  else if (!strncmp(kv, "autocorr_limit=", 15)) S->o.autocorr_limit = atof(v);
  else if (!strncmp(kv, "fit_rtol=", 9)) S->o.fit_rtol = atof(v);
  else if (!strncmp(kv, "coarse_rtol=", 12)) S->o.coarse_rtol = atof(v);
  else if (!strcmp(kv, "jacobian=fd")) S->o.jacobian = PF_ID_JAC_FD;
  else if (!strcmp(kv, "cov=classic")) S->o.cov_method = PF_ID_COV_CLASSIC;
  else if (!strcmp(kv, "start=truth")) S->start_truth = 1;
  else if (!strncmp(kv, "enc=", 4)) S->sc.enc_deg = atof(v) > 0 ? atof(v) : -1; /* 0: exact */
  else if (!strncmp(kv, "noise=", 6)) S->sc.noise = atof(v);
  else if (!strncmp(kv, "dur=", 4)) S->sc.dur_s = atof(v);
  else if (!strncmp(kv, "rate=", 5)) S->sc.rate_Hz = atof(v);
  else return 1;
  return 0;
}

static void report(const study *S, int verbose) {
  int fits = 0, failed = 0, warn = 0, mis[3] = {0}, nonlin = 0, rse = 0, bound = 0;
  int hit[PF_ID_MAXP] = {0}, hitc[PF_ID_MAXP] = {0};
  double z2[PF_ID_MAXP] = {0}, zm[PF_ID_MAXP] = {0}, wall = 0;
  int nz[PF_ID_MAXP] = {0}; /* finite z per parameter (no covariance: NaN, left out) */
  for (int r = 0; r < S->n; r++) {
    if (verbose || S->st[r])
      printf("  rec %2d: %s", r, S->st[r] ? "ERROR " : pf_id_verdict_name(S->verdict[r]));
    if (S->st[r]) {
      printf(" %s\n", S->msg[r]);
      continue;
    }
    fits++;
    wall += S->wall[r];
    failed += S->verdict[r] == PF_ID_VERDICT_FAILED;
    warn += S->verdict[r] == PF_ID_VERDICT_WARNING;
    for (int b = 0; b < 3; b++) mis[b] += (S->misfit[r] >> b) & 1;
    int fl = 0;
    for (int j = 0; j < S->np; j++) fl |= S->flags[r][j];
    nonlin += (fl & PF_ID_FLAG_NONLIN) != 0, rse += (fl & PF_ID_FLAG_RSE) != 0, bound += (fl & PF_ID_FLAG_BOUND) != 0;
    const double t = S->tcrit[r]; /* the fit's own interval */
    for (int j = 0; j < S->np; j++) {
      const int ok = S->verdict[r] != PF_ID_VERDICT_FAILED;
      hit[j] += ok && fabs(S->z[r][j]) <= t;
      hitc[j] += ok && fabs(S->zc[r][j]) <= 1.96; /* classic: t at m - n, in the thousands */
      if (isfinite(S->z[r][j])) z2[j] += S->z[r][j] * S->z[r][j], zm[j] += S->z[r][j], nz[j]++;
    }
    if (verbose) {
      printf(" s2 %.4f (exp %.4f) lag1 %.3f (exp %.3f) misfit %d hac lag %d t %.3f  z:", S->s2[r],
             S->s2e[r], S->lag1[r], S->lag1e[r], S->misfit[r], S->hac_lag[r], S->tcrit[r]);
      for (int j = 0; j < S->np; j++) printf(" %6.2f", S->z[r][j]);
      printf("\n          rel. s.e. %%:");
      for (int j = 0; j < S->np; j++) printf(" %6.3g", 100 * S->rse[r][j]);
      printf("  probe ratio:");
      for (int j = 0; j < S->np; j++) printf(" %5.2f", S->probe[r][j]);
      printf("\n");
      if (S->msg[r][0] && S->verdict[r]) printf("          %.200s\n", S->msg[r]);
    }
  }
  printf("scenario %s: %s\n", S->s->name, S->s->what);
  printf("recordings %d, fitted %d, failed %d, warning %d, ok %d; mean fit wall %.2f s\n", S->n, fits,
         failed, warn, fits - failed - warn, fits ? wall / fits : 0);
  printf("misfit warnings: s2 %d, autocorr %d, edges %d; flagged: not determined %d, interval not "
         "reliable %d, on a bound %d\n", mis[0], mis[1], mis[2], rse, nonlin, bound);
  printf("%-14s %8s %8s %8s %8s\n", "parameter", "robust", "classic", "rms z", "mean z");
  for (int j = 0; j < S->np; j++)
    printf("%-14s %5d/%-2d %5d/%-2d %8.2f %8.2f\n", pf_param_info(S->idx[j])->name, hit[j], S->n,
           hitc[j], S->n, nz[j] ? sqrt(z2[j] / nz[j]) : NAN, nz[j] ? zm[j] / nz[j] : NAN);
}

int main(int argc, char **argv) {
  gsl_set_error_handler_off();
  if (argc < 2 || !strcmp(argv[1], "list")) {
    for (int i = 0; i < NSCEN; i++) printf("%-12s %s\n", SCEN[i].name, SCEN[i].what);
    return argc < 2;
  }
  const scen *s = NULL;
  for (int i = 0; i < NSCEN; i++)
    if (!strcmp(argv[1], SCEN[i].name)) s = &SCEN[i];
  if (!s) return fprintf(stderr, "coverage_identify: unknown scenario '%s' (list)\n", argv[1]), 2;
  study S;
  memset(&S, 0, sizeof S);
  S.s = s;
  S.sc = *s;
  S.n = 20;
  S.seed = 1;
  pf_id_default_options(&S.o);
  int nthr = 1, verbose = 0, pos = 0;
  for (int i = 2; i < argc; i++) {
    if (!strcmp(argv[i], "-v")) verbose = 1;
    else if (!strcmp(argv[i], "-j") && i + 1 < argc) nthr = atoi(argv[++i]);
    else if (strchr(argv[i], '=')) {
      if (set_opt(&S, argv[i])) return fprintf(stderr, "coverage_identify: bad option %s\n", argv[i]), 2;
    } else if (pos == 0) S.n = atoi(argv[i]), pos++;
    else S.seed = strtoul(argv[i], NULL, 10), pos++;
  }
  if (S.n < 1) return fprintf(stderr, "coverage_identify: N must be >= 1\n"), 2;
  rig_truth_params(&S.truth);
  if (set_truth(&S.truth, s->truth)) return 2;
  S.st = calloc((size_t)S.n, sizeof *S.st);
  S.verdict = calloc((size_t)S.n, sizeof *S.verdict);
  S.misfit = calloc((size_t)S.n, sizeof *S.misfit);
  S.flags = calloc((size_t)S.n, sizeof *S.flags);
  S.z = calloc((size_t)S.n, sizeof *S.z);
  S.zc = calloc((size_t)S.n, sizeof *S.zc);
  S.rse = calloc((size_t)S.n, sizeof *S.rse);
  S.probe = calloc((size_t)S.n, sizeof *S.probe);
  S.s2 = calloc((size_t)S.n, sizeof *S.s2);
  S.s2e = calloc((size_t)S.n, sizeof *S.s2e);
  S.lag1 = calloc((size_t)S.n, sizeof *S.lag1);
  S.lag1e = calloc((size_t)S.n, sizeof *S.lag1e);
  S.wall = calloc((size_t)S.n, sizeof *S.wall);
  S.hac_lag = calloc((size_t)S.n, sizeof *S.hac_lag);
  S.tcrit = calloc((size_t)S.n, sizeof *S.tcrit);
  S.msg = calloc((size_t)S.n, sizeof *S.msg);
  if (!S.st || !S.verdict || !S.misfit || !S.flags || !S.z || !S.zc || !S.rse || !S.probe || !S.s2 || !S.s2e || !S.lag1 || !S.lag1e ||
      !S.wall || !S.hac_lag || !S.tcrit || !S.msg)
    return fprintf(stderr, "coverage_identify: out of memory\n"), 1;
  { /* the fit set, once: the workers only read it (each writing it raced) */
    pf_id_spec spec;
    pf_error err;
    if (pf_id_spec_init(&spec, s->fit, &S.truth, &err))
      return fprintf(stderr, "coverage_identify: fit set: %s\n", err.msg), 2;
    S.np = spec.n;
    memcpy(S.idx, spec.idx, (size_t)spec.n * sizeof *S.idx);
  }
  pf_parallel_for((size_t)S.n, nthr, one, &S, NULL, NULL);
  report(&S, verbose);
  free(S.st), free(S.verdict), free(S.misfit), free(S.flags), free(S.z), free(S.zc), free(S.rse), free(S.probe);
  free(S.s2), free(S.s2e), free(S.lag1), free(S.lag1e), free(S.wall), free(S.hac_lag), free(S.tcrit), free(S.msg);
  return 0;
}
