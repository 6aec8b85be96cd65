/*
 * cli.h: private helpers shared by the pamfinger subcommands (cli/ only): messages on
 * stderr, parameter loading with --params/--set and origins, per-run overrides from CSV
 * header comments, a progress line for long work (only when stderr is a terminal and
 * not --quiet), and the exit-code convention:
 *   0 success, 1 failure (bad input data, a failed simulation or fit), 2 usage error.
 */
#ifndef PF_CLI_H
#define PF_CLI_H

#include "pf_model.h"

#include <signal.h>
#include <stddef.h>

enum { CLI_OK = 0, CLI_FAIL = 1, CLI_USAGE = 2 };

typedef struct pf_outset pf_outset;

/* Verbosity and progress settings of one invocation. */
typedef struct cli_ctx {
  const char *cmd;  /* "simulate", ... for messages */
  int quiet;        /* --quiet: only errors */
  int verbose;      /* --verbose: extra detail */
  int tty;          /* stderr is a terminal and not quiet: show progress */
  pf_outset *outer; /* NULL, or the output set of a caller (demo) that the outputs join */
} cli_ctx;

/* outer: NULL for a command of its own; else the caller's output set (see
 * cli_outputs_begin). */
void cli_init(cli_ctx *c, const char *cmd, pf_outset *outer);
/* "pamfinger CMD: error: ..." on stderr; returns CLI_FAIL. */
int cli_error(const cli_ctx *c, const char *fmt, ...) __attribute__((format(printf, 2, 3)));
/* Usage error: message plus "try 'pamfinger CMD --help'"; returns CLI_USAGE. */
int cli_usage_error(const cli_ctx *c, const char *fmt, ...) __attribute__((format(printf, 2, 3)));
/* "pamfinger CMD: warning: ..." unless quiet. */
void cli_warn(const cli_ctx *c, const char *fmt, ...) __attribute__((format(printf, 2, 3)));
/* Informational line on stderr unless quiet. */
void cli_info(const cli_ctx *c, const char *fmt, ...) __attribute__((format(printf, 2, 3)));
/* Informational line on stderr only with --verbose. */
void cli_debug(const cli_ctx *c, const char *fmt, ...) __attribute__((format(printf, 2, 3)));

/* The one progress line of long work (fits, sweeps, studies, designs, syntheses):
 * "LABEL: done/total (pct%), about 1 min 20 s left  EXTRA" redrawn in place on stderr,
 * only when stderr is a terminal and not --quiet, at most 10 times a second. The time left
 * is extrapolated from the rate since the first update, once half a second has passed (with
 * `upper`: "at most", when total is a limit such as the iteration budget). Initialise with
 * {c, "label"} (the other fields 0). cli_progress_end clears the line; with --verbose it
 * leaves "LABEL: done/total in T s". */
typedef struct cli_progress {
  const cli_ctx *c;
  const char *label;
  int shown;
  int upper;          /* total is an upper bound: the time left is "at most" */
  double t0, done0;   /* time (s, monotonic) and count of the first update */
  double t_draw;      /* time of the last redraw */
  double done, total; /* last values */
} cli_progress;
void cli_progress_show(cli_progress *p, double done, double total, const char *extra_fmt, ...)
    __attribute__((format(printf, 4, 5)));
/* pf_progress_fn (user = cli_progress*): cli_progress_show without extra text; returns 1
 * (cancel) after SIGINT/SIGTERM. */
int cli_progress_cb(size_t done, size_t total, void *user);
void cli_progress_end(cli_progress *p);
/* Monotonic clock in seconds. */

/* A growable list of --set assignments. */
typedef struct cli_sets {
  const char *v[256];
  int n;
} cli_sets;
/* Adds one assignment; returns CLI_USAGE (with message) if there are too many, or if an
 * earlier one sets the same parameter (also by its short name: E and muscle.E), which
 * would be overridden silently. Blanks around the key and the value are ignored, as in a
 * parameter file ("muscle.E = 1 MPa" is the line of a file and a valid assignment). */
int cli_sets_add(const cli_ctx *c, cli_sets *s, const char *assignment);

/* Defaults, then FILE (may be NULL), then the --set list; errors are printed. */
int cli_load_params(const cli_ctx *c, const char *file, const cli_sets *sets, pf_params *p,
                    pf_param_origins *o);

/* Applies a run's "# key = value" header comments that name parameters (full
 * "section.key" names, or the short names alpha_contact and K_obj), origin "FILE
 * (header)". The --set list is re-applied afterwards so that the command line wins.
 * Errors name the file and the key. */
int cli_apply_run_meta(const cli_ctx *c, const pf_run_data *run, const cli_sets *sets,
                       pf_params *p, pf_param_origins *o);

/* Reads the run CSV `path` with the --columns mapping `columns` (NULL: none) and, when p
 * is not NULL, applies its header comments (cli_apply_run_meta with sets, o). The one run
 * loader of the subcommands. Errors printed; CLI_OK or CLI_FAIL (run left empty). */
int cli_read_run(const cli_ctx *c, const char *path, const char *columns, const cli_sets *sets,
                 pf_params *p, pf_param_origins *o, pf_run_data *run);
/* A replayed vref_V column outside the valve's range [valve.V_min, valve.V_max] of p: the
 * replay clips it (docs/model.md section 9), so a command in the wrong unit (mV, or a 0-10 V
 * range scaled to 0-100) would drive the plant at the limit silently. Warns (unless quiet)
 * with the file, the first sample outside (time and value), the count and the range;
 * nothing for a run without vref_V. */
void cli_warn_vref_range(const cli_ctx *c, const char *path, const pf_run_data *run, const pf_params *p);
/* Why a simulation of run may have failed, for its error message: "" when its angle stays
 * inside the working range [linkage.alpha_min, linkage.alpha_max] of p; else "; the input
 * angle leaves the working range ... at t = T s (alpha1 = A deg)", and when every value
 * would be inside in the other unit, the question whether the column is in degrees
 * (alpha1_deg) or radians (alpha1_rad). Cut to len bytes. */
void cli_angle_hint(const pf_run_data *run, const pf_params *p, char *buf, size_t len);
/* --columns MAP: checks the mapping at option time (usage error naming --columns; given
 * twice, a usage error too: the mappings are not merged). *out must start NULL. */
int cli_parse_columns(const cli_ctx *c, const char *text, const char **out);
/* The name,value,unit summary CSV of synthesize and synthesize path. A value that is not
 * available (NaN: e.g. a margin of a constraint that could not be evaluated) stays NaN:
 * an empty cell in the file, "n/a" on stdout; never 0 (which would read as "exactly
 * met"). Rows beyond CLI_SUMMARY_MAX are dropped. */
#define CLI_SUMMARY_MAX 96
typedef struct cli_summary {
  int n;
  char name[CLI_SUMMARY_MAX][48];
  double val[CLI_SUMMARY_MAX];
  char unit[CLI_SUMMARY_MAX][24];
} cli_summary;
void cli_summary_add(cli_summary *s, const char *name, double v, const char *unit);
/* pf_write_fn (user = const cli_summary*): "name,value,unit" rows, values shortest exact up to
 * the display-unit conversion's rounding (pf_format_display, 4 units in the last place). */
int cli_summary_writer(FILE *f, void *user);

/* Parses "a,b,c" into up to max strings (pointers into buf, which is modified). */
int cli_split(char *buf, char sep, char **out, int max);

/* Splits "k1=v1,k2=v2" (at most max items) into keys and values (pointers into buf, of
 * size len, which receives a copy of text). Returns the count, or -1 after a usage error
 * naming opt and the item without '='. */
int cli_split_kv(const cli_ctx *c, const char *opt, const char *text, char *buf, size_t len, char **keys,
                 char **vals, int max);

/* 1 if the file exists. */
int cli_exists(const char *path);

/* Demo hooks of the front ends: each appends its default study to the open report r
 * (headings at `level`). They print their own errors and return CLI_OK or CLI_FAIL. */
struct pf_report;
int cli_sensitivity_demo(const cli_ctx *c, struct pf_report *r, int level, const pf_params *p,
                         const pf_run_data *run, const char *input_name, int grid_n);

/* ---------------------------------------------------------------- strict option values */

/* getopt_long of every subcommand runs with opterr = 0 and a short-option string that
 * starts with ':' (CLI_GETOPT_SHORT "qvh"), so that it returns ':' for an option missing
 * its value and '?' for an unknown one; cli_option_error turns ch into the one usage
 * error naming the option: "option '--save' needs a value", "unknown option '--bogus'",
 * "ambiguous option '--s' (--set, --save, --si)", "option '--si' takes no value". */
#define CLI_GETOPT_SHORT ":"
struct option;
int cli_option_error(const cli_ctx *c, int ch, int argc, char **argv, const struct option *opts);

/* The option loop of every subcommand, around getopt_long (opterr off, optind reset by
 * cli_getopt_init). The table has CLI_OPTS_QUIET_HELP or CLI_OPTS_QUIET_VERBOSE_HELP (its
 * place in the table is the order an ambiguous abbreviation lists them) and ends with
 * {0, 0, 0, 0}: -q/--quiet (c->quiet, and no progress line), -v/--verbose and -h/--help are handled here,
 * with the short options of the ones the table has. cli_getopt_next returns the next
 * option's val for the caller's switch (optarg set), or CLI_GETOPT_END (-1, as getopt's
 * end; never 0, which is a valid val) when the options are done: then
 * g->help = 1 after --help (the caller prints its help and succeeds; later arguments are
 * not read) and g->rc = CLI_USAGE after a usage error it printed (cli_option_error, or an
 * argument that is not an option: "unexpected argument 'X'"), else CLI_OK. An option
 * with a flag pointer (getopt_long stores its val there and returns 0) is not returned:
 * the loop goes on to the next one. */
#define CLI_GETOPT_END (-1)
typedef struct cli_getopt {
  cli_ctx *c;
  int argc;
  char **argv;
  const struct option *opts;
  char shorts[8]; /* ":qvh" or ":qh" */
  int help, rc;
  unsigned char given[256]; /* given[val] = 1 once the option of that val was read */
} cli_getopt;
void cli_getopt_init(cli_getopt *g, cli_ctx *c, int argc, char **argv, const struct option *opts);
int cli_getopt_next(cli_getopt *g);
/* 1 if the option --NAME of g's table was given (read by cli_getopt_next so far). */
int cli_given(const cli_getopt *g, const char *name);
/* An option that would be ignored is a usage error, never silently accepted (a user who
 * gives --samples 1000 to a method that takes no samples believes the run used them):
 * for the first option of the comma-separated list `names` ("samples,boot") that was
 * given, prints "--NAME has no effect WHY" (why: " with --method local (it is read by
 * morris and sobol)") and returns CLI_USAGE; CLI_OK if none was given. */
int cli_no_effect(const cli_getopt *g, const char *names, const char *why);
#define CLI_OPTS_QUIET_HELP {"quiet", no_argument, 0, 'q'}, {"help", no_argument, 0, 'h'}
#define CLI_OPTS_QUIET_VERBOSE_HELP                                                            \
  {"quiet", no_argument, 0, 'q'}, {"verbose", no_argument, 0, 'v'}, {"help", no_argument, 0, 'h'}
/* A single-valued option (a file, a directory, a fit list) given once: stores optarg in
 * *slot, or, when *slot is already set, returns the usage error "--NAME given twice
 * ('A' and 'B'); it takes one value" (NAME from opts by the option's value ch): the
 * first one would be ignored silently (--params A --params B is not A then B). An
 * empty value ("--input ''") is the usage error "--NAME: empty value". */
int cli_once(const cli_ctx *c, const char **slot, const struct option *opts, int ch);

/* Flags of cli_parse_double and cli_parse_numbers: the bound itself is excluded; (lists
 * only) each pair of numbers ascending. */
enum { CLI_OPEN_LO = 1, CLI_OPEN_HI = 2, CLI_ASCENDING_PAIRS = 4 };
/* Whole number in [lo, hi] (decimal with an optional sign; no blank before or after it,
 * no other text, no overflow) into *out. Returns CLI_OK or prints "OPT 'TEXT': expected a
 * whole number from LO to HI" and returns CLI_USAGE. opt names the option in messages
 * ("--starts"). Every whole-number option goes through this reader. */
int cli_parse_long(const cli_ctx *c, const char *opt, const char *text, long lo, long hi, long *out);
/* 1 if text (may be NULL) starts or ends with a blank (space, tab, newline): refused in
 * every number of an option value. */
int cli_edge_space(const char *text);
/* As cli_parse_long, into an int (the range must fit an int). */
int cli_parse_int(const cli_ctx *c, const char *opt, const char *text, int lo, int hi, int *out);
/* --seed S of every subcommand: a whole number 0..CLI_SEED_MAX (as cli_parse_long; "-1"
 * is refused, never wrapped to a huge seed) into *out. */
#define CLI_SEED_MAX 4294967295LL
int cli_parse_seed(const cli_ctx *c, const char *opt, const char *text, unsigned long *out);
/* Finite number in [lo, hi] (bounds excluded per flags; +-HUGE_VAL = unbounded), no
 * NaN/Inf/overflow, no blank before or after it, no other text, else CLI_USAGE with the
 * option and range named. */
int cli_parse_double(const cli_ctx *c, const char *opt, const char *text, double lo, double hi,
                     int flags, double *out);
/* --threads T of every subcommand: worker threads, 0 = all cores, the default of every
 * subcommand (results never depend on it). */
#define CLI_THREADS_DEFAULT 0
#define CLI_THREADS_MAX 256
/* Whole number 0..CLI_THREADS_MAX into *out, else a usage error naming --threads. */
int cli_parse_threads(const cli_ctx *c, const char *text, int *out);
/* The one parser of number lists in an option value: exactly n numbers separated by sep
 * ("40,25,20", "A:B", "QM0:QM1:QP0:QP1"), each as in cli_parse_double (finite, in [lo, hi]
 * with the bounds excluded per flags, no trailing text); with CLI_ASCENDING_PAIRS in flags
 * also v[0] < v[1], v[2] < v[3], ... Else CLI_USAGE after the message "OPT 'TEXT':
 * expected FORM, finite numbers in RANGE" (form describes the value: "A:B with A < B");
 * v is then partly written. */
int cli_parse_numbers(const cli_ctx *c, const char *opt, const char *text, char sep, int n,
                      const char *form, double lo, double hi, int flags, double *v);

/* ---------------------------------------------------------------- signals and outputs */

/* SIGINT/SIGTERM: the first one sets a flag (the signal number) that progress callbacks
 * turn into a cancellation and cli_outputs_end into an abort and exit 128+signal; a
 * second one terminates at once (default action). SIGXFSZ is ignored, so that a write
 * over the file-size limit fails (EFBIG) and the run cleans up. Installed by main. */
void cli_signals_install(void);
/* The signal received so far, 0 if none. */
int cli_interrupted(void);
/* 128 + signal if interrupted, else rc. */
int cli_exit_code(int rc);
/* pf_sim_cancel_fn of every CLI simulation: non-zero once SIGINT/SIGTERM arrived (so a
 * long pf_simulate stops within one integration step). t_s and user are unused. */
int cli_sim_cancel(double t_s, void *user);

/* Output transaction of one invocation (status/pf_file.h). Each helper prints its own
 * error naming the option (exit 1: the output cannot be written, or is an input); they
 * return NULL / CLI_FAIL on failure. With c->outer (a subcommand run by the demo) the
 * outputs join that set instead: cli_outputs_begin returns it and cli_outputs_end leaves
 * it to its owner, who commits or aborts all parts together. */
pf_outset *cli_outputs_begin(const cli_ctx *c);
/* Registers an input so that no output may be the same file. */
int cli_outputs_input(const cli_ctx *c, pf_outset *os, const char *opt, const char *path);
/* Stage path to write output file `path` (option opt) to, or NULL. "-" (standard output
 * by convention) is refused with a message, here and in cli_outputs_dir. */
const char *cli_outputs_file(const cli_ctx *c, pf_outset *os, const char *opt, const char *path);
/* Staging directory for the output directory `dir`, or NULL. */
const char *cli_outputs_dir(const cli_ctx *c, pf_outset *os, const char *opt, const char *dir);
/* Commits (rc == CLI_OK and no signal) or aborts, destroys os; returns the exit code
 * (rc, CLI_FAIL if the commit failed, 128+signal if interrupted). os == c->outer: only
 * the exit code (the owner of the set ends it). */
int cli_outputs_end(const cli_ctx *c, pf_outset *os, int rc);

/* The failure err of writing the output `path` (option opt, e.g. "--output"; path may be
 * NULL for a message that names its file itself) into its stage: the message names every
 * output as the user gave it, never a temp file or staging directory (pf_outset_unstage;
 * os may be NULL), and the output once: "OPT MSG" when MSG starts with the output's name
 * (or a file in it), else "OPT PATH: MSG". Returns CLI_FAIL. */
int cli_output_error(const cli_ctx *c, const pf_outset *os, const char *opt, const char *path,
                     const pf_error *err);
/* "wrote DIR/NAME" (tidied: "rep//" and "report.md" give "rep/report.md"; name NULL: "wrote
 * DIR") as cli_info, and with a second file "wrote DIR/NAME and DIR/NAME2" (name2 may be
 * NULL). */
void cli_wrote(const cli_ctx *c, const char *dir, const char *name, const char *name2);

/* Subcommands (cli/cmd_*.c). Each parses its own options and has --help. outer: NULL
 * (main), or the demo's output set that the subcommand's outputs join (cli_init). */
int cmd_simulate(int argc, char **argv, pf_outset *outer);
int cmd_params(int argc, char **argv, pf_outset *outer);
int cmd_demo(int argc, char **argv, pf_outset *outer);
int cmd_identify(int argc, char **argv, pf_outset *outer);
int cmd_design(int argc, char **argv, pf_outset *outer);
int cmd_synthesize(int argc, char **argv, pf_outset *outer);
/* `synthesize path` (cmd_synth_path.c); argv[0] is "path". */
int cli_synth_path(cli_ctx *c, int argc, char **argv);
int cmd_sensitivity(int argc, char **argv, pf_outset *outer);

#endif
