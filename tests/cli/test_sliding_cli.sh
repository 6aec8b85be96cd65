#!/usr/bin/env bash
# test_sliding_cli.sh: a PI controller whose integrator slides along a valve limit (the
# anti-windup switch of docs/model.md section 5, a Filippov sliding mode) simulates:
# exit code 0, a complete trace with V_ref held exactly at the limit for a while and
# never beyond the valve range, no NaN, --verbose says how long it slid, no "known
# limitation". An ordinary step-budget failure keeps its own message.
# Usage: bash test_sliding_cli.sh PAMFINGER SOURCE_DIR   (run in a scratch directory)
set -u
PF=$1
SRC=$2
. "$(dirname "$0")/lib.sh"

# check_trace FILE VMIN VMAX: 8001 rows, finite numbers, vref_V within [VMIN, VMAX] and
# exactly VMIN on at least 10 samples (the sliding intervals and the saturation)
check_trace() {
  local f=$1 lo=$2 hi=$3 r
  [ -s "$f" ] || { fail "$f: no output"; return; }
  r=$(awk -F, -v lo="$lo" -v hi="$hi" '/^#/ { next }
    !h { for (i = 1; i <= NF; i++) if ($i == "vref_V") c = i; h = 1; next }
    { n++; if ($0 ~ /nan|inf/) bad++; v = $c + 0; if (v < lo || v > hi) out++; if (v == lo) at++ }
    END { printf "%d %d %d %d", n, bad, out, at }' "$f")
  set -- $r
  [ "$1" = 8001 ] || fail "$f: $1 rows, expected 8001"
  [ "$2" = 0 ] || fail "$f: $2 rows with nan/inf"
  [ "$3" = 0 ] || fail "$f: $3 rows with V_ref outside [$lo, $hi] V"
  [ "$4" -ge 10 ] || fail "$f: V_ref at the limit $lo V on only $4 samples"
}

rm -f s1.csv s2.csv s3.csv s4.csv
expect 0 "the command slid along a valve limit" -- \
  "$PF" simulate --input "$SRC/datasets/steps.csv" --output s1.csv --set controller.Ki=20 --verbose
grep -qiF "known limitation" err.txt && fail "steps: still called a known limitation"
grep -qF "error" err.txt && fail "steps: an error: $(head -c 400 err.txt)"
check_trace s1.csv 0 10

expect 0 "the command slid along a valve limit" -- \
  "$PF" simulate --input "$SRC/datasets/paper_free_motion.csv" --output s2.csv \
  --set controller.Ki=100 --set valve.V_min=-2 --verbose
check_trace s2.csv -2 10

# a budget too small for the run: the plain message
expect 1 "step budget solver.max_steps = 100 exhausted" -- \
  "$PF" simulate --input "$SRC/datasets/steps.csv" --output s3.csv --set controller.Ki=20 \
  --set solver.max_steps=100
[ -e s3.csv ] && fail "partial output s3.csv"

# a PI gain that does not slide: no sliding reported
expect 0 "" -- "$PF" simulate --input "$SRC/datasets/steps.csv" --output s4.csv --set controller.Ki=2 --verbose
grep -qF "slid" err.txt && fail "Ki = 2 reported sliding: $(head -c 300 err.txt)"

[ "$fails" = 0 ] || exit 1
echo "sliding along a valve limit: ok"
