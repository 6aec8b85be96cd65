/*
 * id_internal.h: what the files of identify/ share and nothing outside uses: the fit
 * problem (id_prob: runs, fitted parameters and their scaled variables, residual layout
 * and weights; read-only once set up), the per-worker workspace (id_lane: one pf_sim per
 * run per thread, Jacobian buffers, cost accounting), and the statistics helpers of
 * id_stats.c. Every function returns a pf_status and never prints.
 */
#ifndef PF_ID_INTERNAL_H
#define PF_ID_INTERNAL_H

#include <stdatomic.h>
#include "pf_identify.h"

/* The problem, shared read-only by all lanes during the solves. */
typedef struct id_prob {
  const pf_id_run *runs;
  int nruns, n;
  const pf_id_options *o;
  int idx[PF_ID_MAXP];
  double scale[PF_ID_MAXP], xlo[PF_ID_MAXP], xhi[PF_ID_MAXP];
  int logv[PF_ID_MAXP];          /* 1: x = log(p / scale), else x = p / scale */
  pf_params *base;               /* nruns: the runs' params with the fit tolerances */
  long m;
  long off[PF_ID_MAXRUNS];       /* first residual row of each run */
  int use_pmu[PF_ID_MAXRUNS], use_p1[PF_ID_MAXRUNS];
  double *w;                     /* m weights 1 / sigma_eff of each residual row */
  int sens;                      /* 1: Jacobian from the forward sensitivities */
  double coarse_rtol;            /* > 0: solver tolerance of the first fit phase and of
                                    the angle-error draws (sensitivity Jacobian only) */
} id_prob;

/* One worker's workspace. */
typedef struct id_lane {
  const id_prob *P;
  int nthreads;                  /* workers for this lane's FD Jacobian */
  pf_sim **sims;                 /* nthreads * nruns */
  pf_sim **ssims;                /* nruns, with forward sensitivities (P->sens) */
  double *rbuf;                  /* 2n * m perturbed residuals (FD) */
  const double *jx;
  double *jr;
  double xp[PF_ID_MAXP], xm[PF_ID_MAXP];
  int skip[2 * PF_ID_MAXP + 1];
  int item_st[2 * PF_ID_MAXP + 1];
  double item_t[2 * PF_ID_MAXP + 1];
  int item_ns[2 * PF_ID_MAXP + 1];
  long n_sims, n_res, n_jac;
  double sim_s;
  int start, nstarts, cancelled, call_iter;
  /* parallel starts (call_iter 0): the flag the starts' progress callback raises on the
   * calling thread (SIGINT), polled at every iteration so that a cancel stops the running
   * starts within one iteration, not when each of them finishes; NULL: none */
  const atomic_int *stop;
  double rtol;                   /* > 0: the simulations use this solver tolerance (the
                                    coarse phase) instead of the base one */
  int it_offset;                 /* iterations of earlier phases, for the callback */
  int nomem; /* an evaluation of this start ran out of memory: the start fails with
                PF_ERR_NOMEM (the solver would otherwise just reject the step) */
  /* Two Jacobian evaluations of the current start kept (one start only: finish() takes
   * the one at the estimate instead of simulating again): the last one made, and the one
   * at the solver's last accepted point (the iteration callback says which) */
  double *kbuf[2];               /* each m x n (J), then m (r); NULL with several starts */
  double kx[2][PF_ID_MAXP], krtol[2];
  int kok[2], klast, kacc;       /* kacc: the accepted point's slot, -1 none */
  pf_guard_pin kpin[2][PF_ID_MAXRUNS];
  pf_guard_pin jac_pin[PF_ID_MAXRUNS]; /* the accuracy guard's decision of each run's
                simulation behind the residuals of the last Jacobian (its sensitivity run,
                or the central run of its differences), PF_GUARD_PIN_NONE if it failed */
} id_lane;

/* Simulates run k at scaled x into s (rtol > 0 overrides the solver tolerance); adds
 * the simulation time to *t_sim and 1 to *ns. */
pf_status id_sim_run(const id_prob *P, pf_sim *s, int k, const double *x, double rtol, double *t_sim,
               int *ns, pf_error *err);

/* The weighted residual rows of run k (all its channels) into r from its trace. */
void id_residuals_of(const id_prob *P, int k, const pf_trace *tr, double *r);

/* Variable transform p = s x or p = s exp(x), its inverse and dp/dx. */
double id_to_phys(const id_prob *P, int j, double x);
double id_to_x(const id_prob *P, int j, double p);
double id_dpdx(const id_prob *P, int j, double x);

/* Sets up P (bounds, scaling, residual layout, weights at the start values) for the
 * runs; P->o must stay valid. Frees what it allocated on failure. */
pf_status id_prob_init(id_prob *P, const pf_id_run *runs, int nruns, const pf_id_spec *spec,
                 const pf_id_options *o, pf_id_result *res, pf_error *err);
void id_prob_free(id_prob *P);

/* Creates a lane with nthreads workers: PF_OK or PF_ERR_NOMEM. */
pf_status id_lane_init(id_lane *L, const id_prob *P, int nthreads, pf_error *err);
void id_lane_free(id_lane *L);

/* Weighted residuals at x (worker `thread` of the lane); r has P->m entries. */
pf_status id_eval(id_lane *L, int thread, const double *x, double *r, pf_error *err);
/* Residuals and Jacobian (m x n row-major, d r / d x) at x: the pf_lsq callbacks, so they
 * return 0 or non-zero (failed evaluation) as pf_lsq_jacobian_fn / pf_lsq_residual_fn. */
int id_jac_cb(const double *x, double *r, double *J, void *user);
/* id_jac_cb at x, or the same numbers (r, J, jac_pin) from the lane's kept evaluation
 * when that was at x and the lane's tolerance: the Jacobian at the estimate, which the
 * fit's last accepted step evaluated already. */
int id_jac_at(id_lane *L, const double *x, double *r, double *J);
int id_res_cb(const double *x, double *r, void *user);

/* on = 1: every worker's workspace of each run repeats the accuracy guard's decision of
 * that run's simulation on worker 0, just made (pf_sim_pin_guard: the runs of a
 * difference, central and perturbed, at the same tolerances); on = 0: the guard decides
 * again (the default). */
void id_pin_guard(id_lane *L, int on);

/* The trace of run k simulated last on worker `thread` of L. */
const pf_trace *id_lane_trace(const id_lane *L, int thread, int k);

/* Effective-variance weights: fills P->w from the traces of a simulation at the start
 * values (lane L, worker 0, just evaluated) and the angle-error model in res->angle. */
pf_status id_weights(id_prob *P, const id_lane *L, const pf_id_result *res, pf_error *err);

/* Resolves the angle-error model of every run (options, else header, else unknown). */
pf_status id_angle_errors(const pf_id_run *runs, int nruns, const pf_id_options *o,
                    pf_id_result *res, pf_error *err);

/* Covariance at the estimate x from the Jacobian J and residuals r (both weighted):
 * classic and robust (stationary HAC + propagated angle error), se, intervals, correlations,
 * variance shares, s2_expected, s2_angle_var and each run's lag1_expected / lag1_sd (the
 * misfit tests' right-model reference). Uses lane L's workspace for the angle-error draws.
 * Ai (n x n, may be NULL): (J^T J)^-1 in the scaled variables, set where res->cov_ok (the
 * interval probes' profile paths use the same inverse). */
pf_status id_covariance(const id_prob *P, id_lane *L, const double *x, const double *J,
                  const double *r, pf_id_result *res, double *Ai, pf_error *err);

/* Lag-1 autocorrelation of x[0..T-1] (mean removed; 0 if x is constant), and the
 * |lag-1 - expected| that the serial-correlation test warns above: autocorr_limit, or
 * z sqrt(sd^2 + 1/T) if wider (z the normal quantile of misfit_alpha / 2, sd the spread
 * of the angle error's lag-1 over the draws). */
double id_lag1(const double *x, long T);
double id_lag1_limit(const pf_id_options *o, double sd, long T);

/* The angle-error draws of the robust covariance (id_covariance's) at the estimate x with
 * J and r there, each draw's J^T u into g (options.input_draws x n; u = the draw's
 * residuals minus those of its reference run at the same tolerance, whose guard decision
 * it repeats). For tests. PF_OK, PF_ERR_NOMEM, or PF_ERR_INVALID (J^T J singular). */
pf_status id_angle_draws(const id_prob *P, const id_lane *L, const double *x, const double *J,
                         const double *r, const pf_id_result *res, double *g);
/* Draw dr's perturbed angles of run k (rad, that run's n) as the draws make them. PF_OK or
 * PF_ERR_NOMEM. */
pf_status id_angle_draw(const id_prob *P, const pf_id_result *res, size_t dr, int k, double *a);

/* Interval probes (id_nonlin.c): res->nonlin[j], the profiled cost rise at the lower end
 * of parameter j's interval over the quadratic model's (needs res->cov_ok; NaN otherwise
 * or with options.nonlin_limit = 0). Ai: (J^T J)^-1 from id_covariance. PF_OK or
 * PF_ERR_NOMEM. */
pf_status id_nonlinearity(const id_prob *P, id_lane *L, const double *x, const double *J,
                          const double *Ai, pf_id_result *res, pf_error *err);

/* The serial-correlation misfit test: the lag-1 autocorrelation of a run's force
 * residuals differs from what the angle error explains by more than its limit (NaN
 * never fires). One rule for the test, the HAC's lag and the summary. */
int id_lag1_fires(double lag1, double expected, double limit);

/* An angle change faster than this (rad/s, 100 deg/s, over 10 samples) is a step, not
 * slow motion: the edge test, the slow-motion flag and the advice share it. */
#define ID_STEP_RATE_RAD_S 1.7453292519943295
/* Fastest angle change over all runs, rad/s, over 10 samples (id_diag.c). */
double id_max_angle_rate(const pf_id_run *runs, int nruns);

/* Misfit tests, correlated pairs, flags and the overall verdict. */
void id_diagnose(const id_prob *P, const double *r, pf_id_result *res);

/* Singular-value diagnostic of the column-normalised J. */
void id_sv_diagnostic(const double *J, long m, int n, pf_id_result *res);

/* Display value of parameter idx with its unit. */
void id_show(int idx, double v, char *buf, size_t len);

/* Whether parameter j's relative standard error se / |estimate| says anything: a finite
 * s.e. and an estimate at least one s.e. away from 0. Nearer to 0 (flow.b driven to ~0,
 * where the ratio read 5e4 %) it only restates that the estimate is small, and every
 * output shows the absolute s.e. instead and "n/a" for the relative one (id_text.c). */
int id_rse_shown(const pf_id_result *res, int j);
/* Parameter j's relative s.e. in percent as "%.3g" (followed by " %" when pct) or "n/a",
 * into buf; returns buf. */
char *id_rse_cell(const pf_id_result *res, int j, int pct, char *buf, size_t len);
/* Why parameter j is not determined, in words, into buf (returns buf): "rel. s.e. 62.1 %
 * > 50 %" (limit: the rse_limit, a fraction), or, when the relative s.e. is not shown,
 * "s.e. 0.0823 against an estimate of 0.000153: within one s.e. of 0" (display units). */
char *id_rse_words(const pf_id_result *res, int j, double limit, char *buf, size_t len);

/* A fitted parameter's name through the model's one resolver (pf_param_lookup: full
 * "section.key" or a unique short key) into *idx; PF_ERR_INVALID with the resolver's
 * message (plus the short names of the default fit set) or for a word option. The
 * public way to name fitted parameters is pf_id_spec_init. */
pf_status pf_id_resolve(const char *name, int *idx, pf_error *err);


/* id_numeric.c: kernels that never call GSL's error handler (README "GSL error handler").
 * id_chol: in-place Cholesky A = L L^T of the row-major n x n symmetric A (lower part
 * read; on return L in the lower part, zeros above); 0, or -1 if A is not positive
 * definite or not finite (A is then garbage). id_chol_solve: b <- A^-1 b with L from
 * id_chol. id_chol_inverse: Ainv = A^-1 (n x n, symmetric). */
int id_chol(double *A, int n);
void id_chol_solve(const double *L, int n, double *b);
void id_chol_inverse(const double *L, int n, double *Ainv);
/* C = A B (all row-major n x n; C may not alias A or B). */
void id_matmul(const double *A, const double *B, int n, double *C);
/* The chi-square quantile with nu > 0 degrees of freedom: x with P(X <= x) = q (upper =
 * 0) or P(X > x) = q (upper = 1), q in (0, 1); NaN for arguments outside. */
double id_chisq_quantile(double q, double nu, int upper);
/* x with P(F > x) = q for the F distribution with (d1, d2) degrees of freedom. */
double id_fdist_upper_quantile(double q, double d1, double d2);


/* Text pieces of the summary for the report (id_text.c): lines starting "WARNING: " or
 * "NOTE: ", written into buf (truncated), returning buf. */
char *id_misfit_text(const pf_id_result *res, const pf_id_run *runs, int nruns, char *buf, size_t len);
char *id_angle_text(const pf_id_result *res, const pf_id_run *runs, int nruns, char *buf, size_t len);
char *id_pair_text(const pf_id_result *res, const pf_id_run *runs, int nruns, char *buf, size_t len);
char *id_flag_text(const pf_id_result *res, const pf_id_run *runs, int nruns, char *buf, size_t len);
/* The interval probe's finding for parameter j (flagged PF_ID_FLAG_NONLIN with
 * nonlin[j] < nonlin_limit) in words, by what decided it (res->nonlin_end: a slow rise,
 * a model that cannot be simulated there, a cost below the estimate's), into buf. */
char *id_probe_text(const pf_id_result *res, int j, char *buf, size_t len);
/* The design's robust points (design.c): pts[0] = base, pts[1..robust-1] the mapped Latin
 * hypercube of pf_lhs_unit (stream 0 of o->seed), every one with the design's solver
 * tolerance; pts: o->robust entries. Used by pf_design_optimize and by the test that all
 * samplers share one Latin hypercube. PF_OK, PF_ERR_NOMEM or PF_ERR_INVALID (a
 * covariance that is not positive definite). */
pf_status id_robust_points(const pf_params *base, const pf_id_spec *spec,
                           const pf_design_options *o, pf_params *pts, pf_error *err);

#endif /* PF_ID_INTERNAL_H */
