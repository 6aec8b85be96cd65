/*
 * pf_identify.h: parameter identification of the plant model from recorded runs
 * (module identify/, built on the Ceres shim pf_lsq.h).
 *
 * Given one or more recorded runs (encoder angle alpha_1(t), measured fingertip force,
 * optionally a measured muscle pressure pmu_Pa / valve pressure p1_Pa and the valve
 * command vref_V), pf_identify() fits a chosen set of REAL parameters of the model table
 * (shared by all runs) by weighted nonlinear least squares:
 *
 *   r = [ (F_sim - F_meas)/sigma_F  for every sample of every run,
 *         (pmu_sim - pmu_meas)/sigma_pmu, (p1_sim - p1_meas)/sigma_p1  when measured ]
 *
 * and returns the estimate with standard errors, Student-t 95 % intervals, the correlation
 * matrix, identifiability verdicts that follow from those numbers, misfit diagnostics, an
 * overall verdict (ok / warning / failed) and the fit quality per run. See
 * docs/identify.md.
 *
 * Uncertainty (default PF_ID_COV_ROBUST): the force weights use the effective variance
 * sigma_eff^2 = sigma_F^2 + (dF/dalpha1)^2 sigma_a^2 of the measured angle's error
 * sigma_a (encoder step q: sigma_a^2 = q^2/12 + noise^2); the covariance is the sandwich
 * A^-1 B A^-1 (A = J^T J of the weighted residuals) with B the long-run variance (Bartlett)
 * of the scores J^T r for residuals that are stationary in each channel (serially
 * correlated residuals; the lag lengthened when the serial-correlation test fires) plus
 * the angle error propagated through the model (input_draws simulated encoder-error
 * realisations, piecewise constant over each stretch of constant recorded angle).
 *
 * GSL error handler (precondition): pf_identify, pf_id_fisher, the experiment design
 * functions and the reports call GSL (eigen-decompositions, distribution functions,
 * random generators). The library never installs a handler itself (gsl_set_error_handler
 * is process-global state) and reaches GSL only with arguments it has checked: singular
 * or non-finite matrices, huge residual counts and every other data-dependent case are
 * handled before GSL sees them (own Cholesky and chi-square / F quantiles, id_numeric.c;
 * tests/reliability/test_gsl_handler.c runs them with GSL's default, aborting handler).
 * What remains is GSL running out of memory inside its own gsl_*_alloc, which calls the
 * handler: a host that must survive that calls gsl_set_error_handler_off() once, before
 * starting threads (the pamfinger CLI does); the functions then return PF_ERR_NOMEM.
 *
 * Assumptions:
 *   - Each run carries its own pf_params (base file + the run's "# key = value" header
 *     comments such as alpha_contact and K_obj + command-line overrides); the fitted
 *     parameters are shared: their start value is taken from runs[0].params and written
 *     into every run during the fit.
 *   - Parameters are fitted in scaled variables, x_j = log(p_j / s_j) for parameters with
 *     a positive lower bound (options.log_params) and x_j = p_j / s_j otherwise, with
 *     s_j = |start_j| (or 1 if the start is 0), so the solver sees O(1) numbers; the
 *     covariance is transformed back with the Jacobian of the transform at the estimate
 *     (cov_p = D cov_x D, D = diag(dp/dx) = diag(p) or diag(s)).
 *   - The Jacobian is a central difference of the simulation (2n perturbed runs per
 *     Jacobian, options.jacobian = PF_ID_JAC_FD) or the model's forward sensitivities
 *     when available, evaluated on options.nthreads workers (pf_parallel_for), each with
 *     its own pf_sim per run; with starts > 1 the starts run in parallel instead (one
 *     worker per start, results bit-identical for any thread count). A failed simulation
 *     makes that evaluation fail (Ceres shrinks the step); it never crashes.
 *   - Nothing here prints. Every fallible function returns a pf_status (0 = PF_OK) and
 *     fills the optional pf_error *err (may be NULL); the others return a name, a text or
 *     nothing, as documented. No global mutable state.
 */
#ifndef PF_IDENTIFY_H
#define PF_IDENTIFY_H

#include "pf_lsq.h"
#include "pf_model.h"

#ifdef __cplusplus
extern "C" {
#endif

#define PF_ID_MAXP 16       /* most fitted parameters */
#define PF_ID_MAXRUNS 16    /* most runs fitted jointly (and most validation runs) */
#define PF_ID_MAXSTARTS 256 /* most multi-start points */

/* ---------------------------------------------------------------- what to fit */

/* The fitted parameters: indices into the model's parameter table and box bounds (SI). */
typedef struct pf_id_spec {
  int n;                  /* number of fitted parameters, 1..PF_ID_MAXP */
  int idx[PF_ID_MAXP];    /* table indices (pf_param_index), REAL entries, no repeats */
  double lo[PF_ID_MAXP];  /* lower bounds, SI (may be -HUGE_VAL) */
  double hi[PF_ID_MAXP];  /* upper bounds, SI (may be +HUGE_VAL) */
} pf_id_spec;

/* Default bounds of parameter idx for a start value `start` (SI): the model table's
 * admissible range, with an open lower end at 0 replaced by start * 1e-3 (the parameter
 * must stay > 0; no plausible value is 1000x below its start) and any other open end
 * moved inward by 1e-9 of the range (so that the bound itself is admissible). For
 * flow.b the upper end is also kept below flow.laminar_ratio (cross check of the model),
 * which is why p is needed (not NULL). */
void pf_id_default_bounds(int idx, const pf_params *p, double *lo, double *hi);

/* Fills spec with the given names (comma-separated list, e.g. "E,n_i,zeta,omega_n,C,b";
 * NULL = that default list) and their default bounds for the start values in p.
 * PF_ERR_INVALID for an unknown, ambiguous, non-REAL or repeated name, or too many. */
pf_status pf_id_spec_init(pf_id_spec *spec, const char *names, const pf_params *p, pf_error *err);

/* Applies one "key=lo:hi" bound (values as in pf_param_parse: SI numbers or numbers with
 * a compatible unit, "0.5MPa:2MPa"; an empty side keeps the current bound) to a fitted
 * parameter. PF_ERR_INVALID (syntax, key not fitted, lo >= hi) / PF_ERR_PARSE. */
pf_status pf_id_spec_set_bounds(pf_id_spec *spec, const char *assignment, pf_error *err);

/* Checks spec against the start values in p: every bound pair has lo < hi and the start
 * lies inside [lo, hi] (the message names the parameter, the value and the bounds in
 * display units). PF_OK or PF_ERR_INVALID. */
pf_status pf_id_spec_check(const pf_id_spec *spec, const pf_params *p, pf_error *err);

/* ---------------------------------------------------------------- runs and options */

/* One recorded run. */
typedef struct pf_id_run {
  const pf_run_data *data; /* borrowed (not NULL): time_s, alpha1_rad, force_N required */
  pf_params params;        /* this run's parameters (see the assumptions above) */
  int replay;              /* 1: drive the valve with data->vref_V (must be present)
                              instead of the simulated controller */
} pf_id_run;

/* Iteration callback of pf_identify: `start` is the 0-based multi-start index (of
 * `nstarts`), it as in pf_lsq.h (x is in scaled variables). Return non-zero to cancel the
 * whole identification (pf_identify then returns PF_ERR_CANCELLED). */
typedef int (*pf_id_iter_fn)(int start, int nstarts, const pf_lsq_iter *it, void *user);

/* Progress of parallel starts, called from the calling thread with the number of starts
 * finished; return non-zero to cancel (PF_ERR_CANCELLED). */
typedef int (*pf_id_starts_fn)(int done, int nstarts, void *user);

enum { PF_ID_JAC_AUTO = 0, /* forward sensitivities if the model offers them, else FD */
       PF_ID_JAC_FD = 1 }; /* central differences */
enum { PF_ID_COV_ROBUST = 0,  /* sandwich: stationary HAC + propagated angle error (default) */
       PF_ID_COV_CLASSIC = 1 }; /* s^2 (J^T J)^-1: white noise, exact input assumed */

typedef struct pf_id_options {
  double sigma_force_N;  /* standard deviation of the force sensor, N (> 0); default 0.05 */
  double sigma_pmu_Pa;   /* of a measured pmu_Pa channel, Pa; default 500; 0 = do not fit
                            that channel even when present */
  double sigma_p1_Pa;    /* of a measured p1_Pa channel, Pa; default 500; 0 = unused */
  int loss;              /* pf_lsq_loss on the weighted residuals; default NONE */
  double loss_scale;     /* robust loss scale in units of the weighted residual; def. 1 */
  int starts;            /* 1..PF_ID_MAXSTARTS: the start from the parameters plus
                            starts - 1 Latin hypercube points; default 1 */
  unsigned long seed;    /* seed of the Latin hypercube (pf_lhs sampler); default 12345 */
  double lhs_factor;     /* LHS box: [max(lo, s/f), min(hi, s f)] around start s > 0
                            (log-uniform when it spans more than a factor 2), default 3 */
  double best_rtol;      /* a start "reached the best" if its cost <= best (1 + this);
                            default 1e-6 */
  int max_iterations;    /* per start, default 100 */
  double function_tolerance, gradient_tolerance, parameter_tolerance; /* Ceres', defaults
                            1e-8, 1e-10, 1e-10. A relative cost change of 1e-8 is ~4e-5 on
                            an 8001-sample run with cost ~4000, far below 0.5 (one standard
                            deviation of the cost), so stopping there leaves the estimate
                            statistically at the minimum; noise-free data drive the cost
                            to 0 geometrically and are not stopped early by it */
  double fit_rtol;       /* solver.rtol and solver.atol used during the fit (> 0; 0 = keep
                            the runs' own); default 1e-8: the central differences need an
                            integration error well below the perturbation effect */
  double coarse_rtol;    /* with the sensitivity Jacobian: solver.rtol = atol of a first
                            fit phase and of the angle-error draws; the fit then polishes at
                            fit_rtol from that point. Default 1e-6 (a simulation costs a
                            third of one at 1e-8; docs/identify.md); 0, or not above
                            fit_rtol, = fit_rtol throughout */
  double coarse_function_tolerance; /* Ceres' function tolerance of the coarse phase; default
                            3e-7: the coarse simulations make the cost noisy at ~1e-7
                            relative, steps below that are noise; stopping much earlier
                            (1e-6) leaves more of the valley to the dearer polish */
  double polish_trust_region; /* initial trust-region radius of the phase at fit_rtol after
                            the coarse one (it starts near the minimum); default 1e4 */
  int log_params;        /* 1 (default): fit x = log(p / start) for parameters whose lower
                            bound is > 0, except fractions (parameters whose admissible
                            range lies in [0, 1], such as flow.b), else x = p / |start|
                            (0: always linear) */
  double initial_trust_region; /* Ceres' initial trust-region radius; default 0.1 (Ceres'
                            1e4 lets the first Gauss-Newton step jump by factors of 10-30
                            into stiff valve settings where every simulation is slow) */
  double diff_step;      /* central-difference step: absolute in log variables (= relative
                            in p), relative to max(|x_j|, 1e-3) in linear scaled
                            variables; default 1e-4 (sweet spot between integration noise
                            and truncation, see docs/identify.md) */
  int nthreads;          /* workers for the 2n perturbed simulations; default 1, <= 0 = all
                            cores */
  double corr_limit;     /* |correlation| above which a pair is flagged, default 0.95 */
  double rse_limit;      /* relative standard error above which a parameter is flagged,
                            default 0.5 */
  double sigma_alpha1_rad; /* noise of the measured angle, rad (>= 0); NaN (default) = from
                            the run's '# alpha1_sigma = ...' header, else 0 */
  double alpha1_step_rad;  /* encoder quantisation step, rad (>= 0); NaN (default) = from the
                            run's '# alpha1_step = 0.09 deg' header, else unknown (the result
                            and report say so: the intervals then ignore the angle error) */
  int jacobian;          /* PF_ID_JAC_AUTO (default) or PF_ID_JAC_FD */
  int cov_method;        /* PF_ID_COV_ROBUST (default) or PF_ID_COV_CLASSIC */
  int input_draws;       /* simulated angle-error realisations for the covariance, default
                            32 (0 = none); fixed seeds: deterministic */
  int hac_lag;           /* HAC (Bartlett) lag in samples; 0 (default) = 4 (T/100)^(2/9),
                            lengthened to the residuals' correlation time when the
                            serial-correlation test fires (docs/identify.md) */
  double hac_lag_max_frac; /* the lengthened HAC lag is at most this x the run's samples,
                            in (0, 0.5]; default 0.25. A lag L of T samples leaves the
                            long-run variance 1.5 T / L equivalent degrees of freedom
                            (res->hac_edf), which the intervals' t takes */
  double misfit_alpha;   /* false-alarm rate of each misfit test, default 1e-3 */
  double autocorr_limit; /* |lag-1 autocorrelation| of the residuals beyond what the angle
                            error explains that warns, def. 0.2 */
  double fail_s2_factor; /* s^2 above this x its expected value: the fit FAILED, def. 10 */
  double fail_range;     /* an estimate beyond start x/÷ this: FAILED (absurd), def. 1000 */
  double nonlin_limit;   /* an interval at one of whose ends the cost, profiled over the
                            other parameters, rises by less than this fraction of what the
                            linearisation predicts is flagged (PF_ID_FLAG_NONLIN, a
                            warning): the likelihood interval would be >= 1/sqrt(this)
                            x longer there. Default 0.5 (1.4 x); 0 = no probes (saves 2n
                            simulations) */
  double nonlin_refine;  /* an end whose straight-path rise exceeds this x the prediction
                            is refined by up to 4 Gauss-Newton steps of the other
                            parameters (the path left a curved valley); default 3 (> 1;
                            1 = linear): on the rig-like steps runs 1.5 cost 23 % of the
                            fit's CPU time, 3 costs 16 %, the straight probes alone 6 % */
  pf_id_iter_fn iter_cb; /* may be NULL; called only while the starts run serially */
  void *iter_user;
  pf_id_starts_fn starts_cb; /* may be NULL; progress of parallel starts */
  void *starts_user;
} pf_id_options;

/* What decided an interval probe's ratio (res->nonlin_end). */
typedef enum pf_id_probe {
  PF_ID_PROBE_RISE = 0,  /* the cost rose there (ratio >= 0) or not probed */
  PF_ID_PROBE_NOSIM = 1, /* the model could not be simulated there (ratio 0) */
  PF_ID_PROBE_BELOW = 2  /* the cost there is below the estimate's (ratio < 0): the fit did
                            not end at a minimum along that path */
} pf_id_probe;

/* Fills *o with the defaults above. */
void pf_id_default_options(pf_id_options *o);

/* ---------------------------------------------------------------- results */

/* Fit quality of one run at some parameter values. */
typedef struct pf_id_quality {
  size_t n;             /* samples */
  double rmse_N;        /* sqrt(mean (F_sim - F_meas)^2), N */
  double nrmse_fit_pct; /* 100 (1 - |F_sim - F_meas| / |F_meas - mean F_meas|), % */
  double max_abs_N;     /* max |F_sim - F_meas|, N */
  double rmse_pmu_Pa;   /* of pmu_sim - pmu_meas, Pa; NaN if not measured */
  double rmse_p1_Pa;    /* of p1_sim - p1_meas, Pa; NaN if not measured */
} pf_id_quality;

/* Verdict flags of one fitted parameter. */
enum {
  PF_ID_FLAG_CORR = 1,     /* |corr| > corr_limit with another fitted parameter */
  PF_ID_FLAG_RSE = 2,      /* se / |value| > rse_limit */
  PF_ID_FLAG_BOUND = 4,    /* the estimate ended on (within 1e-6 relative of) a bound */
  PF_ID_FLAG_NOCOV = 8,    /* the covariance could not be computed (rank deficient J) */
  PF_ID_FLAG_ABSURD = 16,  /* the estimate left [start / fail_range, start * fail_range] */
  PF_ID_FLAG_NONLIN = 32   /* the interval is not reliable: at one of its ends the profiled
                              cost rises by less than nonlin_limit x the linearisation's
                              prediction (res->nonlin), or a flow parameter is fitted to
                              slow motion only (res->slow_motion), where C and b trade off
                              along a valley the local interval does not see */
};

/* Overall verdict of a fit (the CLI maps it to its exit code). */
enum { PF_ID_VERDICT_OK = 0,      /* converged, model fits, every parameter determined */
       PF_ID_VERDICT_WARNING = 1, /* usable with care: see the warnings (misfit, flags) */
       PF_ID_VERDICT_FAILED = 2 }; /* do not use: no convergence, no covariance, gross
                                     misfit (s^2 >> expected) or absurd estimates */

/* Misfit flags (pf_id_result.misfit). */
enum { PF_ID_MISFIT_S2 = 1,       /* s^2 outside its chi-square band */
       PF_ID_MISFIT_AUTOCORR = 2, /* residuals serially correlated (lag 1) */
       PF_ID_MISFIT_EDGES = 4 };  /* residuals larger right after the input's steps */

/* Misfit diagnostics of one run (force residuals, weighted). */
typedef struct pf_id_misfit {
  double lag1;          /* lag-1 autocorrelation of the weighted force residuals */
  double lag1_expected; /* the part of it the angle error explains (mean over the
                           angle-error draws: an encoder offset held over a stretch of
                           constant angle is one error for the whole stretch); 0 without */
  double lag1_sd;       /* its spread over the draws (standard deviation) */
  double lag1_limit;    /* |lag1 - lag1_expected| above this warns: autocorr_limit, or
                           z sqrt(lag1_sd^2 + 1/T) if wider (z: the normal quantile of
                           misfit_alpha / 2, T samples) */
  double dw;            /* Durbin-Watson statistic (about 2 (1 - lag1)) */
  double ljung_box;     /* Ljung-Box Q over lb_lags lags */
  int lb_lags;
  double lb_p;          /* its p-value (chi-square, lb_lags dof) */
  long n_edge;          /* samples within 100 ms after the start of an input step/ramp */
  double edge_ratio;    /* RMS of the residual there / RMS elsewhere (NaN if no edges) */
  double edge_limit;    /* the ratio that warns: sqrt of the F quantile */
} pf_id_misfit;

/* Angle-error model of one run as used. */
typedef struct pf_id_angle_error {
  double step_rad;      /* quantisation step (NaN = unknown) */
  double noise_rad;     /* additional white noise */
  double sigma_rad;     /* sqrt(step^2/12 + noise^2), 0 when unknown */
  char source[32];      /* "options", "header", "unknown" */
} pf_id_angle_error;

/* One start of the multi-start. */
typedef struct pf_id_start {
  double x0[PF_ID_MAXP];  /* start point, SI */
  double value[PF_ID_MAXP]; /* where it ended, SI (NaN if it failed at once) */
  double cost;            /* final cost (INFINITY if it failed) */
  int iterations;
  int status;             /* pf_lsq_solve status */
  int termination;        /* pf_lsq_termination */
  int at_best;            /* cost <= best (1 + best_rtol) */
} pf_id_start;

/* A pair of fitted parameters with |corr| > corr_limit and the combination of the two
 * that the data determine best (smallest-variance eigenvector of their covariance in log
 * parameters): p_i^ei * p_j^ej, normalised so that max(|ei|, |ej|) = 1. */
typedef struct pf_id_pair {
  int i, j;              /* positions in the fit set */
  double corr;
  double ei, ej;         /* exponents */
  double value;          /* p_i^ei p_j^ej at the estimate, SI units to those powers */
  double rse;            /* its relative standard error */
  double rse_worst;      /* relative s.e. of the worst-determined combination */
} pf_id_pair;

typedef struct pf_id_result {
  int n;                        /* fitted parameters */
  int idx[PF_ID_MAXP];          /* their table indices */
  double lo[PF_ID_MAXP], hi[PF_ID_MAXP]; /* bounds used, SI */
  double start[PF_ID_MAXP];     /* start values (from the parameters), SI */
  double value[PF_ID_MAXP];     /* estimate, SI */
  double se[PF_ID_MAXP];        /* standard errors, SI; NaN without covariance */
  double ci_lo[PF_ID_MAXP], ci_hi[PF_ID_MAXP]; /* value -+ t se, SI; NaN without cov. */
  double rse[PF_ID_MAXP];       /* se / |value|; NaN without covariance */
  double cov[PF_ID_MAXP * PF_ID_MAXP];  /* covariance, SI, row-major n x n */
  double corr[PF_ID_MAXP * PF_ID_MAXP]; /* correlation, row-major n x n */
  int cov_ok;                   /* 1 if cov/se/corr are valid */
  char cov_msg[PF_ERRMSG_LEN];  /* why not (rank deficiency with its rcond), else "" */
  double sv_min_dir[PF_ID_MAXP];/* unit right singular vector of the column-normalised J
                                   for its smallest singular value (the least determined
                                   combination; |entries| name who takes part) */
  double sv_ratio;              /* s_min / s_max of the column-normalised J */
  int flags[PF_ID_MAXP];        /* PF_ID_FLAG_* */
  int corr_with[PF_ID_MAXP];    /* position (0..n-1) of the most correlated other
                                   parameter, -1 if n == 1 or no covariance */
  double corr_abs[PF_ID_MAXP];  /* |corr| with it (NaN if none) */
  double corr_limit, rse_limit; /* the thresholds the verdicts used (from the options) */
  double nonlin_limit;          /* the interval probes' limit used (from the options) */
  double autocorr_limit;        /* |lag-1 autocorrelation| that warned (from the options) */
  long m;                       /* residuals */
  long dof;                     /* m - n */
  double tcrit;                 /* t_{0.975, m-n}, or at hac_edf if fewer (robust) */
  double cost;                  /* 1/2 sum rho(r^2) at the estimate (weighted) */
  double s2;                    /* sum r^2 / (m - n) (reduced chi-square) */
  double rmse_force_N;          /* over all samples of all runs */
  pf_lsq_summary summary;       /* of the best start */
  int solve_status;             /* pf_lsq_solve status of the best start */
  int nstarts;                  /* starts attempted */
  int starts_ok;                /* starts that finished (PF_OK) */
  int starts_at_best;           /* starts whose cost reached best (1 + best_rtol) */
  int best_start;               /* 0-based index of the best start (0 = the given start) */
  int nruns;
  pf_id_quality run[PF_ID_MAXRUNS]; /* at the estimate */
  /* the accuracy guard (model/pf_model.h, docs/model.md section 9) on each run's
   * simulation at the estimate (the one the residuals, run[] and the report's plots use) */
  int guard[PF_ID_MAXRUNS];     /* pf_sim_stats.guard: PF_GUARD_* bits, 0 when the guard saw
                                   no risk; PF_GUARD_WARN: that run's model F may be off by
                                   more than guard_target_N[k] (so the fit to it too) */
  double guard_target_N[PF_ID_MAXRUNS]; /* the guard's target there: PF_GUARD_TARGET_ATOL x
                                   the solver.atol identify simulated at (fit_rtol), N */
  int nguard_warned;            /* runs with PF_GUARD_WARN */
  /* cost accounting (bench): simulations of one run count 1 each */
  long n_sims;                  /* all simulations, all starts */
  long n_residual_evals;        /* residual-only evaluations of the whole data set */
  long n_jacobian_evals;        /* Jacobian evaluations of the whole data set */
  int sims_per_jacobian;        /* (2n + 1) * nruns */
  double wall_s;                /* wall time of pf_identify */
  double sim_s;                 /* of which: time inside pf_simulate (summed over
                                   workers, so it can exceed wall_s with threads) */
  int jacobian;                 /* PF_ID_JAC_* actually used */
  /* uncertainty details */
  int cov_method;               /* PF_ID_COV_* used */
  double se_classic[PF_ID_MAXP];/* s^2 (J^T J)^-1 standard errors, SI, for comparison */
  int hac_lag;                  /* longest HAC lag used (0 with CLASSIC) */
  double hac_edf;               /* equivalent degrees of freedom of the HAC long-run
                                   variance, min over runs and channels of 1.5 T / L
                                   (INFINITY with CLASSIC); tcrit is t(0.975, min(dof,
                                   hac_edf)) */
  int hac_capped;               /* k + 1: run k's residuals are still correlated at the
                                   longest lag allowed (hac_lag_max_frac): the intervals
                                   may be too narrow (a warning); 0: none */
  int input_draws;              /* angle-error realisations used (0: none / unknown) */
  double input_var_share[PF_ID_MAXP]; /* share of each variance due to the angle error */
  int slow_motion;              /* 1: no run changes the angle faster than 100 deg/s */
  double nonlin[PF_ID_MAXP];    /* profiled cost rise at the interval's lower-rising end
                                   over the quadratic model's (1 = linear; 0 = the model
                                   failed there; < 0: the cost there is below the
                                   estimate's; NaN = not probed) */
  int nonlin_end[PF_ID_MAXP];   /* what decided nonlin[j] (pf_id_probe) */
  double nonlin_at[PF_ID_MAXP]; /* parameter j's value (SI) at that end (NaN: not probed) */
  pf_id_angle_error angle[PF_ID_MAXRUNS];
  int angle_unknown;            /* 1 if some run's encoder step is unknown */
  /* misfit */
  double s2_expected;           /* expected s^2 for a right model (sensor noise + angle
                                   error propagated), 1 without angle error */
  double s2_angle_var;          /* variance of the angle error's part of s^2 over
                                   realisations of that error (from the draws; 0 without) */
  double s2_lo, s2_hi;          /* band of s^2 (misfit_alpha two-sided): the chi-square
                                   band of the sensor noise (m - n dof), its half-widths
                                   widened in quadrature by the angle part's spread */
  int misfit;                   /* PF_ID_MISFIT_* */
  pf_id_misfit mf[PF_ID_MAXRUNS];
  /* correlated pairs */
  int npairs;
  pf_id_pair pair[PF_ID_MAXP * (PF_ID_MAXP - 1) / 2];
  /* the starts */
  pf_id_start starts[PF_ID_MAXSTARTS];
  /* verdict */
  int verdict;                  /* PF_ID_VERDICT_* */
  char verdict_msg[1024];       /* why (one line per reason), "" when ok */
} pf_id_result;

/* The accuracy guard's warnings on the simulations at the estimate (res->guard), in the
 * words of pf_guard_warning, one line per warned run ("accuracy guard: FILE: F may be off
 * by more than ..."), each ending in '\n', into buf (len >= 1; truncated to fit; "" when
 * no run was warned about). runs/nruns name the files (as given to pf_identify). Returns
 * buf; res, runs and buf must not be NULL. */
char *pf_id_guard_text(const pf_id_result *res, const pf_id_run *runs, int nruns, char *buf, size_t len);

/* ---------------------------------------------------------------- Fisher information */

/* Weighted Jacobian, Fisher information and covariance at given parameter values. */
typedef struct pf_id_fim {
  int n;                        /* fitted parameters */
  long m;                       /* residuals */
  double fim[PF_ID_MAXP * PF_ID_MAXP]; /* J^T J of the weighted residuals with respect to
                                   log p_j (relative parameters; linear p_j / |p_j| for
                                   parameters that may be <= 0), row-major */
  double cov[PF_ID_MAXP * PF_ID_MAXP]; /* inverse of fim transformed to SI: the
                                   covariance for known noise levels (s^2 = 1) */
  double corr[PF_ID_MAXP * PF_ID_MAXP];
  double se[PF_ID_MAXP], rse[PF_ID_MAXP]; /* SI, relative */
  double value[PF_ID_MAXP];     /* the parameter values used, SI */
  double rcond;                 /* reciprocal condition number of fim (eigenvalues) */
  int ok;                       /* 1 if fim is invertible (rcond >= 1e-14) */
} pf_id_fim;

/* Computes, at the values of spec's parameters in runs[0].params (written into every
 * run), the weighted Jacobian of all residuals (the same weights as pf_identify: force
 * with the effective variance of the angle error, pressures when measured and their
 * sigma > 0) and from it the Fisher information, covariance, standard errors and
 * correlations for noise levels as given in o (NULL = defaults). No fit. J, if not NULL,
 * receives the m x n weighted Jacobian with respect to the relative parameters (caller
 * allocates: call once with J = NULL to learn out->m). The runs need force_N; pressure
 * columns are used when present (a design study can fill them with the simulated
 * values). Returns PF_OK (out->ok tells if fim was invertible), PF_ERR_INVALID,
 * PF_ERR_NOMEM or the simulation's error ("PATH: ..."). */
pf_status pf_id_fisher(const pf_id_run *runs, int nruns, const pf_id_spec *spec,
                 const pf_id_options *o, pf_id_fim *out, double *J, pf_error *err);

/* Fits spec's parameters to the runs (1..PF_ID_MAXRUNS) with options o (NULL = defaults).
 * Returns:
 *   PF_OK            res filled (check res->summary.termination and the flags);
 *   PF_ERR_INVALID   bad arguments: no force_N in a run ("PATH: no force_N column:
 *                    identify needs a measured force"), replay without vref_V, bounds with
 *                    lo >= hi, a start outside the bounds, a fitted name that is not REAL;
 *   PF_ERR_ASSEMBLY / PF_ERR_DOMAIN / PF_ERR_INTEGRATOR / ...  the simulation of a run at
 *                    the start values failed (message: "PATH: " + the simulator's message
 *                    with time and angle);
 *   PF_ERR_NOCONVERGE no start finished (every solve failed);
 *   PF_ERR_CANCELLED the iteration callback asked to stop: res->value holds the last
 *                    iterate, the covariance is not computed (cov_ok = 0);
 *   PF_ERR_NOMEM.
 * res may not be NULL; err may be NULL. Nothing is allocated after return. */
pf_status pf_identify(const pf_id_run *runs, int nruns, const pf_id_spec *spec,
                const pf_id_options *o, pf_id_result *res, pf_error *err);

/* Writes the estimate res->value into p (p not NULL). Returns pf_param_set's status. */
pf_status pf_id_apply(const pf_id_result *res, pf_params *p, pf_error *err);

/* Simulates run with run->params (no refit; integration tolerances as during the fit,
 * from o, NULL = defaults) and scores it against its measurements: the validation of
 * fitted parameters on another run. Every measured channel present is scored (pressures
 * whatever their sigma). force_out / pmu_out, if not NULL, receive the simulated force (N)
 * and muscle gauge pressure (Pa), run->data->n values each. Returns PF_OK or the error
 * ("PATH: " + the simulator's message with time and angle). */
pf_status pf_id_score(const pf_id_run *run, const pf_id_options *o, pf_id_quality *q,
                double *force_out, double *pmu_out, pf_error *err);

/* Checks a run before a fit or a validation: it has a force_N column, a vref_V column
 * when replay is set, and (when sigma_force_N > 0, i.e. for a fitted run) a measured
 * force that varies by more than 4 sigma_force_N: a force flat within its noise holds no
 * information on the dynamics and the fit would return arbitrary values. d not NULL.
 * PF_OK or PF_ERR_INVALID with a message naming the file. */
pf_status pf_id_check_run(const pf_run_data *d, int replay, double sigma_force_N, pf_error *err);

/* Whether a finished fit may be written as a result: the solver converged
 * (PF_ERR_NOCONVERGE otherwise), the best run's NRMSE fit is at least min_fit_pct
 * (PF_ERR_INVALID: "the data look like noise to this model"), and the verdict is not
 * FAILED (PF_ERR_INVALID with the verdict's reasons). res not NULL. */
pf_status pf_id_check_result(const pf_id_result *res, double min_fit_pct, pf_error *err);

/* Validation: writes the estimate into each val[k].params (their other parameters stay)
 * and scores the run with pf_id_score into q[k]. PF_OK or the first error, prefixed
 * "validation: ". val and q may be NULL when nval is 0. */
pf_status pf_id_validate(const pf_id_result *res, pf_id_run *val, int nval, const pf_id_options *o,
                   pf_id_quality *q, pf_error *err);

/* A sentence on what input would help determine parameter idx ("faster flexion steps
 * (ramps of about 80 ms) excite the valve dynamics", "a measured muscle pressure
 * (pmu_Pa column)"...). Never NULL. */
const char *pf_id_hint(int idx);

/* Advice for parameter position j of res that fits the data (which channels the runs
 * have, whether they contain steps or only slow motion, closed loop or replay) written
 * into buf; points to `pamfinger design` when a better experiment is the remedy. */
char *pf_id_advice(const pf_id_result *res, const pf_id_run *runs, int nruns, int j,
                   char *buf, size_t len);

/* Name of a verdict: "ok", "warning", "failed". */
const char *pf_id_verdict_name(int verdict);

/* The short name of table entry idx if it is unique (the key after the '.'), else the
 * full name. Never NULL for a valid idx. */
const char *pf_id_short_name(int idx, char *buf, size_t len);

/* Reads the covariance of a previous fit from the '#' header that `pamfinger identify
 * --out` writes into FITTED.ini (the parameter table's rel_se_% column and the
 * correlation block of pf_id_summary_text) and returns it for spec's parameters as the
 * covariance of their logarithms, logcov[j * spec->n + k] = rse_j rse_k corr_jk (relative
 * standard errors as fractions; the table prints them to 3 digits and the correlations to
 * 4 decimals). Every parameter of spec must be in that table (others are ignored).
 * Returns PF_OK, PF_ERR_IO (cannot open), PF_ERR_PARSE (no table or no correlation block,
 * "PATH:LINE: ..."), PF_ERR_INVALID (a parameter of spec was not fitted there). */
pf_status pf_id_read_covariance(const char *path, const pf_id_spec *spec, double *logcov, pf_error *err);

/* ---------------------------------------------------------------- report (id_report.c) */

/* What the report needs besides the result. */
typedef struct pf_id_report_input {
  const char *title;              /* level-1 heading, may be NULL */
  const char *command;            /* command line shown in the report, may be NULL */
  const pf_id_run *runs;          /* the fitted runs, with their ORIGINAL params */
  int nruns;
  const pf_id_run *val;           /* validation runs (params = fitted), may be NULL */
  int nval;
  const pf_id_quality *val_q;     /* their scores (nval entries), may be NULL if nval 0 */
  const pf_id_options *opt;       /* options used, not NULL */
  const char *fitted_path;        /* the FITTED.ini written, may be NULL */
} pf_id_report_input;

/* Writes DIR/report.md (+ SVG plots: measured vs fitted F(t), residuals, F vs alpha_1
 * per run, F(t) per validation run) through pf_report. Call from one thread only
 * (PLplot). On failure nothing is left behind (pf_report_abort). */
pf_status pf_id_write_report(const char *dir, const pf_id_report_input *in, const pf_id_result *res,
                       pf_error *err);

/* Writes the --summary CSV (atomic): header "name,value,std_error,ci95_low,ci95_high,unit",
 * one row per fitted parameter (full name, values in the report's display units named in
 * the unit column, shortest exact form: pf_format_double; a parameter that ended on a
 * bound has empty std_error and ci95 cells, since the bound, not the data, holds it), then
 * "on_bound:<name>" (the bound) for each such parameter, "verdict" (0 ok, 1 warning, 2 failed), "cost", "s2",
 * "s2_expected", "rmse_force_N" and per run "rmse_force_N:<file>", "lag1:<file>",
 * "edge_ratio:<file>", per validation run (val, val_q, nval; may be NULL/0)
 * "val_rmse_force_N:<file>" and "val_fit_pct:<file>", and per start k "start<k>:cost",
 * "start<k>:iterations", "start<k>:at_best" and "start<k>:<name>" (its start value).
 * Non-finite numbers are written as empty cells. */
pf_status pf_id_write_summary(const char *path, const pf_id_result *res, const pf_id_run *runs,
                        int nruns, const pf_id_run *val, const pf_id_quality *val_q, int nval,
                        pf_error *err);

/* Fills buf with the text of the multi-line fit summary (values, s.e., intervals,
 * correlation, verdicts, per-run quality) as printed by the CLI and used in the header
 * comment of the fitted parameter file. Returns buf. */
char *pf_id_summary_text(const pf_id_result *res, const pf_id_run *runs, int nruns,
                         char *buf, size_t len);

/* ---------------------------------------------------------------- experiment design (design.c)
 *
 * Model-based optimal design of an identification experiment (`pamfinger design`). The
 * Fisher information of the fitted parameters in relative (log) parameters,
 *
 *   M = sum_i w_i s_i s_i^T,   s_ij = dF_i / dlog p_j,   w_i = 1 / (sigma_F^2 + (dF_i/dalpha1_i)^2 sigma_a^2)
 *
 * (plus the same term for a muscle-pressure channel when sigma_pmu > 0), is computed from
 * the output sensitivities of one simulation of the candidate experiment at the base
 * parameters (effective variance: the encoder error enters through the static sensitivity
 * of the force to the measured angle at fixed state). inv(M) is then the predicted
 * covariance of the log parameters, so sqrt(diag inv(M)) are relative standard errors.
 * The input family (replay): `levels` piecewise-constant valve commands V_ref with
 * optimised values and hold times (every hold >= min_hold_s) at one alpha_1 set-point
 * (fixed, or optimised inside a range); closed: piecewise-constant alpha_1 levels with
 * ramps of ramp_s under the model's controller. NLopt: a seeded global phase (CRS2 with
 * a penalty) then a COBYLA polish with the rig limits as explicit constraints, checked
 * on the simulated experiment at every robust point. Deterministic for a seed and
 * independent of the thread count. Nothing prints. NLopt's random generator is
 * process-global: do not run two designs at once in one process. */

typedef enum { PF_DESIGN_D = 0, PF_DESIGN_A = 1, PF_DESIGN_E = 2 } pf_design_criterion;

/* The rig's noise model (the same one identify weights its residuals with). */
typedef struct pf_design_noise {
  double sigma_force_N;     /* force sensor, N (> 0); default 0.05 */
  double sigma_alpha1_rad;  /* encoder error, rad (>= 0): standard deviation of a uniform
                               quantisation error, step / sqrt(12); default 0.09 deg / sqrt 12 */
  double sigma_pmu_Pa;      /* muscle-pressure sensor, Pa; 0 = none (default: the paper's
                               rig has none) */
} pf_design_noise;

/* Progress of the design: evaluations done of the budget, best criterion so far.
 * Return non-zero to cancel (pf_design_optimize returns PF_ERR_CANCELLED). */
typedef int (*pf_design_progress_fn)(int evals, int budget, double best, void *user);

typedef struct pf_design_options {
  double duration_s;      /* experiment length, s; default 8 */
  double rate_Hz;         /* sample rate, Hz; default 1000 */
  int criterion;          /* pf_design_criterion; default A (the sum of the squared relative
                             s.e.: D trades E's encoder-offset variance for the others') */
  int closed;             /* 0 = replay of V_ref (default), 1 = alpha_1 levels, closed loop */
  int levels;             /* number of levels (>= 2); default 16 */
  double min_hold_s;      /* shortest hold of a level, s (valve bandwidth / operator);
                             default 0.1 */
  double ramp_s;          /* ramp between alpha_1 levels or set-points (the operator), s;
                             default 0.08 */
  int setpoints;          /* replay with an alpha_1 range: number of optimised set-points,
                             each held for a run of consecutive levels (at most `levels`
                             are used); default 16 (one per level: independent encoder offsets) */
  double max_force_N;     /* |F| limit (force sensor range), N; default 80 */
  double max_pressure_Pa; /* muscle gauge pressure limit, Pa; default 600 kPa */
  double alpha1_lo_rad, alpha1_hi_rad; /* set-point range (replay) or level range (closed);
                             equal = fixed set-point; default 20 to 50 deg */
  int robust;             /* points of the parameter box the criterion is averaged over
                             (1 = the base point only, default) */
  double robust_factor;   /* box [p / f, p f] around the base of every fitted parameter
                             (log-uniform Latin hypercube, the base is point 0); default 1.3 */
  int robust_cov;         /* 1: draw the robust points instead from the normal distribution
                             of the log parameters with covariance robust_logcov around the
                             base (Latin hypercube in the normal quantiles, then correlated
                             by its Cholesky factor); default 0 (the box) */
  double robust_logcov[PF_ID_MAXP * PF_ID_MAXP]; /* spec order, row-major, positive
                             definite: e.g. a previous fit's (pf_id_read_covariance) */
  double max_corr;        /* cap on the worst predicted |correlation| (at every robust point,
                             with the held-angle offsets, as identify's default robust
                             covariance estimates it), a constraint of the design; 1 = none;
                             default 0.8 (margin under 0.9). When no
                             input meets it the one within the rig limits closest to the
                             cap is returned (pf_design_result.corr_met = 0) */
  unsigned long seed;     /* NLopt and Latin hypercube seed; default 1 */
  int global_evals;       /* criterion evaluations of the global phase; default 320 */
  int local_evals;        /* of the local polish; default 480 */
  int differences;        /* 0 (default): the model's forward sensitivities
                             (pf_sim_set_sensitivities, one simulation per evaluation);
                             1: differences of whole simulations (forward while searching,
                             central for the reported numbers), for checks */
  double diff_step;       /* step in log p of those differences; default 1e-4 */
  double sim_rtol;        /* rtol = atol of the simulations; default 1e-8 */
  int nthreads;           /* workers for the simulations; default 1, <= 0 = all cores */
  pf_design_noise noise;
  pf_design_progress_fn progress; /* may be NULL */
  void *progress_user;
} pf_design_options;

/* Fills *o with the defaults above. */
void pf_design_default_options(pf_design_options *o);

/* Checks o (ranges, levels x min_hold fits the duration); the message names the option
 * and the expected range. PF_OK or PF_ERR_INVALID. */
pf_status pf_design_check_options(const pf_design_options *o, const pf_params *base, pf_error *err);

/* Evaluation of one experiment at one parameter point. */
typedef struct pf_design_eval {
  int n;                               /* fitted parameters */
  int idx[PF_ID_MAXP];                 /* their table indices */
  double fim[PF_ID_MAXP * PF_ID_MAXP]; /* M, log parameters, row-major */
  int ok;                              /* 1 if M is positive definite */
  double logdet;                       /* log det M (D), -inf if singular */
  double trace_cov;                    /* trace inv(M) = sum rse^2 (A) */
  double lambda_min;                   /* smallest eigenvalue of M (E) */
  double crit;                         /* the chosen criterion, higher is better:
                                          D log det M, A -log trace inv(M), E log lambda_min */
  double rse[PF_ID_MAXP];              /* predicted relative standard errors, - */
  double corr[PF_ID_MAXP * PF_ID_MAXP];/* predicted correlations */
  double worst_corr;                   /* max |corr| off the diagonal */
  int worst_i, worst_j;                /* its pair (positions), -1 if n == 1 */
  double worst_corr_fit;               /* the same from inv(A) (A = S^T W S): what a fit that
                                          ignores the held-angle offsets reports */
  double max_abs_force_N;              /* of the simulated experiment */
  double max_pmu_Pa;                   /* max muscle gauge pressure */
  double min_hold_s;                   /* shortest constant-V_ref (replay) hold, s */
  size_t n_samples;
} pf_design_eval;

/* Evaluates the experiment exp (time_s, alpha1_rad and, for replay, vref_V; vref_V NULL =
 * closed loop) at the parameters p for the fit set spec with the noise model and
 * numerical settings of o (NULL = defaults). trace_F / trace_pmu (may be NULL) receive
 * the simulated force (N) and muscle gauge pressure (Pa), exp->n values each. Returns PF_OK or
 * the simulation's error ("experiment: " + message with time and angle). */
pf_status pf_design_evaluate(const pf_params *p, const pf_id_spec *spec, const pf_run_data *exp,
                       const pf_design_options *o, pf_design_eval *ev, double *trace_F,
                       double *trace_pmu, pf_error *err);

/* Builds the staircase experiment: `levels` V_ref levels evenly from v_lo to v_hi (V),
 * each held hold_s, at the fixed angle alpha1_rad, sampled at rate_Hz (length
 * levels x hold_s). exp is allocated (free with pf_run_free). */
pf_status pf_design_staircase(int levels, double v_lo, double v_hi, double hold_s, double alpha1_rad,
                        double rate_Hz, pf_run_data *exp, pf_error *err);

/* What one level of the designed input does. */
typedef struct pf_design_segment {
  double t0_s, t1_s;          /* interval */
  double vref_V;              /* replay: the command (closed: NaN) */
  double alpha1_rad;          /* the angle (set-point or level) */
  double pmu_end_Pa;          /* muscle pressure at its end */
  double choked_frac;         /* fraction of the level's samples with choked flow (pressure
                                 ratio below b, either direction) */
  double info_share[PF_ID_MAXP]; /* share of A_jj = (S^T W S)_jj, the information before
                                 the held-angle offsets, from this level, - (sums to 1 over
                                 the levels) */
} pf_design_segment;

#define PF_DESIGN_MAXLEVELS 64

typedef struct pf_design_result {
  pf_run_data exp;            /* the designed experiment (owned; pf_design_result_free) */
  pf_design_eval ev;          /* at the base parameters */
  double robust_crit;         /* criterion averaged over the robust points */
  int nseg;
  pf_design_segment seg[PF_DESIGN_MAXLEVELS];
  double *F_N, *pmu_Pa, *p1_Pa; /* predicted response at the base (exp.n values each) */
  int evals;                  /* criterion evaluations */
  int feasible;               /* 1 if the rig limits hold at every robust point */
  int corr_met;               /* 1 if the correlation cap holds at every robust point too */
  double start_crit;          /* criterion of the start (the staircase-like input) */
  double wall_s;
} pf_design_result;

/* Designs the experiment for spec at base with options o (NULL = defaults). Returns PF_OK
 * (res filled; res->feasible says whether the limits hold, PF_ERR_INFEASIBLE if no
 * evaluated input satisfied them), PF_ERR_INVALID (options), a simulation error at the
 * start input, PF_ERR_CANCELLED, PF_ERR_NOMEM. res may not be NULL. */
pf_status pf_design_optimize(const pf_params *base, const pf_id_spec *spec, const pf_design_options *o,
                       pf_design_result *res, pf_error *err);
void pf_design_result_free(pf_design_result *res);

/* --verify: simulates exp at `truth` (tight tolerance), adds the noise model (force
 * noise, encoder quantisation with a random zero; seeded), fits spec with pf_identify
 * (replay when exp has vref_V) from the truth perturbed by start_factor (alternating
 * up/down per parameter), and compares. */
typedef struct pf_design_verify {
  pf_id_result fit;             /* the identification */
  double truth[PF_ID_MAXP];     /* SI */
  double rel_err[PF_ID_MAXP];   /* (estimate - truth) / truth */
  double z[PF_ID_MAXP];         /* (estimate - truth) / fitted s.e. */
  double z_pred[PF_ID_MAXP];    /* (estimate - truth) / predicted s.e. (pred_rse x truth) */
  double pred_rse[PF_ID_MAXP];  /* predicted at the truth, for comparison */
  double pred_worst_corr;       /* with the held-angle offsets */
  double pred_worst_corr_fit;   /* without them: what identify's own covariance shows */
} pf_design_verify;

pf_status pf_design_run_verify(const pf_params *truth, const pf_params *start, const pf_id_spec *spec,
                         const pf_run_data *exp, const pf_design_options *o, unsigned long seed,
                         pf_design_verify *v, pf_error *err);

/* ---------------------------------------------------------------- design report (design_report.c) */

/* One experiment of the comparison table. */
typedef struct pf_design_compare {
  const char *name;           /* "designed", "staircase (16 x 0.5 s, 0-4 V, 30 deg)", ... */
  pf_design_eval ev;
} pf_design_compare;

typedef struct pf_design_report_input {
  const char *command;        /* may be NULL */
  const pf_design_options *opt;
  const pf_design_result *res;
  const pf_design_compare *cmp; /* ncmp rows, the designed one first */
  int ncmp;
  const pf_design_verify *ver;  /* may be NULL */
  const char *experiment_path;  /* may be NULL */
} pf_design_report_input;

/* DIR/report.md + SVGs (designed input and predicted response, information per level and
 * parameter, the comparison, verify). One thread only (PLplot). Nothing left on failure. */
pf_status pf_design_write_report(const char *dir, const pf_design_report_input *in, pf_error *err);

/* Writes EXPERIMENT.csv (atomic): '#' comment lines with the predicted standard errors and
 * correlations, then time_s,alpha1_rad,vref_V (vref_V only for replay), numbers in shortest exact form
 * (pf_format_double). */
pf_status pf_design_write_experiment(const char *path, const pf_design_report_input *in, pf_error *err);

/* Writes the comparison as CSV (atomic): experiment,criterion,logdet,trace_cov,lambda_min,
 * worst_abs_corr,max_abs_force_N,max_pmu_Pa, then rse_<name> per parameter. */
pf_status pf_design_write_summary(const char *path, const pf_design_report_input *in, pf_error *err);

#ifdef __cplusplus
}
#endif
#endif /* PF_IDENTIFY_H */
