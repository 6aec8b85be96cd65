#!/bin/bash
# test_design_cli.sh: end-to-end checks of `pamfinger design`:
#   bad options give exit 2 and a message naming the option and its range (unit, levels,
#   alpha_1 outside the working range, levels x hold longer than the experiment, both
#   --alpha1 and --alpha1-range, --truth without --verify); a missing --params file
#   gives exit 1; an output that is an input is refused and the input is untouched; a
#   failed run leaves no output and keeps an existing one; a small design writes the
#   replay CSV that `simulate` and `identify --drive replay` read, the summary and the
#   report, and its rows say the design beats the staircase; --robust-cov reads the
#   covariance from identify's FITTED.ini (and refuses files without it).
# Usage: bash test_design_cli.sh PAMFINGER SOURCE_DIR   (run in a scratch directory)
set -u
PF="$1"
SRC="$2"
. "$SRC/tests/cli/lib.sh"

rm -rf exp.csv sum.csv rep
SMALL=(--duration 2s --levels 4 --evals 12)
expect 2 "--duration '8x': unknown unit 'x'" -- "$PF" design --out exp.csv --duration 8x
expect 2 "--duration '700s': out of range" -- "$PF" design --out exp.csv --duration 700s
expect 2 "--levels '100': expected a whole number from 2 to 64" -- "$PF" design --out exp.csv --levels 100
expect 2 "working range [15, 53] deg" -- "$PF" design --out exp.csv --alpha1 60deg
expect 2 "do not fit in the duration" -- "$PF" design --out exp.csv --levels 40 --duration 2s --min-hold 0.1s
expect 2 "--alpha1 and --alpha1-range exclude each other" -- "$PF" design --out exp.csv --alpha1 30deg --alpha1-range 20:40deg
expect 2 "--truth needs --verify" -- "$PF" design --out exp.csv --truth x.ini
expect 2 "--criterion 'X': expected D, A or E" -- "$PF" design --out exp.csv --criterion X
expect 2 "--max-pressure '600kpa': unknown unit 'kpa'" -- "$PF" design --out exp.csv --max-pressure 600kpa
expect 2 "--out EXPERIMENT.csv is required" -- "$PF" design
expect 2 "--sigma: unknown channel 'force'" -- "$PF" design --out exp.csv --sigma force=1
expect 1 "nope.ini" -- "$PF" design --out exp.csv --params nope.ini
[ -e exp.csv ] && fail "an output was left after failed runs"

# an output that is an input: refused, the input untouched
cp "$SRC/datasets/table1.ini" base.ini
cp base.ini base.orig
expect 1 "" -- "$PF" design --params base.ini --out base.ini "${SMALL[@]}"
cmp -s base.ini base.orig || fail "the input parameter file was changed"

# a failed run keeps an existing output: the report directory cannot be created
echo "old" > exp.csv
touch notadir
expect 1 "--report" -- "$PF" design --out exp.csv --report notadir/sub "${SMALL[@]}" --compare "$SRC/datasets/steps.csv"
[ "$(cat exp.csv)" = "old" ] || fail "an existing output was not kept after a failed run"
rm -f exp.csv

# a small design: outputs readable by simulate and identify
expect 0 "" -- "$PF" design --out exp.csv --summary sum.csv --report rep "${SMALL[@]}" \
  --compare "$SRC/datasets/steps.csv" --verify
head -c 0 out.txt
grep -q '^time_s,alpha1_rad,vref_V$' exp.csv || fail "EXPERIMENT.csv header"
shortest exp.csv sum.csv
[ "$(grep -vc '^#' exp.csv)" = 2002 ] || fail "EXPERIMENT.csv rows: $(grep -vc '^#' exp.csv)"
grep -q "predicted relative standard errors" exp.csv || fail "no prediction in EXPERIMENT.csv"
grep -q '^# .*=' exp.csv && fail "a comment line with '=' (would be read as a parameter)"
grep -q '^experiment,criterion,logdet' sum.csv || fail "summary header"
grep -qi nan sum.csv && fail "NaN in the summary"
[ -s rep/report.md ] && [ -s rep/input_vref.svg ] && [ -s rep/information_per_level.svg ] || fail "report files"
grep -q "What each level is for" rep/report.md || fail "report section"
# the designed criterion beats the staircase's (column 3 = log det)
awk -F, 'NR == 2 { d = $3 } /staircase/ { s = $3 } END { exit !(d > s) }' sum.csv || fail "design does not beat the staircase"
grep -q "verification" out.txt || fail "no verification table"
expect 0 "" -- "$PF" simulate --input exp.csv --output sim.csv

# --robust-cov: needs --robust N >= 2; a file without identify's table is an error; the
# FITTED.ini of identify is read and the report says where the points came from
expect 2 "--robust-cov needs --robust N" -- "$PF" design --out exp2.csv --robust-cov base.ini
expect 1 "no parameter table" -- "$PF" design --out exp2.csv --robust 2 --robust-cov base.ini "${SMALL[@]}"
expect 0 "" -- "$PF" identify --data "$SRC/datasets/synthetic/steps_noisy.csv" --fit E,n_i,zeta,omega_n --out fit.ini
expect 0 "" -- "$PF" design --out exp2.csv --robust 2 --robust-cov fit.ini --fit E,n_i,zeta,omega_n --report rep2 "${SMALL[@]}" --max-corr 1
grep -q "drawn from a previous fit's covariance" rep2/report.md || fail "report: robust points from the covariance"
expect 1 "flow.C was not fitted there" -- "$PF" design --out exp3.csv --robust 2 --robust-cov fit.ini "${SMALL[@]}"
[ -e exp3.csv ] && fail "an output was left after a failed --robust-cov run"
# a design that misses its correlation cap does not do its job: the closest input is
# written (as synthesize writes its least violating design), exit 1 with the reason
rm -f cap.csv capsum.csv
expect 1 "the design does not meet --max-corr 0.30 (worst predicted |corr|" -- \
  "$PF" design --out cap.csv --summary capsum.csv --max-corr 0.3 "${SMALL[@]}" --compare "$SRC/datasets/steps.csv"
grep -q "no input met the correlation cap 0.30" err.txt || fail "cap missed: no warning: $(cat err.txt)"
[ -s cap.csv ] && [ -s capsum.csv ] || fail "cap missed: the closest input was not written"
printf '' > /dev/null
[ "$fails" = 0 ] && echo "all design CLI checks passed"
exit $((fails > 0))
