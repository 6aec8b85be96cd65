#!/usr/bin/env bash
# test_ux_cli.sh: what a demanding new user runs into. A write over the file-size limit
# (ulimit -f) fails like a full disk (exit 1, "File too large", the existing output kept,
# no temp file left) instead of the process being killed by SIGXFSZ.
# Usage: bash test_ux_cli.sh PAMFINGER SOURCE_DIR   (run in a scratch directory)
set -u
PF=$1
SRC=$2
. "$(dirname "$0")/lib.sh"
rm -rf ./* 2>/dev/null
cp "$SRC/datasets/steps.csv" in.csv
no_temps() { # no temp file anywhere below .
  local t
  t=$(find . -name '*.tmp.*' | head -3)
  [ -z "$t" ] || fail "temp files left after $1: $t"
}

# --- over the file-size limit: a clean failure, not SIGXFSZ (the trace is ~1.7 MB)
echo keep >big.csv
( ulimit -f 64; exec "$PF" simulate --input in.csv --output big.csv --report rep ) >out.txt 2>err.txt
rc=$?
[ $rc = 1 ] || fail "ulimit -f: exit $rc (expected 1; 153 = killed by SIGXFSZ)"
grep -q "File too large" err.txt || fail "ulimit -f: no 'File too large': $(cat err.txt)"
[ "$(cat big.csv)" = keep ] || fail "ulimit -f: the existing output changed"
[ -e rep ] && fail "ulimit -f: a report directory was created"
no_temps "ulimit -f"

[ "$fails" = 0 ] || { echo "$fails failure(s)"; exit 1; }
echo "all ux CLI checks passed"
