/*
 * test_cli_options.c: the option helpers of cli/cli_common.c, linked in directly (they
 * are private to the binary): cli_getopt_next's end marker must not be confused with an
 * option whose flag pointer getopt_long fills (it returns 0 for those), and
 * cli_parse_numbers, the one parser of number lists in option values, refuses what it
 * must (empty or extra fields, trailing text, NaN, out of range, unordered pairs), and
 * the whole-number and number readers of every option (cli_parse_long / _int / _seed /
 * _double) refuse a blank before or after the value (strtol and strtod skip leading
 * blanks: "--seed ' 5'" was taken as 5), a sign where none fits, overflow and trailing text.
 */
#include "cli.h"
#include "pf_test.h"

#include <getopt.h>

static int g_flag; /* a flag option's target: getopt_long writes it */

static void test_getopt_flag(void) {
  static const struct option opts[] = {{"flag", no_argument, &g_flag, 7},
                                       {"value", required_argument, 0, 'x'},
                                       CLI_OPTS_QUIET_HELP,
                                       {0, 0, 0, 0}};
  char a0[] = "prog", a1[] = "--flag", a2[] = "--value", a3[] = "3", a4[] = "-q";
  char *argv[] = {a0, a1, a2, a3, a4, NULL};
  cli_ctx c;
  cli_init(&c, "test", NULL);
  cli_getopt g;
  cli_getopt_init(&g, &c, 5, argv, opts);
  int seen_x = 0, n = 0, ch;
  while ((ch = cli_getopt_next(&g)) != CLI_GETOPT_END && n++ < 10) {
    CHECK(ch != 0); /* a flag option is not handed to the caller */
    if (ch == 'x') seen_x = !strcmp(optarg, "3");
  }
  CHECK(g_flag == 7);
  CHECK(seen_x);      /* the options after the flag are read */
  CHECK(c.quiet == 1);
  CHECK(g.rc == CLI_OK && !g.help);

  /* an unknown option after a flag is still the usage error */
  char b1[] = "--flag", b2[] = "--bogus";
  char *argv2[] = {a0, b1, b2, NULL};
  g_flag = 0;
  cli_getopt_init(&g, &c, 3, argv2, opts);
  while ((ch = cli_getopt_next(&g)) != CLI_GETOPT_END && n++ < 20) {}
  CHECK(g_flag == 7);
  CHECK(g.rc == CLI_USAGE);
}

static void test_parse_numbers(void) {
  cli_ctx c;
  cli_init(&c, "test", NULL);
  c.quiet = 1;
  double v[4] = {0};
  CHECK(cli_parse_numbers(&c, "--x", "40,25,20", ',', 3, "P,M,D", 0, 1000, CLI_OPEN_LO, v) == CLI_OK);
  CHECK(v[0] == 40 && v[1] == 25 && v[2] == 20);
  CHECK(cli_parse_numbers(&c, "--x", "0:0", ':', 2, "A:B", -HUGE_VAL, HUGE_VAL, 0, v) == CLI_OK);
  CHECK(cli_parse_numbers(&c, "--x", "-3:2.5e1", ':', 2, "A:B", -180, 180, CLI_ASCENDING_PAIRS, v) == CLI_OK);
  CHECK(v[0] == -3 && v[1] == 25);
  CHECK(cli_parse_numbers(&c, "--x", "1:2:3:4", ':', 4, "Q", -180, 180, CLI_ASCENDING_PAIRS, v) == CLI_OK);
  const char *bad2[] = {"", ":", "1:", ":1", "1::2", "1:2:", "1:2:3", "1:2x", "x:2", "1 :2", "nan:1", "1:inf",
                        "1e999:2", "2:1", "1:1", "-200:0", "0:200", "1,2"};
  for (size_t i = 0; i < sizeof bad2 / sizeof bad2[0]; i++) {
    const int r = cli_parse_numbers(&c, "--x", bad2[i], ':', 2, "A:B", -180, 180, CLI_ASCENDING_PAIRS, v);
    if (r != CLI_USAGE) fprintf(stderr, "accepted '%s'\n", bad2[i]);
    CHECK(r == CLI_USAGE);
  }
  CHECK(cli_parse_numbers(&c, "--x", "1:2:4:3", ':', 4, "Q", -180, 180, CLI_ASCENDING_PAIRS, v) == CLI_USAGE);
  CHECK(cli_parse_numbers(&c, "--x", "0,25,20", ',', 3, "P", 0, 1000, CLI_OPEN_LO, v) == CLI_USAGE);
  CHECK(cli_parse_numbers(&c, "--x", "40,25", ',', 3, "P", 0, 1000, CLI_OPEN_LO, v) == CLI_USAGE);
  CHECK(cli_parse_numbers(&c, "--x", NULL, ',', 3, "P", 0, 1000, 0, v) == CLI_USAGE);
}

static void test_whole_numbers(void) {
  cli_ctx c;
  cli_init(&c, "test", NULL);
  c.quiet = 1;
  long l = -7;
  int i = -7;
  unsigned long u = 7;
  double d = -7;
  CHECK(cli_parse_long(&c, "--x", "5", 0, 10, &l) == CLI_OK && l == 5);
  CHECK(cli_parse_long(&c, "--x", "+5", 0, 10, &l) == CLI_OK && l == 5);
  CHECK(cli_parse_long(&c, "--x", "-3", -5, 10, &l) == CLI_OK && l == -3);
  CHECK(cli_parse_int(&c, "--x", "10", 0, 10, &i) == CLI_OK && i == 10);
  CHECK(cli_parse_seed(&c, "--seed", "4294967295", &u) == CLI_OK && u == 4294967295UL);
  CHECK(cli_parse_seed(&c, "--seed", "0", &u) == CLI_OK && u == 0);
  CHECK(cli_parse_double(&c, "--x", "2.5", 0, 10, 0, &d) == CLI_OK && d == 2.5);
  const char *bad[] = {" 5", "5 ", "\t5", "5\n", " ", "", "5x", "0x5", "5.0", "1e1", "11", "-1",
                       "99999999999999999999", "5 5", "--5"};
  for (size_t k = 0; k < sizeof bad / sizeof bad[0]; k++) {
    l = -7;
    const int r = cli_parse_long(&c, "--x", bad[k], 0, 10, &l);
    if (r != CLI_USAGE || l != -7) fprintf(stderr, "cli_parse_long accepted '%s'\n", bad[k]);
    CHECK(r == CLI_USAGE && l == -7); /* refused, and *out untouched */
    CHECK(cli_parse_int(&c, "--x", bad[k], 0, 10, &i) == CLI_USAGE);
  }
  const char *bad_seed[] = {" 5", "5 ", "-1", "4294967296", "1e3", ""};
  for (size_t k = 0; k < sizeof bad_seed / sizeof bad_seed[0]; k++) {
    const int r = cli_parse_seed(&c, "--seed", bad_seed[k], &u);
    if (r != CLI_USAGE) fprintf(stderr, "cli_parse_seed accepted '%s'\n", bad_seed[k]);
    CHECK(r == CLI_USAGE);
  }
  const char *bad_d[] = {" 2.5", "2.5 ", "\n2.5", "2.5\t", "nan", "inf", "1e999", "2,5", ""};
  for (size_t k = 0; k < sizeof bad_d / sizeof bad_d[0]; k++) {
    const int r = cli_parse_double(&c, "--x", bad_d[k], 0, 10, 0, &d);
    if (r != CLI_USAGE) fprintf(stderr, "cli_parse_double accepted '%s'\n", bad_d[k]);
    CHECK(r == CLI_USAGE);
  }
  double v[3];
  CHECK(cli_parse_numbers(&c, "--x", "40, 25,20", ',', 3, "P,M,D", 0, 1000, CLI_OPEN_LO, v) == CLI_USAGE);
  CHECK(cli_parse_numbers(&c, "--x", "40,25,20 ", ',', 3, "P,M,D", 0, 1000, CLI_OPEN_LO, v) == CLI_USAGE);
  CHECK(cli_edge_space(" a") && cli_edge_space("a\n") && !cli_edge_space("a b") && !cli_edge_space("") &&
        !cli_edge_space(NULL));
}

int main(void) {
  test_getopt_flag();
  test_parse_numbers();
  test_whole_numbers();
  PF_TEST_END();
}
