#!/usr/bin/env bash
# test_ugly_cli.sh: what a demanding new user's ugly inputs found. design reads its
# --compare runs and --truth only after the design's work: a bad one (an empty file)
# must fail at once, naming the file, not minutes later (the test gives it 30 s; the
# design alone takes minutes). design --seed is checked like every --seed (an overflow
# or a negative number is a usage error with the range, not a silent wrap). A metric that
# no varied parameter moves (every normalised sensitivity exactly 0: the command sits at
# the valve's limit on a constant out-of-range angle) is said so, not "X matters most".
# Usage: bash test_ugly_cli.sh PAMFINGER SOURCE_DIR   (run in a scratch directory)
set -u
PF="$1"; SRC="$2"
. "$(dirname "$0")/lib.sh"
rm -rf ./* 2>/dev/null

: >empty.csv
expect 1 "pamfinger design: error: empty.csv: empty file" -- timeout 30 "$PF" design --out d.csv --compare empty.csv
expect 1 "notthere.ini" -- timeout 30 "$PF" design --out d.csv --verify --truth notthere.ini
[ -e d.csv ] && fail "design wrote d.csv for a bad input"
for s in 99999999999999999999 -1 4294967296 1x; do
  expect 2 "--seed '$s': expected a whole number from 0 to 4294967295" -- "$PF" design --out d.csv --seed "$s"
done
no_temps "design"

printf 'time_s,alpha1_deg\n0,170\n0.1,170\n' >flat.csv
expect 0 "" -- "$PF" sensitivity --input flat.csv --threads 1
grep -q "rmse_N does not move with any varied parameter" out.txt || fail "flat metric reading: $(grep reading out.txt)"
grep -q "matters most for rmse_N\|dominates rmse_N" out.txt && fail "a constant metric ranked: $(grep reading out.txt)"

[ "$fails" = 0 ] || { echo "$fails failure(s)"; exit 1; }
echo "all ugly-input checks passed"
