/*
 * test_number.c: pf_strtod_decimal, the one decimal number reader: the decimal forms are
 * read exactly as strtod reads them; hexadecimal, inf, nan and leading junk are not
 * numbers (*end = s); what follows a number (a unit, junk) is left to the caller.
 * pf__nonfinite_text, the readers' one test for an inf/nan spelling (named "non-finite
 * value" rather than "not a number"): the spellings only, not a decimal overflow or hex.
 */
#include "../pf_test.h"
#include "pf_model.h"
#include "model_internal.h"

#include <errno.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

/* s reads as a number of nchars characters equal to strtod's value. */
static void ok(const char *s, size_t nchars) {
  char *end;
  const double v = pf_strtod_decimal(s, &end);
  if ((size_t)(end - s) != nchars) {
    fprintf(stderr, "'%s': consumed %zu characters, expected %zu\n", s, (size_t)(end - s), nchars);
    pf_test_failures++;
    return;
  }
  char buf[64];
  snprintf(buf, sizeof buf, "%.*s", (int)nchars, s);
  CHECK(v == strtod(buf, NULL));
}

/* s is not a number: nothing consumed. */
static void no(const char *s) {
  char *end = NULL;
  const double v = pf_strtod_decimal(s, &end);
  if (end != s || v != 0.0) {
    fprintf(stderr, "'%s': read as a number (%g, %zu characters)\n", s, v, (size_t)(end - s));
    pf_test_failures++;
  }
}

int main(void) {
  ok("0", 1);
  ok("20", 2);
  ok("-3.25", 5);
  ok("+7", 2);
  ok(".5", 2);
  ok("5.", 2);
  ok("-.5e-3", 6);
  ok("1e5", 3);
  ok("1E+05", 5);
  ok("2.5e-308", 8);
  ok("  42", 4);           /* leading blanks, as strtod */
  ok("55mm", 2);           /* the unit is the caller's */
  ok("55 mm", 2);
  ok("1e", 1);             /* an exponent needs digits */
  ok("1e+", 1);
  ok("0.0x1", 3);          /* "0.0" then junk: only a lone 0 starts a hex literal */
  ok("10x", 2);
  no("0x14");
  no("0X14");
  no("-0x1");
  no("+0x1p3");
  no("0x");
  no("inf");
  no("-inf");
  no("infinity");
  no("nan");
  no("NAN(123)");
  no("");
  no(".");
  no("-");
  no("+.e5");
  no("e5");
  no("x1");
  no("mm55");
  CHECK(pf_strtod_decimal("12", NULL) == 12.0); /* end may be NULL */
  errno = 0;
  char *end;
  CHECK(pf_strtod_decimal("1e999", &end) == HUGE_VAL && errno == ERANGE && !*end);
  const char *nf[] = {"inf", "-inf", "+Infinity", "nan", "NAN(123)", " inf", "inf MPa", "info"};
  const size_t nfl[] = {3, 4, 9, 3, 8, 4, 3, 3};
  for (size_t i = 0; i < sizeof nf / sizeof nf[0]; i++) {
    end = NULL;
    CHECK(pf__nonfinite_text(nf[i], &end) == 1);
    CHECK(end == nf[i] + nfl[i]);
  }
  const char *fin[] = {"1e999", "-1e999", "1", "0x14", "in", "", "x", "1inf"};
  for (size_t i = 0; i < sizeof fin / sizeof fin[0]; i++) {
    end = NULL;
    CHECK(pf__nonfinite_text(fin[i], &end) == 0);
    CHECK(end == fin[i]);
  }
  CHECK(pf__nonfinite_text("nan", NULL) == 1);
  PF_TEST_END();
}
