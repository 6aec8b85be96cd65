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
sigint_long "$pid" "f.ini.tmp.*" "identify --starts 4" 8
echo "stopped ${stop_s} s after SIGINT"
[ "$(cat f.ini)" = "old fit" ] || fail "the earlier f.ini was changed"
[ -e rep ] && fail "a report of an interrupted fit: $(ls rep)"
no_temps "identify SIGINT"

[ "$fails" = 0 ] || { echo "$fails failure(s)"; exit 1; }
echo "all cancel checks passed"
