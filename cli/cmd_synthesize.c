/*
 * cmd_synthesize.c: `pamfinger synthesize finger|evaluate|path`. finger: NLopt synthesis
 * of the device linkage for a finger (pf_syn_run), written as a complete parameter file
 * (muscle, valve etc. from --base) with the working range in linkage.alpha_min/max;
 * evaluate: every constraint margin of an existing parameter file; path: classic
 * coupler-curve path generation, in cmd_synth_path.c (`synthesize path --help`). All take
 * --summary OUT.csv (name,value,unit; atomic; never NaN) and --report DIR. An infeasible
 * request exits 1 naming the violated constraint and writes no output file.
 */
#define _GNU_SOURCE
#include "cli.h"
#include "pf_math.h"
#include "pf_report.h"
#include "pf_optimize.h"

#include <ctype.h>
#include <errno.h>
#include <getopt.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* Phalanx lengths of --finger and --finger-set rows are in (0, FINGER_MAX_MM) mm: a human
 * finger's are tens of mm; a larger number is a unit slip (m or um), not a finger. */
#define FINGER_MAX_MM 1000.0

/* all != 0: `synthesize --help` (every sub-command); 0: finger/evaluate --help (only what
 * they take; path has its own help). */
static void help(int all) {
  printf(
      "Usage: pamfinger synthesize finger   (--finger P,M,D | --finger-set FILE.csv:ROW)\n"
      "                                     [--base P.ini] [--placement lateral|sagittal]\n"
      "                                     --out LINKAGE.ini [--input-out MAPPED.csv]\n"
      "                                     [--report DIR] [--summary S.csv]\n"
      "       pamfinger synthesize evaluate --params P.ini (--finger ... | --finger-set ...)\n"
      "                                     [--report DIR] [--summary S.csv]\n");
  if (all)
    printf("       pamfinger synthesize path     --points PTS.csv [--timing prescribed|free]\n"
           "                                     [--closed] [--report DIR] [--summary S.csv]\n");
  printf(
      "\n"
      "finger designs a linkage that renders force: every constraint is a margin computed with\n"
      "the plant model (muscle, spring, valve and controller from --base), the design must\n"
      "track the paper's free motion mapped onto its working range at least as well as the\n"
      "base device tracks its own (checked by a closed-loop simulation), and the swept angle\n"
      "is maximised. It writes LINKAGE.ini and the mapped input (MAPPED.csv, default\n"
      "LINKAGE_input.csv) so that `pamfinger simulate --params LINKAGE.ini --input MAPPED.csv`\n"
      "reproduces that check. With no feasible design it writes the least violating one,\n"
      "marked INFEASIBLE, with the single relaxation that makes one feasible, and exits 1.\n"
      "evaluate computes the same margins for an existing design; an infeasible one (an\n"
      "enforced margin < 0) has its printout, summary (feasible,0) and report written and\n"
      "exits 1, naming the worst violated constraint: exit 0 means the design does its job.\n\n"
      "finger/evaluate options (see docs/synthesis.md):\n"
      "  --finger P,M,D        phalanx lengths in mm (proximal, middle, distal incl. pulp),\n"
      "                        each in (0, 1000)\n"
      "  --finger-set F:ROW    a row of datasets/fingers.csv, e.g. datasets/fingers.csv:index_p95\n"
      "  --base P.ini          parameters that are not designed (default: Table 1); its linkage\n"
      "                        is the reference device of the tracking target\n"
      "  --set K=V             override a base parameter (repeatable)\n"
      "  --placement lateral|sagittal  lateral (default): links in a plane beside the finger,\n"
      "                        only the holder P meets it; sagittal: links in the finger's plane,\n"
      "                        no link may touch a phalanx (interference enforced)\n"
      "  --hand-plane DEG:MM   moving link points q keep cos(DEG) q_x + sin(DEG) q_y >= MM\n"
      "                        (default 0:0: nothing behind the MCP plane, where the hand is)\n"
      "  --posture-band A:B:C:D  keep the implied posture in MCP A..B and PIP C..D deg\n"
      "                        (off by default; e.g. 0:90:0:80)\n"
      "  --rmse-target N       tracking target, RMSE of F - F_ref in N (default: the base\n"
      "                        device's RMSE on its own scenario)\n"
      "  --objective range|path  range (default): maximise the angle P sweeps about O;\n"
      "                        path: follow PIP = k MCP (--pip-ratio k, --mcp-range a:b deg)\n"
      "  --seed S  --popsize N  --generations N   differential evolution (defaults 1, 60, 120)\n"
      "  --bound KEY=LO:HI     design bound with units, e.g. l1=30mm:90mm, alpha_min=0deg:40deg\n"
      "                        (keys l1 l2 h2 d2 l4 h0 hx1 alpha_min alpha_span)\n"
      "  --margin MM           P inside W by at least MM (default 2)\n"
      "  --min-sweep DEG       minimum swept angle (default 40)\n"
      "  --mu-range A:B        transmission window in deg (default 30:150)\n"
      "  --force-req N         required peak fingertip force at --p-max (default 10)\n"
      "  --p-max KPA           muscle gauge pressure available (default K_V*V_max)\n"
      "  --dir-max DEG         force direction within DEG of P's path (default 45)\n"
      "  --coupler-min MM      minimum coupler diagonal |A - B| (default 5)\n"
      "  --kf-min X            minimum force ratio kF = dF/dF_x (default 0.05)\n"
      "  --finger-radius MM    sagittal: phalanges are capsules of this radius (default 8)\n"
      "  --interference-clearance MM  sagittal: gap link - finger surface (default 2)\n"
      "  --hinge-exempt MM     rocker and tendon checked from MM away from O on (default 20)\n"
      "  --pad MM              fingertip pad: last MM of the coupler before P, exempt (default 15)\n"
      "  --dorsal-rule side|off  side-of-line rule (default off: reported, not enforced)\n"
      "  --dorsal-clearance MM clearance of that rule (default 5); given alone it enables it\n"
      "  -q, --quiet   -v, --verbose   -h, --help\n");
  if (all) printf("path options: see 'pamfinger synthesize path --help'\n");
  printf("Exit status: 0 success, 1 failure (infeasible, bad data), 2 usage error.\n");
}

/* ---------------------------------------------------------------- summary */

static void sum_design(cli_summary *s, const pf_params *p, const pf_syn_eval *ev) {
  static const char *const nm[] = {"l1", "l2", "h2", "d2", "l4", "h0", "hx1", "l5max"};
  const double v[] = {p->linkage.l1, p->linkage.l2, p->linkage.h2, p->linkage.d2,
                      p->linkage.l4, p->linkage.h0, p->linkage.hx1, p->linkage.l5max};
  for (int i = 0; i < 8; i++) cli_summary_add(s, nm[i], v[i] * 1e3, "mm");
  cli_summary_add(s, "alpha_min", p->linkage.alpha_min / PF_RAD_PER_DEG, "deg");
  cli_summary_add(s, "alpha_max", p->linkage.alpha_max / PF_RAD_PER_DEG, "deg");
  /* fewer assembled than samples: the empty cells below are "not computed", see report */
  cli_summary_add(s, "samples", ev->n, "");
  cli_summary_add(s, "assembled_samples", ev->nassembled, "");
  cli_summary_add(s, "sweep", ev->sweep_rad / PF_RAD_PER_DEG, "deg");
  if (isfinite(ev->path_rms_m)) cli_summary_add(s, "path_rms", ev->path_rms_m * 1e3, "mm");
  cli_summary_add(s, "absP_max", ev->absP_max * 1e3, "mm");
  cli_summary_add(s, "reach", ev->reach_m * 1e3, "mm");
  cli_summary_add(s, "kF_min", ev->kF_min, "");
  cli_summary_add(s, "kF_max", ev->kF_max, "");
  cli_summary_add(s, "loop_gain_min", ev->gain_min, "");
  cli_summary_add(s, "tendon_travel", ev->travel_m * 1e3, "mm");
  cli_summary_add(s, "rmse_predicted", ev->rmse_pred_N, "N");
  cli_summary_add(s, "rmse_target", ev->rmse_target_N, "N");
  for (int k = 0; k < PF_SYN_NCON; k++) {
    char n[48];
    snprintf(n, sizeof n, "margin.%s", pf_syn_con_name(k));
    cli_summary_add(s, n, ev->margin[k] / pf_syn_con_scale(k), pf_syn_con_unit(k));
  }
  for (int k = 0; k < PF_SYN_NCON; k++) {
    char n[48];
    snprintf(n, sizeof n, "enforced.%s", pf_syn_con_name(k));
    cli_summary_add(s, n, ev->enforced[k], "");
  }
  cli_summary_add(s, "feasible", ev->feasible, "");
}

/* ---------------------------------------------------------------- parsing helpers */

/* One bound of --bound KEY=LO:HI through the model's unit parser (that of --set and the
 * parameter files, so "30mm" and "0.03 m" mean the same everywhere). A unit is required:
 * a bare number is SI in --set but was millimetres here once, so it is refused rather
 * than guessed. */
static int parse_bound_value(const cli_ctx *c, const char *arg, int angle, const char *text,
                             double *out) {
  const int idx = pf_param_index(angle ? "linkage.alpha_min" : "linkage.l1");
  int has_unit = 0;
  pf_error e;
  if (pf_param_parse_quantity(idx, NULL, text, out, &has_unit, &e) != PF_OK)
    return cli_usage_error(c, "--bound %s: '%s': %s", arg, text, e.msg);
  if (!has_unit)
    return cli_usage_error(c, "--bound %s: '%s' has no unit; give one (%s), e.g. %s", arg, text,
                           angle ? "deg or rad" : "mm, cm or m",
                           angle ? "alpha_min=0deg:40deg" : "l1=30mm:90mm");
  return CLI_OK;
}

static int parse_bound(const cli_ctx *c, pf_syn_problem *pr, const char *arg) {
  char buf[128];
  snprintf(buf, sizeof buf, "%s", arg);
  char *eq = strchr(buf, '='), *col = eq ? strchr(eq, ':') : NULL;
  if (!eq || !col) return cli_usage_error(c, "--bound %s: expected KEY=LO:HI", arg);
  *eq = 0;
  *col = 0;
  int i = pf_syn_var_index(buf);
  if (i < 0) return cli_usage_error(c, "--bound: unknown design variable '%s' (l1 l2 h2 d2 l4 h0 hx1 alpha_min alpha_span)", buf);
  int ang = i >= PF_SYN_AMIN;
  double lo, hi;
  if (parse_bound_value(c, arg, ang, eq + 1, &lo) || parse_bound_value(c, arg, ang, col + 1, &hi))
    return CLI_USAGE;
  if (lo > hi) return cli_usage_error(c, "--bound %s: LO > HI", arg);
  /* the bounds must lie in the physical domain of the variable (the model's table range;
   * alpha_span: a positive angle up to a full turn) */
  if (i == PF_SYN_ASPAN) {
    if (!(lo > 0 && hi <= 2 * PF_PI))
      return cli_usage_error(c, "--bound %s: alpha_span must lie in (0, 360] deg", arg);
  } else {
    char name[160];
    snprintf(name, sizeof name, "linkage.%.128s", buf);
    const int pi = pf_param_index(name);
    pf_params tp;
    pf_error e;
    pf_default_params(&tp);
    if (pi >= 0 && (pf_param_set(&tp, pi, lo, &e) != PF_OK || pf_param_set(&tp, pi, hi, &e) != PF_OK))
      return cli_usage_error(c, "--bound %s: %s", arg, e.msg);
  }
  pr->lb[i] = lo;
  pr->ub[i] = hi;
  return CLI_OK;
}

/* --finger-set FILE:ROW through the model's CSV table reader (libcsv: BOM, quotes, long
 * lines, comments; duplicated columns, ragged rows and directories are errors). */
static int read_finger_set(const cli_ctx *c, const char *spec, pf_finger *f, char *label, size_t ll) {
  const char *colon = strrchr(spec, ':');
  if (!colon || !colon[1] || colon == spec) return cli_usage_error(c, "--finger-set %s: expected FILE.csv:ROW", spec);
  char *path = malloc((size_t)(colon - spec) + 1);
  if (!path) return cli_error(c, "out of memory");
  memcpy(path, spec, (size_t)(colon - spec));
  path[colon - spec] = '\0';
  const char *row = colon + 1;
  pf_csv_table t;
  pf_error err;
  int rc = CLI_OK;
  if (pf_csv_table_read(path, &t, &err) != PF_OK) {
    rc = cli_error(c, "--finger-set: %s", err.msg);
    goto out;
  }
  static const char *const need[3] = {"proximal_mm", "middle_mm", "distal_mm"};
  int col[3];
  for (int k = 0; k < 3; k++)
    if ((col[k] = pf_csv_table_col(&t, need[k])) < 0) {
      rc = cli_error(c, "%s: the header needs the columns proximal_mm, middle_mm, distal_mm (no %s)", path, need[k]);
      goto out;
    }
  size_t hit = t.nrow;
  for (size_t i = 0; i < t.nrow; i++) {
    if (strcmp(pf_csv_table_cell(&t, i, 0), row) != 0) continue;
    if (hit < t.nrow) {
      rc = cli_error(c, "%s:%d: row '%s' appears twice (also line %d)", path, t.line[i], row, t.line[hit]);
      goto out;
    }
    hit = i;
  }
  if (hit == t.nrow) {
    rc = cli_error(c, "%s: no row named '%s' (first column)", path, row);
    goto out;
  }
  double v[3];
  for (int k = 0; k < 3; k++) {
    if (pf_csv_table_number(&t, hit, col[k], &v[k], &err) != PF_OK) {
      rc = cli_error(c, "%s", err.msg);
      goto out;
    }
    if (!(v[k] > 0 && v[k] < FINGER_MAX_MM)) {
      rc = cli_error(c, "%s:%d:%d: %s = %g of row '%s' must be in (0, %g) mm", path, t.line[hit], col[k] + 1,
                     need[k], v[k], row, FINGER_MAX_MM);
      goto out;
    }
  }
  f->L_p = v[0] * 1e-3;
  f->L_m = v[1] * 1e-3;
  f->L_d = v[2] * 1e-3;
  snprintf(label, ll, "%s (%.2f/%.2f/%.2f mm)", row, f->L_p * 1e3, f->L_m * 1e3, f->L_d * 1e3);
out:
  pf_csv_table_free(&t);
  free(path);
  return rc;
}

static int progress_cb(int done, int total, long evals, void *user) {
  cli_progress_show(user, done, total, "%ld evaluations", evals);
  return cli_interrupted(); /* SIGINT/SIGTERM: stop */
}

/* One "name value" line of the printout; "n/a" when the value could not be computed
 * (NaN: the linkage does not assemble there, see pf_syn_eval), never 0 or "nan". */
static void print_row(const char *name, int ok, const char *fmt, ...) PF_REPORT_PRINTF(3, 4);
static void print_row(const char *name, int ok, const char *fmt, ...) {
  printf("%-18s ", name);
  if (!ok) {
    puts("n/a");
    return;
  }
  va_list ap;
  va_start(ap, fmt);
  vprintf(fmt, ap);
  va_end(ap);
  putchar('\n');
}

static void print_eval(const cli_ctx *c, const pf_params *p, const pf_syn_eval *ev) {
  if (c->quiet) return;
  const double a0 = p->linkage.alpha_min / PF_RAD_PER_DEG, a1 = p->linkage.alpha_max / PF_RAD_PER_DEG;
  printf("alpha_range_deg    %.3f %.3f\n", a0, a1);
  printf("assembled          %d of %d samples%s\n", ev->nassembled, ev->n,
         ev->nassembled == ev->n ? ""
         : ev->nassembled == 0   ? " (the linkage does not assemble: n/a = not computed)"
                                 : " (figures cover the assembled samples; n/a = not computed)");
  print_row("sweep_deg", isfinite(ev->sweep_rad), "%.4f", ev->sweep_rad / PF_RAD_PER_DEG);
  print_row("absP_mm", isfinite(ev->absP_min), "%.3f %.3f (reach %.3f)", ev->absP_min * 1e3,
            ev->absP_max * 1e3, ev->reach_m * 1e3);
  if (isfinite(ev->path_rms_m)) printf("path_rms_mm        %.4f\n", ev->path_rms_m * 1e3);
  print_row("kF", isfinite(ev->kF_min), "%.4f %.4f", ev->kF_min, ev->kF_max);
  print_row("loop_gain", isfinite(ev->gain_min), "%.3f %.3f", ev->gain_min, ev->gain_max);
  print_row("tendon_travel_mm", isfinite(ev->travel_m), "%.3f", ev->travel_m * 1e3);
  if (isfinite(ev->rmse_pred_N))
    printf("rmse_predicted_N   %.4f (target %.4f)\n", ev->rmse_pred_N, ev->rmse_target_N);
  else
    printf("rmse_predicted_N   n/a (target %.4f)\n", ev->rmse_target_N);
  for (int k = 0; k < PF_SYN_NCON; k++) {
    char v[32] = "n/a";
    const int have = isfinite(ev->margin[k]);
    if (have) snprintf(v, sizeof v, "%.4g", ev->margin[k] / pf_syn_con_scale(k));
    printf("margin.%-14s %10s %-6s %s\n", pf_syn_con_name(k), v, pf_syn_con_unit(k),
           !have ? (ev->enforced[k] ? "not computed (counts as violated)" : "not computed (not enforced)")
           : !ev->enforced[k] ? (ev->margin[k] >= 0 ? "ok (not enforced)" : "violated (not enforced)")
           : ev->margin[k] >= 0 ? "ok" : "VIOLATED");
  }
  print_row("interference_at", ev->interf_seg >= 0,
            "%s vs %s phalanx, alpha_1 %.2f deg, q_m %.2f deg, q_p %.2f deg",
            pf_syn_link_name(ev->interf_seg), pf_syn_phalanx_name(ev->interf_phal),
            ev->interf_a1 / PF_RAD_PER_DEG, ev->interf_qm / PF_RAD_PER_DEG, ev->interf_qp / PF_RAD_PER_DEG);
  printf("feasible           %s\n", ev->feasible ? "yes" : "no");
}

/* ---------------------------------------------------------------- finger / evaluate */

/* Everything the finger and evaluate sub-commands read from the command line. */
typedef struct syn_args {
  const char *fspec, *fset, *base, *out, *inout, *rep, *sum;
  cli_sets sets;
  const char *bounds[32];
  int mode; /* 0 finger, 1 evaluate */
  int nb, objective, placement, drule, band;
  double margin, minsw, freq, pmax, dclear, k, mu0, mu1, q0, q1, frad, iclear, pad, hex;
  double hand_deg, hand_mm, band_v[4], rmse, dirmax, cmin, kfmin;
  pf_syn_options o;
} syn_args;

/* "A:B" in deg with A < B, each in [lo, hi], into *a, *b. */
static int parse_range(const cli_ctx *c, const char *opt, const char *t, double lo, double hi, double *a,
                       double *b) {
  double v[2];
  const int r = cli_parse_numbers(c, opt, t, ':', 2, "A:B in deg with A < B", lo, hi, CLI_ASCENDING_PAIRS, v);
  if (r == CLI_OK) *a = v[0], *b = v[1];
  return r;
}

/* Option parsing (getopt_long over argv already shifted past the sub-command). */
static int parse_syn_args(cli_ctx *c, int argc, char **argv, syn_args *a) {
  static const struct option opts[] = {
      {"finger", 1, 0, 'f'}, {"finger-set", 1, 0, 'F'}, {"base", 1, 0, 'b'}, {"params", 1, 0, 'p'},
      {"set", 1, 0, 'x'}, {"objective", 1, 0, 'O'}, {"seed", 1, 0, 's'}, {"popsize", 1, 0, 'n'},
      {"generations", 1, 0, 'g'}, {"bound", 1, 0, 'B'}, {"margin", 1, 0, 'M'},
      {"min-sweep", 1, 0, 'W'}, {"mu-range", 1, 0, 'U'}, {"force-req", 1, 0, 'R'},
      {"p-max", 1, 0, 'X'}, {"dorsal-clearance", 1, 0, 'D'}, {"pip-ratio", 1, 0, 'k'},
      {"mcp-range", 1, 0, 'Q'}, {"out", 1, 0, 'o'}, {"input-out", 1, 0, 'N'},
      {"report", 1, 0, 'r'}, {"summary", 1, 0, 'S'}, CLI_OPTS_QUIET_VERBOSE_HELP,
      {"finger-radius", 1, 0, 'G'},
      {"interference-clearance", 1, 0, 'I'}, {"placement", 1, 0, 'L'}, {"pad", 1, 0, 'A'},
      {"dorsal-rule", 1, 0, 'd'}, {"hinge-exempt", 1, 0, 'H'}, {"hand-plane", 1, 0, 'P'},
      {"posture-band", 1, 0, 'Y'}, {"rmse-target", 1, 0, 'T'}, {"dir-max", 1, 0, 'Z'},
      {"coupler-min", 1, 0, 'C'}, {"kf-min", 1, 0, 'K'}, {0, 0, 0, 0}};
  const double inf = HUGE_VAL;
  int r = CLI_OK;
  cli_getopt g;
  cli_getopt_init(&g, c, argc, argv, opts);
  for (int ch; r == CLI_OK && (ch = cli_getopt_next(&g)) != CLI_GETOPT_END;) {
    switch (ch) {
    case 'f': r = cli_once(c, &a->fspec, opts, ch); break;
    case 'F': r = cli_once(c, &a->fset, opts, ch); break;
    case 'b': case 'p': r = cli_once(c, &a->base, opts, ch); break;
    case 'x': r = cli_sets_add(c, &a->sets, optarg); break;
    case 'O':
      if (!strcmp(optarg, "range")) a->objective = PF_SYN_OBJ_RANGE;
      else if (!strcmp(optarg, "path")) a->objective = PF_SYN_OBJ_PATH;
      else r = cli_usage_error(c, "--objective must be range or path");
      break;
    case 'L':
      if (!strcmp(optarg, "lateral")) a->placement = PF_SYN_PLACE_LATERAL;
      else if (!strcmp(optarg, "sagittal")) a->placement = PF_SYN_PLACE_SAGITTAL;
      else r = cli_usage_error(c, "--placement must be lateral or sagittal");
      break;
    case 's': r = cli_parse_seed(c, "--seed", optarg, &a->o.seed); break;
    case 'n': r = cli_parse_int(c, "--popsize", optarg, 5, 100000, &a->o.popsize); break;
    case 'g': r = cli_parse_int(c, "--generations", optarg, 0, 1000000, &a->o.generations); break;
    case 'B': if (a->nb < 32) a->bounds[a->nb++] = optarg; else r = cli_usage_error(c, "too many --bound"); break;
    case 'M': r = cli_parse_double(c, "--margin", optarg, 0, 100, 0, &a->margin); break;
    case 'W': r = cli_parse_double(c, "--min-sweep", optarg, 0, 360, 0, &a->minsw); break;
    case 'R': r = cli_parse_double(c, "--force-req", optarg, 0, 1e3, CLI_OPEN_LO, &a->freq); break;
    case 'X': r = cli_parse_double(c, "--p-max", optarg, 0, 1e5, CLI_OPEN_LO, &a->pmax); break;
    case 'D': r = cli_parse_double(c, "--dorsal-clearance", optarg, 0, 100, 0, &a->dclear); break;
    case 'G': r = cli_parse_double(c, "--finger-radius", optarg, 0, 50, 0, &a->frad); break;
    case 'I': r = cli_parse_double(c, "--interference-clearance", optarg, 0, 100, 0, &a->iclear); break;
    case 'A': r = cli_parse_double(c, "--pad", optarg, 0, 200, 0, &a->pad); break;
    case 'H': r = cli_parse_double(c, "--hinge-exempt", optarg, 0, 200, 0, &a->hex); break;
    case 'P': { /* an angle and an offset: no order between them (0:0 is the default) */
      double v[2];
      r = cli_parse_numbers(c, "--hand-plane", optarg, ':', 2, "DEG:MM", -inf, inf, 0, v);
      a->hand_deg = v[0], a->hand_mm = v[1];
    } break;
    case 'Y':
      r = cli_parse_numbers(c, "--posture-band", optarg, ':', 4, "QM0:QM1:QP0:QP1 in deg with QM0 < QM1 and "
                            "QP0 < QP1", -180, 180, CLI_ASCENDING_PAIRS, a->band_v);
      a->band = 1;
      break;
    case 'T': r = cli_parse_double(c, "--rmse-target", optarg, 0, 1e3, CLI_OPEN_LO, &a->rmse); break;
    case 'Z': r = cli_parse_double(c, "--dir-max", optarg, 0, 180, CLI_OPEN_LO, &a->dirmax); break;
    case 'C': r = cli_parse_double(c, "--coupler-min", optarg, 0, 1e3, 0, &a->cmin); break;
    case 'K': r = cli_parse_double(c, "--kf-min", optarg, -inf, inf, 0, &a->kfmin); break;
    case 'd':
      if (!strcmp(optarg, "side")) a->drule = PF_SYN_DORSAL_SIDE;
      else if (!strcmp(optarg, "off")) a->drule = PF_SYN_DORSAL_OFF;
      else r = cli_usage_error(c, "--dorsal-rule must be side or off");
      break;
    case 'k': r = cli_parse_double(c, "--pip-ratio", optarg, 0, 10, 0, &a->k); break;
    case 'U': r = parse_range(c, "--mu-range", optarg, 0, 180, &a->mu0, &a->mu1); break;
    case 'Q': r = parse_range(c, "--mcp-range", optarg, -180, 180, &a->q0, &a->q1); break;
    case 'o': r = cli_once(c, &a->out, opts, ch); break;
    case 'N': r = cli_once(c, &a->inout, opts, ch); break;
    case 'r': r = cli_once(c, &a->rep, opts, ch); break;
    case 'S': r = cli_once(c, &a->sum, opts, ch); break;
    }
  }
  if (r != CLI_OK) return r;
  if (g.help) help(0);
  if (g.help || g.rc) return g.help ? -1 : g.rc;
  /* options the sub-command would ignore are refused */
  if (a->mode == 1 &&
      cli_no_effect(&g, "out,input-out,seed,popsize,generations,bound",
                    " with synthesize evaluate (it evaluates the linkage of --params and writes no "
                    "linkage file; it is read by synthesize finger)"))
    return CLI_USAGE;
  if (a->objective != PF_SYN_OBJ_PATH &&
      cli_no_effect(&g, "pip-ratio,mcp-range", " without --objective path (it sets the target path)"))
    return CLI_USAGE;
  return CLI_OK;
}

/* The finger of the command line; label describes it. */
static int syn_finger(cli_ctx *c, const syn_args *a, pf_finger *fg, char *label, size_t ll) {
  pf_finger_default(fg);
  if (a->fspec) {
    double v[3]; /* the range of --finger-set */
    if (cli_parse_numbers(c, "--finger", a->fspec, ',', 3, "three lengths P,M,D in mm, e.g. 40,25,20", 0,
                          FINGER_MAX_MM, CLI_OPEN_LO | CLI_OPEN_HI, v) != CLI_OK)
      return CLI_USAGE;
    fg->L_p = v[0] * 1e-3;
    fg->L_m = v[1] * 1e-3;
    fg->L_d = v[2] * 1e-3;
    snprintf(label, ll, "%.2f/%.2f/%.2f mm", v[0], v[1], v[2]);
  } else {
    const int r = read_finger_set(c, a->fset, fg, label, ll); /* 2 for a malformed spec */
    if (r != CLI_OK) return r;
  }
  pf_error err;
  if (pf_finger_check(fg, &err)) return cli_error(c, "%s", err.msg);
  return CLI_OK;
}

/* The problem: defaults for the finger and base, then the options. */
static int syn_problem(cli_ctx *c, const syn_args *a, const pf_finger *fg, const pf_params *bp,
                       pf_syn_problem *pr) {
  pf_syn_problem_default(pr, fg, bp);
  pr->objective = a->objective;
  pr->placement = a->placement;
  for (int i = 0; i < a->nb; i++) if (parse_bound(c, pr, a->bounds[i]) != CLI_OK) return CLI_USAGE;
  if (isfinite(a->margin)) pr->ws_margin_m = a->margin * 1e-3;
  if (isfinite(a->minsw)) pr->min_sweep_rad = a->minsw * PF_RAD_PER_DEG;
  if (isfinite(a->freq)) pr->F_req_N = a->freq;
  if (isfinite(a->pmax)) pr->p_max_Pa = a->pmax * 1e3;
  if (isfinite(a->dclear)) pr->dorsal_clear_m = a->dclear * 1e-3;
  /* an explicit --dorsal-clearance asks for the side rule unless --dorsal-rule says otherwise */
  if (a->drule >= 0) pr->dorsal_rule = a->drule;
  else if (isfinite(a->dclear)) pr->dorsal_rule = PF_SYN_DORSAL_SIDE;
  if (isfinite(a->frad)) pr->finger_radius_m = a->frad * 1e-3;
  if (isfinite(a->iclear)) pr->interf_clear_m = a->iclear * 1e-3;
  if (isfinite(a->pad)) pr->pad_m = a->pad * 1e-3;
  if (isfinite(a->hex)) pr->hinge_exempt_m = a->hex * 1e-3;
  if (isfinite(a->hand_deg)) { pr->hand_angle_rad = a->hand_deg * PF_RAD_PER_DEG; pr->hand_offset_m = a->hand_mm * 1e-3; }
  if (a->band) {
    pr->band_on = 1;
    pr->band_qm[0] = a->band_v[0] * PF_RAD_PER_DEG; pr->band_qm[1] = a->band_v[1] * PF_RAD_PER_DEG;
    pr->band_qp[0] = a->band_v[2] * PF_RAD_PER_DEG; pr->band_qp[1] = a->band_v[3] * PF_RAD_PER_DEG;
  }
  if (isfinite(a->rmse)) pr->rmse_target_N = a->rmse;
  if (isfinite(a->dirmax)) pr->dir_max_rad = a->dirmax * PF_RAD_PER_DEG;
  if (isfinite(a->cmin)) pr->coupler_min_m = a->cmin * 1e-3;
  if (isfinite(a->kfmin)) pr->kF_min = a->kfmin;
  if (isfinite(a->k)) pr->path_k = a->k;
  if (isfinite(a->mu0)) { pr->mu_min_rad = a->mu0 * PF_RAD_PER_DEG; pr->mu_max_rad = a->mu1 * PF_RAD_PER_DEG; }
  if (isfinite(a->q0)) { pr->path_qm0 = a->q0 * PF_RAD_PER_DEG; pr->path_qm1 = a->q1 * PF_RAD_PER_DEG; }
  return CLI_OK;
}

/* MAPPED.csv: the mapped reference input with the object in its header comments. */
typedef struct mapped_csv {
  const pf_params *base, *p;
} mapped_csv;

static int mapped_writer(FILE *f, void *u) {
  const mapped_csv *m = u;
  double *t = malloc(sizeof(double) * PF_SYN_REF_N), *a = malloc(sizeof(double) * PF_SYN_REF_N);
  int st = t && a && pf_syn_mapped_input(m->base, m->p, t, a, NULL) == PF_OK ? PF_OK : PF_ERR_NOMEM;
  if (!st) {
    fprintf(f, "# pamfinger synthesize: the reference free motion mapped onto the working range "
               "%.6f..%.6f deg (docs/synthesis.md)\n",
            m->p->linkage.alpha_min / PF_RAD_PER_DEG, m->p->linkage.alpha_max / PF_RAD_PER_DEG);
    char x[32], y[32]; /* shortest exact numbers, as every CSV pamfinger writes */
    pf_format_double(m->p->object.alpha_contact, x, sizeof x);
    pf_format_double(m->p->object.K_obj, y, sizeof y);
    fprintf(f, "# alpha_contact = %s rad\n# K_obj = %s N/rad\n", x, y);
    fprintf(f, "time_s,alpha1_rad\n");
    for (int i = 0; i < PF_SYN_REF_N; i++) {
      pf_format_double(t[i], x, sizeof x);
      pf_format_double(a[i], y, sizeof y);
      fprintf(f, "%s,%s\n", x, y);
    }
  }
  free(t);
  free(a);
  return st ? st : ferror(f) ? PF_ERR_IO : PF_OK;
}

static int run_evaluate(cli_ctx *c, const syn_args *a, const pf_syn_problem *pr,
                        const pf_params *bp, const char *label) {
  pf_error err;
  pf_syn_eval ev;
  if (pf_syn_evaluate(pr, bp, 0, NULL, &ev, &err)) return cli_error(c, "%s", err.msg);
  pf_outset *os = cli_outputs_begin(c);
  if (!os) return CLI_FAIL;
  const char *sum_st = NULL, *rep_st = NULL;
  int rc = CLI_FAIL;
  if (cli_outputs_input(c, os, "--params", a->base) != CLI_OK) goto done;
  if (a->sum && !(sum_st = cli_outputs_file(c, os, "--summary", a->sum))) goto done;
  if (a->rep && !(rep_st = cli_outputs_dir(c, os, "--report", a->rep))) goto done;
  if (!c->quiet) printf("finger             %s\nplacement          %s\n", label, pf_syn_placement_name(pr->placement));
  print_eval(c, bp, &ev);
  cli_summary *s = calloc(1, sizeof *s);
  if (!s) { cli_error(c, "out of memory"); goto done; }
  sum_design(s, bp, &ev);
  int w = sum_st ? pf_write_atomic(sum_st, cli_summary_writer, s, &err) : PF_OK;
  free(s);
  if (w) { cli_output_error(c, os, "--summary", a->sum, &err); goto done; }
  if (rep_st) {
    char title[256];
    snprintf(title, sizeof title, "Evaluation of %s for finger %s", a->base, label);
    if (pf_syn_write_report(rep_st, pr, bp, NULL, title, label, NULL, &err)) {
      cli_output_error(c, os, "--report", a->rep, &err);
      goto done;
    }
  }
  /* an infeasible design is a failed check, as an unconverged fit is for identify: its
   * margins (summary, report) are the answer and are kept, but the exit status is 1 */
  rc = cli_outputs_end(c, os, CLI_OK);
  os = NULL;
  if (rc == CLI_OK && a->rep) cli_wrote(c, a->rep, "report.md", NULL);
  if (rc == CLI_OK && !ev.feasible)
    rc = cli_error(c, "the design is INFEASIBLE: it violates constraint '%s' (margin %.4g %s)%s",
                   pf_syn_con_name(ev.worst), ev.margin[ev.worst] / pf_syn_con_scale(ev.worst),
                   pf_syn_con_unit(ev.worst),
                   ev.nassembled == 0 ? "; it does not assemble anywhere in its working range, so "
                                        "nothing that needs a pose was computed (n/a)"
                   : ev.nassembled < ev.n ? "; it assembles only at part of its working range: "
                                            "figures cover that part, the tracking prediction is n/a"
                                          : "");
done:
  if (os) rc = cli_outputs_end(c, os, rc);
  return rc;
}

static void print_result(const cli_ctx *c, const pf_syn_result *res, const char *label,
                         const pf_syn_problem *pr) {
  if (c->quiet) return;
  printf("finger             %s\nplacement          %s\nalgorithm          %s\n", label,
         pf_syn_placement_name(pr->placement), res->algorithm);
  for (int i = 0; i < PF_SYN_NVAR; i++)
    printf("%-18s %.4f %s%s\n", pf_syn_var_name(i), res->x[i] / pf_syn_var_scale(i),
           pf_syn_var_unit(i), res->on_bound[i] < 0 ? "  (on its lower bound)"
                               : res->on_bound[i] > 0 ? "  (on its upper bound)" : "");
  printf("l5max              %.4f mm\n", res->params.linkage.l5max * 1e3);
  print_eval(c, &res->params, &res->eval);
  printf("rmse_simulated_N   %.4f (target %.4f): %s\n", res->rmse_sim_N, res->rmse_target_N,
         res->tracks ? "tracks" : "does NOT track");
  printf("evaluations        %ld\ncpu_time_s         %.3f\nwall_time_s        %.3f\n",
         res->evaluations, res->cpu_s, res->wall_s);
}

/* Writes LINKAGE.ini, MAPPED.csv, the summary and the report into their stages. */
static int write_finger_outputs(cli_ctx *c, const pf_outset *os, const syn_args *a, const pf_syn_problem *pr,
                                const pf_syn_result *res, int feasible, const char *label,
                                const char *const st[4], const char *inout) {
  const char *out = a->out;
  pf_error err;
  char adv[256], hdr[3072];
  pf_syn_relax_text(res, adv, sizeof adv);
  snprintf(hdr, sizeof hdr,
           "pamfinger synthesize finger: linkage for finger %s (%s placement)%s\n%s\n"
           "sweep %.3f deg over alpha_1 %.3f..%.3f deg; tracking RMSE %.4f N simulated on %s "
           "(target %.4f N)\nthe object (K_obj, alpha_contact) is the reference one mapped onto "
           "this working range%s%s",
           label, pf_syn_placement_name(pr->placement), feasible ? "" : "\nINFEASIBLE: the least violating design, see the report",
           res->algorithm, res->eval.sweep_rad / PF_RAD_PER_DEG, res->params.linkage.alpha_min / PF_RAD_PER_DEG,
           res->params.linkage.alpha_max / PF_RAD_PER_DEG, res->rmse_sim_N, inout, res->rmse_target_N,
           adv[0] ? "\n" : "", adv);
  if (pf_params_save(st[0], &res->params, hdr, &err)) return cli_output_error(c, os, "--out", out, &err);
  mapped_csv mc = {&pr->base, &res->params};
  if (pf_write_atomic(st[1], mapped_writer, &mc, &err)) return cli_output_error(c, os, "--input-out", inout, &err);
  if (st[2]) {
    cli_summary *s = calloc(1, sizeof *s);
    if (!s) return cli_error(c, "out of memory");
    sum_design(s, &res->params, &res->eval);
    cli_summary_add(s, "rmse_simulated", res->rmse_sim_N, "N");
    cli_summary_add(s, "tracks", res->tracks, "");
    cli_summary_add(s, "evaluations", (double)res->evaluations, "");
    cli_summary_add(s, "cpu_time", res->cpu_s, "s");
    cli_summary_add(s, "relax.found", res->relax.found, "");
    int w = pf_write_atomic(st[2], cli_summary_writer, s, &err);
    free(s);
    if (w) return cli_output_error(c, os, "--summary", a->sum, &err);
  }
  if (st[3]) {
    char title[256];
    snprintf(title, sizeof title, "Linkage synthesized for finger %s%s", label, feasible ? "" : " (INFEASIBLE)");
    const char *files[2] = {out, inout};
    if (pf_syn_write_report(st[3], pr, &res->params, res, title, label, files, &err))
      return cli_output_error(c, os, "--report", a->rep, &err);
  }
  return CLI_OK;
}

static int run_finger(cli_ctx *c, const syn_args *a, const pf_syn_problem *pr, const char *label) {
  /* the mapped input's name, as long as --out is (never cut) */
  size_t n = strlen(a->inout ? a->inout : a->out);
  char *inout = malloc(n + sizeof "_input.csv");
  if (!inout) return cli_error(c, "out of memory");
  if (a->inout) memcpy(inout, a->inout, n + 1);
  else {
    if (n > 4 && !strcmp(a->out + n - 4, ".ini")) n -= 4;
    memcpy(inout, a->out, n);
    memcpy(inout + n, "_input.csv", sizeof "_input.csv");
  }
  pf_outset *os = cli_outputs_begin(c);
  if (!os) {
    free(inout);
    return CLI_FAIL;
  }
  const char *st[4] = {NULL, NULL, NULL, NULL};
  int rc = CLI_FAIL;
  if (a->base && cli_outputs_input(c, os, "--base", a->base) != CLI_OK) goto done;
  if (!(st[0] = cli_outputs_file(c, os, "--out", a->out))) goto done;
  if (!(st[1] = cli_outputs_file(c, os, "--input-out", inout))) goto done;
  if (a->sum && !(st[2] = cli_outputs_file(c, os, "--summary", a->sum))) goto done;
  if (a->rep && !(st[3] = cli_outputs_dir(c, os, "--report", a->rep))) goto done;
  pf_syn_result *res = calloc(1, sizeof *res);
  if (!res) { cli_error(c, "out of memory"); goto done; }
  pf_error err;
  cli_progress pg = {.c = c, .label = "synthesize: generations"};
  int s = pf_syn_run(pr, &a->o, res, progress_cb, &pg, &err);
  cli_progress_end(&pg);
  if (s && s != PF_ERR_INFEASIBLE) {
    cli_error(c, "%s", err.msg);
  } else {
    print_result(c, res, label, pr);
    rc = write_finger_outputs(c, os, a, pr, res, s == PF_OK, label, st, inout);
    if (rc == CLI_OK && s) {
      cli_error(c, "finger %s: %s (%ld evaluations, %.2f s); the least violating design is "
                   "written, marked INFEASIBLE", label, err.msg, res->evaluations, res->cpu_s);
      int e = cli_outputs_end(c, os, CLI_OK); /* the least violating design is kept */
      os = NULL;
      rc = e == CLI_OK ? CLI_FAIL : e;
    }
  }
  free(res);
done:
  if (os) rc = cli_outputs_end(c, os, rc);
  if (rc == CLI_OK) cli_info(c, "wrote %s and %s", a->out, inout);
  free(inout);
  return rc;
}

int cmd_synthesize(int argc, char **argv, pf_outset *outer) {
  cli_ctx c;
  cli_init(&c, "synthesize", outer);
  if (argc < 2 || !strcmp(argv[1], "--help") || !strcmp(argv[1], "-h")) {
    help(1);
    return argc < 2 ? CLI_USAGE : CLI_OK;
  }
  const char *sub = argv[1];
  int mode = !strcmp(sub, "finger") ? 0 : !strcmp(sub, "evaluate") ? 1 : !strcmp(sub, "path") ? 2 : -1;
  if (mode < 0) return cli_usage_error(&c, "unknown sub-command '%s' (finger, evaluate, path)", sub);
  if (mode == 2) { c.cmd = "synthesize path"; return cli_synth_path(&c, argc - 1, argv + 1); }
  c.cmd = mode ? "synthesize evaluate" : "synthesize finger";
  syn_args a;
  memset(&a, 0, sizeof a);
  a.drule = -1;
  a.objective = PF_SYN_OBJ_RANGE;
  a.placement = PF_SYN_PLACE_LATERAL;
  double *nan_fields[] = {&a.margin, &a.minsw, &a.freq, &a.pmax, &a.dclear, &a.k, &a.mu0, &a.mu1,
                          &a.q0, &a.q1, &a.frad, &a.iclear, &a.pad, &a.hex, &a.hand_deg,
                          &a.hand_mm, &a.rmse, &a.dirmax, &a.cmin, &a.kfmin};
  for (size_t i = 0; i < sizeof nan_fields / sizeof nan_fields[0]; i++) *nan_fields[i] = NAN;
  pf_syn_options_default(&a.o);
  a.mode = mode;
  int r = parse_syn_args(&c, argc - 1, argv + 1, &a);
  if (r < 0) return CLI_OK; /* --help */
  if (r != CLI_OK) return r;
  if (!a.fspec == !a.fset) return cli_usage_error(&c, "give exactly one of --finger P,M,D and --finger-set FILE:ROW");
  if (mode == 0 && !a.out) return cli_usage_error(&c, "--out LINKAGE.ini is required");
  if (mode == 1 && !a.base) return cli_usage_error(&c, "--params P.ini is required");
  char label[160];
  pf_finger fg;
  if ((r = syn_finger(&c, &a, &fg, label, sizeof label)) != CLI_OK) return r;
  pf_params bp;
  pf_param_origins orig;
  if (cli_load_params(&c, a.base, &a.sets, &bp, &orig) != CLI_OK) return CLI_FAIL;
  pf_syn_problem pr;
  if ((r = syn_problem(&c, &a, &fg, &bp, &pr)) != CLI_OK) return r;
  if (mode == 1) {
    /* the evaluated file is also the base (its object is taken as already mapped onto
     * its range); the tracking target is the Table 1 linkage and object with the file's
     * muscle, spring, valve and controller, unless --rmse-target gives one */
    if (!isfinite(pr.rmse_target_N)) {
      pf_params ref = bp, def;
      pf_error err;
      pf_default_params(&def);
      ref.linkage = def.linkage;
      ref.linkage.tendon = bp.linkage.tendon;
      ref.object = def.object;
      if (pf_syn_reference_rmse(&ref, &pr.rmse_target_N, &err))
        return cli_error(&c, "reference device: %s", err.msg);
    }
    return run_evaluate(&c, &a, &pr, &bp, label);
  }
  return run_finger(&c, &a, &pr, label);
}
