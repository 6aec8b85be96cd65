/*
 * params.c: the parameter table of pamfinger (the project's only list of parameter
 * names, SI units, display units, admissible ranges and defaults), value parsing with
 * units, the parameter file loader/saver and the --set assignments.
 *
 * Assumptions and choices:
 *   - Values are SI inside. A value text is a plain SI number ("0.055") or a number with
 *     a unit of the entry's dimension ("55 mm", "55mm", "0.95 MPa", "20deg"); unit text is
 *     normalised by removing blanks and '*' before matching, so "V/(N s)" == "V/(N*s)".
 *     Scales with an integer denominator divide ("55 mm" = 55/1000), so "55 mm" and
 *     "0.055" give the same double.
 *   - Physical ranges (documented in the table): lengths of links/muscle > 0; the offsets
 *     l2, d2, g2, h2, hx, hx1 >= 0 (with l2^2 + h2^2 > 0 checked in pf_params_validate);
 *     h0 is a signed coordinate of O2 in [-1 m, 1 m]. Lengths have an upper bound of 1 m
 *     (linkage) or 2 m (muscle), which catches "l1 = 55" meant as millimetres. Every
 *     other real entry has a finite physical range too (generous: orders of magnitude
 *     around the device's values), so that no admissible value overflows the model
 *     (muscle.p_mu0 = 1e300 is an error naming the range, not an "inf" result).
 *   - pf_param_is_physical tells the device's physical quantities (which may be fitted
 *     or varied) from solver settings and discrete options (which may not).
 *   - File dialect (pf_params_load): libinih (Debian's build has no line numbers in the
 *     handler, INI_HANDLER_LINENO = 0) parses "key = value" / "key: value" lines. It is fed
 *     through ini_parse_stream with a reader of ours that reads one physical line per call
 *     (pf__getline: any length; LF, CRLF or lone CR), counts lines, removes a UTF-8 BOM, CR/LF, comments (from the
 *     first '#' or ';' to the end of the line), leading blanks (so inih never sees a
 *     multi-line continuation) and checks [section] headers itself. Keys before the first
 *     section must be dotted ("linkage.l1 = 55 mm"). The library's global inih options are
 *     never changed.
 *   - No global mutable state; nothing prints except pf_params_print into the caller's FILE.
 */
#include "pf_model.h"
#include "model_internal.h"
#include "pf_math.h"

#include <ctype.h>
#include <errno.h>
#include <ini.h>
#include <math.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <sys/types.h>


/* ---------------------------------------------------------------- units */

/* One accepted spelling: SI value = number * mul / div. */
typedef struct unit_spelling {
  const char *text; /* as shown in messages; matched after normalisation */
  double mul, div;
} unit_spelling;

typedef enum {
  D_NONE, D_LENGTH, D_ANGLE, D_PRESSURE, D_FORCE, D_MASS, D_TIME, D_STIFF, D_ROTSTIFF,
  D_GAIN_P, D_GAIN_I, D_GAIN_D, D_VALVE, D_FREQ, D_COND, D_TEMP, D_GASCONST, D_DENSITY,
  D_ACCEL, D_VOLT, D_COUNT
} dim_id;

static const unit_spelling u_none[] = {{"-", 1, 1}, {NULL, 0, 0}};
static const unit_spelling u_length[] = {
    {"m", 1, 1}, {"cm", 1, 100}, {"mm", 1, 1000}, {"um", 1, 1e6}, {"\xc2\xb5m", 1, 1e6},
    {NULL, 0, 0}};
static const unit_spelling u_angle[] = {{"rad", 1, 1}, {"deg", PF_PI, 180}, {NULL, 0, 0}};
static const unit_spelling u_pressure[] = {{"Pa", 1, 1},   {"kPa", 1000, 1}, {"MPa", 1e6, 1},
                                           {"GPa", 1e9, 1}, {"bar", 1e5, 1},  {"mbar", 100, 1},
                                           {NULL, 0, 0}};
static const unit_spelling u_force[] = {{"N", 1, 1}, {"mN", 1, 1000}, {"kN", 1000, 1}, {NULL, 0, 0}};
static const unit_spelling u_mass[] = {{"kg", 1, 1}, {"g", 1, 1000}, {NULL, 0, 0}};
static const unit_spelling u_time[] = {{"s", 1, 1}, {"ms", 1, 1000}, {"us", 1, 1e6}, {NULL, 0, 0}};
static const unit_spelling u_stiff[] = {{"N/m", 1, 1}, {"N/mm", 1000, 1}, {NULL, 0, 0}};
static const unit_spelling u_rotstiff[] = {{"N/rad", 1, 1}, {"N/deg", 180, PF_PI}, {NULL, 0, 0}};
static const unit_spelling u_gain_p[] = {{"V/N", 1, 1}, {"mV/N", 1, 1000}, {NULL, 0, 0}};
static const unit_spelling u_gain_i[] = {{"V/(N s)", 1, 1}, {"V/N/s", 1, 1}, {NULL, 0, 0}};
static const unit_spelling u_gain_d[] = {{"V s/N", 1, 1}, {"V ms/N", 1, 1000}, {NULL, 0, 0}};
static const unit_spelling u_valve[] = {{"Pa/V", 1, 1}, {"kPa/V", 1000, 1}, {"MPa/V", 1e6, 1},
                                        {"bar/V", 1e5, 1}, {NULL, 0, 0}};
static const unit_spelling u_freq[] = {{"rad/s", 1, 1}, {"1/s", 1, 1}, {"Hz", 2 * PF_PI, 1},
                                       {NULL, 0, 0}};
static const unit_spelling u_cond[] = {{"m^3/(s Pa)", 1, 1}, {"m3/(s Pa)", 1, 1},
                                       {"dm^3/(s bar)", 1, 1e8}, {"L/(s bar)", 1, 1e8},
                                       {"L/(min bar)", 1, 6e9}, {NULL, 0, 0}};
static const unit_spelling u_temp[] = {{"K", 1, 1}, {NULL, 0, 0}};
static const unit_spelling u_gasconst[] = {{"J/(kg K)", 1, 1}, {NULL, 0, 0}};
static const unit_spelling u_density[] = {{"kg/m^3", 1, 1}, {"kg/m3", 1, 1}, {"g/L", 1, 1},
                                          {NULL, 0, 0}};
static const unit_spelling u_accel[] = {{"m/s^2", 1, 1}, {"m/s2", 1, 1}, {NULL, 0, 0}};
static const unit_spelling u_volt[] = {{"V", 1, 1}, {"mV", 1, 1000}, {NULL, 0, 0}};

typedef struct dim_info {
  const char *noun; /* "a length" */
  const unit_spelling *units;
} dim_info;

static const dim_info dims[D_COUNT] = {
    [D_NONE] = {"a dimensionless number", u_none},
    [D_LENGTH] = {"a length", u_length},
    [D_ANGLE] = {"an angle", u_angle},
    [D_PRESSURE] = {"a pressure", u_pressure},
    [D_FORCE] = {"a force", u_force},
    [D_MASS] = {"a mass", u_mass},
    [D_TIME] = {"a time", u_time},
    [D_STIFF] = {"a linear stiffness", u_stiff},
    [D_ROTSTIFF] = {"a rotational stiffness", u_rotstiff},
    [D_GAIN_P] = {"a proportional gain", u_gain_p},
    [D_GAIN_I] = {"an integral gain", u_gain_i},
    [D_GAIN_D] = {"a derivative gain", u_gain_d},
    [D_VALVE] = {"a valve gain", u_valve},
    [D_FREQ] = {"an angular frequency", u_freq},
    [D_COND] = {"a sonic conductance", u_cond},
    [D_TEMP] = {"a temperature", u_temp},
    [D_GASCONST] = {"a specific gas constant", u_gasconst},
    [D_DENSITY] = {"a density", u_density},
    [D_ACCEL] = {"an acceleration", u_accel},
    [D_VOLT] = {"a voltage", u_volt},
};

/* ---------------------------------------------------------------- the table */

enum { F_AUTO = 1, F_PM1 = 2, F_WHOLE = 4 };

typedef struct entry {
  pf_param_desc d;
  int dim;       /* dim_id */
  size_t off;    /* offset of the field in pf_params */
  int is_int;    /* the field is an int (WORD entries) */
  double def;    /* default, SI (WORD: enum value) */
  int flags;     /* F_AUTO: NaN = "auto"; F_PM1: only +1/-1; F_WHOLE: whole number */
} entry;

#define OFF(f) offsetof(pf_params, f)
#define INF INFINITY
#define R(nm, f, dm, un, su, ss, lo, hi, lop, hop, df, doc)                                \
  { {nm, PF_PARAM_REAL, un, su, ss, lo, hi, lop, hop, NULL, doc}, dm, OFF(f), 0, df, 0 }
#define RF(nm, f, dm, un, su, ss, lo, hi, lop, hop, df, fl, doc)                           \
  { {nm, PF_PARAM_REAL, un, su, ss, lo, hi, lop, hop, NULL, doc}, dm, OFF(f), 0, df, fl }
#define W(nm, f, words, df, doc)                                                           \
  { {nm, PF_PARAM_WORD, "", "", 1, 0, 0, 0, 0, words, doc}, D_NONE, OFF(f), 1, df, 0 }

static const entry table[] = {
    R("linkage.l1", linkage.l1, D_LENGTH, "m", "mm", 1e-3, 0, 1, 1, 0, 55e-3, "length of link 1 (O2-B)"),
    R("linkage.l2", linkage.l2, D_LENGTH, "m", "mm", 1e-3, 0, 1, 0, 0, 5e-3, "coupler: B to the foot of A along the coupler axis"),
    R("linkage.d2", linkage.d2, D_LENGTH, "m", "mm", 1e-3, 0, 1, 0, 0, 25e-3, "coupler: fingertip support P beyond that foot"),
    R("linkage.g2", linkage.g2, D_LENGTH, "m", "mm", 1e-3, 0, 1, 0, 0, 13e-3, "coupler: centre of mass G beyond that foot"),
    R("linkage.h2", linkage.h2, D_LENGTH, "m", "mm", 1e-3, 0, 1, 0, 0, 7e-3, "coupler: normal offset of A"),
    R("linkage.l4", linkage.l4, D_LENGTH, "m", "mm", 1e-3, 0, 1, 1, 0, 63.9e-3, "length of the rocker (O-A)"),
    R("linkage.l5max", linkage.l5max, D_LENGTH, "m", "mm", 1e-3, 0, 1, 1, 0, 81.4e-3, "tendon length at maximum flexion"),
    R("linkage.h0", linkage.h0, D_LENGTH, "m", "mm", 1e-3, -1, 1, 0, 0, 15e-3, "height of link 1's fixed hinge O2 above O (signed)"),
    R("linkage.hx", linkage.hx, D_LENGTH, "m", "mm", 1e-3, 0, 1, 0, 0, 0.0, "depth of the tendon guide X below O"),
    R("linkage.hx1", linkage.hx1, D_LENGTH, "m", "mm", 1e-3, 0, 1, 0, 0, 18e-3, "offset of the tendon attachment X1 from the coupler axis"),
    R("linkage.m_c", linkage.m_c, D_MASS, "kg", "g", 1e-3, 0, 10, 0, 0, 55e-3, "equivalent mass of the coupler at G"),
    RF("linkage.assembly", linkage.assembly, D_NONE, "", "", 1, -1, 1, 0, 0, 1.0, F_PM1, "assembly mode of the four-bar, +1 or -1"),
    W("linkage.tendon", linkage.tendon, "unilateral|bilateral", PF_TENDON_UNILATERAL, "unilateral: the tendon cannot push"),
    R("linkage.alpha_min", linkage.alpha_min, D_ANGLE, "rad", "deg", PF_RAD_PER_DEG, -PF_PI, PF_PI, 0, 0, PF_DEG2RAD(15), "rocker working range, lower end (full extension)"),
    R("linkage.alpha_max", linkage.alpha_max, D_ANGLE, "rad", "deg", PF_RAD_PER_DEG, -PF_PI, PF_PI, 0, 0, PF_DEG2RAD(53), "rocker working range, upper end (maximum flexion)"),

    R("muscle.l0", muscle.l0, D_LENGTH, "m", "mm", 1e-3, 0, 2, 1, 0, 162e-3, "pre-loaded muscle length at zero stroke"),
    R("muscle.l_i", muscle.l_i, D_LENGTH, "m", "mm", 1e-3, 0, 2, 1, 0, 110e-3, "rest length of the muscle"),
    R("muscle.r_i", muscle.r_i, D_LENGTH, "m", "mm", 1e-3, 0, 1, 1, 0, 10e-3, "rest radius of the muscle"),
    R("muscle.s_i", muscle.s_i, D_LENGTH, "m", "mm", 1e-3, 0, 0.1, 1, 0, 0.8e-3, "inner chamber thickness"),
    R("muscle.n_i", muscle.n_i, D_NONE, "", "", 1, 0.1, 50, 0, 0, 1.52, "number of fibre turns"),
    R("muscle.h", muscle.h, D_LENGTH, "m", "mm", 1e-3, 0, 2, 1, 0, 178e-3, "fibre length"),
    R("muscle.E", muscle.E, D_PRESSURE, "Pa", "MPa", 1e6, 0, 1e10, 1, 0, 0.95e6, "Young modulus of the chamber"),
    R("muscle.p_mu0", muscle.p_mu0, D_PRESSURE, "Pa", "kPa", 1e3, 0, 1e7, 0, 0, 0.0, "initial gauge pressure in the muscle"),
    W("muscle.volume_change", muscle.volume_change, "off|on", 0, "on: add -P dV/dt / V to the pressure equation"),

    R("spring.k_m", spring.k_m, D_STIFF, "N/m", "N/m", 1, 0, 1e7, 0, 0, 140.0, "spring rate"),
    R("spring.F_m0", spring.F_m0, D_FORCE, "N", "N", 1, 0, 1e5, 0, 0, 13.934, "spring preload"),
    R("spring.C_att1", spring.C_att1, D_LENGTH, "m", "mm", 1e-3, 0, 1, 0, 0, 20e-3, "actuator stroke at maximum flexion"),

    R("controller.Kp", controller.Kp, D_GAIN_P, "V/N", "V/N", 1, 0, 1e4, 0, 0, 0.28, "proportional gain"),
    R("controller.Ki", controller.Ki, D_GAIN_I, "V/(N s)", "V/(N s)", 1, 0, 1e6, 0, 0, 0.0, "integral gain"),
    R("controller.Kd", controller.Kd, D_GAIN_D, "V s/N", "V s/N", 1, 0, 100, 0, 0, 0.0, "derivative gain"),
    R("controller.Tf", controller.Tf, D_TIME, "s", "ms", 1e-3, 0, 100, 1, 0, 5e-3, "derivative filter time constant"),

    R("object.K_obj", object.K_obj, D_ROTSTIFF, "N/rad", "N/rad", 1, 0, 1e7, 0, 0, 8.0, "virtual object stiffness"),
    RF("object.alpha_contact", object.alpha_contact, D_ANGLE, "rad", "deg", PF_RAD_PER_DEG, -PF_PI, PF_PI, 0, 0, NAN, F_AUTO, "contact angle; auto = the first a1 sample"),

    R("valve.K_V", valve.K_V, D_VALVE, "Pa/V", "kPa/V", 1e3, 0, 1e8, 1, 0, 1e5, "static gain of the valve"),
    R("valve.zeta", valve.zeta, D_NONE, "", "", 1, 0, 1e3, 1, 0, 1.8, "damping ratio of the valve"),
    R("valve.omega_n", valve.omega_n, D_FREQ, "rad/s", "rad/s", 1, 0, 1e6, 1, 0, 140.0, "natural frequency of the valve"),
    R("valve.V_min", valve.V_min, D_VOLT, "V", "V", 1, -1e3, 1e3, 0, 0, 0.0, "lowest valve setpoint"),
    R("valve.V_max", valve.V_max, D_VOLT, "V", "V", 1, -1e3, 1e3, 0, 0, 10.0, "highest valve setpoint"),

    R("flow.C", flow.C, D_COND, "m^3/(s Pa)", "m^3/(s Pa)", 1, 0, 1e-3, 1, 0, 5.25e-9, "ISO 6358 sonic conductance"),
    R("flow.b", flow.b, D_NONE, "", "", 1, 0, 1, 1, 1, 0.39, "ISO 6358 critical pressure ratio"),
    R("flow.laminar_ratio", flow.laminar_ratio, D_NONE, "", "", 1, 0, 1, 1, 1, 0.999, "pressure ratio where the laminar branch starts"),

    /* air around a rubber muscle: 150..500 K covers any lab, cold chamber or oven the
     * rubber survives (1 K or 2000 K is a typing error, not an experiment) */
    R("environment.T", environment.T, D_TEMP, "K", "K", 1, 150, 500, 0, 0, 293.15, "air temperature"),
    /* ambient pressure: 10 kPa (higher than any mountain, ~16 km up) to 1 MPa (beyond
     * any hyperbaric chamber); 1 Pa, a vacuum, is a unit error (kPa meant) */
    R("environment.p_atm", environment.p_atm, D_PRESSURE, "Pa", "kPa", 1e3, 1e4, 1e6, 0, 0, 101325.0, "atmospheric pressure"),
    R("environment.R", environment.R, D_GASCONST, "J/(kg K)", "J/(kg K)", 1, 0, 1e5, 1, 0, 287.2, "gas constant of air"),
    R("environment.rho0", environment.rho0, D_DENSITY, "kg/m^3", "kg/m^3", 1, 0, 1e3, 1, 0, 1.18, "air density at normal conditions"),
    R("environment.g", environment.g, D_ACCEL, "m/s^2", "m/s^2", 1, 0, 100, 0, 0, 9.81, "gravity (acts along +y)"),

    W("input.interp", input.interp, "steffen|linear", PF_INTERP_STEFFEN, "interpolation of a1(t) between samples"),

    W("solver.method", solver.method, "bs32|dp54", PF_METHOD_BS32, "embedded Runge-Kutta pair"),
    R("solver.rtol", solver.rtol, D_NONE, "", "", 1, 0, 0.1, 1, 1, 1e-6, "relative tolerance"),
    R("solver.atol", solver.atol, D_NONE, "", "", 1, 0, 1, 1, 0, 1e-6, "absolute tolerance relative to each state's scale"),
    R("solver.h_max", solver.h_max, D_TIME, "s", "ms", 1e-3, 0, 1e4, 0, 0, 0.0, "largest step (0 = no limit)"),
    RF("solver.max_steps", solver.max_steps, D_NONE, "", "", 1, 1, 1e12, 0, 0, 1e6, F_WHOLE, "step budget per run"),
};

#define NPARAM ((int)(sizeof table / sizeof table[0]))

/* The origins struct has a fixed number of slots. */
_Static_assert(sizeof table / sizeof table[0] <= 128, "pf_param_origins has 128 slots");

int pf_param_is_physical(int i) {
  if (i < 0 || i >= NPARAM) return 0;
  const entry *e = &table[i];
  if (e->d.kind != PF_PARAM_REAL || (e->flags & (F_PM1 | F_WHOLE))) return 0;
  return strncmp(e->d.name, "solver.", 7) != 0;
}

/* ---------------------------------------------------------------- small helpers */

/* Shortest "%.Ng" that reads back to exactly v, without an exponent for values in
 * [1, 1e15) (140 is written "140", not "1.4e+02"). */
static void fmt_exact(double v, char *buf, size_t len) {
  int prec = 1;
  for (; prec < 17; prec++) {
    snprintf(buf, len, "%.*g", prec, v);
    if (strtod(buf, NULL) == v) break;
  }
  double a = fabs(v);
  if (a >= 1 && a < 1e15) {
    int digits = (int)floor(log10(a)) + 1;
    if (prec < digits) prec = digits;
  }
  snprintf(buf, len, "%.*g", prec, v);
}

/* Copies s without blanks and '*' into out. */
static void normalise_unit(const char *s, char *out, size_t len) {
  size_t k = 0;
  for (; *s && k + 1 < len; s++)
    if (*s != ' ' && *s != '\t' && *s != '*') out[k++] = *s;
  out[k] = '\0';
}

static const unit_spelling *find_unit(const unit_spelling *u, const char *norm) {
  char buf[64];
  for (; u->text; u++) {
    normalise_unit(u->text, buf, sizeof buf);
    if (strcmp(buf, norm) == 0) return u;
  }
  return NULL;
}

/* "m, cm, mm, um" for messages. */
static void unit_list(int dim, char *buf, size_t len) {
  size_t k = 0;
  buf[0] = '\0';
  for (const unit_spelling *u = dims[dim].units; u->text && k < len; u++) {
    if (u->text[0] & 0x80) continue; /* skip the non-ASCII alias */
    k += (size_t)snprintf(buf + k, len - k, "%s%s", k ? ", " : "", u->text);
  }
}

static double *field_d(pf_params *p, int i) { return (double *)((char *)p + table[i].off); }
static int *field_i(pf_params *p, int i) { return (int *)((char *)p + table[i].off); }

/* Number of words of a WORD entry. */
static int nwords(const entry *e) {
  int n = 1;
  for (const char *s = e->d.words; *s; s++) n += (*s == '|');
  return n;
}

/* k-th word of a WORD entry into buf; 0 if k is out of range. */
static int word_at(const entry *e, int k, char *buf, size_t len) {
  const char *s = e->d.words;
  for (int j = 0; j < k; j++) {
    s = strchr(s, '|');
    if (!s) return 0;
    s++;
  }
  size_t n = strcspn(s, "|");
  if (n + 1 > len) n = len - 1;
  memcpy(buf, s, n);
  buf[n] = '\0';
  return 1;
}

/* "unilateral or bilateral" */
static void word_list(const entry *e, char *buf, size_t len) {
  int n = nwords(e);
  size_t k = 0;
  char w[64];
  buf[0] = '\0';
  for (int j = 0; j < n && k < len; j++) {
    word_at(e, j, w, sizeof w);
    k += (size_t)snprintf(buf + k, len - k, "%s%s", j == 0 ? "" : (j == n - 1 ? " or " : ", "), w);
  }
}

/* Display text of an SI value of entry i ("55 mm"). */
static void fmt_show(int i, double v, char *buf, size_t len) {
  const pf_param_desc *d = &table[i].d;
  if (d->show_unit[0])
    snprintf(buf, len, "%.10g %s", v / d->show_scale, d->show_unit);
  else
    snprintf(buf, len, "%.10g", v);
}

/* "> 0 m and <= 1 m" */
static void fmt_range(int i, char *buf, size_t len) {
  const pf_param_desc *d = &table[i].d;
  const char *u = d->unit[0] ? " " : "";
  char lo[48] = "", hi[48] = "";
  if (isfinite(d->lo)) snprintf(lo, sizeof lo, "%s %.10g%s%s", d->lo_open ? ">" : ">=", d->lo, u, d->unit);
  if (isfinite(d->hi)) snprintf(hi, sizeof hi, "%s %.10g%s%s", d->hi_open ? "<" : "<=", d->hi, u, d->unit);
  if (lo[0] && hi[0])
    snprintf(buf, len, "%s and %s", lo, hi);
  else if (lo[0] || hi[0])
    snprintf(buf, len, "%s", lo[0] ? lo : hi);
  else
    snprintf(buf, len, "a finite number");
}

/* Which check of entry i value v (SI) fails: 0 none, else the CV_* of the message. */
enum { CV_OK, CV_NONFINITE, CV_WORD, CV_PM1, CV_WHOLE, CV_RANGE };
static int check_kind(const entry *e, double v) {
  const pf_param_desc *d = &e->d;
  if (isnan(v) && (e->flags & F_AUTO)) return CV_OK;
  if (!isfinite(v)) return CV_NONFINITE;
  if (d->kind == PF_PARAM_WORD) return (v != floor(v) || v < 0 || v >= nwords(e)) ? CV_WORD : CV_OK;
  if ((e->flags & F_PM1) && v != 1 && v != -1) return CV_PM1;
  if ((e->flags & F_WHOLE) && v != floor(v)) return CV_WHOLE;
  const int bad = (d->lo_open ? !(v > d->lo) : !(v >= d->lo)) || (d->hi_open ? !(v < d->hi) : !(v <= d->hi));
  return bad ? CV_RANGE : CV_OK;
}

/* Range and special checks of entry i for value v (SI). shown is the value as the user
 * wrote it (or NULL: then the display form is used); plain = 1 if it had no unit. The
 * display form is made only for a message (pf_model_create validates every entry). */
static int check_value(int i, double v, const char *shown, int plain, pf_error *err) {
  const entry *e = &table[i];
  const pf_param_desc *d = &e->d;
  const int kind = check_kind(e, v);
  if (kind == CV_OK) return PF_OK;
  char sv[96], rg[160];
  if (!shown) {
    fmt_show(i, v, sv, sizeof sv);
    shown = sv;
  }
  switch (kind) {
  case CV_NONFINITE:
    return pf_seterr(err, PF_ERR_INVALID, "%s = %s is not a finite number", d->name, shown);
  case CV_WORD:
    word_list(e, rg, sizeof rg);
    return pf_seterr(err, PF_ERR_INVALID, "%s = %s is not a valid option (expected %s)", d->name,
                     shown, rg);
  case CV_PM1:
    return pf_seterr(err, PF_ERR_INVALID, "%s = %s is not allowed (expected +1 or -1)", d->name,
                     shown);
  case CV_WHOLE:
    return pf_seterr(err, PF_ERR_INVALID, "%s = %s is not a whole number", d->name, shown);
  default:
    fmt_range(i, rg, sizeof rg);
    return pf_seterr(err, PF_ERR_INVALID, "%s = %s is out of range (expected %s)%s%s%s", d->name,
                     shown, rg, plain && d->unit[0] ? "; a number without a unit is in SI (" : "",
                     plain && d->unit[0] ? d->unit : "", plain && d->unit[0] ? ")" : "");
  }
}

/* Parses text for entry i into *v (SI); *plain = 1 if the text had no unit. No range
 * check. Messages name the quantity `name` (NULL = the parameter), never the file. */
static int parse_value_in(int i, const char *name, char *buf, double *v, int *plain,
                          pf_error *err);

static int parse_value(int i, const char *name, const char *text, double *v, int *plain,
                       pf_error *err) {
  /* a copy of any length: a long value is never cut (its unit would be lost) */
  const size_t n = strlen(text ? text : "") + 1;
  char *buf = malloc(n);
  if (!buf) return pf_seterr(err, PF_ERR_NOMEM, "out of memory parsing %s", table[i].d.name);
  memcpy(buf, text ? text : "", n);
  const int st = parse_value_in(i, name, buf, v, plain, err);
  free(buf);
  return st;
}

static int parse_value_in(int i, const char *name, char *buf, double *v, int *plain,
                          pf_error *err) {
  const entry *e = &table[i];
  pf_param_desc dn = e->d; /* the entry, called `name` in the messages */
  if (name) dn.name = name;
  const pf_param_desc *d = &dn;
  char list[160];
  char *s = pf__trim(buf);
  *plain = 1;
  if (!*s) return pf_seterr(err, PF_ERR_PARSE, "no value given for %s", d->name);
  if (d->kind == PF_PARAM_WORD) {
    int n = nwords(e);
    char w[64];
    for (int k = 0; k < n; k++) {
      word_at(e, k, w, sizeof w);
      if (strcmp(w, s) == 0) {
        *v = k;
        return PF_OK;
      }
    }
    word_list(e, list, sizeof list);
    return pf_seterr(err, PF_ERR_PARSE, "unknown option '%s' for %s (expected %s)", s, d->name, list);
  }
  if ((e->flags & F_AUTO) && strcmp(s, "auto") == 0) {
    *v = NAN;
    return PF_OK;
  }
  char *end, *after;
  errno = 0;
  double x = pf_strtod_decimal(s, &end);
  /* inf, nan (alone or before a unit) named as such; "info" is no number */
  if (end == s && pf__nonfinite_text(s, &after) && (!*after || isspace((unsigned char)*after)))
    return pf_seterr(err, PF_ERR_PARSE, "non-finite value '%s' for %s", s, d->name);
  if (end == s)
    return pf_seterr(err, PF_ERR_PARSE, "'%s' is not a number (%s needs %s%s)", s, d->name,
                     dims[e->dim].noun, (e->flags & F_AUTO) ? " or auto" : "");
  if (!isfinite(x))
    return pf_seterr(err, PF_ERR_PARSE, "non-finite value '%s' for %s", s, d->name);
  char norm[64];
  normalise_unit(end, norm, sizeof norm);
  if (!norm[0]) {
    *v = x;
    return PF_OK;
  }
  const unit_spelling *u = find_unit(dims[e->dim].units, norm);
  if (u) {
    *plain = 0;
    *v = x * u->mul / u->div;
    if (!isfinite(*v))
      return pf_seterr(err, PF_ERR_PARSE, "non-finite value '%s' for %s", s, d->name);
    return PF_OK;
  }
  char *unit_text = pf__trim(end);
  unit_list(e->dim, list, sizeof list);
  for (int k = 0; k < D_COUNT; k++) {
    if (k == e->dim || k == D_NONE) continue;
    if (find_unit(dims[k].units, norm))
      return pf_seterr(err, PF_ERR_PARSE, "unit '%s' is %s, %s needs %s (%s)", unit_text,
                       dims[k].noun, d->name, dims[e->dim].noun,
                       e->dim == D_NONE ? "no unit, or -" : list);
  }
  if (e->dim == D_NONE)
    return pf_seterr(err, PF_ERR_PARSE, "unknown unit '%s' for %s (expected a dimensionless number: no unit, or -)",
                     unit_text, d->name);
  return pf_seterr(err, PF_ERR_PARSE, "unknown unit '%s' for %s (expected %s: %s)", unit_text,
                   d->name, dims[e->dim].noun, list);
}

static void store(pf_params *p, int i, double v) {
  if (table[i].is_int)
    *field_i(p, i) = (int)v;
  else
    *field_d(p, i) = v;
}

/* ---------------------------------------------------------------- public table API */

int pf_param_count(void) { return NPARAM; }

const pf_param_desc *pf_param_info(int i) { return (i >= 0 && i < NPARAM) ? &table[i].d : NULL; }

int pf_param_index(const char *name) {
  if (!name) return -1;
  for (int i = 0; i < NPARAM; i++)
    if (strcmp(table[i].d.name, name) == 0) return i;
  return -1;
}

static void suggest(const char *name, char *buf, size_t len);

int pf_param_lookup(const char *name, pf_error *err) {
  if (!name || !*name) {
    pf_seterr(err, PF_ERR_INVALID, "no parameter name given");
    return -1;
  }
  int i = pf_param_index(name);
  if (i >= 0) return i;
  if (!strchr(name, '.')) { /* a short key: unique across sections */
    int found = -1, n = 0;
    char both[256] = "";
    for (int k = 0; k < NPARAM; k++) {
      const char *key = strchr(table[k].d.name, '.') + 1;
      if (strcmp(key, name) != 0) continue;
      size_t u = strlen(both);
      snprintf(both + u, sizeof both - u, "%s%s", n ? " or " : "", table[k].d.name);
      found = k;
      n++;
    }
    if (n == 1) return found;
    if (n > 1) {
      pf_seterr(err, PF_ERR_INVALID, "parameter name '%s' is ambiguous: %s", name, both);
      return -1;
    }
  }
  char sug[512];
  suggest(name, sug, sizeof sug);
  pf_seterr(err, PF_ERR_INVALID, "unknown parameter '%s'%s", name, sug[0] ? sug : " (pamfinger params lists them)");
  return -1;
}

double pf_param_get(const pf_params *p, int i) {
  if (!p || i < 0 || i >= NPARAM) return NAN;
  const char *base = (const char *)p + table[i].off;
  if (table[i].is_int) return (double)*(const int *)base;
  return *(const double *)base;
}

pf_status pf_param_set(pf_params *p, int i, double v, pf_error *err) {
  if (!p || i < 0 || i >= NPARAM)
    return pf_seterr(err, PF_ERR_INVALID, "pf_param_set: no parameter with index %d", i);
  int st = check_value(i, v, NULL, 0, err);
  if (st) return st;
  store(p, i, v);
  return PF_OK;
}

pf_status pf_param_parse_quantity(int i, const char *name, const char *text, double *v,
                                  int *has_unit, pf_error *err) {
  if (i < 0 || i >= NPARAM || !v)
    return pf_seterr(err, PF_ERR_INVALID, "pf_param_parse_quantity: no parameter with index %d", i);
  int plain = 1;
  const int st = parse_value(i, name, text, v, &plain, err);
  if (has_unit) *has_unit = !plain;
  return st;
}

pf_status pf_param_parse(int i, const char *text, double *v, pf_error *err) {
  if (i < 0 || i >= NPARAM || !v)
    return pf_seterr(err, PF_ERR_INVALID, "pf_param_parse: no parameter with index %d", i);
  int plain;
  char shown[256];
  snprintf(shown, sizeof shown, "%s", text ? text : "");
  int st = parse_value(i, NULL, text, v, &plain, err);
  if (st) return st;
  return check_value(i, *v, pf__trim(shown), plain, err);
}

void pf_param_format(const pf_params *p, int i, int si, char *buf, size_t len) {
  if (!buf || len == 0) return;
  if (!p || i < 0 || i >= NPARAM) {
    snprintf(buf, len, "?");
    return;
  }
  const entry *e = &table[i];
  double v = pf_param_get(p, i);
  if (e->d.kind == PF_PARAM_WORD) {
    if (v < 0 || !word_at(e, (int)v, buf, len)) snprintf(buf, len, "?");
    return;
  }
  if ((e->flags & F_AUTO) && isnan(v)) {
    snprintf(buf, len, "auto");
    return;
  }
  if (e->flags & F_PM1) {
    snprintf(buf, len, "%s", v == 1 ? "+1" : v == -1 ? "-1" : "?");
    if (buf[0] != '?') return;
  }
  if (si) {
    char num[40];
    fmt_exact(v, num, sizeof num);
    snprintf(buf, len, "%s%s%s", num, e->d.unit[0] ? " " : "", e->d.unit);
  } else {
    fmt_show(i, v, buf, len);
  }
}

void pf_default_params(pf_params *p) {
  if (!p) return;
  memset(p, 0, sizeof *p);
  for (int i = 0; i < NPARAM; i++) store(p, i, table[i].def);
}

pf_status pf_params_validate(const pf_params *p, pf_error *err) {
  if (!p) return pf_seterr(err, PF_ERR_INVALID, "pf_params_validate: no parameters");
  for (int i = 0; i < NPARAM; i++) {
    int st = check_value(i, pf_param_get(p, i), NULL, 0, err);
    if (st) return st;
  }
  const double mm = 1e3;
  if (!(p->muscle.l_i < p->muscle.h))
    return pf_seterr(err, PF_ERR_INVALID,
                     "muscle.l_i = %.10g mm must be less than the fibre length muscle.h = %.10g mm",
                     p->muscle.l_i * mm, p->muscle.h * mm);
  if (!(p->muscle.l0 < p->muscle.h))
    return pf_seterr(err, PF_ERR_INVALID,
                     "muscle.l0 = %.10g mm must be less than the fibre length muscle.h = %.10g mm",
                     p->muscle.l0 * mm, p->muscle.h * mm);
  if (!(p->muscle.l0 - p->spring.C_att1 > 0))
    return pf_seterr(err, PF_ERR_INVALID,
                     "the muscle length at maximum flexion, muscle.l0 - spring.C_att1 = %.10g mm, "
                     "must be > 0",
                     (p->muscle.l0 - p->spring.C_att1) * mm);
  if (!(p->linkage.l2 * p->linkage.l2 + p->linkage.h2 * p->linkage.h2 > 0))
    return pf_seterr(err, PF_ERR_INVALID,
                     "linkage.l2 and linkage.h2 are both 0: the coupler has no length");
  if (!(p->linkage.alpha_min < p->linkage.alpha_max))
    return pf_seterr(err, PF_ERR_INVALID,
                     "linkage.alpha_min = %.10g deg must be less than linkage.alpha_max = %.10g deg",
                     p->linkage.alpha_min / PF_RAD_PER_DEG, p->linkage.alpha_max / PF_RAD_PER_DEG);
  if (!(p->valve.V_min < p->valve.V_max))
    return pf_seterr(err, PF_ERR_INVALID, "valve.V_min = %.10g V must be less than valve.V_max = %.10g V",
                     p->valve.V_min, p->valve.V_max);
  if (!(p->flow.b < p->flow.laminar_ratio))
    return pf_seterr(err, PF_ERR_INVALID,
                     "flow.laminar_ratio = %.10g must lie between flow.b = %.10g and 1",
                     p->flow.laminar_ratio, p->flow.b);
  return PF_OK;
}

void pf_origins_init(pf_param_origins *o) {
  if (!o) return;
  for (int i = 0; i < 128; i++) snprintf(o->where[i], PF_ORIGIN_LEN, "default");
}

/* ---------------------------------------------------------------- suggestions */

static int edit_distance(const char *a, const char *b) {
  size_t na = strlen(a), nb = strlen(b);
  if (na > 63 || nb > 63) return 99;
  int row[64];
  for (size_t j = 0; j <= nb; j++) row[j] = (int)j;
  for (size_t i = 1; i <= na; i++) {
    int diag = row[0];
    row[0] = (int)i;
    for (size_t j = 1; j <= nb; j++) {
      int up = row[j];
      int best = diag + (a[i - 1] != b[j - 1]);
      if (row[j] + 1 < best) best = row[j] + 1;
      if (row[j - 1] + 1 < best) best = row[j - 1] + 1;
      row[j] = best;
      diag = up;
    }
  }
  return row[nb];
}

/* "; did you mean linkage.l1, linkage.l2?" or "" (close names: same key in another
 * section, or edit distance <= 2). */
static void suggest(const char *name, char *buf, size_t len) {
  size_t k = 0;
  int n = 0;
  const char *key = strchr(name, '.');
  key = key ? key + 1 : name;
  buf[0] = '\0';
  for (int i = 0; i < NPARAM && n < 6; i++) {
    const char *full = table[i].d.name, *tk = strchr(full, '.') + 1;
    if (strcasecmp(tk, key) == 0 || edit_distance(full, name) <= 2 ||
        (!strchr(name, '.') && edit_distance(tk, key) <= 1)) { /* a mistyped short key */
      k += (size_t)snprintf(buf + k, len - k, "%s%s", n ? ", " : "; did you mean ", full);
      if (k >= len) break;
      n++;
    }
  }
  if (n && k < len) snprintf(buf + k, len - k, "?");
}

/* Known keys of a section ("l1, l2, ..."), or the known sections when section is NULL. */
static void known_keys(const char *section, char *buf, size_t len) {
  size_t k = 0, sl = section ? strlen(section) : 0;
  const char *prev = NULL;
  size_t prevlen = 0;
  buf[0] = '\0';
  for (int i = 0; i < NPARAM && k < len; i++) {
    const char *full = table[i].d.name, *dot = strchr(full, '.');
    size_t seclen = (size_t)(dot - full);
    if (section) {
      if (seclen == sl && strncmp(full, section, sl) == 0)
        k += (size_t)snprintf(buf + k, len - k, "%s%s", k ? ", " : "", dot + 1);
    } else if (!prev || prevlen != seclen || strncmp(prev, full, seclen) != 0) {
      k += (size_t)snprintf(buf + k, len - k, "%s%.*s", k ? ", " : "", (int)seclen, full);
      prev = full;
      prevlen = seclen;
    }
  }
}

static int section_known(const char *s) {
  size_t n = strlen(s);
  for (int i = 0; i < NPARAM; i++)
    if (strncmp(table[i].d.name, s, n) == 0 && table[i].d.name[n] == '.') return 1;
  return 0;
}

/* ---------------------------------------------------------------- loading */

typedef struct load_ctx {
  const char *path;
  FILE *f;
  char *line;
  size_t cap;
  int lineno;
  char section[64];
  pf_params work;
  pf_param_origins *orig; /* working copy, may be NULL */
  int setline[128];       /* line where entry i was set in this file, 0 if not */
  int failed;
  pf_error e;             /* first error, already prefixed with FILE:LINE */
} load_ctx;

static void ld_fail(load_ctx *c, int status, const char *msg) {
  if (c->failed) return;
  c->failed = 1;
  pf_seterr(&c->e, status, "%s:%d: %s", c->path, c->lineno, msg);
}

/* fgets-style reader handed to ini_parse_stream: one physical line per call, cleaned. */
static char *ld_reader(char *str, int num, void *stream) {
  load_ctx *c = stream;
  if (c->failed) return NULL;
  errno = 0;
  ssize_t n = pf__getline(&c->line, &c->cap, c->f);
  if (n == -2) ld_fail(c, PF_ERR_NOMEM, "out of memory reading the line");
  if (n < 0) return NULL;
  c->lineno++;
  char *s = c->line;
  if ((size_t)n != strlen(s)) {
    ld_fail(c, PF_ERR_PARSE, "NUL byte in line (not a text file?)");
    return NULL;
  }
  if (c->lineno == 1 && (unsigned char)s[0] == 0xEF && (unsigned char)s[1] == 0xBB &&
      (unsigned char)s[2] == 0xBF)
    s += 3;
  s[strcspn(s, "#;")] = '\0';
  s = pf__trim(s);
  char out[512];
  if (*s == '[') {
    char *close = strchr(s, ']');
    if (!close || close[1] != '\0') {
      ld_fail(c, PF_ERR_PARSE, "malformed section header (expected [section])");
      return NULL;
    }
    *close = '\0';
    char *name = pf__trim(s + 1);
    if (!section_known(name)) {
      char known[256], msg[512];
      known_keys(NULL, known, sizeof known);
      snprintf(msg, sizeof msg, "unknown section [%.64s] (known: %s)", name, known);
      ld_fail(c, PF_ERR_PARSE, msg);
      return NULL;
    }
    snprintf(c->section, sizeof c->section, "%s", name);
    snprintf(out, sizeof out, "[%s]\n", name);
  } else if (*s) {
    size_t eq = strcspn(s, "=:");
    if (s[eq] == '\0' || eq == 0) {
      char msg[512];
      snprintf(msg, sizeof msg, "expected 'key = value' or '[section]', got '%.200s'", s);
      ld_fail(c, PF_ERR_PARSE, msg);
      return NULL;
    }
    if (strlen(s) + 2 > sizeof out) { /* never cut a value (its unit would be lost) */
      ld_fail(c, PF_ERR_PARSE, "line too long (at most 509 characters of key and value)");
      return NULL;
    }
    snprintf(out, sizeof out, "%s\n", s);
  } else {
    snprintf(out, sizeof out, "\n");
  }
  if (strlen(out) + 1 > (size_t)num) {
    char msg[128];
    snprintf(msg, sizeof msg, "line too long (at most %d characters of key and value)", num - 3);
    ld_fail(c, PF_ERR_PARSE, msg);
    return NULL;
  }
  memcpy(str, out, strlen(out) + 1);
  return str;
}

static int ld_handler(void *user, const char *section, const char *name, const char *value) {
  load_ctx *c = user;
  char full[192], msg[PF_ERRMSG_LEN];
  if (c->failed) return 0;
  if (!section[0]) {
    if (!strchr(name, '.')) {
      snprintf(msg, sizeof msg,
               "key '%.64s' is outside any section (put it under a [section] header or write "
               "section.key)",
               name);
      ld_fail(c, PF_ERR_PARSE, msg);
      return 0;
    }
    snprintf(full, sizeof full, "%.100s", name);
  } else {
    snprintf(full, sizeof full, "%.64s.%.100s", section, name);
  }
  int i = strchr(name, '.') && section[0] ? -1 : pf_param_index(full);
  if (i < 0) {
    char known[512];
    if (section[0]) {
      known_keys(section, known, sizeof known);
      snprintf(msg, sizeof msg, "unknown key '%.64s' in section [%.64s] (known: %s)", name, section, known);
    } else {
      suggest(full, known, sizeof known);
      snprintf(msg, sizeof msg, "unknown parameter '%.100s'%s", full, known);
    }
    ld_fail(c, PF_ERR_PARSE, msg);
    return 0;
  }
  if (c->setline[i]) {
    snprintf(msg, sizeof msg, "duplicate key %s (first set at line %d)", table[i].d.name, c->setline[i]);
    ld_fail(c, PF_ERR_PARSE, msg);
    return 0;
  }
  double v;
  int plain;
  pf_error e;
  pf_clearerr(&e);
  int st = parse_value(i, NULL, value, &v, &plain, &e);
  if (!st) {
    char shown[256];
    snprintf(shown, sizeof shown, "%s", value);
    st = check_value(i, v, pf__trim(shown), plain, &e);
  }
  if (st) {
    ld_fail(c, st, e.msg);
    return 0;
  }
  store(&c->work, i, v);
  c->setline[i] = c->lineno;
  if (c->orig) snprintf(c->orig->where[i], PF_ORIGIN_LEN, "%.140s:%d", c->path, c->lineno);
  return 1;
}

pf_status pf_params_load(const char *path, pf_params *p, pf_param_origins *origins, pf_error *err) {
  if (!path || !p) return pf_seterr(err, PF_ERR_INVALID, "pf_params_load: no path or parameters");
  load_ctx *c = calloc(1, sizeof *c);
  if (!c) return pf_seterr(err, PF_ERR_NOMEM, "%s: out of memory", path);
  c->path = path;
  c->work = *p;
  if (origins) {
    c->orig = malloc(sizeof *c->orig);
    if (!c->orig) {
      free(c);
      return pf_seterr(err, PF_ERR_NOMEM, "%s: out of memory", path);
    }
    *c->orig = *origins;
  }
  int st = PF_OK;
  c->f = fopen(path, "rb");
  if (!c->f) {
    st = path[0] ? pf_seterr(err, PF_ERR_IO, "%s: cannot open parameter file: %s", path, strerror(errno))
                 : pf_seterr(err, PF_ERR_IO, "empty parameter file name");
    goto done;
  }
  int rc = ini_parse_stream(ld_reader, c, ld_handler, c);
  if (c->failed) {
    st = pf_seterr(err, c->e.status, "%s", c->e.msg);
  } else if (ferror(c->f)) {
    st = pf_seterr(err, PF_ERR_IO, "%s:%d: read error: %s", path, c->lineno + 1, strerror(errno));
  } else if (rc > 0) {
    st = pf_seterr(err, PF_ERR_PARSE, "%s:%d: syntax error (expected 'key = value' or '[section]')", path, rc);
  } else if (rc < 0) {
    st = pf_seterr(err, rc == -2 ? PF_ERR_NOMEM : PF_ERR_IO, "%s: the INI parser failed (%d)", path, rc);
  } else {
    pf_error e;
    pf_clearerr(&e);
    if (pf_params_validate(&c->work, &e)) {
      st = pf_seterr(err, e.status, "%s: %s", path, e.msg);
    } else {
      *p = c->work;
      if (origins) *origins = *c->orig;
    }
  }
done:
  if (c->f) fclose(c->f);
  free(c->line);
  free(c->orig);
  free(c);
  return st;
}

pf_status pf_params_set_text(pf_params *p, const char *assignment, pf_param_origins *origins,
                       pf_error *err) {
  if (!p || !assignment) return pf_seterr(err, PF_ERR_INVALID, "--set: no assignment");
  const size_t len = strlen(assignment) + 1;
  char *buf = malloc(len); /* any length: never cut */
  if (!buf) return pf_seterr(err, PF_ERR_NOMEM, "--set: out of memory");
  memcpy(buf, assignment, len);
  int st = PF_OK;
  char *eq = strchr(buf, '=');
  if (!eq) {
    st = pf_seterr(err, PF_ERR_PARSE, "--set %.300s: expected section.key=value (e.g. linkage.l1=55mm)",
                   assignment);
    goto out;
  }
  *eq = '\0';
  char *name = pf__trim(buf), *value = pf__trim(eq + 1);
  pf_error le;
  pf_clearerr(&le);
  int i = pf_param_lookup(name, &le);
  if (i < 0) {
    st = pf_seterr(err, PF_ERR_INVALID, "--set %.300s: %s", assignment, le.msg);
    goto out;
  }
  double v;
  pf_error e;
  pf_clearerr(&e);
  st = pf_param_parse(i, value, &v, &e);
  if (st) {
    st = pf_seterr(err, st, "--set %.300s: %s", assignment, e.msg);
    goto out;
  }
  store(p, i, v);
  if (origins) snprintf(origins->where[i], PF_ORIGIN_LEN, "--set");
out:
  free(buf);
  return st;
}

/* ---------------------------------------------------------------- saving and printing */

typedef struct save_ctx {
  const pf_params *p;
  const char *header;
} save_ctx;

/* v (SI) written in entry i's display unit ("55 mm") with the fewest digits that load
 * back to exactly v through the loader's own conversion (number * mul / div); the display
 * number's neighbours are tried too, because v / scale may not be the decimal that
 * converts back. Returns 0 if no such text exists (the caller writes SI instead). */
static int fmt_display_exact(int i, double v, char *buf, size_t len) {
  const entry *e = &table[i];
  char norm[64];
  normalise_unit(e->d.show_unit, norm, sizeof norm);
  const unit_spelling *u = norm[0] ? find_unit(dims[e->dim].units, norm) : NULL;
  if (!u || !isfinite(v)) return 0;
  const double x0 = v * u->div / u->mul;
  char num[40];
  for (int prec = 1; prec <= 17; prec++) {
    double x = x0;
    for (int k = 0; k < 7; k++) { /* x0, then up to 3 ulps either side */
      x = k == 0 ? x0 : nextafter(x0, k % 2 ? INFINITY : -INFINITY);
      for (int r = 1; r < (k + 1) / 2; r++) x = nextafter(x, k % 2 ? INFINITY : -INFINITY);
      snprintf(num, sizeof num, "%.*g", prec, x);
      const double ax = fabs(strtod(num, NULL));
      if (ax >= 1 && ax < 1e15) { /* "110", not "1.1e+02": as many digits as the integer part */
        const int digits = (int)floor(log10(ax)) + 1;
        if (prec < digits) snprintf(num, sizeof num, "%.*g", digits, x);
      }
      if (strtod(num, NULL) * u->mul / u->div == v) {
        snprintf(buf, len, "%s %s", num, e->d.show_unit);
        return 1;
      }
    }
  }
  return 0;
}

static int save_writer(FILE *f, void *user) {
  const save_ctx *c = user;
  if (c->header) {
    const char *s = c->header;
    while (*s) {
      size_t n = strcspn(s, "\n");
      fprintf(f, "# %.*s\n", (int)n, s);
      s += n;
      if (*s) s++;
    }
  }
  fprintf(f, "# pamfinger parameters: values in their display units (or SI where no short display\n"
             "# text is exact); every value loads back bit for bit.\n");
  char sec[64] = "";
  for (int i = 0; i < NPARAM; i++) {
    const char *full = table[i].d.name, *dot = strchr(full, '.');
    size_t sl = (size_t)(dot - full);
    if (strlen(sec) != sl || strncmp(sec, full, sl) != 0) {
      snprintf(sec, sizeof sec, "%.*s", (int)sl, full);
      fprintf(f, "\n[%s]\n", sec);
    }
    char val[96];
    const double v = pf_param_get(c->p, i);
    const entry *e = &table[i];
    int plain_real = e->d.kind == PF_PARAM_REAL && !(e->flags & F_PM1) && !((e->flags & F_AUTO) && isnan(v));
    if (!plain_real || !fmt_display_exact(i, v, val, sizeof val)) pf_param_format(c->p, i, 1, val, sizeof val);
    fprintf(f, "%-14s = %s\n", dot + 1, val);
  }
  return ferror(f) ? PF_ERR_IO : PF_OK;
}

pf_status pf_params_save(const char *path, const pf_params *p, const char *header, pf_error *err) {
  if (!path || !p) return pf_seterr(err, PF_ERR_INVALID, "pf_params_save: no path or parameters");
  save_ctx c = {p, header};
  return pf_write_atomic(path, save_writer, &c, err);
}

void pf_params_print(FILE *f, const pf_params *p, const pf_param_origins *origins) {
  if (!f || !p) return;
  int wk = 3, wv = 5, wu = 4;
  char val[96];
  for (int i = 0; i < NPARAM; i++) {
    const pf_param_desc *d = &table[i].d;
    pf_param_format(p, i, 0, val, sizeof val);
    char *sp = strchr(val, ' ');
    int vl = sp ? (int)(sp - val) : (int)strlen(val);
    if ((int)strlen(d->name) > wk) wk = (int)strlen(d->name);
    if (vl > wv) wv = vl;
    if ((int)strlen(d->show_unit) > wu) wu = (int)strlen(d->show_unit);
  }
  fprintf(f, "%-*s  %*s  %-*s  %s\n", wk, "key", wv, "value", wu, "unit", "origin");
  for (int i = 0; i < NPARAM; i++) {
    const pf_param_desc *d = &table[i].d;
    pf_param_format(p, i, 0, val, sizeof val);
    const char *unit = "";
    char *sp = strchr(val, ' ');
    if (sp) { /* "55 mm" -> "55" and the display unit */
      *sp = '\0';
      unit = d->show_unit;
    }
    fprintf(f, "%-*s  %*s  %-*s  %s\n", wk, d->name, wv, val, wu, unit,
            origins ? origins->where[i] : "default");
  }
}
