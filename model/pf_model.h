/*
 * pf_model.h: the public interface of pamfinger's plant model (module model/).
 *
 * The model of the haptic finger of Franco et al. (four-bar linkage, McKibben muscle,
 * spring, tendon, virtual object, PID force controller, second-order proportional valve,
 * ISO 6358 resistance, isothermal muscle pressure), implemented exactly as fixed by
 * docs/model.md. Everything is SI inside (m, kg, s, N, Pa, rad, V).
 *
 * Design (after MuJoCo / NLopt / GSL):
 *   - pf_params  : plain struct of every parameter, filled by pf_default_params().
 *   - pf_model   : opaque, immutable once created from a pf_params; shared read-only by
 *                  any number of threads.
 *   - pf_sim     : opaque per-run object (input, integrator workspace, output trace);
 *                  one per thread. No global mutable state anywhere in the library.
 *   - every fallible function returns a pf_status (0 = PF_OK) and, where a pf_error*
 *     is taken, writes a human-readable message into it (it may be NULL).
 *   - nothing in the library prints or aborts.
 */
#ifndef PF_MODEL_H
#define PF_MODEL_H

#include <stddef.h>
#include <stdio.h>

#include "pf_file.h"
#include "pf_status.h"

#ifdef __cplusplus
extern "C" {
#endif

/* ---------------------------------------------------------------- parameters */

/* Word options (docs/model.md section 9). */
typedef enum { PF_TENDON_UNILATERAL = 0, PF_TENDON_BILATERAL = 1 } pf_tendon;
typedef enum { PF_INTERP_STEFFEN = 0, PF_INTERP_LINEAR = 1 } pf_interp;
typedef enum { PF_METHOD_BS32 = 0, PF_METHOD_DP54 = 1 } pf_method;

/* Every parameter of the model, SI units. Filled by pf_default_params() with the
 * defaults of docs/model.md section 10 (the paper's Table 1). Use the parameter table
 * (pf_param_*) for generic access by "section.key" name; fields keep the names of
 * docs/model.md. */
typedef struct pf_params {
  struct pf_linkage_params { /* named: the simulation's geometry cache is keyed on it */
    double l1, l2, d2, g2, h2, l4;  /* link dimensions, m (docs/model.md section 1) */
    double l5max;                   /* tendon length at maximum flexion, m */
    double h0;                      /* height of link 1's fixed hinge O2 above O, m */
    double hx;                      /* depth of the tendon guide X below O, m */
    double hx1;                     /* offset of the tendon attachment X1 from the coupler, m */
    double m_c;                     /* equivalent mass of the coupler at G, kg */
    double assembly;                /* assembly mode, +1 or -1 */
    int tendon;                     /* pf_tendon */
    double alpha_min, alpha_max;    /* rocker working range, rad */
  } linkage;
  struct pf_muscle_params { /* named, like spring: the simulation's output cache is keyed on them */
    double l0;        /* pre-loaded muscle length at zero stroke, m */
    double l_i, r_i;  /* rest length and radius, m */
    double s_i;       /* inner chamber thickness, m */
    double n_i;       /* number of fibre turns, - */
    double h;         /* fibre length, m */
    double E;         /* Young modulus of the chamber, Pa */
    double p_mu0;     /* initial gauge pressure in the muscle, Pa */
    int volume_change;/* 0 = off (paper), 1 = add -P dV/dt / V */
  } muscle;
  struct pf_spring_params {
    double k_m;    /* spring rate, N/m */
    double F_m0;   /* spring preload, N */
    double C_att1; /* stroke at maximum flexion (spring preload stroke), m */
  } spring;
  struct {
    double Kp;  /* V/N */
    double Ki;  /* V/(N s) */
    double Kd;  /* V s/N */
    double Tf;  /* derivative filter time constant, s */
  } controller;
  struct {
    double K_obj;         /* virtual object stiffness, N/rad */
    double alpha_contact; /* contact angle, rad; NaN = the first a1 sample ("auto") */
  } object;
  struct {
    double K_V;          /* static gain, Pa/V */
    double zeta;         /* damping ratio, - */
    double omega_n;      /* natural frequency, rad/s */
    double V_min, V_max; /* setpoint range, V */
  } valve;
  struct {
    double C;             /* sonic conductance, m^3/(s Pa) */
    double b;             /* critical pressure ratio, - */
    double laminar_ratio; /* x_lam of the laminar branch, - */
  } flow;
  struct {
    double T;     /* air temperature, K */
    double p_atm; /* atmospheric pressure, Pa */
    double R;     /* gas constant of air, J/(kg K) */
    double rho0;  /* air density at normal conditions, kg/m^3 */
    double g;     /* gravity, m/s^2 (acts along +y) */
  } environment;
  struct pf_input_params { /* named: the simulation's time cubics are keyed on it */
    int interp; /* pf_interp for alpha_1(t) */
  } input;
  struct {
    int method;       /* pf_method: embedded Runge-Kutta pair */
    double rtol;      /* relative tolerance, - */
    double atol;      /* absolute tolerance relative to each state's nominal scale, - */
    double h_max;     /* largest step, s (0 = no limit) */
    double max_steps; /* step budget per run (counted as a double for the table) */
  } solver;
} pf_params;

/* Fills p with docs/model.md section 10 defaults (Table 1) and the solver defaults. */
void pf_default_params(pf_params *p);

/* Kind of a parameter-table entry. */
typedef enum { PF_PARAM_REAL = 0, PF_PARAM_WORD = 1 } pf_param_kind;

/* One entry of the parameter table: the only list of parameter names, units, ranges
 * and defaults in the project (every other module asks the model). */
typedef struct pf_param_desc {
  const char *name;      /* "section.key", e.g. "linkage.l1" */
  pf_param_kind kind;    /* REAL (a double) or WORD (an enum option) */
  const char *unit;      /* SI unit as written in files ("m", "Pa", "N/rad", "" if none) */
  const char *show_unit; /* unit used for display ("mm", "MPa", "deg"...) */
  double show_scale;     /* SI value / show_scale = displayed value */
  double lo, hi;         /* admissible range in SI (REAL) */
  int lo_open, hi_open;  /* 1 if the bound itself is excluded */
  const char *words;     /* WORD: "unilateral|bilateral" (index = enum value) */
  const char *doc;       /* one-line description */
} pf_param_desc;

/* Number of table entries. */
int pf_param_count(void);
/* Entry i (0 <= i < pf_param_count()), NULL if out of range. */
const pf_param_desc *pf_param_info(int i);
/* 1 if entry i is a physical quantity of the device (a real with a continuous range:
 * it may be fitted or varied), 0 for solver settings (solver.*), discrete options
 * (words, linkage.assembly = +-1) and out-of-range i. */
int pf_param_is_physical(int i);
/* Index of "section.key", or -1 if unknown. */
int pf_param_index(const char *name);
/* The one name resolver of every subcommand (--set, --vary, --fit, header comments):
 * index of a full "section.key" or of a short key that is unique across sections ("Kp"
 * = controller.Kp, "E" = muscle.E); -1 otherwise, with err (may be NULL) saying
 * "unknown parameter 'X'; did you mean ...?" or "ambiguous: a or b". name may be NULL. */
int pf_param_lookup(const char *name, pf_error *err);
/* Value of entry i in SI (WORD: the enum value as a double). */
double pf_param_get(const pf_params *p, int i);
/* Sets entry i to v (SI) after the range check; PF_ERR_INVALID naming the key and the
 * admissible range otherwise. object.alpha_contact accepts NaN (= auto). */
pf_status pf_param_set(pf_params *p, int i, double v, pf_error *err);
/* Parses a value text for entry i: a plain SI number, a number with a unit compatible
 * with the entry ("55 mm", "0.95MPa", "20deg", "8 N/rad"), or a word for options.
 * Stores the SI value in *v. PF_ERR_PARSE / PF_ERR_INVALID with a message. */
pf_status pf_param_parse(int i, const char *text, double *v, pf_error *err);
/* As pf_param_parse (the same units and messages) without the range check, for other
 * quantities of the same kind as entry i (design bounds, spans, header comments): the
 * one unit parser of the project. The messages call the quantity `name` (may be NULL:
 * the entry's "section.key"). *has_unit (may be NULL) = 0 when the text was a bare number
 * (read as SI). PF_ERR_PARSE (not a number, non-finite, unknown or mismatched unit),
 * PF_ERR_INVALID (bad i, v NULL), PF_ERR_NOMEM. */
pf_status pf_param_parse_quantity(int i, const char *name, const char *text, double *v,
                                  int *has_unit, pf_error *err);
/* Formats entry i of p for display/files: "55 mm", "unilateral", "auto". buf >= 64. */
void pf_param_format(const pf_params *p, int i, int si, char *buf, size_t len);
/* Cross-parameter checks (l_i < h, l0 < h, alpha_min < alpha_max, V_min < V_max,
 * x_lam in (b, 1), ...) beyond the per-entry ranges. */
pf_status pf_params_validate(const pf_params *p, pf_error *err);

#define PF_ORIGIN_LEN 160
/* Where each value came from: "default", "FILE:LINE", "--set". Indexed like the table. */
typedef struct pf_param_origins {
  char where[128][PF_ORIGIN_LEN];
} pf_param_origins;
/* Marks every entry "default". */
void pf_origins_init(pf_param_origins *o);

/* Loads an INI-style parameter file ([section] then key = value [unit], '#' or ';'
 * comments) over the values already in p. Unknown sections/keys, unknown or mismatched
 * units, out-of-range values and duplicated keys are errors naming FILE:LINE. origins may
 * be NULL. Cross checks (pf_params_validate) are run at the end. */
pf_status pf_params_load(const char *path, pf_params *p, pf_param_origins *origins, pf_error *err);
/* Applies "section.key=value" (value as in pf_param_parse); origins may be NULL. */
pf_status pf_params_set_text(pf_params *p, const char *assignment, pf_param_origins *origins,
                       pf_error *err);
/* Writes a complete, loadable parameter file (atomic: temp file + rename). header may be
 * NULL or a comment block (each line is prefixed with "# "). */
pf_status pf_params_save(const char *path, const pf_params *p, const char *header, pf_error *err);
/* Prints the effective parameter set as an aligned table with units and origins (origins
 * may be NULL). */
void pf_params_print(FILE *f, const pf_params *p, const pf_param_origins *origins);

/* ---------------------------------------------------------------- model */

typedef struct pf_model pf_model;

/* Creates an immutable model from p (copied) after pf_params_validate, and finds the
 * linkage's assemblable range (pf_assembly_range). NULL on failure with err (may be
 * NULL) filled: pf_params_validate's error, PF_ERR_INVALID (p NULL, l2 = h2 = 0),
 * PF_ERR_ASSEMBLY (the linkage cannot be assembled at alpha_min), PF_ERR_NOMEM.
 * Thread-safe to share once created. */
pf_model *pf_model_create(const pf_params *p, pf_error *err);
void pf_model_destroy(pf_model *m);
/* The parameters the model was created from. */
const pf_params *pf_model_params(const pf_model *m);

/* ---------------------------------------------------------------- algebraic plant
 *
 * The algebraic part of the plant (docs/model.md sections 1-4, 5-7) as stateless
 * functions of a pf_params: the only implementation of each equation in the project
 * (the simulation's right-hand side, synthesis, identification and the reports all call
 * these). They neither allocate nor keep state, and are safe from any thread. They do not
 * run pf_params_validate (pass validated parameters: every pf_model's are), but they
 * refuse the parameters their divisions need (PF_ERR_INVALID); a linkage that cannot be
 * assembled, a singular statics or a muscle length outside (0, h) is reported by the
 * return code, never by a NaN. */

/* Linkage pose and the a1-only part of the model (docs/model.md sections 1-2). */
typedef struct pf_pose {
  double a1;                          /* rocker angle, rad */
  double theta1, theta2, beta;        /* link 1, coupler and tendon angles, rad */
  double A[2], B[2], P[2], X1[2], G[2]; /* points, m */
  double l5;                          /* tendon length |X1 - X|, m */
  double C_att;                       /* actuator stroke, m */
  double l;                           /* muscle length l0 - C_att, m */
  double kF;                          /* F = kF * F_x + kW, N/N */
  double kW;                          /* fingertip force from the coupler weight alone, N */
  /* the other two unknowns of the same 3x3 statics solve, also affine in F_x:
   * F_B = kFB F_x + kWB (link 1), F_A = kFA F_x + kWA (rocker), N/N and N */
  double kFB, kWB, kFA, kWA;
} pf_pose;

/* Derivatives of every pose quantity with respect to a1 (per rad): velocity analysis of
 * the four-bar (analytic), and kF', kW' from the acceleration analysis through the
 * virtual-work form kF = (dl5/da1) / dot(n2, dP/da1). */
typedef struct pf_pose_deriv {
  double theta1, theta2, beta;          /* rad/rad */
  double A[2], B[2], P[2], X1[2], G[2]; /* m/rad */
  double l5, C_att, l;                  /* m/rad (dC_att = -dl5, dl = dl5) */
  double kF, kW;                        /* 1/rad, N/rad */
} pf_pose_deriv;

/* Closed-form pose of the linkage of p at a1 (rad), with the assembly mode
 * p->linkage.assembly (+1: cross(B - O2, A - B) > 0), the tendon length and stroke, the
 * muscle length and the coupler statics (one 3x3 solve). dpose (may be NULL) receives
 * the a1-derivatives. p and pose must not be NULL. Returns PF_OK; PF_ERR_ASSEMBLY where
 * the circles do not meet; PF_ERR_DOMAIN at a toggle position (singular statics, or with
 * dpose a singular velocity analysis); PF_ERR_INVALID for NULL or non-finite a1. The
 * message (err may be NULL) names a1 in degrees. */
pf_status pf_linkage_pose(const pf_params *p, double a1, pf_pose *pose, pf_pose_deriv *dpose,
                    pf_error *err);
/* pf_linkage_pose on the model's parameters (identical numbers); the error message also
 * gives the model's assemblable range. */
pf_status pf_pose_eval(const pf_model *m, double a1, pf_pose *pose, pf_error *err);
/* The coupler statics of docs/model.md section 2 (the same solver as pf_linkage_pose)
 * for the geometry in pose (its a1, angles and points, e.g. a pose of a candidate linkage
 * built elsewhere) and the weight m_c g of m, at tendon tension Fx (N): out = {F_B, F_A,
 * F} in N. For a pose from pf_linkage_pose, pose->kF Fx + kW is the same solve on
 * unrounded vectors (agreement to rounding). PF_ERR_INVALID for NULL arguments,
 * PF_ERR_DOMAIN if the system is singular (toggle). */
pf_status pf_statics(const pf_model *m, const pf_pose *pose, double Fx, double out[3]);
/* Assemblable interval of a1 around the working range, [lo, hi] rad (lo or hi may be
 * NULL), found when the model was created: a scan outward from alpha_min in 0.25 deg
 * steps (at most one turn) refined by bisection to 1e-13 rad. PF_OK, or PF_ERR_INVALID
 * for m NULL (a model whose alpha_min does not assemble is never created). */
pf_status pf_assembly_range(const pf_model *m, double *lo, double *hi);

/* Tendon length l5 = |X1 - X| (m) for the attachment point X1 (m, frame of section 1),
 * and beta = atan2(X1_y + hx, X1_x) (rad) when beta is not NULL. */
double pf_tendon_length(const pf_params *p, const double X1[2], double *beta);
/* Actuator stroke C_att = l5max - l5 + C_att1 (m) for tendon length l5 (m). */
double pf_stroke(const pf_params *p, double l5);
/* Muscle length l = l0 - C_att (m) for stroke C_att (m). */
double pf_muscle_length(const pf_params *p, double C_att);

/* Muscle state at length l and gauge pressure p_gauge (docs/model.md section 3). */
typedef struct pf_muscle_out {
  double F;      /* force, N, tension positive */
  double r, V;   /* radius (m) and volume (m^3) */
  double dF_dp;  /* dF/dp_gauge, N/Pa = m^2 */
  double dF_dl;  /* dF/dl, N/m */
  double dV_dl;  /* dV/dl, m^2 */
} pf_muscle_out;
/* Muscle force, radius, volume and their derivatives at length l (m) and gauge pressure
 * p_gauge (Pa). PF_ERR_DOMAIN (message naming l and h in mm) unless 0 < l < h;
 * PF_ERR_INVALID if p or out is NULL. */
pf_status pf_muscle_eval(const pf_params *p, double l, double p_gauge, pf_muscle_out *out,
                   pf_error *err);
/* Muscle force (N) of the model at l (m, 0 < l < h, not checked) and gauge pressure p
 * (Pa); radius r (m) and volume V (m^3) when not NULL. Same numbers as pf_muscle_eval. */
double pf_muscle_force(const pf_model *m, double l, double p, double *r, double *V);

/* Tendon tension F_x (N) from the muscle force Fmu (N) at stroke C_att (m): Fmu minus the
 * spring force k_m C_att + F_m0, clipped at 0 for linkage.tendon = unilateral
 * (docs/model.md section 4). */
double pf_tendon_tension(const pf_params *p, double Fmu, double C_att);

/* The static plant at one a1: pose -> muscle at gauge pressure p_gauge -> spring and
 * tendon -> fingertip force. */
typedef struct pf_static_out {
  double F;      /* fingertip force kF F_x + kW, N */
  double Fx;     /* tendon tension (after the unilateral clip), N */
  double Fmu;    /* muscle force, N */
  double dF_dp;  /* dF/dp_gauge, N/Pa (0 while a unilateral tendon is slack) */
  double dF_da;  /* dF/da1 at fixed p_gauge, N/rad (analytic; the F_x term is 0 while slack) */
  int slack;     /* 1 if the unilateral tendon is slack (F_x clipped to 0) */
} pf_static_out;
/* Fingertip force at a1 (rad) and muscle gauge pressure p_gauge (Pa); pose (may be NULL)
 * receives the pose. Return codes of pf_linkage_pose (with the derivatives: PF_ERR_DOMAIN
 * also at a toggle of the velocity analysis) and pf_muscle_eval. */
pf_status pf_static_force(const pf_params *p, double a1, double p_gauge, pf_static_out *out,
                    pf_pose *pose, pf_error *err);
/* Static loop gain L = Kp K_V dF/dp_mu (dimensionless) of the proportional force loop at
 * a1 (rad) and gauge pressure p_gauge (Pa). At equilibrium the valve output equals the
 * muscle pressure, so the steady P-control error is e = (F_ref - F(p=0)) / (1 + L) to
 * first order. Return codes of pf_static_force. */
pf_status pf_loop_gain(const pf_params *p, double a1, double p_gauge, double *gain, pf_error *err);

/* ISO 6358 mass flow into the muscle (kg/s, negative when the muscle exhausts) from the
 * absolute valve pressure P1 to the absolute muscle pressure Pmu (Pa), both directions,
 * laminar near zero drop (docs/model.md section 7); 0 when both are <= 0. */
double pf_flow_rate(const pf_params *p, double P1, double Pmu);
/* phi(x) of docs/model.md section 7 for the pressure ratio x in [0, 1]. */
double pf_flow_phi_at(const pf_params *p, double x);
/* Isothermal muscle pressure rate (docs/model.md section 8), Pa/s: R T G / V, minus
 * Pmu dV/dt / V when muscle.volume_change is on. G mass flow (kg/s), V volume (m^3),
 * Pmu absolute pressure (Pa), dV_dt (m^3/s). */
double pf_pressure_rate(const pf_params *p, double G, double V, double Pmu, double dV_dt);

/* ---------------------------------------------------------------- simulation */

/* Output trace: one row per input sample. Pressures are gauge (relative to p_atm). The
 * arrays are read-only to the caller: the simulation workspace owns them, and some columns
 * (time, alpha1, l5, stroke, angles) are written once when a cache is filled and reused by
 * later runs, so a write into them would corrupt those runs (copy a column to change it). */
typedef struct pf_trace {
  size_t n;
  const double *time_s, *alpha1_rad, *F_N, *Fref_N, *e_N, *vref_V, *p1_Pa, *pmu_Pa, *Fmu_N,
      *Fx_N, *l5_m, *stroke_m, *theta1_rad, *theta2_rad, *beta_rad;
} pf_trace;

/* Number of trace columns; their names in output order, and access by column index (NULL
 * for tr NULL or c outside [0, pf_trace_ncols())). */
int pf_trace_ncols(void);
const char *pf_trace_colname(int c);
const double *pf_trace_col(const pf_trace *tr, int c);

/* Integration statistics of the last run. */
typedef struct pf_sim_stats {
  long rhs_evals, steps, rejected;
  long kinks;              /* steps shortened to end just past a kink of the model */
  long slides;             /* intervals sliding along a valve limit (docs/model.md section 5) */
  double slide_s;          /* their total duration, s */
  double first_outside_t;  /* first time a1 left [alpha_min, alpha_max], s; NaN if never */
  double outside_a1;       /* a1 there, rad */
  /* The accuracy guard (docs/model.md section 9): after the run at the set tolerances,
   * the linearised closed loop at a few samples predicts how much the solver's local
   * errors add up in F; where that may exceed the contract (PF_GUARD_TARGET_ATOL times
   * solver.atol newtons), the run is repeated at tolerances 100x tighter and that trace is
   * returned (once more 100x tighter where the change does not prove its error within the
   * target; PF_GUARD_WARN if its estimated error is still above the target). The other members describe the
   * run returned. */
  int guard;               /* PF_GUARD_* bits, 0 when the guard saw no risk */
  double guard_decay_per_s; /* slowest decay rate of the linearised closed loop over the
                              samples checked, 1/s (negative: a growing mode) */
  double guard_predicted_N; /* the error it predicted for the run at the set tolerances, N */
  double guard_transient_N; /* the same from the loop linearised at the trace's own state
                               where the valve and muscle pressures are furthest apart
                               (computed only when guard_predicted_N is within the target;
                               0: not computed or nothing seen), N */
  double guard_check_N;    /* the check run's estimate of the first run's error, N (0: no
                              check; INFINITY: the check did not finish) */
  double guard_rtol;       /* rtol (= the factor on atol) of the run returned */
  double guard_change_N;   /* max |F| change made by the last refinement, N (0: none) */
  double guard_error_N;    /* estimated error of the returned F, N (0: none refined) */
  long guard_evals;        /* right-hand-side evaluations of the runs not returned */
} pf_sim_stats;

/* The guard's target: the contract's 1e-4 N at the default atol = 1e-6, i.e. this many
 * times solver.atol newtons (every state's tolerance is atol times its change that moves
 * F by 1 N). */
#define PF_GUARD_TARGET_ATOL 100.0
/* pf_sim_stats.guard bits. */
#define PF_GUARD_RISK 1     /* the prediction exceeded the target: refinement runs made */
#define PF_GUARD_REFINED 2  /* the trace returned is from a refined run */
#define PF_GUARD_WARN 4     /* F may still be off by more than the target: see the cause bits;
                               remedy: solver.rtol = solver.atol = 1e-8 or tighter */
#define PF_GUARD_SLOW 8     /* cause: a slowly decaying or growing mode of the closed loop
                               (lightly damped valve or loop, strong integral gain, an
                               integrator winding up against a slack tendon, a limit cycle) */
#define PF_GUARD_BUDGET 16  /* a refinement run stopped (step budget solver.max_steps or
                               another failure), or a second refinement was not started since
                               its steps would exceed the budget: the result of the last run
                               that completed */
#define PF_GUARD_TRANSIENT 32 /* cause: a transient far from the settled loop (the valve and
                               muscle pressures apart, the flow off its laminar branch), where
                               the loop is less damped than settled */
#define PF_GUARD_CHECKED 64 /* a check run at tolerances 10x looser estimated the error of the
                               first run (guard_check_N); RISK only if that exceeded the target */
#define PF_GUARD_PINNED 128 /* the decision was pinned (pf_sim_pin_guard): one run, no
                               linearisation, check or refinement; REFINED if at the refined
                               tolerances */
#define PF_GUARD_REFINED2 256 /* (with REFINED) the trace returned is from a second refinement,
                               PF_GUARD_FACTOR^2 tighter: the first one's change did not prove
                               its error within the target (docs/model.md section 9) */
/* A refinement run divides solver.rtol and solver.atol by this factor (once), never
 * below PF_GUARD_TOL_MIN: with rtol / PF_GUARD_FACTOR below it the guard cannot refine
 * (PF_GUARD_WARN). */
#define PF_GUARD_FACTOR 100.0
#define PF_GUARD_TOL_MIN 1e-12

/* The accuracy guard's warning for the run whose statistics are st (st->guard has
 * PF_GUARD_WARN), in words, into buf (len >= 1; truncated to fit): what may be off, the
 * cause, and the remedy ("F may be off by more than 1e-04 N at these solver settings: ...;
 * check with --set solver.rtol=1e-8 --set solver.atol=1e-8 or tighter"), target_N the
 * target (PF_GUARD_TARGET_ATOL solver.atol). Every front end words it so. buf "" when st
 * is NULL or carries no warning. */
void pf_guard_warning(const pf_sim_stats *st, double target_N, char *buf, size_t len);

typedef struct pf_sim pf_sim;

/* Creates a simulation workspace for up to n_max samples (caller-owned, one per thread). */
pf_sim *pf_sim_create(size_t n_max, pf_error *err);
void pf_sim_destroy(pf_sim *s);
/* Sets the input: n >= 2 strictly increasing times (s), a1 (rad), optional replayed valve
 * command vref (V; NULL = closed-loop controller). Arrays are copied; s, t and a1 must not
 * be NULL. PF_OK; PF_ERR_INVALID (NULL, n < 2, n above the workspace's n_max, time not
 * strictly increasing: the message names the sample); PF_ERR_NONFINITE (a non-finite
 * sample, or an angle too steep for a finite interpolant; the input is then unset). */
pf_status pf_sim_set_input(pf_sim *s, size_t n, const double *t, const double *a1, const double *vref,
                     pf_error *err);
/* Largest max_da_rad of pf_sim_set_input_near (rad, 0.115 deg): the size of an encoder's
 * error, not of a different input. */
#define PF_NEAR_MAX_DA 2e-3
/* The input of ref (its times and replayed V_ref) with the angles a1 (rad, ref's sample
 * count) that differ from ref's by at most max_da_rad at every sample (in [0,
 * PF_NEAR_MAX_DA]): an angle error of the same recording (the covariance's simulated
 * encoder errors). The cached kinematics are carried over from ref's (which pf_simulate
 * filled for the linkage it used) to first order in the difference, instead of the closed
 * form at every sample: relative error below d^2 max|g''| / (2 |g|) for each quantity g,
 * i.e. a fraction d |g''| / (2 |g'|) (about 1e-3 at d = 1e-3 rad) of the change the
 * difference makes. Where a sample differs by more, or ref has no cache or one without
 * derivatives, or the simulation later uses another linkage, pf_simulate computes the
 * closed form as after pf_sim_set_input. s != ref; errors as pf_sim_set_input. */
pf_status pf_sim_set_input_near(pf_sim *s, const pf_sim *ref, const double *a1, double max_da_rad,
                                pf_error *err);
/* Integrates the model over the input and fills the trace (MuJoCo-style: the model m is
 * read-only, all mutable state is in s). Errors name the time and the quantity: a1 not
 * assemblable, muscle length outside (0, h), step-size underflow, step budget, NaN;
 * PF_ERR_CANCELLED when the callback of pf_sim_set_cancel asked to stop. */
pf_status pf_simulate(const pf_model *m, pf_sim *s, pf_error *err);
/* The interpolated input at time t (s, clamped to the sampled interval): a1 (rad, not
 * NULL) with the rule interp (pf_interp) and, when vref is not NULL and a V_ref was given,
 * the linearly interpolated V_ref (V, before saturation). PF_ERR_INVALID for s or a1
 * NULL and before an input is set. Does not change s (safe to call while no simulation
 * runs on s). */
pf_status pf_sim_input_at(const pf_sim *s, int interp, double t, double *a1, double *vref);
/* Cancellation point of a long simulation: cancel(t_s, user) is called by pf_simulate
 * after every accepted integration step (from the calling thread; t_s = the time reached,
 * s) and a non-zero return stops the run at once with PF_ERR_CANCELLED ("t = ... s:
 * cancelled by the caller"; the trace is then empty). It must be cheap (it runs every
 * step; reading a caller-owned volatile flag set by a signal handler is the intended
 * use) and must not touch s. cancel = NULL (the default) turns the check off; user may be
 * NULL. The setting stays until changed and is per workspace (no global state). */
typedef int (*pf_sim_cancel_fn)(double t_s, void *user);
void pf_sim_set_cancel(pf_sim *s, pf_sim_cancel_fn cancel, void *user);

/* The accuracy guard's decision pinned for the runs on a workspace (pf_sim_pin_guard). */
typedef enum pf_guard_pin {
  PF_GUARD_PIN_NONE = 0,   /* the default: the guard decides after each run (above) */
  PF_GUARD_PIN_SET = 1,    /* one run at the model's solver.rtol and solver.atol */
  PF_GUARD_PIN_REFINED = 2, /* one run at solver.rtol and solver.atol / PF_GUARD_FACTOR: the
                              tolerances of a refined run */
  PF_GUARD_PIN_REFINED2 = 3 /* one run at solver.rtol and solver.atol / PF_GUARD_FACTOR^2: the
                              tolerances of a run refined twice (PF_GUARD_REFINED2) */
} pf_guard_pin;
/* The pin that repeats the decision behind a finished run whose statistics are st
 * (pf_sim_get_stats, of any workspace): PF_GUARD_PIN_REFINED2 if st->guard has
 * PF_GUARD_REFINED2, PF_GUARD_PIN_REFINED if it has PF_GUARD_REFINED (the trace returned
 * was from the refined run), else PF_GUARD_PIN_SET
 * (no risk seen, a check that cleared the run, a refinement that did not finish or was
 * not possible); PF_GUARD_PIN_NONE for st NULL. */
pf_guard_pin pf_guard_decision(const pf_sim_stats *st);
/* Pins the accuracy guard's decision for the following pf_simulate calls on s. The
 * guard's decision depends on the parameters, so runs at nearby parameters (a
 * finite-difference Jacobian: the central run and its perturbed ones) can fall on both
 * sides of it; their difference then mixes two solver settings and is off by up to the
 * unrefined run's error over the step, whatever the true derivative. Pinning the perturbed
 * runs' workspaces to pf_guard_decision of the central run's statistics makes every run
 * of the quotient use the same tolerances (relative to each model's solver.rtol/atol).
 * A pinned pf_simulate makes one run at the pinned tolerances: no linearisation, check or
 * refinement; its statistics carry PF_GUARD_PINNED (plus PF_GUARD_REFINED for
 * PF_GUARD_PIN_REFINED, and PF_GUARD_REFINED2 as well for PF_GUARD_PIN_REFINED2),
 * guard_rtol the rtol used and the other guard_* members 0. Its
 * trace is bit-identical to what an unpinned run returns whose guard made that decision.
 * A PF_GUARD_PIN_REFINED run that fails (step budget) returns its error: it does not fall
 * back to the set tolerances, which would mix the two settings again. Where the pinned
 * tolerances would be below PF_GUARD_TOL_MIN the guard could not have refined that far:
 * the run is made at the tightest level above it and carries PF_GUARD_WARN. The pin stays until changed (per
 * workspace; no global state); PF_GUARD_PIN_NONE restores the default. PF_OK, or
 * PF_ERR_INVALID (message) for s NULL or pin not a pf_guard_pin; err may be NULL. */
pf_status pf_sim_pin_guard(pf_sim *s, pf_guard_pin pin, pf_error *err);
/* ---- forward sensitivities */

/* Outputs whose sensitivities are reported (pf_sim_sensitivity). */
typedef enum {
  PF_OUT_F = 0,   /* fingertip force F, N */
  PF_OUT_PMU = 1, /* muscle gauge pressure p_mu, Pa */
  PF_OUT_P1 = 2   /* valve output gauge pressure p1, Pa */
} pf_output;
/* j of pf_sim_sensitivity for the partial with respect to the measured angle alpha_1. */
#define PF_SENS_ALPHA1 (-1)
/* Most parameters one workspace integrates sensitivities for. */
#define PF_SENS_MAX 64

/* Chooses the parameters whose forward sensitivities the next pf_simulate integrates
 * with the state: param_idx[0..np) are parameter-table indices (pf_param_index) of real
 * physical parameters. np = 0 turns sensitivities off (the default; then they cost
 * nothing). solver.*, word options and linkage.assembly are rejected (PF_ERR_INVALID,
 * the message names the parameter); so is np > PF_SENS_MAX. Allocates the storage here,
 * never in pf_simulate (PF_ERR_NOMEM). Invalidates the current trace.
 *
 * What is computed: S_j = dy/dtheta_j of the state, integrated with the same Runge-Kutta
 * stages and accepted steps as the state (the step-size control looks at the state only,
 * so the trace is bit-identical with sensitivities on or off), from the hand-derived
 * Jacobians df/dy and df/dtheta of the right-hand side; at the model's kinks (slack
 * tendon, contact, saturation, p1 clamp, flow branches, conditional integration) the
 * branch the state is on is differentiated. The dimensions of the linkage (l1, l2, d2,
 * g2, h2, l4, h0, hx, hx1) enter through the closed-form kinematics, differentiated by
 * central differences (about 1e-10 relative). object.alpha_contact = auto is
 * differentiated as the contact angle in use (the first sample). linkage.alpha_min and
 * alpha_max do not affect a simulation: their sensitivities are 0. */
pf_status pf_sim_set_sensitivities(pf_sim *s, int np, const int *param_idx, pf_error *err);

/* After a successful pf_simulate with sensitivities on: an array of trace-n values,
 * element k = d output(t_k) / d theta_j, for output in pf_output and j in [0, np), in N
 * or Pa per SI unit of parameter j (e.g. N/Pa for muscle.E, N per (rad/s) for
 * valve.omega_n). j = PF_SENS_ALPHA1 gives instead the partial of the output at sample k
 * with respect to the measured angle alpha_1 at that sample, at a fixed state, per rad:
 * for F the kinematic dependence dF/da1 = dkF/da1 F_x + kF dF_x/dl dl/da1 + m_c g
 * dkW1/da1 (lever arm, weight term and muscle length through the muscle force and the
 * spring; not the effect of alpha_1 on later states through the controller); 0 for the
 * pressures, which are states. NULL if not computed (sensitivities off, no successful
 * run since they were set, bad output or j). Valid until the next pf_simulate or
 * pf_sim_set_* on s. */
const double *pf_sim_sensitivity(const pf_sim *s, int output, int j);

/* The trace of the last successful pf_simulate (n = 0 before). Its arrays belong to s and
 * are read-only (the columns that do not depend on the state are written once per input
 * and parameter cache, not per run); the pointers stay the same for the life of s. */
const pf_trace *pf_sim_trace(const pf_sim *s);
const pf_sim_stats *pf_sim_get_stats(const pf_sim *s);

/* ---------------------------------------------------------------- data files */

#define PF_RUN_PATH_LEN 512
/* A recorded or reference run read from CSV. Optional columns are NULL when absent. */
typedef struct pf_run_data {
  size_t n;
  double *time_s, *alpha1_rad;     /* required (alpha1_deg is converted) */
  double *vref_V, *force_N, *pmu_Pa, *p1_Pa; /* optional, NULL if absent */
  int nmeta;                         /* "# key = value" header comments, any number */
  char **meta_key, **meta_val;       /* nmeta malloc'ed strings each, whole (never cut) */
  char path[PF_RUN_PATH_LEN];        /* the file read (a longer name is an error) */
} pf_run_data;

/* Reads a run CSV (libcsv): header row with time_s (or time_ms: milliseconds, stored as
 * time_s / 1000; both is an error) and alpha1_rad or alpha1_deg, optional
 * vref_V, force_N, pmu_Pa, p1_Pa (others are ignored); UTF-8 BOM, CRLF, quoted fields and
 * '#' comment lines accepted. Errors (non-numeric cell, NaN/Inf, a NUL byte in a cell,
 * non-increasing time, fewer than 2 rows, missing column, ragged row, a header-comment
 * key given twice, a ';'-separated header: "use commas") name FILE:LINE:COLUMN; a missing
 * column lists the header's columns. Free with pf_run_free (also after an error). */
pf_status pf_run_read(const char *path, pf_run_data *run, pf_error *err);
/* As pf_run_read, with a column mapping for files whose columns have other names:
 * columns = "OURS=THEIRS,..." (e.g. "force_N=Force,time_ms=t"; blanks around names are
 * trimmed; NULL or "" = no mapping, i.e. pf_run_read). OURS is one of time_s, time_ms
 * (the column is in milliseconds), alpha1_rad, alpha1_deg, vref_V, force_N, pmu_Pa, p1_Pa;
 * THEIRS is the file's header name. A mapped quantity is read from THEIRS only (a file
 * column carrying our name is then ignored, and so is the other spelling of time or
 * angle). Errors: a malformed or unknown OURS, a quantity or a file column mapped twice
 * (PF_ERR_INVALID, before the file is opened); a mapped column absent from the header, or
 * one file column read as two quantities (PF_ERR_PARSE, listing the header's columns).
 * Messages about cells name the column as the file spells it. */
pf_status pf_run_read_columns(const char *path, const char *columns, pf_run_data *run, pf_error *err);
/* Checks a column mapping as pf_run_read_columns would (no file read): PF_OK (also for
 * NULL or ""), PF_ERR_INVALID with the message, PF_ERR_NOMEM. */
pf_status pf_run_columns_check(const char *columns, pf_error *err);
void pf_run_free(pf_run_data *run);
/* Value of a "# key = value" header comment, NULL if absent. */
const char *pf_run_meta(const pf_run_data *run, const char *key);

/* strtod for decimal numbers only: [+-]digits[.digits][(e|E)[+-]digits], ".5" and "5."
 * allowed; hexadecimal (0x..), inf and nan are not numbers (*end = s, returns 0). Leading
 * blanks are skipped; *end (may be NULL) points after the number, the caller checks what
 * follows. Out of range: +-HUGE_VAL or 0 and errno = ERANGE, as strtod. Used for every
 * number a user writes (model/number.c). */
double pf_strtod_decimal(const char *s, char **end);

/* A CSV table read with libcsv (pf_csv_table_read): the small data files of the front ends
 * (finger sets, path points). Cells are kept as trimmed text with their physical line. */
typedef struct pf_csv_table {
  char path[PF_RUN_PATH_LEN]; /* the file read */
  int ncol;                   /* columns (header names are unique and non-empty) */
  char **col;                 /* ncol header names */
  size_t nrow;                /* data rows */
  char **cell;                /* nrow * ncol cells, row-major */
  int *line;                  /* physical line (1-based) of each row */
} pf_csv_table;

/* Reads a CSV file with a header row: UTF-8 BOM, CR/LF/CRLF, quoted fields, '#' comment
 * lines and blank lines, lines of any length. Errors name FILE:LINE:COLUMN: a directory,
 * a NUL byte, an empty or duplicated column name, a row with more or fewer fields than
 * the header, malformed quoting, no header. PF_OK, PF_ERR_IO, PF_ERR_PARSE, PF_ERR_NOMEM;
 * free with pf_csv_table_free (also after an error: t is then empty). */
pf_status pf_csv_table_read(const char *path, pf_csv_table *t, pf_error *err);
/* Column index of name, -1 if absent. */
int pf_csv_table_col(const pf_csv_table *t, const char *name);
/* Cell text (row < nrow, 0 <= col < ncol), NULL out of range. */
const char *pf_csv_table_cell(const pf_csv_table *t, size_t row, int col);
/* The cell as a finite number (strtod consumes it whole); PF_ERR_PARSE naming
 * FILE:LINE:COLUMN and the column otherwise. */
pf_status pf_csv_table_number(const pf_csv_table *t, size_t row, int col, double *v, pf_error *err);
void pf_csv_table_free(pf_csv_table *t);

/* Writes v into buf (len >= 25 holds any double) in the shortest of %.15g, %.16g and %.17g
 * that strtod reads back to exactly v: 0.28, not 0.28000000000000003. Every CSV number
 * pamfinger writes goes through it. Non-finite v writes "" (CSV files never hold NaN;
 * an empty cell means "not available"). Returns the length written (0 for non-finite v
 * or a buffer too small, then buf = ""). buf may not be NULL unless len == 0. */
int pf_format_double(double v, char *buf, size_t len);
/* Like pf_format_double, for a value converted to a display unit (deg, mm): the shortest
 * text within ulps units in the last place of v when there is one shorter than the exact
 * form (15 deg converted from rad is 14.999999999999998; this writes 15). ulps <= 0 is
 * pf_format_double. Same return and buffer rules. */
int pf_format_display(double v, int ulps, char *buf, size_t len);

/* Writes the trace as CSV with full round-trip precision (pf_format_double), atomically. extra_*
 * (may be NULL/0) appends more named columns of length tr->n. Fails without leaving a
 * file if any value is non-finite. */
pf_status pf_trace_write(const char *path, const pf_trace *tr, int n_extra, const char *const *extra_names,
                   const double *const *extra_cols, pf_error *err);

/* pf_write_atomic and the output transaction pf_outset: status/pf_file.h. */

/* ---------------------------------------------------------------- parallel batches */

/* Task run by pf_parallel_for for item i on worker `thread` (0..nthreads-1). It must
 * write its results only into per-item slots (never accumulate across items), so that the
 * outcome is bit-identical whatever the thread count. Its return value is ignored (return
 * 0): a failed item stores its status in its own slot and the other items still run. */
typedef int (*pf_task_fn)(size_t i, int thread, void *user);

/* Called from the calling thread between batches with the number of finished items, for
 * progress display; returning non-zero cancels the remaining items. May be NULL. */
typedef int (*pf_progress_fn)(size_t done, size_t total, void *user);

/* Runs task(i) for i in [0, n) on nthreads worker threads (nthreads <= 0: all cores).
 * Returns PF_OK when every item ran (item failures are the task's business: it stores
 * them in its slot), PF_ERR_CANCELLED if progress() asked to stop, PF_ERR_INVALID for a
 * NULL task (n > 0), PF_ERR_NOMEM or PF_ERR_INTERNAL if threads could not be started. */
pf_status pf_parallel_for(size_t n, int nthreads, pf_task_fn task, void *user,
                    pf_progress_fn progress, void *progress_user);

/* Number of online processor cores (>= 1). */
int pf_ncores(void);

/* ---------------------------------------------------------------- end */
#ifdef __cplusplus
}
#endif
#endif /* PF_MODEL_H */
