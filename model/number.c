/*
 * number.c: the one decimal number reader of pamfinger (pf_strtod_decimal). Every number
 * read from a user's text (CSV cells, parameter files, --set, command-line options) goes
 * through it, so that all of them accept the same form.
 *
 * Assumptions and choices:
 *   - Accepted: [+-]digits[.digits][(e|E)[+-]digits], also ".5" and "5." (a digit on at
 *     least one side of the point). strtod alone also reads hexadecimal ("0x14" is 20),
 *     "inf", "infinity" and "nan(...)": a device engineer who writes 0x14 in a force
 *     column means no such thing, so those are not numbers here (a "0x" prefix makes the
 *     whole text not a number, rather than a 0 followed by a unit "x..").
 *   - The form is checked first, then strtod (C locale: '.' is the point) converts the
 *     same characters, so rounding is strtod's (correctly rounded in glibc).
 *   - Leading blanks are skipped as strtod does; what follows the number is left to the
 *     caller (through *end), which decides whether a unit or nothing may follow.
 *   - Out-of-range magnitudes give +-HUGE_VAL or 0 with errno = ERANGE, as strtod.
 */
#include "pf_model.h"
#include "model_internal.h"

#include <ctype.h>
#include <math.h>
#include <stdlib.h>

static const char *digits(const char *p) {
  while (*p >= '0' && *p <= '9') p++;
  return p;
}

double pf_strtod_decimal(const char *s, char **end) {
  const char *p = s;
  while (isspace((unsigned char)*p)) p++;
  const char *num = p;
  if (*p == '+' || *p == '-') p++;
  const char *int_end = digits(p);
  int nd = (int)(int_end - p);
  p = int_end;
  if (*p == '.') {
    const char *frac_end = digits(p + 1);
    nd += (int)(frac_end - p - 1);
    p = frac_end;
  }
  if (nd == 0) { /* no digit: not a number (this also refuses inf and nan) */
    if (end) *end = (char *)s;
    return 0.0;
  }
  if (*p == 'e' || *p == 'E') { /* the exponent only counts with digits, as in strtod */
    const char *q = p + 1;
    if (*q == '+' || *q == '-') q++;
    const char *exp_end = digits(q);
    if (exp_end > q) p = exp_end;
  }
  /* "0x..": a hexadecimal literal as a whole, so no number at all (not "0" followed by
   * a unit "x.."), and the caller reports the whole text as not a number */
  const char *d0 = num + (*num == '+' || *num == '-');
  if (p == int_end && int_end == d0 + 1 && *d0 == '0' && (*p == 'x' || *p == 'X')) {
    if (end) *end = (char *)s;
    return 0.0;
  }
  char *e2;
  const double v = strtod(num, &e2);
  if (e2 != p) { /* cannot happen in the C locale; refuse rather than guess */
    if (end) *end = (char *)s;
    return 0.0;
  }
  if (end) *end = (char *)p;
  return v;
}

int pf__nonfinite_text(const char *s, char **end) {
  char *d, *e = (char *)s;
  (void)pf_strtod_decimal(s, &d);
  /* no decimal number there ("1e999" is one, too large: the caller's range check), but
   * strtod reads a non-finite value */
  const int yes = d == s && !isfinite(strtod(s, &e)) && e != s;
  if (end) *end = yes ? e : (char *)s;
  return yes;
}
