#!/usr/bin/env bash
# test_newuser_cli.sh: what a demanding new user's ugly inputs found (each check failed on
# the binary before its fix). An endless binary input (a private character device like
# /dev/zero, made with mknod in this scratch directory; root only) given as a run CSV, a
# parameter file, a points or finger table is refused at its first NUL byte (it filled
# the memory without end); a NUL in a quoted cell too. `sensitivity` on an input its
# nominal point cannot simulate says so naming the file before it runs the study. A
# replayed vref_V outside the valve's range is clipped silently no more: a warning with
# the file, the first value and the range. `synthesize finger --finger` takes lengths in
# (0, 1000) mm like --finger-set (1e300 reached the solver). `demo --out DIR` never
# replaces a DIR/README.md that is not an earlier demo's index (`--out .` in a checkout
# replaced the repository's README, `--out` = `--data` the data's).
# Usage: bash test_newuser_cli.sh PAMFINGER SOURCE_DIR   (run in a scratch directory)
set -u
PF=$1
SRC=$2
. "$(dirname "$0")/lib.sh"
rm -rf ./* 2>/dev/null

# --- an endless binary stream: refused at once, not read into memory (timeout: the old
# reader grew without bound; KILL because it ignored the TERM while reading)
if mknod zero c 1 5 2>/dev/null; then
  t() { timeout -s KILL 20 "$@"; }
  expect 1 "zero:1:1: the cell contains a NUL byte" -- t "$PF" simulate --input zero --output o.csv
  expect 1 "zero:1: NUL byte in line" -- t "$PF" params --params zero
  expect 1 "zero:1:1: the cell contains a NUL byte" -- t "$PF" identify --data zero --out o.ini
  expect 1 "zero:1:1: the cell contains a NUL byte" -- t "$PF" synthesize path --points zero --out o.csv
  expect 1 "zero:1:1: the cell contains a NUL byte" -- t "$PF" synthesize finger --finger-set zero:x --out o.ini
  [ -e o.csv ] || [ -e o.ini ] && fail "an output was written for a binary input"
else
  echo "SKIP: mknod not permitted (not root): the endless-device checks are skipped"
fi
printf 'time_s,alpha1_rad\n0,"0.3\n\0\0\0\0' >qnul.csv
expect 1 "qnul.csv:3: NUL byte inside a quoted cell" -- "$PF" simulate --input qnul.csv --output o.csv
printf '# note\0junk\ntime_s,alpha1_rad\n0,0.3\n0.001,0.3\n' >cnul.csv
expect 1 "cnul.csv:1:1: the cell contains a NUL byte" -- "$PF" simulate --input cnul.csv --output o.csv
[ -e o.csv ] && fail "an output was written for a NUL byte"

# --- sensitivity: the nominal run fails, so no study runs (was: 55 runs, then an error
# without the file's name)
printf 'time_s,alpha1_rad\n0,5\n0.001,5\n0.002,5\n' >unasm.csv
expect 1 "unasm.csv: the nominal run (the parameters as given) cannot be simulated, so no study was run: t = 0 s: alpha1 = 286.479 deg cannot be assembled" \
  -- "$PF" sensitivity --input unasm.csv --csv s.csv
grep -q "none of the" err.txt && fail "sensitivity ran the study on an input its nominal point cannot run"
[ -e s.csv ] && fail "sensitivity wrote s.csv for a failed nominal run"

# --- a replayed command outside [V_min, V_max]: warned, with the range
printf 'time_s,alpha1_rad,vref_V\n0,0.5,100\n0.001,0.5,1\n0.002,0.5,2\n' >vbig.csv
expect 0 "vbig.csv: vref_V = 100 V at t = 0 s is outside the valve's range [0, 10] V (valve.V_min, valve.V_max; 1 of 3 samples)" \
  -- "$PF" simulate --input vbig.csv --output v.csv
expect 0 "" -- "$PF" simulate --input vbig.csv --output v.csv --closed-loop
grep -q "vref_V" err.txt && fail "closed loop: a warning about the ignored vref_V column: $(cat err.txt)"
expect 0 "" -- "$PF" simulate --input "$SRC/datasets/synthetic/steps_noisy.csv" --output v.csv
grep -q "outside the valve" err.txt && fail "a shipped replay run warned: $(cat err.txt)"

# --- synthesize finger: absurd lengths are a usage error with the range
expect 2 "--finger '1e300,25,20': expected three lengths P,M,D in mm, e.g. 40,25,20, finite numbers in (0, 1000)" -- \
  "$PF" synthesize finger --finger 1e300,25,20 --out L.ini
expect 2 "--finger '40,0,20': expected three lengths P,M,D in mm, e.g. 40,25,20, finite numbers in (0, 1000)" -- \
  "$PF" synthesize finger --finger 40,0,20 --out L.ini
[ -e L.ini ] && fail "synthesize wrote L.ini for a usage error"
"$PF" synthesize finger --help | grep -q "each in (0, 1000)" || fail "synthesize finger --help: no length range"

# --- demo: a README.md of the user's in --out is never replaced
mkdir -p mine && echo "my own notes" >mine/README.md
expect 1 "mine/README.md exists and is not the index of an earlier demo" -- \
  "$PF" demo --quick --data "$SRC/datasets" --out mine
[ "$(cat mine/README.md)" = "my own notes" ] || fail "demo replaced the user's README.md"
[ "$(ls mine)" = README.md ] || fail "demo wrote into mine/: $(ls mine)"
no_temps "demo refused"

[ "$fails" = 0 ] || { echo "$fails failure(s)"; exit 1; }
echo "all new-user CLI checks passed"
