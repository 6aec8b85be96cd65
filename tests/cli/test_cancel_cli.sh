#!/usr/bin/env bash
# test_cancel_cli.sh: SIGINT stops `identify --starts N` with parallel starts within one
# iteration. Before, the running starts did not look at the cancel (only a serial fit
# called back per iteration): each ran to its end, 20-70 s after the Ctrl-C on this
# machine, before the exit 130. The run must end within 8 s of the signal, exit 130, keep
# the earlier output and leave no temp file.
# Usage: bash test_cancel_cli.sh PAMFINGER SOURCE_DIR   (run in a scratch directory)
set -u
PF="$1"; SRC="$2"
. "$(dirname "$0")/lib.sh"
rm -rf ./* 2>/dev/null

echo "old fit" >f.ini
"$PF" identify --data "$SRC/datasets/synthetic/steps_noisy.csv" --out f.ini --starts 4 --threads 2 \
  --report rep 2>err.txt >/dev/null &
pid=$!
for _ in $(seq 100); do compgen -G "f.ini.tmp.*" >/dev/null && break; sleep 0.1; done
sleep 1 # the starts are running
kill -s INT "$pid"
t0=$(date +%s.%N)
for _ in $(seq 80); do kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
if kill -0 "$pid" 2>/dev/null; then
  fail "identify --starts 4 still running 8 s after SIGINT"
  kill -s KILL "$pid"
fi
wait "$pid"
rc=$?
echo "stopped $(echo "$(date +%s.%N) - $t0" | bc) s after SIGINT"
[ "$rc" = 130 ] || fail "identify SIGINT: exit $rc: $(cat err.txt)"
grep -q "interrupted by SIGINT" err.txt || fail "identify SIGINT message: $(cat err.txt)"
[ "$(cat f.ini)" = "old fit" ] || fail "the earlier f.ini was changed"
[ -e rep ] && fail "a report of an interrupted fit: $(ls rep)"
no_temps "identify SIGINT"

[ "$fails" = 0 ] || { echo "$fails failure(s)"; exit 1; }
echo "all cancel checks passed"
