#!/usr/bin/env bash
# test_ugly_cli.sh: what a demanding new user's ugly inputs found. design reads its
# --compare runs and --truth only after the design's work: a bad one (an empty file)
# must fail at once, naming the file, not minutes later (the test gives it 30 s; the
# design alone takes minutes). design --seed is checked like every --seed (an overflow
# or a negative number is a usage error with the range, not a silent wrap). A metric that
# no varied parameter moves (every normalised sensitivity exactly 0: the command sits at
# the valve's limit on a constant out-of-range angle) is said so, not "X matters most".
# A report whose SVG cannot be written whole (over the file-size limit: PLplot's driver
# ignores failed writes) fails with the reason and leaves nothing, instead of a "wrote"
# over cut plots. An output in a missing directory says the directory does not exist; an
# input that is a directory says so (not "read error"); an angle column in the wrong unit
# gets the question whether it is degrees or radians; a path through fewer than 3
# distinct points is refused (any linkage "fits" it exactly); "-" as an output name
# (standard output by convention) is refused, not made a file called "-".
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

cp "$SRC/datasets/steps.csv" in.csv
# the report's first SVG is ~900 kB, report.md 5 kB: with 300 kB the SVG write fails
( ulimit -f 300; exec "$PF" simulate --input in.csv --report rep ) >out.txt 2>err.txt
rc=$?
[ $rc = 1 ] || fail "cut SVG: exit $rc (expected 1): $(cat err.txt)"
grep -q "rep/force_time.svg: cannot write: File too large" err.txt || fail "cut SVG: message: $(cat err.txt)"
grep -q "wrote" err.txt && fail "cut SVG: reported as written: $(cat err.txt)"
[ -e rep ] && fail "cut SVG: rep/ left behind: $(ls rep)"
no_temps "cut SVG"
expect 1 "--output nodir/o.csv: cannot be created: the directory 'nodir' does not exist" -- \
  "$PF" simulate --input in.csv --output nodir/o.csv
mkdir adir
expect 1 "adir: is a directory, expected a CSV file" -- "$PF" simulate --input adir --output o.csv
expect 1 "adir: is a directory, expected a parameter file (.ini)" -- "$PF" params --params adir
printf 'time_s,alpha1_rad\n0,20\n0.5,30\n1,40\n' >degrees.csv
expect 1 "read as degrees every value would be inside it; is the column alpha1_deg?" -- \
  "$PF" simulate --input degrees.csv --output o.csv
printf 'time_s,alpha1_deg\n0,0.35\n0.5,0.5\n1,0.7\n' >radians.csv
expect 1 "is the column alpha1_rad?" -- "$PF" simulate --input radians.csv --output o.csv
printf 'x,y\n1,2\n1,2\n3,4\n1,2\n3,4\n' >two.csv
expect 1 "two.csv: need at least 3 distinct points (the 5 rows hold 2)" -- "$PF" synthesize path --points two.csv --summary s.csv
expect 1 "--output -: writing to standard output is not supported" -- "$PF" simulate --input in.csv --output -
expect 1 "--report -: writing to standard output is not supported" -- "$PF" simulate --input in.csv --report -
[ -e - ] && fail "a file or directory named '-' was made"
expect 1 "--out nodir/sub: cannot create the directory: No such file or directory (its parent directory does not exist)" -- \
  "$PF" demo --out nodir/sub --data "$SRC/datasets"
[ -e o.csv ] || [ -e s.csv ] && fail "a refused input wrote output"

[ "$fails" = 0 ] || { echo "$fails failure(s)"; exit 1; }
echo "all ugly-input checks passed"
