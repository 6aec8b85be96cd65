#!/usr/bin/env bash
# test_sensitivity_cli.sh: end-to-end checks of `pamfinger sensitivity`: bad --vary specs
# (unknown key with a suggestion, lo >= hi, a range leaving the admissible range, a word
# option, malformed specs) exit 2 with a clear message; a small local study writes the CSV
# with the exact header, one row per (metric, parameter) pair and no "nan"; a failing
# range is recorded, not fatal (but a sweep of which nothing ran is exit 1, and a partial
# one reads as partial); a grid writes the report; thread count does not matter; runs the
# accuracy guard warned about are counted and named on stderr and in the report.
# Usage: bash test_sensitivity_cli.sh PAMFINGER SOURCE_DIR   (run in a scratch directory)
set -u
PF=$1
SRC=$2
. "$(dirname "$0")/lib.sh"

# a short steps-like input (docs/model.md section 9 levels 15 -> 45 -> 25 deg, 1 kHz, 2 s)
awk 'BEGIN { print "# alpha_contact = 20 deg"; print "time_s,alpha1_deg";
  for (i = 0; i <= 2000; i++) { k = int(i / 1000); tt = (i - 1000 * k) / 1000;
    if (k == 0) d = 15; else { lo = (k == 1) ? 15 : 45; hi = (k == 1) ? 45 : 25;
      d = (tt < 0.08) ? lo + (hi - lo) * tt / 0.08 : hi }
    printf "%.3f,%.17g\n", i / 1000, d } }' > in.csv

S="$PF sensitivity --input in.csv"
expect 2 "unknown parameter 'controller.kp'" -- $S --vary controller.kp=0.1:1
grep -qF "controller.Kp" err.txt || fail "no suggestion for controller.kp: $(cat err.txt)"
# one set of names for every subcommand: short keys resolve for --vary as for --fit/--set
expect 2 "did you mean controller.Kp" -- $S --vary Kpp=0.1:1
expect 2 "did you mean controller.Kp" -- $PF identify --data in.csv --fit Kpp --out never.ini
expect 1 "did you mean controller.Kp" -- $PF simulate --input in.csv --output never.csv --set Kpp=1
expect 2 "must be less than" -- $S --vary controller.Kp=1:0.1
expect 2 "must be less than" -- $S --vary controller.Kp=0.5:0.5
expect 2 "controller.Kp = -1 is out of range (expected >= 0" -- $S --vary controller.Kp=-1:1
expect 2 "spring.F_m0 = -5N is out of range (expected" -- $S --vary spring.F_m0=-5N:20N
expect 2 "word option" -- $S --vary linkage.tendon=0:1
expect 2 "expected" -- $S --vary controller.Kp
expect 2 "expected" -- $S --vary controller.Kp=0.1
expect 2 "N '1': expected a whole number from 2 to 10000" -- $S --vary controller.Kp=0.1:1:1
expect 2 "given twice" -- $S --vary controller.Kp=0.1:1 --vary controller.Kp=0.2:1
expect 2 "--method" -- $S --method bogus
expect 2 "exactly two" -- $S --method grid --vary controller.Kp=0.1:1
expect 2 "unknown metric" -- $S --method grid --metric bogus
expect 2 "--input" -- $PF sensitivity
expect 1 "" -- $PF sensitivity --input does_not_exist.csv

# a small local study with units in the --vary ranges
expect 0 "" -- $S --vary Kp=0.1:1 --vary "spring.F_m0=5 N:20 N" --csv local.csv --report rep -q
grep -q '^rmse_N,controller.Kp,' local.csv || fail "--vary Kp did not resolve to controller.Kp"
[ "$(head -1 local.csv)" = "metric,parameter,nominal,value,normalized_sensitivity" ] || fail "local CSV header: $(head -1 local.csv)"
[ "$(wc -l < local.csv)" = "19" ] || fail "local CSV rows: $(wc -l < local.csv) (expected 1 + 9 x 2)"
grep -qi "nan\|inf" local.csv && fail "nan/inf in local.csv"
grep -q "^rmse_N,controller.Kp,0.28,[0-9.e-]*,-[0-9]" local.csv || fail "rmse_N/Kp row: $(grep ^rmse_N local.csv)"
[ -s rep/report.md ] && [ -s rep/runs.csv ] || fail "report files missing"
grep -q "tornado" rep/report.md || fail "no tornado chart in the report"
grep -qi "nan" rep/runs.csv && fail "nan in runs.csv"

# defaults (5 parameters), stdout summary
expect 0 "" -- $S --threads 2
grep -q "controller.Kd" out.txt || fail "default parameters not in the summary"

# failing runs are recorded, not fatal; thread count does not change the numbers
expect 0 "could not be simulated" -- $S --method sweep --vary muscle.l0=20mm:170mm:4 --csv sw1.csv --threads 1
grep -q ",failed," sw1.csv || fail "no failed row in sweep CSV"
expect 0 "" -- $S --method sweep --vary muscle.l0=20mm:170mm:4 --csv sw2.csv --threads 2 -q
cmp -s sw1.csv sw2.csv || fail "sweep CSV differs between 1 and 2 threads"
# the reading claims only what ran: a sweep with 1 of 3 points simulated shows no trend
# over the range asked; a sweep whose every point fails (only the nominal ran) is exit 1
expect 0 "could not be simulated" -- $S --method sweep --vary muscle.l_i=100mm:300mm:3
grep -q "Sweeping muscle.l_i from 0.1 to 0.3 m: only 1 of 3 points could be simulated (0.1 m, rmse_N = " out.txt ||
  fail "partial sweep reading: $(grep reading out.txt)"
grep -q "moves rmse_N" out.txt && fail "partial sweep: a trend over the range asked: $(grep reading out.txt)"
expect 1 "none of the 3 runs of the study could be simulated (only the nominal point ran); first reason: muscle.l_i = 200 mm" -- \
  $S --method sweep --vary muscle.l_i=200mm:300mm:3 --csv never.csv
[ -e never.csv ] && fail "a study that computed nothing wrote its CSV"

# a small grid and sobol with a report
expect 0 "" -- $S --method grid --vary controller.Kp=0.1:1:4 --vary spring.F_m0=5:20:3 --report repg -q
ls repg/*heat*.svg >/dev/null 2>&1 || fail "no heat map"
expect 0 "" -- $S --method sobol --samples 8 --boot 20 --vary controller.Kp=0.1:1 --vary spring.F_m0=5:20 --csv sob.csv -q
head -1 sob.csv | grep -q "^metric,parameter,S1,S1_lo,S1_hi,ST" || fail "sobol CSV header"
grep -qi "nan" sob.csv && fail "nan in sobol CSV"
shortest local.csv sw1.csv sob.csv

# Morris on the steps input: trajectories through small Kp, where every step of F is too
# small to count, leave the step metrics out; the report says which metrics rest on fewer
expect 0 "" -- $PF sensitivity --input "$SRC/datasets/steps.csv" --method morris --report mo -q
grep -q "Fewer trajectories for some metrics: overshoot_pct [0-9]* of 20" mo/report.md ||
  fail "Morris report does not say that overshoot_pct rests on fewer trajectories"
grep "Fewer trajectories" mo/report.md | grep -q "rmse_N" && fail "rmse_N listed among the metrics with fewer trajectories"

# the accuracy guard's per-run warnings reach the user: a lightly damped valve (zeta = 0.1)
# whose refinement cannot finish within the step budget is named, in simulate's words, on
# stderr and in the report; the well-damped rows are not
expect 0 "1 of 4 runs: F may be off by more than 1e-04 N at these solver settings" -- \
  $PF sensitivity --input "$SRC/datasets/paper_free_motion.csv" --vary valve.zeta=0.1:1.5:3 --method sweep \
  --set solver.max_steps=100000 --report guardrep
grep -qF "(run 1)" err.txt || fail "the warned run is not named: $(cat err.txt)"
grep -qF "step budget solver.max_steps" err.txt || fail "no cause in the guard warning: $(cat err.txt)"
grep -qF "Accuracy guard: 1 of 4 runs: F may be off" guardrep/report.md || fail "no guard warning in the report"
expect 0 "" -- $PF sensitivity --input "$SRC/datasets/paper_free_motion.csv" --vary valve.zeta=0.8:1.5:2 --method sweep \
  --set solver.max_steps=100000
grep -qF "F may be off" err.txt && fail "guard warning on well-damped runs: $(cat err.txt)"

[ "$fails" = 0 ] && echo "all sensitivity CLI checks passed"
exit $((fails > 0))
