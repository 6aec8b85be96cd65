/*
 * cmd_demo.c: `pamfinger demo [--out DIR] [--data DIR]` runs the shipped examples on the
 * shipped data and writes their reports under DIR (default out/): the paper's free-motion
 * scenario and the steps input simulated with Table 1 (out/simulate_*), and, when the
 * front ends are built, an identification on the synthetic recorded runs, a default
 * sensitivity study and a finger synthesis. Each part is the same code path as the
 * corresponding subcommand; out/README.md links the reports.
 */
#define _GNU_SOURCE
#include "cli.h"
#include "pf_file.h"
#include "pf_report.h"

#include <errno.h>
#include <getopt.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

static void help(void) {
  printf("Usage: pamfinger demo [--out DIR] [--data DIR] [--quick]\n\n"
         "Run the shipped examples and write their reports under DIR (default out/):\n"
         "  DIR/simulate_free_motion/  the paper's free-motion scenario with Table 1\n"
         "  DIR/simulate_steps/        the steps input with Table 1\n"
         "  DIR/identify/              fit of E, n_i, zeta, omega_n, C, b to synthetic runs\n"
         "  DIR/design/                a (small-budget) designed identification experiment\n"
         "  DIR/sensitivity/           default sensitivity study (gains and spring preload)\n"
         "  DIR/synthesis/             linkage synthesis for a 95th-percentile index finger\n\n"
         "  --out DIR    output directory (default out)\n"
         "  --data DIR   the shipped datasets directory (default datasets)\n"
         "  --quick      a faster first look (about a third of the time): identification\n"
         "               without the validation run, design without its verification fit and\n"
         "               with one comparison run, a 5 x 5 sensitivity grid instead of 9 x 9,\n"
         "               synthesis with 40 generations instead of 120\n"
         "  -q, --quiet  errors only\n"
         "  -h, --help   this text\n");
}

typedef struct part { const char *name, *dir; int rc; } part;

/* Every path the demo builds, allocated to its length (no fixed buffers: a long --out or
 * --data is used whole, never cut) and freed together at the end. */
typedef struct demo_paths { char *p[40]; int n, nomem; } demo_paths;
static char *dpath(demo_paths *d, const char *fmt, ...) __attribute__((format(printf, 2, 3)));
/* NULL (and d->nomem) when out of memory; the caller checks d->nomem before use. */
static char *dpath(demo_paths *d, const char *fmt, ...) {
  va_list ap;
  va_start(ap, fmt);
  char *s = NULL;
  if (d->n >= (int)(sizeof d->p / sizeof d->p[0]) || vasprintf(&s, fmt, ap) < 0) s = NULL;
  va_end(ap);
  if (!s) d->nomem = 1;
  else d->p[d->n++] = s;
  return s;
}
static void dpaths_free(demo_paths *d) {
  for (int i = 0; i < d->n; i++) free(d->p[i]);
}

/* The index page out/README.md (written atomically: an old index survives a failure). */
typedef struct index_ctx { const char *data; const part *parts; int np, quick; } index_ctx;
static int write_index(FILE *f, void *user) {
  const index_ctx *x = user;
  fprintf(f, "# pamfinger demo\n\nMade by `pamfinger demo%s` from the shipped data in `%s/`.\n\n",
          x->quick ? " --quick" : "", x->data);
  if (x->quick)
    fprintf(f, "A quick first look: the identification has no validation run, the design no "
               "verification fit, the sensitivity grid is 5 x 5 and the synthesis ran 40 "
               "generations. Run `pamfinger demo` without `--quick` for the full examples.\n\n");
  for (int i = 0; i < x->np; i++) {
    if (x->parts[i].rc == 0) fprintf(f, "- [%s](%s/report.md)\n", x->parts[i].name, x->parts[i].dir);
    else fprintf(f, "- %s: FAILED (exit %d)\n", x->parts[i].name, x->parts[i].rc);
  }
  return PF_OK;
}

static int run_cmd(const cli_ctx *c, int (*fn)(int, char **), char **argv) {
  int argc = 0;
  while (argv[argc]) argc++;
  if (!c->quiet) {
    fprintf(stderr, "pamfinger demo: running pamfinger");
    for (int i = 0; i < argc; i++) fprintf(stderr, " %s", argv[i]);
    fputc('\n', stderr);
  }
  return fn(argc, argv);
}

/* Ends argv at the first argument equal to arg and the one before it when that is an
 * option taking arg ("--compare IN"): the optional tail of a part's command line. */
static void cut_at(char **argv, const char *arg) {
  for (int i = 0; argv[i]; i++)
    if (strcmp(argv[i], arg) == 0) {
      argv[i > 0 && argv[i - 1][0] == '-' && arg[0] != '-' ? i - 1 : i] = NULL;
      return;
    }
}

#ifdef PF_HAVE_SENSITIVITY
static int demo_sensitivity(const cli_ctx *c, const char *dir, const char *params, const char *input,
                            int grid_n) {
  if (!c->quiet) fprintf(stderr, "pamfinger demo: sensitivity study on %s -> %s\n", input, dir);
  pf_params p;
  static pf_param_origins o;
  if (cli_load_params(c, params, NULL, &p, &o) != CLI_OK) return CLI_FAIL;
  pf_error err;
  pf_run_data run;
  memset(&run, 0, sizeof run);
  if (cli_read_run(c, input, NULL, NULL, &p, &o, &run) != CLI_OK) return CLI_FAIL;
  int rc = CLI_OK;
  pf_report *r = rc == CLI_OK ? pf_report_create(dir, "Sensitivity of force tracking (demo)", &err) : NULL;
  if (rc == CLI_OK && !r) rc = cli_error(c, "%s", err.msg);
  if (r) {
    pf_report_para(r, "Default study of `pamfinger demo` on `%s` with the paper's parameters: "
                      "local sensitivities of every tracking metric to the controller gains and "
                      "the spring, then the controller.Kp x spring.F_m0 map (%d x %d). The same "
                      "studies, and Morris and Sobol analyses, are available with `pamfinger "
                      "sensitivity`.",
                   input, grid_n, grid_n);
    rc = cli_sensitivity_demo(c, r, 2, &p, &run, input, grid_n);
    if (rc == CLI_OK) {
      if (pf_report_close(r, &err) != PF_OK) rc = cli_error(c, "%s", err.msg);
    } else {
      pf_report_abort(r);
    }
  }
  pf_run_free(&run);
  return rc;
}
#endif

int cmd_demo(int argc, char **argv) {
  cli_ctx c;
  cli_init(&c, "demo");
  const char *out = "out", *data = "datasets";
  int quick = 0;
  static const struct option opts[] = {{"out", required_argument, 0, 'o'},
                                       {"data", required_argument, 0, 'd'},
                                       {"quick", no_argument, 0, 'Q'},
                                       {"quiet", no_argument, 0, 'q'},
                                       {"help", no_argument, 0, 'h'},
                                       {0, 0, 0, 0}};
  int ch;
  optind = 1;
  opterr = 0;
  while ((ch = getopt_long(argc, argv, CLI_GETOPT_SHORT "qh", opts, NULL)) != -1) {
    switch (ch) {
    case 'o': out = optarg; break;
    case 'd': data = optarg; break;
    case 'Q': quick = 1; break;
    case 'q': c.quiet = 1; break;
    case 'h': help(); return CLI_OK;
    default: return cli_option_error(&c, ch, argc, argv, opts);
    }
  }
  if (optind < argc) return cli_usage_error(&c, "unexpected argument '%s'", argv[optind]);
  demo_paths dp = {{0}, 0, 0};
  char *in_free = dpath(&dp, "%s/paper_free_motion.csv", data);
  char *in_steps = dpath(&dp, "%s/steps.csv", data);
  char *table1 = dpath(&dp, "%s/table1.ini", data);
  if (dp.nomem) {
    dpaths_free(&dp);
    return cli_error(&c, "out of memory");
  }
  if (!cli_exists(in_free) || !cli_exists(table1)) {
    dpaths_free(&dp);
    return cli_error(&c, "cannot find the shipped data in '%s' (run from the repository root or pass --data DIR)", data);
  }
  if (mkdir(out, 0777) != 0 && !cli_exists(out)) {
    dpaths_free(&dp);
    return cli_error(&c, "cannot create %s: %s", out, strerror(errno));
  }
  char *d1 = dpath(&dp, "%s/simulate_free_motion", out);
  char *d2 = dpath(&dp, "%s/simulate_steps", out);
  char *o1 = dpath(&dp, "%s/simulate_free_motion/trace.csv", out);
  char *o2 = dpath(&dp, "%s/simulate_steps/trace.csv", out);
  part parts[8];
  int np = 0;
  const char *q = c.quiet ? "--quiet" : "--quiet"; /* sub-runs print their summaries to stdout only with -v */
  /* a part runs only while no signal arrived and every path was built */
#define DEMO_GO (!cli_interrupted() && !dp.nomem)
  if (DEMO_GO) {
    mkdir(d1, 0777);
    char *a[] = {"simulate", "--params", table1, "--input", in_free, "--output", o1, "--report", d1, (char *)q, NULL};
    parts[np++] = (part){"Paper free-motion scenario, Table 1", "simulate_free_motion", run_cmd(&c, cmd_simulate, a)};
  }
  if (DEMO_GO) {
    mkdir(d2, 0777);
    char *a[] = {"simulate", "--params", table1, "--input", in_steps, "--output", o2, "--report", d2, (char *)q, NULL};
    parts[np++] = (part){"Steps input, Table 1", "simulate_steps", run_cmd(&c, cmd_simulate, a)};
  }
#ifdef PF_HAVE_IDENTIFY
  { /* fit of the six default parameters to the synthetic noisy steps run, validated on the
     * synthetic free-motion run (datasets/synthetic/README.md: true values known) */
    char *did = dpath(&dp, "%s/identify", out);
    char *fit = dpath(&dp, "%s/identify/fitted.ini", out);
    char *sum = dpath(&dp, "%s/identify/summary.csv", out);
    char *run1 = dpath(&dp, "%s/synthetic/steps_noisy.csv", data);
    char *run2 = dpath(&dp, "%s/synthetic/free_motion_noisy.csv", data);
    if (DEMO_GO) mkdir(did, 0777);
    char *a[] = {"identify", "--params", table1, "--data", run1, "--out", fit, "--report", did,
                 "--summary", sum, "--quiet", "--validate", run2, NULL};
    if (quick) cut_at(a, "--validate"); /* no validation run */
    if (DEMO_GO) parts[np++] = (part){"Identification on synthetic recorded runs", "identify", run_cmd(&c, cmd_identify, a)};
  }
#endif
#ifdef PF_HAVE_IDENTIFY
  { /* experiment design with a small budget (a 4-s replay experiment of 8 levels, 40
     * evaluations) and its verification; the full default takes minutes */
    char *dd = dpath(&dp, "%s/design", out);
    char *ex = dpath(&dp, "%s/design/experiment.csv", out);
    char *sum = dpath(&dp, "%s/design/summary.csv", out);
    if (DEMO_GO) mkdir(dd, 0777);
    char *a[] = {"design", "--params", table1, "--out", ex, "--report", dd, "--summary", sum,
                 "--duration", "4s", "--levels", "8", "--evals", "40", "--quiet", "--compare", in_steps,
                 "--compare", in_free, "--verify", NULL};
    if (quick && !dp.nomem) cut_at(a, in_free); /* one comparison run, no verification fit */
    if (DEMO_GO) parts[np++] = (part){"Experiment design (small budget)", "design", run_cmd(&c, cmd_design, a)};
  }
#endif
#ifdef PF_HAVE_SENSITIVITY
  { /* default study on the steps input: local sensitivities and the Kp x F_m0 grid */
    char *dsens = dpath(&dp, "%s/sensitivity", out);
    if (DEMO_GO)
      parts[np++] = (part){"Sensitivity of force tracking (steps input)", "sensitivity",
                           demo_sensitivity(&c, dsens, table1, in_steps, quick ? 5 : 9)};
  }
#endif

#ifdef PF_HAVE_SYNTHESIZE
  { /* linkage synthesis for a 95th-percentile index finger */
    char *dsyn = dpath(&dp, "%s/synthesis", out);
    char *ini = dpath(&dp, "%s/synthesis/LINKAGE_index_p95.ini", out);
    char *sum = dpath(&dp, "%s/synthesis/summary.csv", out);
    char *fset = dpath(&dp, "%s/fingers.csv:index_p95", data);
    if (DEMO_GO) mkdir(dsyn, 0777);
    char *a[] = {"synthesize", "finger", "--finger-set", fset, "--base", table1, "--out", ini,
                 "--report", dsyn, "--summary", sum, "--quiet", "--generations", "40", NULL};
    if (!quick) cut_at(a, "--generations"); /* the default 120 */
    if (DEMO_GO) parts[np++] = (part){"Linkage synthesis, 95th-percentile index finger", "synthesis",
                         run_cmd(&c, cmd_synthesize, a)};
  }
#endif

#undef DEMO_GO
  /* index page: only for a demo that ran to its end (an interrupted one keeps the old) */
  char *idx = dpath(&dp, "%s/README.md", out);
  int failed = 0;
  if (dp.nomem) failed = cli_error(&c, "out of memory");
  else if (!cli_interrupted()) {
    index_ctx ic = {data, parts, np, quick};
    pf_error err;
    if (pf_write_atomic(idx, write_index, &ic, &err) != PF_OK) failed = cli_error(&c, "%s", err.msg);
  }
  for (int i = 0; i < np; i++) {
    if (parts[i].rc) failed++;
    if (!c.quiet) fprintf(stderr, "pamfinger demo: %-45s %s\n", parts[i].name, parts[i].rc ? "FAILED" : "ok");
  }
  if (!c.quiet && !failed && !cli_interrupted()) fprintf(stderr, "pamfinger demo: reports under %s/ (index: %s)\n", out, idx);
  dpaths_free(&dp);
  return cli_exit_code(failed ? CLI_FAIL : CLI_OK);
}
