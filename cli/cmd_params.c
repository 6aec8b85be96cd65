/*
 * cmd_params.c: `pamfinger params [--params FILE] [--set k=v]... [--save OUT.ini]`
 * prints the effective parameter set with display units and the origin of every value
 * (default, FILE:LINE, --set), and optionally writes it as a complete parameter file.
 */
#define _GNU_SOURCE
#include "cli.h"

#include <getopt.h>
#include <stdio.h>
#include <string.h>

static void help(void) {
  printf("Usage: pamfinger params [--params FILE] [--set section.key=value]... [--save OUT.ini]\n\n"
         "Print every model parameter with its value, unit and origin (default, FILE:LINE or --set).\n\n"
         "  --params FILE   parameter file (INI: [section] then key = value [unit])\n"
         "  --set K=V       override one parameter, e.g. --set linkage.l1=55mm (repeatable)\n"
         "  --save OUT.ini  also write the effective set as a complete parameter file\n"
         "  --si            print values in SI units instead of display units\n"
         "  -q, --quiet     no messages but errors\n"
         "  -h, --help      this text\n");
}

int cmd_params(int argc, char **argv, pf_outset *outer) {
  cli_ctx c;
  cli_init(&c, "params", outer);
  const char *file = NULL, *save = NULL;
  int si = 0;
  cli_sets sets = {0};
  static const struct option opts[] = {
      {"params", required_argument, 0, 'p'},  {"set", required_argument, 0, 's'},
      {"save", required_argument, 0, 'o'},    {"si", no_argument, 0, 'S'},
      CLI_OPTS_QUIET_HELP, {0, 0, 0, 0}};
  cli_getopt g;
  cli_getopt_init(&g, &c, argc, argv, opts);
  for (int ch; (ch = cli_getopt_next(&g)) != CLI_GETOPT_END;) {
    switch (ch) {
    case 'p': if (cli_once(&c, &file, opts, ch)) return CLI_USAGE; break;
    case 's': if (cli_sets_add(&c, &sets, optarg)) return CLI_USAGE; break;
    case 'o': if (cli_once(&c, &save, opts, ch)) return CLI_USAGE; break;
    case 'S': si = 1; break;
    }
  }
  if (g.help) help();
  if (g.help || g.rc) return g.rc;
  pf_params p;
  pf_param_origins o;
  if (cli_load_params(&c, file, &sets, &p, &o) != CLI_OK) return CLI_FAIL;
  pf_outset *os = save ? cli_outputs_begin(&c) : NULL;
  const char *stage = NULL;
  if (save && (!os || cli_outputs_input(&c, os, "--params", file) ||
               !(stage = cli_outputs_file(&c, os, "--save", save))))
    return cli_outputs_end(&c, os, CLI_FAIL);
  if (si) {
    char buf[128];
    for (int i = 0; i < pf_param_count(); i++) {
      pf_param_format(&p, i, 1, buf, sizeof buf);
      printf("%-28s %-24s %s\n", pf_param_info(i)->name, buf, o.where[i]);
    }
  } else {
    pf_params_print(stdout, &p, &o);
  }
  int rc = CLI_OK;
  if (save) {
    pf_error err;
    if (pf_params_save(stage, &p, "written by pamfinger params", &err) != PF_OK)
      rc = cli_output_error(&c, os, "--save", save, &err);
    rc = cli_outputs_end(&c, os, rc);
    if (rc == CLI_OK) cli_wrote(&c, save, NULL, NULL);
  }
  return rc;
}
