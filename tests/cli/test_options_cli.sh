#!/usr/bin/env bash
# test_options_cli.sh: option values and output names a user spells in more than one way.
# --hand-plane DEG:MM is an angle and an offset (no order between them: its default 0:0 is
# accepted, and the value changes the hand margin); --posture-band enforces the posture
# margin and refuses an unordered band; --robust-box / --max-corr refuse values outside
# their range with the option and the range named, like every other number option. An
# output file and the output directory of one name are refused whichever comes first
# (and "rep/" is "rep"), before any work, the existing outputs kept; an output file name
# ending in '/' says so. identify --drive replay warns about a vref_V outside the valve's
# range (the replay clips it). SIGINT during sensitivity's nominal run (one long
# integration before the study starts) stops it: exit 130, no temp file, the old outputs
# kept.
# Usage: bash test_options_cli.sh PAMFINGER SOURCE_DIR   (run in a scratch directory)
set -u
PF="$1"; SRC="$2"
. "$(dirname "$0")/lib.sh"
rm -rf ./* 2>/dev/null; cp "$SRC/datasets/steps.csv" in.csv
T1="$SRC/datasets/table1.ini"

# --- synthesize evaluate: --hand-plane and --posture-band (Table 1 on a 40/25/20 finger is
# infeasible through its monotonic margin: exit 1, the margins printed)
margin() { awk -v k="margin.$1" '$1 == k { print $2, $4 }' out.txt; }
expect 1 "INFEASIBLE" -- "$PF" synthesize evaluate --params "$T1" --finger 40,25,20 --hand-plane 0:0
h0=$(margin hand)
[ -n "$h0" ] || fail "--hand-plane 0:0: no hand margin: $(head -c 300 out.txt)"
expect 1 "INFEASIBLE" -- "$PF" synthesize evaluate --params "$T1" --finger 40,25,20 --hand-plane 90:500
h1=$(margin hand)
case "$h1" in -*" VIOLATED") ;; *) fail "--hand-plane 90:500: hand margin '$h1' (expected < 0, VIOLATED)" ;; esac
expect 1 "" -- "$PF" synthesize evaluate --params "$T1" --finger 40,25,20 --hand-plane -30.5:-2
expect 2 "--hand-plane '0': expected DEG:MM, finite numbers in (-inf, inf)" -- \
  "$PF" synthesize evaluate --params "$T1" --finger 40,25,20 --hand-plane 0
expect 1 "" -- "$PF" synthesize evaluate --params "$T1" --finger 40,25,20
case "$(margin posture)" in *"ok"|*"violated") ;; *) fail "posture margin without a band: '$(margin posture)'" ;; esac
expect 1 "" -- "$PF" synthesize evaluate --params "$T1" --finger 40,25,20 --posture-band 0:10:0:10 --summary s.csv
case "$(margin posture)" in -*" VIOLATED") ;; *) fail "--posture-band 0:10:0:10: posture margin '$(margin posture)'" ;; esac
grep -qx "enforced.posture,1," s.csv || fail "--posture-band: posture not enforced in s.csv: $(grep posture s.csv)"
expect 1 "" -- "$PF" synthesize evaluate --params "$T1" --finger 40,25,20 --posture-band -180:180:-180:180
case "$(margin posture)" in [0-9]*" ok") ;; *) fail "--posture-band -180:180:-180:180: posture margin '$(margin posture)'" ;; esac
for b in 62:5:18:41 5:62:41:18 5:62:18 5:62:18:41:0 5:62:18:x 5:62:18:nan 5:62:18:400; do
  expect 2 "--posture-band '$b': expected QM0:QM1:QP0:QP1 in deg with QM0 < QM1 and QP0 < QP1, finite numbers in [-180, 180]" -- \
    "$PF" synthesize evaluate --params "$T1" --finger 40,25,20 --posture-band "$b"
done

# --- design: --robust-box, --max-corr as every number option
for o in "--robust-box 1|(1, 10]" "--robust-box 11|(1, 10]" "--robust-box nan|(1, 10]" "--robust-box 1.5x|(1, 10]" \
  "--max-corr 0|(0, 1]" "--max-corr 1.01|(0, 1]" "--max-corr -0.5|(0, 1]"; do
  opt=${o%%|*}; eval "set -- $opt"
  expect 2 "$1 '$2': expected a finite number in ${o#*|}" -- "$PF" design --out e.csv --robust 2 "$1" "$2"
done
expect 2 "--max-corr: empty value" -- "$PF" design --out e.csv --robust 2 --max-corr "" # no option takes one
[ -e e.csv ] && fail "design wrote e.csv for a usage error"

# --- an output file and the output directory of one name: refused before the work
for pair in "--output rep --report rep" "--report rep --output rep" "--output rep --report rep/" \
  "--report ./rep/ --output rep"; do
  rm -rf rep
  expect 1 "" -- "$PF" simulate --input in.csv $pair
  grep -q "already an output" err.txt || fail "simulate $pair: $(cat err.txt)"
  [ -e rep ] && fail "simulate $pair: created rep"
done
mkdir rep && echo old >rep/report.md && echo old >o.csv
expect 1 "--output rep: is a directory, expected a file name" -- "$PF" simulate --input in.csv --output rep --report rep2
expect 1 "--output o.csv/: ends in '/', a directory name; expected a file name" -- \
  "$PF" simulate --input in.csv --output o.csv/ --report rep
[ "$(cat o.csv)" = old ] && [ "$(cat rep/report.md)" = old ] || fail "a refused output changed an existing one"
expect 1 "--report o.csv: 'o.csv' exists and is not a directory" -- "$PF" simulate --input in.csv --report o.csv
expect 1 "--report o.csv/" -- "$PF" simulate --input in.csv --report o.csv/
[ "$(cat o.csv)" = old ] || fail "--report o.csv changed the file o.csv"
# "rep/" writes where "rep" does
expect 0 "" -- "$PF" simulate --input in.csv --report rep/ --quiet
[ -s rep/report.md ] && [ "$(cat rep/report.md)" != old ] || fail "--report rep/: rep/report.md not written"
[ -e rep/force_time.svg ] || fail "--report rep/: no plot in rep"
no_temps "output names"

# --- identify --drive replay: a vref_V sample outside [V_min, V_max] is warned about
awk -F, 'BEGIN { OFS = "," } /^#/ || $1 == "time_s" { print; next } !d { $3 = 100; d = 1 } { print }' \
  "$SRC/datasets/synthetic/steps_noisy.csv" >vbig.csv
TRUTH=(--set muscle.n_i=1.48 --set valve.zeta=1.5 --set valve.omega_n=120 --set flow.C=4.5e-9 --set flow.b=0.33)
expect 0 "vbig.csv: vref_V = 100 V at t = 0 s is outside the valve's range [0, 10] V (valve.V_min, valve.V_max; 1 of 8001 samples): the replay clips it" \
  -- "$PF" identify --data vbig.csv --drive replay --fit E "${TRUTH[@]}" --out f.ini --threads 1
expect 0 "" -- "$PF" identify --data vbig.csv --fit E "${TRUTH[@]}" --out f2.ini --threads 1
grep -q "outside the valve" err.txt && fail "identify (closed loop) warned about the unused vref_V: $(cat err.txt)"

# --- SIGINT during sensitivity's nominal run (one long integration before the study)
printf 'time_s,alpha1_deg\n0,20\n100,30\n' >two.csv
echo "old study" >study.csv
mkdir -p srep && echo "old report" >srep/report.md
"$PF" sensitivity --input two.csv --csv study.csv --report srep --set solver.h_max=1e-6 \
  --set solver.max_steps=1e9 --threads 1 2>err.txt >/dev/null &
sigint_long $! 'study.csv.tmp.*' "sensitivity (nominal run)"
grep -q "cannot be simulated" err.txt && fail "the interruption reported as a failed nominal run: $(cat err.txt)"
[ "$(cat study.csv)" = "old study" ] || fail "sensitivity SIGINT: study.csv changed"
[ "$(cat srep/report.md)" = "old report" ] || fail "sensitivity SIGINT: srep/report.md changed"
no_temps "sensitivity SIGINT"

[ "$fails" = 0 ] || { echo "$fails failure(s)"; exit 1; }
echo "all option checks passed"
