/*
 * main.c: the pamfinger binary. Dispatches to one subcommand per capability; each
 * subcommand parses its own options and documents them under --help. GSL's abort-on-
 * error handler is switched off here, once, so that library code only returns statuses.
 */
#include "cli.h"

#include <errno.h>
#include <gsl/gsl_errno.h>
#include <stdio.h>
#include <string.h>

typedef struct subcmd {
  const char *name;
  int (*fn)(int, char **, pf_outset *);
  const char *summary;
} subcmd;

static const subcmd cmds[] = {
    {"simulate", cmd_simulate, "simulate the plant on an input CSV, write the trace (and a report)"},
#ifdef PF_HAVE_IDENTIFY
    {"identify", cmd_identify, "fit model parameters to recorded runs with Ceres, with uncertainty"},
    {"design", cmd_design, "design the rig experiment that determines the fitted parameters best"},
#endif
#ifdef PF_HAVE_SYNTHESIZE
    {"synthesize", cmd_synthesize, "synthesize or evaluate four-bar linkages for a finger (NLopt)"},
#endif
#ifdef PF_HAVE_SENSITIVITY
    {"sensitivity", cmd_sensitivity, "how force tracking depends on gains and spring preload"},
#endif
    {"params", cmd_params, "print the effective parameter set with units and origins"},
    {"demo", cmd_demo, "run the shipped examples and write their reports under out/"},
};
#define NCMDS (int)(sizeof cmds / sizeof cmds[0])

static void usage(FILE *f) {
  fprintf(f,
          "pamfinger %s: design and identification of a McKibben-driven haptic finger\n\n"
          "Usage: pamfinger COMMAND [OPTIONS]\n"
          "       pamfinger COMMAND --help\n"
          "       pamfinger --version\n\nCommands:\n",
          PF_VERSION);
  for (int i = 0; i < NCMDS; i++) fprintf(f, "  %-12s %s\n", cmds[i].name, cmds[i].summary);
  fprintf(f, "\nExit status: 0 success, 1 failure (bad input, failed simulation or fit), 2 usage error,\n"
             "130 interrupted by SIGINT (Ctrl-C), 143 by SIGTERM (128 + the signal: no output written).\n");
}

/* Results printed on stdout must have reached it (a full disk, a closed pipe): a lost
 * result is a failure. Then the signal convention (128 + signal). */
static int finish(int rc, const char *cmd) {
  if (fflush(stdout) != 0 || ferror(stdout)) {
    const int e = errno ? errno : EIO;
    fprintf(stderr, "pamfinger %s: error: cannot write to standard output: %s\n", cmd, strerror(e));
    if (rc == CLI_OK) rc = CLI_FAIL;
  }
  return cli_exit_code(rc);
}

int main(int argc, char **argv) {
  gsl_set_error_handler_off();
  if (argc < 2) {
    usage(stderr);
    return CLI_USAGE;
  }
  if (!strcmp(argv[1], "--help") || !strcmp(argv[1], "-h") || !strcmp(argv[1], "help")) {
    usage(stdout);
    return finish(CLI_OK, "--help");
  }
  if (!strcmp(argv[1], "--version")) {
    printf("pamfinger %s\n", PF_VERSION);
    return finish(CLI_OK, "--version");
  }
  cli_signals_install();
  for (int i = 0; i < NCMDS; i++)
    if (!strcmp(argv[1], cmds[i].name)) return finish(cmds[i].fn(argc - 1, argv + 1, NULL), argv[1]);
  fprintf(stderr, "pamfinger: unknown command '%s'\n\n", argv[1]);
  usage(stderr);
  return CLI_USAGE;
}
