#!/bin/bash
# test_identify_cli.sh: end-to-end checks of `pamfinger identify`:
#   bad inputs give the documented exit code and a message naming the problem (no force
#   column, unknown fit key, bounds lo >= hi, start outside the bounds, a run the linkage
#   cannot follow, --drive replay without vref_V), with no output file left behind;
#   a small fit writes FITTED.ini that `pamfinger simulate --params` accepts, and the
#   --summary CSV has the specified header; a parameter held by a bound has no interval
#   in the summary; the same recording given twice (or as its own validation) is refused.
# Usage: bash test_identify_cli.sh PAMFINGER SOURCE_DIR   (run in a scratch directory)
set -u
PF="$1"
SRC="$2"
. "$(dirname "$0")/lib.sh"

rm -f fitted.ini sum.csv
# a short slice of the synthetic steps run (2 s) keeps the fit quick
head -n 2006 "$SRC/datasets/synthetic/steps_noisy.csv" > short.csv
printf '# alpha_contact = 20 deg\ntime_s,alpha1_deg\n0,20\n0.001,20\n0.002,21\n' > noforce.csv
awk 'BEGIN { print "time_s,alpha1_deg,force_N"; for (i = 0; i < 20; i++) printf "%g,%g,%g\n", i * 0.001, 20 + 8 * i, 0.5 * i }' > badlink.csv
awk -F, 'BEGIN{OFS=","} /^#/ {print; next} {print $1,$2,$4}' short.csv > novref.csv

expect 1 "noforce.csv: no force_N column: identify needs a measured force" -- \
  "$PF" identify --data noforce.csv --out fitted.ini
expect 2 "unknown parameter 'Bogus'" -- "$PF" identify --data short.csv --fit E,Bogus --out fitted.ini
expect 2 "E, n_i, zeta, omega_n, C, b" -- "$PF" identify --data short.csv --fit E,Bogus --out fitted.ini
expect 2 "lower bound" -- "$PF" identify --data short.csv --bounds E=2MPa:1MPa --out fitted.ini
expect 1 "start value of muscle.E = 0.95 MPa is outside its bounds [1 MPa, 2 MPa]" -- \
  "$PF" identify --data short.csv --bounds E=1MPa:2MPa --out fitted.ini
expect 1 "badlink.csv: t = " -- "$PF" identify --data badlink.csv --out fitted.ini
expect 1 "alpha1 = " -- "$PF" identify --data badlink.csv --out fitted.ini
expect 1 "novref.csv: --drive replay needs a vref_V column" -- \
  "$PF" identify --data novref.csv --drive replay --out fitted.ini
expect 2 "--out FITTED.ini is required" -- "$PF" identify --data short.csv
[ -e fitted.ini ] && fail "a failed identify left fitted.ini behind"

# a small fit: 3 parameters on the 2-s slice, with report and summary
"$PF" identify --data short.csv --fit zeta,omega_n,C --out fitted.ini --summary sum.csv \
  --report rep -q > out.txt 2> err.txt
rc=$?
[ $rc = 0 ] || { fail "small fit exited $rc"; cat err.txt >&2; }
[ -s fitted.ini ] || fail "no fitted.ini"
shortest sum.csv
[ -s rep/report.md ] || fail "no report"
grep -q "^# pamfinger identify" fitted.ini || fail "fitted.ini lacks the fit summary header"
head -n 1 sum.csv | grep -qx "name,value,std_error,ci95_low,ci95_high,unit" || fail "summary header"
grep -q "^valve.zeta," sum.csv || fail "summary lacks valve.zeta"
grep -q "^cost,[0-9.e+-]*,,,,$" sum.csv || fail "summary cost row"
grep -q "^rmse_force_N,[0-9.e+-]*,,,,N$" sum.csv || fail "summary rmse row"
grep -qi "nan" sum.csv && fail "NaN in the summary"
"$PF" simulate --params fitted.ini --input "$SRC/datasets/steps.csv" --output sim.csv -q \
  || fail "simulate does not accept fitted.ini"
[ -s sim.csv ] || fail "simulate wrote nothing"
"$PF" params --params fitted.ini > /dev/null 2>&1 || fail "params does not accept fitted.ini"

# replay drive on the same slice runs too (the other parameters at the data's truth)
"$PF" identify --data short.csv --fit zeta,omega_n --drive replay --out fitted2.ini -q \
  --set muscle.E=1.1MPa --set muscle.n_i=1.48 --set flow.C=4.5e-9 --set flow.b=0.33 \
  || fail "replay fit failed"

# a fit the model cannot make (valve only, muscle and flow wrong: s^2 ~ 50): FAILED,
# exit 1, no output file
rm -f fitted3.ini
expect 1 "the fit FAILED (no output written)" -- \
  "$PF" identify --data short.csv --fit zeta,omega_n --drive replay --out fitted3.ini
[ -e fitted3.ini ] && fail "a FAILED fit wrote fitted3.ini"
grep -q "^VERDICT: failed" out.txt || fail "the verdict is not printed first"

# an estimate held by a bound (zeta, truth 1.5, bounded at 1.49): the summary gives no
# s.e. or interval for it (they would look confident; the bound, not the data, holds it)
# and names the bound; the other parameter keeps its interval
expect 0 "use its numbers with care" -- "$PF" identify --data short.csv --fit zeta,omega_n --drive replay \
  --set muscle.E=1.1MPa --set muscle.n_i=1.48 --set flow.C=4.5e-9 --set flow.b=0.33 --set valve.zeta=1.2 \
  --bounds zeta=1:1.49 --out fb.ini --summary fb.csv
grep -q "valve.zeta ended on a bound" out.txt || fail "bounded fit: no warning: $(head -5 out.txt)"
grep -qx "valve.zeta,1.49,,,," fb.csv || fail "bounded fit: interval of a parameter on its bound: $(grep ^valve.zeta fb.csv)"
grep -qx "on_bound:valve.zeta,1.49,,,," fb.csv || fail "bounded fit: no on_bound row"
grep -qE "^valve.omega_n,[0-9.]+,[0-9.]+,[0-9.]+,[0-9.]+,rad/s$" fb.csv || fail "bounded fit: omega_n lost its interval"
# the same recording twice (a copy): refused, it would count twice; validation on it too
cp short.csv copy.csv
expect 1 "--data short.csv and --data copy.csv are the same recording" -- \
  "$PF" identify --data short.csv --data copy.csv --fit zeta --out dup.ini
expect 1 "--validate copy.csv is the same recording as --data short.csv" -- \
  "$PF" identify --data short.csv --validate copy.csv --fit zeta --out dup.ini
[ -e dup.ini ] && fail "a refused duplicate wrote dup.ini"

[ "$fails" = 0 ] || { echo "$fails failure(s)"; exit 1; }
echo "all identify CLI checks passed"
