/*
 * pf_sensitivity.h: the public interface of pamfinger's sensitivity module (sensitivity/):
 * how force tracking depends on controller gains, spring preload or any parameter of the
 * model. sens_methods.c: sampling plans and sensitivity estimators, generic over a model y = f(x) with k inputs in a box [lo, hi] and m outputs
 * ("metrics") per evaluation.
 *
 * Design: plan / evaluate / estimate. A *plan* function fills a caller-owned, row-major
 * matrix X (one row = one input point x of k values, in the caller's physical units);
 * the caller evaluates the model on every row itself (typically with pf_parallel_for,
 * one row per item) into a row-major matrix Y (rows x m, Y[row*m + j] = metric j), writing
 * NaN (any non-finite value) for a failed evaluation; an *estimator* function turns Y
 * (and, for Morris, X) into indices. Nothing here prints, aborts or keeps global state;
 * every output array is caller-owned; all results are deterministic functions of the
 * inputs and the seed (GSL's Sobol sequence, the gsl_rng_mt19937 generator for Morris and
 * the bootstrap, the project's own generator for the Latin hypercube).
 *
 * Conventions: functions return a pf_status (0 = PF_OK; PF_ERR_INVALID for bad
 * arguments, PF_ERR_NOMEM when an internal buffer cannot be allocated) and fill the
 * optional err (may be NULL). Unless stated otherwise, no array pointer may be NULL.
 * lo[i] < hi[i] must hold and both be finite for every parameter i.
 *
 * GSL error handler (precondition): the plans and estimators call GSL's Sobol sequence,
 * mt19937, sort and quantile functions only with arguments checked here (dimension <=
 * PF_SOBOL_MAX_DIM, ranges of gsl_rng_uniform_int), so GSL's default, aborting handler is
 * never reached from data. The library installs no handler (process-global state); GSL's
 * own allocation failures (gsl_rng_alloc, gsl_qrng_alloc) do call it, so a host that must
 * survive out-of-memory calls gsl_set_error_handler_off() once before starting threads
 * (the pamfinger CLI does); the functions then return PF_ERR_NOMEM.
 */
#ifndef PF_SENSITIVITY_H
#define PF_SENSITIVITY_H

#include <stddef.h>
#include "pf_model.h"

#ifdef __cplusplus
extern "C" {
#endif


 /* pf_status, pf_error */


/* ---------------------------------------------------------------- Sobol / Saltelli */

/* GSL's gsl_qrng_sobol supports at most 40 dimensions; a Saltelli plan draws 2k. */
#define PF_SOBOL_MAX_DIM 40
#define PF_SALTELLI_MAX_K (PF_SOBOL_MAX_DIM / 2)
/* GSL's Sobol generator uses 30-bit integers: at most 2^30 points per sequence. */
#define PF_SALTELLI_MAX_N ((size_t)1 << 29)

/* Number of rows of a Saltelli plan, N (k + 2); 0 if k or N is 0 or the count overflows. */
size_t pf_saltelli_rows(size_t k, size_t N);

/* Saltelli sampling plan for first-order and total Sobol indices.
 *   k  : number of parameters, 1 <= k <= PF_SALTELLI_MAX_K (20).
 *   N  : number of base rows, 1 <= N <= PF_SALTELLI_MAX_N; powers of two keep the Sobol
 *        sequence balanced (e.g. 1024 ... 8192).
 *   lo, hi : k bounds each, lo[i] < hi[i] (physical units of parameter i).
 *   X  : out, pf_saltelli_rows(k, N) x k, row-major (X[row*k + i]). Row layout (blocks):
 *          rows [0, N)               : A        (A[r] = point r of the sequence, dims 0..k-1)
 *          rows [N, 2N)              : B        (B[r] = the same point, dims k..2k-1)
 *          rows [(2+i)N, (3+i)N)     : A_B^(i)  (A with column i taken from B), i = 0..k-1
 *        Point r is point r of GSL's 2k-dimensional Sobol sequence (gsl_qrng_sobol),
 *        which already omits the origin: point 0 is (1/2, ..., 1/2), so no corner of the
 *        box is sampled and nothing is skipped. A unit coordinate u maps to
 *        lo + u (hi - lo).
 * Returns PF_OK or PF_ERR_INVALID (k = 0, k > 20, N = 0, N too large, bad bounds, NULL). */
pf_status pf_saltelli_plan(size_t k, size_t N, const double *lo, const double *hi, double *X,
                     pf_error *err);

/* Options of pf_sobol_indices. */
typedef struct pf_sobol_options {
  size_t n_boot;       /* bootstrap replicates (default 1000); 0 = no intervals */
  double conf;         /* confidence level of the percentile intervals, in (0,1) (0.95) */
  unsigned long seed;  /* seed of the gsl_rng_mt19937 used for resampling (default 1;
                        * GSL maps seed 0 to its default seed 4357) */
} pf_sobol_options;

/* Fills o with the defaults above (o may not be NULL). */
void pf_sobol_default_options(pf_sobol_options *o);

/* Sobol indices of one parameter for one metric. */
typedef struct pf_sobol_index {
  double S1, S1_lo, S1_hi; /* first-order index and its bootstrap percentile interval */
  double ST, ST_lo, ST_hi; /* total index and its bootstrap percentile interval */
} pf_sobol_index;

/* First-order and total Sobol indices from the evaluations of a pf_saltelli_plan.
 *   Y   : pf_saltelli_rows(k, N) x m, row-major, rows in the plan's order; a non-finite
 *         value marks a failed evaluation.
 *   opt : may be NULL (defaults).
 *   out : out, m x k, out[j*k + i] = indices of parameter i for metric j.
 *   n_used : out, m counts (may be NULL): base rows r used for metric j.
 *   var : out, m variances of metric j over the used rows of A and B combined (may be NULL).
 * Estimators, with fA = f(A[r]), fB = f(B[r]), fABi = f(A_B^(i)[r]) over the used rows:
 *   V    = variance of {fA} U {fB} (population form, 1/(2n)), f0 = their mean;
 *   S1_i = mean((fB - f0) (fABi - fA)) / V              (Saltelli et al. 2010, Table 2 (b);
 *          subtracting the constant f0 keeps it consistent and makes the indices invariant
 *          to an offset of f, which otherwise inflates the estimator's variance);
 *   ST_i = mean((fA - fABi)^2) / (2 V)                   (Jansen 1999).
 * Failed rows: for each metric separately, base row r is dropped together with all its
 * rows (A, B and every A_B^(i)) when any of its k+2 values of that metric is non-finite.
 * Intervals: n_boot bootstrap replicates resample the used base rows with replacement
 * (drawn with gsl_rng_mt19937 seeded with opt->seed afresh for every metric, so the
 * result of a metric does not depend on the others); the interval is the
 * ((1-conf)/2, (1+conf)/2) percentile pair (linear interpolation) of the replicates.
 * Undefined values are NaN: every index of a metric with fewer than 2 used rows or
 * V == 0, and every interval bound when opt->n_boot == 0.
 * Allocates O(n_used + n_boot k) scratch. Returns PF_OK, PF_ERR_INVALID (bad k, N, m,
 * options, NULL) or PF_ERR_NOMEM. */
pf_status pf_sobol_indices(size_t k, size_t N, size_t m, const double *Y,
                     const pf_sobol_options *opt, pf_sobol_index *out, size_t *n_used,
                     double *var, pf_error *err);

/* Range check of one Sobol estimate S with its interval [lo, hi] from N base rows. A
 * Sobol index lies in [0, 1]; an estimate outside [-tol, 1 + tol] is sampling error that N
 * rows did not average out (it happens for strongly non-linear metrics at small N).
 * Returns 0 (inside, or S not finite), 1 (outside, but the interval reaches back into
 * [0, 1]: the estimate is noise-dominated), 2 (outside beyond its interval: even the
 * bootstrap interval understates the error). For a non-zero return, *N_rec (may be NULL)
 * receives the smallest power of two N' >= 4 N with w sqrt(N / N') <= tol, w = (hi - lo)/2
 * the interval's half-width (intervals shrink as 1/sqrt(N)); at most PF_SALTELLI_MAX_N.
 * tol > 0 (pf_study_options.sobol_tol, 0.05). */
int pf_sobol_range_flag(double S, double lo, double hi, size_t N, double tol, size_t *N_rec);

/* ---------------------------------------------------------------- Morris */

/* Number of rows of a Morris plan, r (k + 1); 0 if k or r is 0 or the count overflows. */
size_t pf_morris_rows(size_t k, size_t r);

/* Morris (1991) elementary-effects plan: r random trajectories of k+1 points each on a
 * p-level grid {0, 1/(p-1), ..., 1} of the normalised box, with step
 * delta = p / (2 (p-1)) (p even, so that delta is a whole number of grid steps).
 * Trajectory t: a random base point x* with every coordinate on the grid in
 * [0, 1 - delta], random directions d_i = +-1 and a random parameter order (the
 * B* = (J x* + delta/2 ((2B - J) D* + J)) P* construction): row 0 is x* (+ delta in the
 * coordinates with d_i = -1), and each following row moves one more parameter, in the
 * random order, by d_i delta. Normalised u maps to lo + u (hi - lo).
 *   k >= 1, r >= 1, p even >= 2, seed for gsl_rng_mt19937.
 *   X : out, pf_morris_rows(k, r) x k, row-major; rows [t(k+1), (t+1)(k+1)) are
 *       trajectory t (t = 0..r-1), in trajectory order.
 * Returns PF_OK or PF_ERR_INVALID. */
pf_status pf_morris_plan(size_t k, size_t r, int p, unsigned long seed, const double *lo,
                   const double *hi, double *X, pf_error *err);

/* Elementary-effects statistics of one parameter for one metric. */
typedef struct pf_morris_effect {
  double mu;      /* mean of the elementary effects */
  double mu_star; /* mean of their absolute values (Campolongo et al. 2007) */
  double sigma;   /* sample standard deviation (1/(r-1)) of the elementary effects */
} pf_morris_effect;

/* Morris statistics from the evaluations of a pf_morris_plan.
 *   X, lo, hi : the plan and the bounds given to pf_morris_plan (the changed parameter
 *       and the step of each row are read back from X; X may also be any plan with the
 *       same structure: each row of a trajectory differs from the previous one in exactly
 *       one parameter, and each parameter changes exactly once per trajectory).
 *   Y  : pf_morris_rows(k, r) x m, row-major, non-finite = failed evaluation.
 *   out: out, m x k, out[j*k + i] for parameter i and metric j.
 *   r_used : out, m counts (may be NULL): trajectories used for metric j.
 * Elementary effect of parameter i in a trajectory: EE = (y_after - y_before) / du with du
 * the change of the *normalised* input (x_i - lo_i) / (hi_i - lo_i) (+-delta), i.e. EE is
 * in metric units per unit of the normalised [0, 1] parameter range (divide by
 * hi_i - lo_i for physical units). For each metric separately, a trajectory with any
 * non-finite value of that metric is dropped whole. Undefined values are NaN: all three
 * statistics when no trajectory is used, sigma when only one is.
 * Returns PF_OK or PF_ERR_INVALID (bad arguments or X not a set of trajectories). */
pf_status pf_morris_effects(size_t k, size_t r, size_t m, const double *X, const double *lo,
                      const double *hi, const double *Y, pf_morris_effect *out,
                      size_t *r_used, pf_error *err);

/* ---------------------------------------------------------------- other plans */

/* Latin hypercube sample of n points in the box: for each parameter independently, the
 * n points fall one in each of the n equal strata of [lo_i, hi_i], at a uniformly random
 * position inside it (never on a bound), in a random order. It is the sampler identify's
 * multi-start and the design's robust points use, with the same generator: for one seed
 * and the same n and k they share the strata (X_si = lo_i + U_si (hi_i - lo_i) with the
 * same U). Deterministic for a seed on every machine.
 *   X : out, n x k, row-major. 1 <= n <= 2^53, k >= 1.
 * Returns PF_OK or PF_ERR_INVALID. */
pf_status pf_lhs(size_t n, size_t k, const double *lo, const double *hi, unsigned long seed,
           double *X, pf_error *err);

/* Spacing of sweep and grid values. */
typedef enum pf_spacing {
  PF_SPACING_LINEAR = 0, /* equal differences */
  PF_SPACING_LOG = 1     /* equal ratios; requires 0 < lo */
} pf_spacing;

/* n values from lo to hi inclusive (v[0] = lo and v[n-1] = hi exactly), linear or
 * logarithmic; an inner value within 8 rounding units of a decimal of at most 15 digits is
 * that decimal (1.2 to 1.9 in 8 gives 1.8, not 1.7999999999999998), unless the step is
 * too fine for that. n >= 1; n == 1 gives {lo}; for n >= 2, lo < hi. Returns PF_OK or
 * PF_ERR_INVALID. */
pf_status pf_sweep_values(size_t n, double lo, double hi, pf_spacing spacing, double *v,
                    pf_error *err);

/* Rows of a one-at-a-time plan: n_each[0] + ... + n_each[k-1] (n_each may be NULL: k n);
 * 0 if a count is 0 or the sum overflows. */
size_t pf_oat_rows(size_t k, size_t n, const size_t *n_each);

/* One-at-a-time sweep: every parameter in turn swept over its values of [lo_i, hi_i]
 * (pf_sweep_values with spacing[i]) while the others stay at the base point x0.
 *   n, n_each : values per parameter: n_each[i] (k counts >= 1) or, if n_each is NULL, n
 *        for every parameter.
 *   x0 : k values, or NULL for the centre of the box ((lo+hi)/2, or sqrt(lo hi) for a
 *        log-spaced parameter).
 *   spacing : k values, or NULL for all linear.
 *   X : out, pf_oat_rows(k, n, n_each) x k, row-major; parameter i's sweep is the block
 *       of rows starting at n_0 + ... + n_(i-1) (i n when n_each is NULL), row s of the
 *       block has parameter i at its s-th value.
 * Returns PF_OK or PF_ERR_INVALID (the message names the parameter). */
pf_status pf_oat_plan(size_t k, size_t n, const size_t *n_each, const double *x0,
                      const double *lo, const double *hi, const pf_spacing *spacing, double *X,
                      pf_error *err);

/* Two-dimensional grid over parameters a and b (a != b, both < k) with the others at x0:
 * na values of [lo_a, hi_a] (spacing_a) times nb values of [lo_b, hi_b] (spacing_b).
 *   x0 : k values (may not be NULL; x0[a] and x0[b] are ignored).
 *   X : out, (na nb) x k, row-major; row s*nb + t has parameter a at its s-th value and
 *       parameter b at its t-th value (b varies fastest).
 * Returns PF_OK or PF_ERR_INVALID. */
pf_status pf_grid2_plan(size_t k, const double *x0, size_t a, size_t na, double lo_a, double hi_a,
                  pf_spacing spacing_a, size_t b, size_t nb, double lo_b, double hi_b,
                  pf_spacing spacing_b, double *X, pf_error *err);

/* ================================================================ study engine
 * Tracking metrics of a simulated trace and a sensitivity study over the plant model
 * (sensitivity/sensitivity.c; report in sensitivity/sens_report.c; formulas in
 * docs/sensitivity.md). Metrics are NaN when "not applicable" (e.g. the step metrics on
 * an input without plateaus such as paper_free_motion); NaN never reaches a file. */

/* Tracking-quality metrics of one closed-loop run, in the units of their names. */
typedef struct pf_track_metrics {
  double rmse_N;              /* sqrt(mean(e^2)), e = F_ref - F over all samples */
  double max_abs_error_N;     /* max |e| */
  double mean_error_loaded_N; /* mean(e) over the samples with F_ref > 0; NaN if none */
  double steady_state_error_N;/* mean over steps of |mean(e)| in each step's final window */
  double overshoot_pct;       /* mean over the dynamic steps (n_steps_dynamic) of the overshoot
                                 of F beyond its settled value, in % of the step of F; NaN
                                 without such steps */
  double settling_time_s;     /* mean over steps of the 2 % settling time; NaN without steps */
  double oscillation_index_N; /* RMS of F - lowpass(F) (zero-phase, corner trend_fc_Hz) over
                                 the samples away from step edges of F_ref; NaN if none */
  double peak_pmu_kPa;        /* max muscle gauge pressure */
  double saturated_fraction;  /* fraction of samples with the valve command at V_min or V_max */
  int n_steps;                /* steps found (plateaus of alpha_1 after a change of F_ref) */
  int n_steps_dynamic;        /* steps whose force change was large enough for overshoot and
                                 settling time (pf_metric_options.min_step_N and
                                 min_response_frac); the others are skipped by both */
} pf_track_metrics;

/* Metric indices: the order of the metric table and of rows in Y matrices. */
enum {
  PF_MET_RMSE = 0, PF_MET_MAX_ABS, PF_MET_MEAN_LOADED, PF_MET_SSE, PF_MET_OVERSHOOT,
  PF_MET_SETTLING, PF_MET_OSC, PF_MET_PEAK_PMU, PF_MET_SAT, PF_NMETRICS
};

/* One entry of the metric table. */
typedef struct pf_metric_desc {
  const char *name; /* "rmse_N", ... (as in CSV files) */
  const char *unit; /* "N", "%", "s", "kPa", "" */
  const char *doc;  /* one-line description */
} pf_metric_desc;

/* Number of metrics (PF_NMETRICS), entry j (NULL if out of range), index by name (-1). */
int pf_metric_count(void);
const pf_metric_desc *pf_metric_info(int j);
int pf_metric_index(const char *name);
/* Copies the PF_NMETRICS metric values of m into y in table order. */
void pf_track_metrics_to_array(const pf_track_metrics *m, double *y);

/* Options of the metrics (tolerances are options, see docs/sensitivity.md). */
typedef struct pf_metric_options {
  double trend_fc_Hz;     /* corner frequency of the zero-phase low-pass trend (5 Hz) */
  double settle_band;     /* settling band, fraction of the step of F (0.02) */
  double plateau_tol_rad; /* |a1[i+1] - a1[i]| <= this counts as constant (1e-6 rad) */
  double plateau_min_s;   /* shortest plateau that counts as a step level (0.1 s) */
  double final_frac;      /* final fraction of a plateau that defines "settled" (0.2) */
  double min_step_N;      /* smallest |change of F_ref| that makes a step (0.1 N); half of
                             it is the smallest |change of F| for overshoot/settling */
  double min_response_frac; /* overshoot and settling time use only the steps whose settled
                             change of F is at least this fraction of the change of F_ref
                             (0.25): a percentage of a step F barely made (a slack tendon,
                             a tiny gain) would be huge and meaningless */
  double fast_ref_Nps;    /* oscillation index: a reference changing faster than this
                             (10 N/s) is a step edge ... */
  double osc_guard_s;     /* ... and samples within this time of one (0.25 s) are left out */
} pf_metric_options;
void pf_metric_default_options(pf_metric_options *o);

/* Metrics from sampled signals: n >= 2 samples of time t (s, increasing), rocker angle a1
 * (rad), F and F_ref (N), muscle gauge pressure pmu (Pa) and the saturated valve command
 * vcmd (V) with its range [V_min, V_max]. opt may be NULL (defaults). pmu and vcmd may be
 * NULL (then peak_pmu_kPa / saturated_fraction are NaN). Allocates 9 n bytes of scratch.
 * Returns PF_OK, PF_ERR_INVALID (a NULL array, n < 2, invalid options) or PF_ERR_NOMEM. */
pf_status pf_track_metrics_compute(size_t n, const double *t, const double *a1, const double *F,
                             const double *Fref, const double *pmu, const double *vcmd,
                             double V_min, double V_max, const pf_metric_options *opt,
                             pf_track_metrics *out, pf_error *err);
/* The same from a simulated trace and the parameters it was made with. */
pf_status pf_track_metrics_trace(const pf_trace *tr, const pf_params *p, const pf_metric_options *opt,
                           pf_track_metrics *out, pf_error *err);

/* Study methods. */
typedef enum pf_study_method {
  PF_STUDY_LOCAL = 0,  /* normalised local sensitivities by checked finite differences */
  PF_STUDY_SWEEP = 1,  /* one-at-a-time sweeps around the nominal point */
  PF_STUDY_GRID = 2,   /* 2-D grid over the first two varied parameters */
  PF_STUDY_MORRIS = 3, /* Morris elementary effects */
  PF_STUDY_SOBOL = 4   /* Saltelli / Sobol first-order and total indices */
} pf_study_method;
/* "local", "sweep", ... ; pf_study_method_parse returns -1 for an unknown name. */
const char *pf_study_method_name(int method);
int pf_study_method_parse(const char *name);

/* One varied parameter: table index (a REAL entry), range [lo, hi] in SI with lo < hi
 * inside the entry's admissible range, and n points (sweep/grid; 0 = default). */
typedef struct pf_study_param {
  int index;
  double lo, hi;
  int n;
} pf_study_param;

/* Maximum number of varied parameters. */
#define PF_STUDY_MAX_K PF_SALTELLI_MAX_K
/* Length kept of a failed run's message (the first 200 characters). */
#define PF_STUDY_MSG_LEN 201

typedef struct pf_study_options {
  int method;            /* pf_study_method */
  int nthreads;          /* worker threads, <= 0 = all cores */
  size_t samples;        /* sobol: base rows N (0 = 256); morris: trajectories r (0 = 20) */
  int morris_levels;     /* Morris grid levels p, even (4) */
  unsigned long seed;    /* Morris plan and Sobol bootstrap seed (1) */
  size_t n_boot;         /* Sobol bootstrap replicates (500) */
  double conf;           /* confidence level of the intervals (0.95) */
  int sweep_n;           /* default points per sweep (11) */
  int grid_n;            /* default points per grid axis (15) */
  int grid_metric;       /* metric index of the grid's best cell (PF_MET_RMSE) */
  double osc_threshold_N;/* grid/sweep: "oscillates" when oscillation_index_N > this (0.05 N) */
  double sat_threshold;  /* grid/sweep: "saturates" when saturated_fraction > this (0.05) */
  double local_h[4];     /* local: ladder of relative steps tried in order (1e-3, 1e-2, 5e-2,
                            0 = end); relative to |p|, or to hi - lo when p == 0 */
  double local_rtol;     /* local: step accepted when the h and h/2 normalised estimates
                            differ by <= local_rtol * max(|S_h|, |S_h/2|) + local_atol (0.05) */
  double local_atol;     /* (1e-3; a normalised coefficient this small is immaterial) */
  double sobol_tol;      /* sobol: indices outside [-tol, 1 + tol] are flagged, and the N
                            recommended makes the interval half-width <= tol (0.05) */
  pf_metric_options metric;
  pf_progress_fn progress; /* may be NULL; called from the calling thread */
  void *progress_user;
} pf_study_options;
void pf_study_default_options(pf_study_options *o);

/* Local sensitivity of one metric to one parameter. */
typedef struct pf_local_sens {
  double J;          /* metric at the nominal point */
  double dJdp;       /* derivative estimate with the accepted step (h/2 estimate), metric
                        unit per SI unit of the parameter; NaN if undefined */
  double normalized; /* dJ/dp * p / J, or dJ/dp * (hi - lo) / J when p == 0 (range_norm) */
  int range_norm;    /* 1: normalised by the range width because p == 0 */
  int one_sided;     /* 1: second-order one-sided differences (p - h outside the domain) */
  double h_abs;      /* accepted step, SI */
  double h_rel;      /* accepted relative step */
  double S_h, S_h2;  /* normalised estimates with steps h and h/2 (the check) */
  int check_ok;      /* 1: |S_h - S_h2| within tolerance; 0: no step of the ladder passed,
                        the one with the smallest difference is reported */
  int nondiff;       /* PF_LOCAL_SMOOTH, or why the metric is not differentiable here */
  double S_fwd, S_bwd; /* central scheme: normalised one-sided slopes (J(p+h/2) - J)/(h/2)
                        and (J - J(p-h/2))/(h/2) of the reported step; NaN otherwise */
} pf_local_sens;

/* pf_local_sens.nondiff: what the step ladder shows about the metric's smoothness. */
enum {
  PF_LOCAL_SMOOTH = 0, /* no sign of a kink or a plateau */
  PF_LOCAL_KINK = 1,   /* the one-sided slopes differ by more than the check tolerance at
                          h/2 and their difference does not shrink with the step (a smooth
                          metric's halves with h): the derivative does not exist */
  PF_LOCAL_PIECEWISE_CONSTANT = 2, /* J is exactly unchanged at the smallest steps but
                          changes at a larger one (e.g. max |e| at the 1 ms sample
                          resolution): the slope 0 means nothing; dJ/dp is the secant of
                          the smallest step that moved J */
  PF_LOCAL_FLAT = 3    /* J exactly unchanged at every step of the ladder (up to the largest,
                          5 %): no influence in that neighbourhood, or a plateau wider than
                          it */
};

/* Result of a study (read-only for callers; free with pf_study_destroy). */
typedef struct pf_study {
  int method;
  size_t k, m;                       /* varied parameters, metrics (PF_NMETRICS) */
  pf_study_param par[PF_STUDY_MAX_K];
  double nominal[PF_STUDY_MAX_K];    /* base values of the varied parameters, SI */
  pf_params base;                    /* the base parameter set */
  pf_study_options opt;
  int nthreads_used;
  double J0[PF_NMETRICS];            /* metrics at the nominal point (NaN if it failed) */
  int nominal_ok; char nominal_msg[PF_STUDY_MSG_LEN];
  /* every run: X (nrun x k, SI), Y (nrun x m, NaN for failed runs or NA metrics) */
  size_t nrun, nfailed;
  double *X, *Y;
  int *status;                       /* pf_status of each run, PF_OK if it ran */
  char (*msg)[PF_STUDY_MSG_LEN];     /* first 200 characters of a failed run's message */
  int *guard;                        /* pf_sim_stats.guard of each run (0 if it failed) */
  size_t nwarned;                    /* runs whose F the accuracy guard warned about
                                        (PF_GUARD_WARN: may be off by more than the target) */
  /* local: m x k entries */
  pf_local_sens *local;
  /* sweep: parameter i uses rows [sweep_off[i], sweep_off[i] + sweep_n[i]) */
  size_t sweep_off[PF_STUDY_MAX_K], sweep_n[PF_STUDY_MAX_K];
  /* grid: parameters par[0] (a, ga values) x par[1] (b, gb values); row s*gb + t */
  size_t ga, gb;
  double *gx, *gy;
  long best_row;                     /* best cell's row (-1 if none) */
  int best_edge;                     /* best cell on the grid's edge: PF_EDGE_* bits */
  int best_near_osc;                 /* 1: a neighbouring cell (of 8) oscillates */
  /* morris: m x k effects, r_used per metric; sobol: m x k indices, n_used and var per metric */
  pf_morris_effect *morris;
  size_t *used;
  pf_sobol_index *sobol;
  double *var;
  size_t N_or_r;                     /* Sobol N or Morris r */
} pf_study;

/* pf_study.best_edge bits: the best cell is at the low / high end of par[0] (A) or
 * par[1] (B), so the optimum may lie outside the range. */
enum { PF_EDGE_A_LO = 1, PF_EDGE_A_HI = 2, PF_EDGE_B_LO = 4, PF_EDGE_B_HI = 8 };

/* Runs a study: base parameters (validated), an input of n samples (t in s, a1 in rad,
 * vref in V or NULL for the closed-loop controller), k >= 1 varied parameters (grid needs
 * k == 2 and uses par[0] x par[1]), options (NULL = defaults). Simulations run with
 * pf_parallel_for, one pf_sim per worker, so results are bit-identical for any thread
 * count. A run that fails is recorded (status, message) and excluded; the study itself
 * fails only for invalid arguments (PF_ERR_INVALID), memory (PF_ERR_NOMEM), threads or
 * cancellation. *out receives the result (NULL on failure). */
pf_status pf_study_run(const pf_params *base, size_t n, const double *t, const double *a1,
                 const double *vref, size_t k, const pf_study_param *par,
                 const pf_study_options *opt, pf_study **out, pf_error *err);
void pf_study_destroy(pf_study *s);

/* Checks one varied-parameter spec against the parameter table: a REAL entry, finite
 * lo < hi, [lo, hi] inside the admissible range (open bounds excluded), n == 0 or >= 2.
 * PF_ERR_INVALID with a message naming the key and the admissible range. */
pf_status pf_study_param_check(const pf_study_param *sp, pf_error *err);
/* Default varied parameters (controller.Kp, Ki, Kd, spring.F_m0, spring.k_m with the
 * ranges of docs/sensitivity.md); returns their number (5), fills up to max entries. */
int pf_study_default_params(pf_study_param *par, int max);

/* Writes the study's tables, plots and plain-language reading into an open report
 * (sensitivity/sens_report.c; one thread only: PLplot). heading_level (1-5) is the level
 * of the study's heading; input_name labels the input (may be NULL); runs_csv is the name,
 * relative to the report, of the runs CSV the caller writes beside it (may be NULL: the
 * report then mentions no such file). Returns the report's status. */
struct pf_report;
pf_status pf_study_report_append(struct pf_report *r, const pf_study *s, int heading_level,
                           const char *input_name, const char *runs_csv, pf_error *err);
/* Creates DIR/report.md with the study alone and DIR/runs.csv (pf_study_write_runs_csv)
 * that it refers to; the report is only closed (made visible) when both are written. */
pf_status pf_study_report_write(const char *dir, const pf_study *s, const char *input_name,
                          pf_error *err);
/* Writes every number of the study as CSV (atomic; empty cell = not available, never NaN).
 * local: metric,parameter,nominal,value,normalized_sensitivity (one row per pair). */
pf_status pf_study_write_csv(const char *path, const pf_study *s, pf_error *err);
/* Every run as CSV: run,status,<varied parameters>,<metrics>,message (atomic; empty = NA). */
pf_status pf_study_write_runs_csv(const char *path, const pf_study *s, pf_error *err);
/* The plain-language reading: appends up to len bytes of sentences to buf. */
void pf_study_reading(const pf_study *s, char *buf, size_t len);
/* The accuracy guard's warning over the study's runs, in the words of pf_guard_warning,
 * into buf (len >= 1): "N of M runs: F may be off by more than ... (runs i, j, ...)", the
 * cause that of the first warned run, at most 20 run numbers listed; "" when no run was
 * warned about (s->nwarned == 0) or s is NULL. */
void pf_study_guard_warning(const pf_study *s, char *buf, size_t len);

/* ---------------------------------------------------------------- simulation report */

/* Summary numbers of one simulated trace; the tracking ones are pf_track_metrics. */
typedef struct pf_sim_summary {
  double rmse_N;             /* RMS of e = F_ref - F */
  double max_abs_error_N;    /* max |e| */
  double peak_pmu_kPa;       /* peak muscle gauge pressure */
  double peak_p1_kPa;        /* peak valve output gauge pressure */
  double saturated_fraction; /* fraction of samples with V_ref at V_min or V_max */
  double slack_fraction;     /* fraction of samples with a slack tendon (F_x <= 0) */
  double rmse_vs_measured_N; /* RMS of F - force_N (measured); NaN without that column */
} pf_sim_summary;

/* Fills s from trace tr made with parameters p; run (may be NULL) supplies the measured
 * force. tr, p and s must be non-NULL. */
void pf_sim_summarize(const pf_trace *tr, const pf_params *p, const pf_run_data *run,
                      pf_sim_summary *s);

/* Writes DIR/report.md (atomic, see pf_report.h) for one simulation: summary, plots of
 * force, pressures and valve command (measured channels of run as points under the
 * model), parameter table with origins. title names the input (may be NULL); o, run and
 * st may be NULL; vref_replayed = 1 if the valve replayed the run's vref_V (open loop).
 * Returns PF_OK, PF_ERR_INVALID, PF_ERR_IO, PF_ERR_NOMEM or PF_ERR_INTERNAL (PLplot). */
pf_status pf_sim_report_write(const char *dir, const char *title, const pf_params *p,
                        const pf_param_origins *o, const pf_run_data *run, const pf_trace *tr,
                        const pf_sim_stats *st, int vref_replayed, pf_error *err);

#ifdef __cplusplus
}
#endif
#endif /* PF_SENSITIVITY_H */
