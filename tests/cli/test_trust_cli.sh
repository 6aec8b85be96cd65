#!/usr/bin/env bash
# test_trust_cli.sh: the simulate report says what to trust and what not, and design's
# refusals name what the user can change. Before: the report's accuracy guard warning was
# on stderr only (the report of a run whose F may be off by more than 1e-4 N looked like
# any other), a replayed V_ref that the valve clips was not in the report, nothing said
# that the parameters were still the paper's defaults; design refused `--min-hold 0.05s`
# with "ramp 0.08 s: expected in (0, minimum hold 0.05 s)" (a ramp no option sets) even
# with one fixed --alpha1, which has no ramps, and "2 levels x minimum hold 0.01 s = 0.02 s
# do not fit in the duration 0.05 s" when the sample rate was the reason.
# Usage: bash test_trust_cli.sh PAMFINGER SOURCE_DIR   (run in a scratch directory)
set -u
PF="$1"; SRC="$2"
. "$(dirname "$0")/lib.sh"
rm -rf ./* 2>/dev/null
D="$SRC/datasets"

# a lightly damped valve whose refinement cannot finish in the step budget: the warning
# is in the report's "What to trust" section, in the guard's words
expect 0 "F may be off by more than 1e-04 N" -- "$PF" simulate --input "$D/paper_free_motion.csv" \
  --set valve.zeta=0.1 --set solver.max_steps=100000 --report warn
grep -q "^## What to distrust" warn/report.md || fail "no What to distrust section"
grep -qF "**Warning:** Solver accuracy: F may be off by more than 1e-04 N" warn/report.md ||
  fail "the guard's warning is not in the report: $(sed -n '/What to distrust/,/Plots/p' warn/report.md)"
grep -qF "41 of the 43 physical parameters are the built-in defaults" warn/report.md ||
  fail "the report does not say how many parameters are defaults"
# a well-damped default run: the guard's estimate, no warning
expect 0 "" -- "$PF" simulate --input "$D/steps.csv" --report ok -q
grep -q "Solver accuracy: the accuracy guard (docs/model.md section 9) predicted |F - F_converged| = [0-9.e+-]* N at these tolerances, within the target of 0.0001 N" ok/report.md ||
  fail "no accuracy estimate in the report: $(sed -n '/What to distrust/,/Plots/p' ok/report.md)"
grep -q "Warning" ok/report.md && fail "a warning in a well-damped run's report: $(grep Warning ok/report.md)"
grep -qF "42 of the 43 physical parameters are the built-in defaults" ok/report.md || fail "defaults not counted (steps.csv sets alpha_contact)"
# parameters from a file are the user's: not called defaults
expect 0 "" -- "$PF" simulate --input "$D/steps.csv" --params "$D/table1.ini" --report file -q
grep -qF "physical parameters are the built-in defaults" file/report.md &&
  fail "parameters of a file called defaults: $(grep 'built-in defaults' file/report.md)"
# a replayed command outside the valve's range: clipped, said in the report
printf 'time_s,alpha1_deg,vref_V\n0,30,1\n0.1,30,20\n0.2,30,2\n' >vr.csv
expect 0 "is outside the valve's range" -- "$PF" simulate --input vr.csv --report vr
grep -qF "1 of 3 recorded V_ref samples (first at t = 0.1 s: 20 V) lie outside the valve's range [0, 10] V" vr/report.md ||
  fail "the clipped replay is not in the report: $(sed -n '/What to distrust/,/Plots/p' vr/report.md)"
grep -qiE "(^|[^a-z])(nan|inf)([^a-z]|$)" warn/report.md ok/report.md vr/report.md &&
  fail "NaN or Inf in a report: $(grep -iE '(^|[^a-z])(nan|inf)([^a-z]|$)' warn/report.md ok/report.md vr/report.md | head -3)"

# design: the refusal names the hold and the ramp; one fixed angle has no ramps
expect 2 "minimum hold 0.05 s: must be longer than the ramp of 0.08 s between alpha_1 set-points" -- \
  "$PF" design --out d.csv --min-hold 0.05s
expect 2 "(at 10 Hz: 2 x 1 samples needed, 1 sample intervals available)" -- \
  "$PF" design --out d.csv --duration 0.05s --levels 2 --rate 10Hz --min-hold 0.01s
[ -e d.csv ] && fail "a refused design wrote d.csv"
expect 0 "" -- "$PF" design --out d.csv --min-hold 0.05s --alpha1 30deg --evals 2 --levels 2 --duration 1s \
  --max-corr 1 --threads 1 -q
[ -s d.csv ] || fail "design with one fixed angle and a 50 ms hold wrote no d.csv"
no_temps "trust"

[ "$fails" = 0 ] || { echo "$fails failure(s)"; exit 1; }
echo "all trust checks passed"
