/*
 * cmd_demo.c: `pamfinger demo [--out DIR] [--data DIR]` runs the shipped examples on the
 * shipped data and writes their reports under DIR (default out/): the paper's free-motion
 * scenario and the steps input simulated with Table 1 (out/simulate_*), and, when the
 * front ends are built, an identification on the synthetic recorded runs, a default
 * sensitivity study and a finger synthesis. Each part is the same code path as the
 * corresponding subcommand; out/README.md links the reports. The demo is one output
 * transaction: every part's outputs join one pf_outset (cli_ctx.outer), committed with
 * the index only when every part succeeded; a failed or interrupted part stops the demo
 * and leaves DIR as it was.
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
         "  --quick      a faster first look: identification without the validation run,\n"
         "               design without its verification fit and with one comparison run, a\n"
         "               5 x 5 sensitivity grid instead of 9 x 9, synthesis with 40\n"
         "               generations instead of 120 (measured: 68-85 %% of the full demo's CPU\n"
         "               time, see README.md)\n"
         "  -q, --quiet  errors only\n"
         "  -h, --help   this text\n\n"
         "All reports and the index DIR/README.md are written together at the end (an existing\n"
         "DIR/README.md that is not an earlier demo's index is refused, never replaced): a part\n"
         "that fails stops the demo, and DIR is left as it was (exit 1; SIGINT/SIGTERM: 130/143).\n");
}

typedef struct part { const char *name, *dir; int rc; } part;

/* Every path the demo builds, allocated to its length (no fixed buffers: a long --out or
 * --data is used whole, never cut) and freed together at the end. */
typedef struct demo_paths { char *p[40]; int n, nomem; } demo_paths;
static char *dpath(demo_paths *d, const char *fmt, ...) __attribute__((format(printf, 2, 3)));
/* NULL (and d->nomem) when out of memory; the caller checks d->nomem before use. The path is
 * tidied (pf_path_tidy: "--out out/" gives "out/identify", not "out//identify"). */
static char *dpath(demo_paths *d, const char *fmt, ...) {
  va_list ap;
  va_start(ap, fmt);
  char *s = NULL;
  if (d->n >= (int)(sizeof d->p / sizeof d->p[0]) || vasprintf(&s, fmt, ap) < 0) s = NULL;
  va_end(ap);
  if (!s) d->nomem = 1;
  else d->p[d->n++] = pf_path_tidy(s);
  return s;
}
static void dpaths_free(demo_paths *d) {
  for (int i = 0; i < d->n; i++) free(d->p[i]);
}

/* The index page out/README.md (committed with the reports: only a demo whose every part
 * succeeded writes one). */
typedef struct index_ctx { const char *data; const part *parts; int np, quick; } index_ctx;
static int write_index(FILE *f, void *user) {
  const index_ctx *x = user;
  fprintf(f, "# pamfinger demo\n\nMade by `pamfinger demo%s` from the shipped data in `%s/`.\n\n",
          x->quick ? " --quick" : "", x->data);
  if (x->quick)
    fprintf(f, "A quick first look: the identification has no validation run, the design no "
               "verification fit, the sensitivity grid is 5 x 5 and the synthesis ran 40 "
               "generations. Run `pamfinger demo` without `--quick` for the full examples.\n\n");
  for (int i = 0; i < x->np; i++) fprintf(f, "- [%s](%s/report.md)\n", x->parts[i].name, x->parts[i].dir);
  return PF_OK;
}

/* 1 if `path` may be replaced by the index: absent, or an index of an earlier demo (its
 * first line). Anything else is the user's file (`--out .` in a repository would replace
 * its README.md, `--out DIR` equal to --data the data's README.md): never overwritten. */
static int index_replaceable(const char *path) {
  FILE *f = fopen(path, "r");
  if (!f) return !cli_exists(path);
  char line[32] = "";
  const int ok = fgets(line, sizeof line, f) && !strcmp(line, "# pamfinger demo\n");
  fclose(f);
  return ok;
}

/* One demo: its paths, its output set, the parts run so far and the directories it
 * created (removed again, when still empty, if the demo fails). */
typedef struct demo_run {
  cli_ctx *c;
  demo_paths dp;
  pf_outset *os;
  part parts[8];
  int np, failed;
  char *made[8];
  int nmade;
} demo_run;

/* A part runs only while no signal arrived, every path was built and no part failed. */
static int demo_go(const demo_run *d) { return !cli_interrupted() && !d->dp.nomem && !d->failed; }

/* Creates a part's directory (its files are staged inside it), remembering a new one. */
static void demo_mkdir(demo_run *d, const char *dir) {
  if (dir && mkdir(dir, 0777) == 0 && d->nmade < (int)(sizeof d->made / sizeof d->made[0]))
    d->made[d->nmade++] = (char *)dir;
}

/* Runs `pamfinger ARGV` with its outputs joining the demo's set, as part `name`. */
static void run_part(demo_run *d, const char *name, const char *dir, int (*fn)(int, char **, pf_outset *),
                     char **argv) {
  if (!demo_go(d)) return;
  int argc = 0;
  while (argv[argc]) argc++;
  if (!d->c->quiet) {
    fprintf(stderr, "pamfinger demo: running pamfinger");
    for (int i = 0; i < argc; i++) fprintf(stderr, " %s", argv[i]);
    fputc('\n', stderr);
  }
  const int rc = fn(argc, argv, d->os);
  d->parts[d->np++] = (part){name, dir, rc};
  if (rc) d->failed = 1;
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
/* The report goes to a staging directory of the demo's output set (committed with the rest). */
static int demo_sensitivity(const cli_ctx *c, pf_outset *os, const char *dir, const char *params,
                            const char *input, int grid_n) {
  if (!c->quiet) fprintf(stderr, "pamfinger demo: sensitivity study on %s -> %s\n", input, dir);
  pf_params p;
  pf_param_origins o;
  if (cli_load_params(c, params, NULL, &p, &o) != CLI_OK) return CLI_FAIL;
  const char *stage = cli_outputs_dir(c, os, "--out", dir);
  if (!stage) return CLI_FAIL;
  pf_error err;
  pf_run_data run;
  memset(&run, 0, sizeof run);
  if (cli_read_run(c, input, NULL, NULL, &p, &o, &run) != CLI_OK) return CLI_FAIL;
  int rc = CLI_OK;
  pf_report *r = pf_report_create(stage, "Sensitivity of force tracking (demo)", &err);
  if (!r) rc = cli_output_error(c, os, "--out", dir, &err);
  if (r) {
    pf_report_para(r, "Default study of `pamfinger demo` on `%s` with the paper's parameters: "
                      "local sensitivities of every tracking metric to the controller gains and "
                      "the spring, then the controller.Kp x spring.F_m0 map (%d x %d). The same "
                      "studies, and Morris and Sobol analyses, are available with `pamfinger "
                      "sensitivity`.",
                   input, grid_n, grid_n);
    rc = cli_sensitivity_demo(c, r, 2, &p, &run, input, grid_n);
    if (rc == CLI_OK) {
      if (pf_report_close(r, &err) != PF_OK) rc = cli_output_error(c, os, "--out", dir, &err);
    } else {
      pf_report_abort(r);
    }
  }
  pf_run_free(&run);
  return rc;
}
#endif

/* The parts of the demo, in order (each runs only while demo_go). */
static void demo_parts(demo_run *d, const char *out, const char *data, const char *table1,
                       const char *in_free, const char *in_steps, int quick) {
  demo_paths *dp = &d->dp;
  char *d1 = dpath(dp, "%s/simulate_free_motion", out);
  char *d2 = dpath(dp, "%s/simulate_steps", out);
  char *o1 = dpath(dp, "%s/simulate_free_motion/trace.csv", out);
  char *o2 = dpath(dp, "%s/simulate_steps/trace.csv", out);
  char *q = "--quiet"; /* sub-runs print their summaries to stdout only with -v */
  if (demo_go(d)) {
    demo_mkdir(d, d1);
    char *a[] = {"simulate", "--params", (char *)table1, "--input", (char *)in_free, "--output", o1, "--report", d1, q, NULL};
    run_part(d, "Paper free-motion scenario, Table 1", "simulate_free_motion", cmd_simulate, a);
  }
  if (demo_go(d)) {
    demo_mkdir(d, d2);
    char *a[] = {"simulate", "--params", (char *)table1, "--input", (char *)in_steps, "--output", o2, "--report", d2, q, NULL};
    run_part(d, "Steps input, Table 1", "simulate_steps", cmd_simulate, a);
  }
#ifdef PF_HAVE_IDENTIFY
  { /* fit of the six default parameters to the synthetic noisy steps run, validated on the
     * synthetic free-motion run (datasets/synthetic/README.md: true values known) */
    char *did = dpath(dp, "%s/identify", out);
    char *fit = dpath(dp, "%s/identify/fitted.ini", out);
    char *sum = dpath(dp, "%s/identify/summary.csv", out);
    char *run1 = dpath(dp, "%s/synthetic/steps_noisy.csv", data);
    char *run2 = dpath(dp, "%s/synthetic/free_motion_noisy.csv", data);
    if (demo_go(d)) demo_mkdir(d, did);
    char *a[] = {"identify", "--params", (char *)table1, "--data", run1, "--out", fit, "--report", did,
                 "--summary", sum, q, "--validate", run2, NULL};
    if (quick) cut_at(a, "--validate"); /* no validation run */
    run_part(d, "Identification on synthetic recorded runs", "identify", cmd_identify, a);
  }
  { /* experiment design with a small budget (a 4-s replay experiment of 8 levels, 200
     * evaluations; the full default takes minutes) and its verification. The correlation
     * cap (--max-corr 0.8, the default) is active at this optimum: without it the best input
     * pairs two parameters at |corr| 0.92, so the design sits on the cap (0.79x), as any
     * optimum of an active constraint sits on its bound; that is no fragility. What can
     * fail is finding an input within the cap at all: at 40 evaluations (17 variables; the
     * local phase's first simplex alone takes 18) 9 of 36 seeds found none and the demo
     * failed; at 200 all 36 did. A design that still misses the cap fails the demo, as it
     * should. */
    char *dd = dpath(dp, "%s/design", out);
    char *ex = dpath(dp, "%s/design/experiment.csv", out);
    char *sum = dpath(dp, "%s/design/summary.csv", out);
    if (demo_go(d)) demo_mkdir(d, dd);
    char *a[] = {"design", "--params", (char *)table1, "--out", ex, "--report", dd, "--summary", sum,
                 "--duration", "4s", "--levels", "8", "--evals", "200", q, "--compare", (char *)in_steps,
                 "--compare", (char *)in_free, "--verify", NULL};
    if (quick && !dp->nomem) cut_at(a, in_free); /* one comparison run, no verification fit */
    run_part(d, "Experiment design (small budget)", "design", cmd_design, a);
  }
#endif
#ifdef PF_HAVE_SENSITIVITY
  { /* default study on the steps input: local sensitivities and the Kp x F_m0 grid */
    char *dsens = dpath(dp, "%s/sensitivity", out);
    if (demo_go(d)) {
      demo_mkdir(d, dsens);
      const int rc = demo_sensitivity(d->c, d->os, dsens, table1, in_steps, quick ? 5 : 9);
      d->parts[d->np++] = (part){"Sensitivity of force tracking (steps input)", "sensitivity", rc};
      if (rc) d->failed = 1;
    }
  }
#endif
#ifdef PF_HAVE_SYNTHESIZE
  { /* linkage synthesis for a 95th-percentile index finger */
    char *dsyn = dpath(dp, "%s/synthesis", out);
    char *ini = dpath(dp, "%s/synthesis/LINKAGE_index_p95.ini", out);
    char *sum = dpath(dp, "%s/synthesis/summary.csv", out);
    char *fset = dpath(dp, "%s/fingers.csv:index_p95", data);
    if (demo_go(d)) demo_mkdir(d, dsyn);
    char *a[] = {"synthesize", "finger", "--finger-set", fset, "--base", (char *)table1, "--out", ini,
                 "--report", dsyn, "--summary", sum, q, "--generations", "40", NULL};
    if (!quick) cut_at(a, "--generations"); /* the default 120 */
    run_part(d, "Linkage synthesis, 95th-percentile index finger", "synthesis", cmd_synthesize, a);
  }
#endif
  (void)data;
}

int cmd_demo(int argc, char **argv, pf_outset *outer) {
  cli_ctx c;
  cli_init(&c, "demo", outer);
  const char *out = NULL, *data = NULL; /* defaults out/ and datasets/ after the options */
  int quick = 0;
  static const struct option opts[] = {
      {"out", required_argument, 0, 'o'},   {"data", required_argument, 0, 'd'},
      {"quick", no_argument, 0, 'Q'},       CLI_OPTS_QUIET_HELP, {0, 0, 0, 0}};
  cli_getopt g;
  cli_getopt_init(&g, &c, argc, argv, opts);
  for (int ch; (ch = cli_getopt_next(&g)) != CLI_GETOPT_END;) {
    switch (ch) {
    case 'o': if (cli_once(&c, &out, opts, ch)) return CLI_USAGE; break;
    case 'd': if (cli_once(&c, &data, opts, ch)) return CLI_USAGE; break;
    case 'Q': quick = 1; break;
    }
  }
  if (g.help) help();
  if (g.help || g.rc) return g.rc;
  if (!out) out = "out";
  if (!data) data = "datasets";
  demo_run d;
  memset(&d, 0, sizeof d);
  d.c = &c;
  out = dpath(&d.dp, "%s", out); /* tidied, for every path and message below */
  data = dpath(&d.dp, "%s", data);
  if (d.dp.nomem) {
    dpaths_free(&d.dp);
    return cli_error(&c, "out of memory");
  }
  char *in_free = dpath(&d.dp, "%s/paper_free_motion.csv", data);
  char *in_steps = dpath(&d.dp, "%s/steps.csv", data);
  char *table1 = dpath(&d.dp, "%s/table1.ini", data);
  char *idx = dpath(&d.dp, "%s/README.md", out);
  int rc = CLI_FAIL;
  const char *idx_st = NULL;
  const int out_new = !cli_exists(out);
  if (d.dp.nomem) cli_error(&c, "out of memory");
  else if (!cli_exists(in_free) || !cli_exists(table1))
    cli_error(&c, "cannot find the shipped data in '%s' (run from the repository root or pass --data DIR)", data);
  else if (!index_replaceable(idx))
    cli_error(&c, "%s exists and is not the index of an earlier demo (it does not start with "
                  "'# pamfinger demo'): refusing to overwrite it; give another --out DIR", idx);
  else if (mkdir(out, 0777) != 0 && errno != EEXIST)
    cli_error(&c, "--out %s: cannot create the directory: %s%s", out, strerror(errno),
              errno == ENOENT ? " (its parent directory does not exist)" : ""); /* strerror keeps errno */
  else if ((d.os = cli_outputs_begin(&c)) && (idx_st = cli_outputs_file(&c, d.os, "--out", idx)))
    rc = CLI_OK;
  if (out_new && cli_exists(out)) d.made[d.nmade++] = (char *)out; /* removed again on failure */
  if (rc == CLI_OK) demo_parts(&d, out, data, table1, in_free, in_steps, quick);
  if (rc == CLI_OK && d.dp.nomem) rc = cli_error(&c, "out of memory");
  if (rc == CLI_OK && !d.failed && !cli_interrupted()) {
    index_ctx ic = {data, d.parts, d.np, quick};
    pf_error err;
    if (pf_write_atomic(idx_st, write_index, &ic, &err) != PF_OK) rc = cli_output_error(&c, d.os, "--out", idx, &err);
  }
  for (int i = 0; i < d.np; i++)
    if (!c.quiet) fprintf(stderr, "pamfinger demo: %-45s %s\n", d.parts[i].name, d.parts[i].rc ? "FAILED" : "ok");
  if (d.failed) rc = CLI_FAIL;
  if (d.failed && !cli_interrupted()) {
    cli_error(&c, "part '%s' failed (exit %d): the demo stopped and changed nothing under %s/ "
                  "(the earlier reports and index are kept)", d.parts[d.np - 1].name, d.parts[d.np - 1].rc, out);
  }
  rc = d.os ? cli_outputs_end(&c, d.os, rc) : cli_exit_code(rc);
  if (rc != CLI_OK)
    for (int i = d.nmade - 1; i >= 0; i--) rmdir(d.made[i]); /* only the ones still empty */
  else if (!c.quiet) fprintf(stderr, "pamfinger demo: reports under %s/ (index: %s)\n", out, idx);
  dpaths_free(&d.dp);
  return rc;
}
