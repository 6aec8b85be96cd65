#!/usr/bin/env bash
# test_signals_cli.sh: SIGINT and SIGTERM during a long run stop the work, remove every
# temp file, leave the earlier outputs untouched and exit 130 / 143 (issue 13). A real
# signal is sent to a running `pamfinger sensitivity` (a Sobol study far too long to
# finish), to `simulate` while it writes its report and to `simulate` in the middle of
# one long integration (the cancellation point of pf_simulate). Killing without our handler
# would leave the stage files (created before the work), so the checks can fail.
# Usage: bash test_signals_cli.sh PAMFINGER SOURCE_DIR   (run in a scratch directory)
set -u
PF=$1
SRC=$2
. "$(dirname "$0")/lib.sh"
rm -rf ./* 2>/dev/null
cp "$SRC/datasets/steps.csv" in.csv

# waits until FILE exists (the run has registered its outputs), at most ~10 s
wait_for() {
  for _ in $(seq 100); do
    compgen -G "$1" >/dev/null && return 0
    sleep 0.1
  done
  return 1
}

for sig in INT TERM; do
  echo "old $sig" >study.csv
  mkdir -p rep && echo "old report" >rep/report.md
  "$PF" sensitivity --input in.csv --method sobol --samples 4000 --force --csv study.csv \
    --report rep --threads 1 2>err.txt &
  pid=$!
  wait_for 'study.csv.tmp.*' || fail "$sig: the run never created its stage file"
  sleep 0.5
  kill -s $sig $pid
  wait $pid
  rc=$?
  want=$([ $sig = INT ] && echo 130 || echo 143)
  [ "$rc" = "$want" ] || fail "SIG$sig: exit $rc, expected $want"
  grep -q "interrupted by SIG$sig" err.txt || fail "SIG$sig message: $(cat err.txt)"
  [ "$(cat study.csv)" = "old $sig" ] || fail "SIG$sig: study.csv changed"
  [ "$(cat rep/report.md)" = "old report" ] || fail "SIG$sig: rep/report.md changed"
  left=$(find . -name '*.tmp.*')
  [ -z "$left" ] || fail "SIG$sig: temp files left: $left"
done

# a signal while the report of a long simulation is written
awk -F, '/^#/ {print; next} $1 == "time_s" {print; next} {for (k = 0; k < 4; k++) printf "%.17g,%s\n", $1 + k * 8.001, $2}' in.csv |
  sort -t, -k1,1g -s | awk -F, 'NR == 1 || /^#/ || $1 != p {print} {p = $1}' >long.csv
echo "old trace" >trace.csv
"$PF" simulate --input long.csv --output trace.csv --report srep 2>err.txt >/dev/null &
pid=$!
wait_for 'srep.tmp.*/*' || wait_for 'srep.tmp.*' || fail "simulate never staged its report"
kill -s INT $pid
wait $pid
rc=$?
[ "$rc" = 130 ] || fail "simulate SIGINT: exit $rc: $(cat err.txt)"
[ "$(cat trace.csv)" = "old trace" ] || fail "simulate SIGINT: trace.csv changed"
[ -e srep ] && fail "simulate SIGINT: srep created"
left=$(find . -name '*.tmp.*')
[ -z "$left" ] || fail "simulate SIGINT: temp files left: $left"

# a signal during one long integration (no report, no study: the only cancellation point
# is inside pf_simulate): about 1e8 steps, minutes uninterrupted; it must stop within
# seconds of the signal (without the cancellation point it would run on; after 15 s the
# test gives up and kills it)
printf 'time_s,alpha1_deg\n0,20\n100,30\n' >two.csv
echo "old trace" >long_out.csv
"$PF" simulate --input two.csv --output long_out.csv --set solver.h_max=1e-6 \
  --set solver.max_steps=1e9 2>err.txt >/dev/null &
sigint_long $! 'long_out.csv.tmp.*' "long simulate"
grep -q "cancelled by the caller" err.txt && fail "long simulate SIGINT: the cancellation shown as an error"
[ "$(cat long_out.csv)" = "old trace" ] || fail "long simulate SIGINT: long_out.csv changed"
left=$(find . -name '*.tmp.*')
[ -z "$left" ] || fail "long simulate SIGINT: temp files left: $left"

[ "$fails" = 0 ] || { echo "$fails failure(s)"; exit 1; }
echo "all signal checks passed"
