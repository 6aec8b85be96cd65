#!/usr/bin/env bash
# test_noeffect_cli.sh: an option that the chosen mode would ignore is a usage error
# (exit 2, the option and who reads it named, nothing written), never silently accepted:
# a user who gives `--method local --samples 1000` believes the study used 1000 samples.
# Before, every line below ran (exit 0 or 1) and ignored the option: sensitivity's
# method-specific options (--samples/--trajectories/--levels morris and sobol, --boot sobol,
# --seed morris and sobol, --metric grid, the N of --vary K=LO:HI:N sweep and grid),
# --method given twice (the last one won), design --setpoints with --alpha1 or --drive
# closed (or above --levels: clipped), identify --seed with one start and --loss none:A,
# synthesize evaluate with the synthesis options (--out, --input-out: no file was written,
# --seed, --popsize, --generations, --bound) and --pip-ratio/--mcp-range without
# --objective path, --quiet with --verbose (quiet won), an empty option value (--sigma ""
# fitted with the default noise levels), --max-runs/--max-time with --force, a y_UNIT column
# in another unit than x_UNIT (read in x's unit). Two --set of one parameter (also by its short name) are refused like a
# duplicate key in a parameter file (the first was overridden silently); blanks around
# the key and the value of --set are trimmed as the parameter file's reader does, so one
# text gives one value in both. The same options in the modes that read them still work.
# Usage: bash test_noeffect_cli.sh PAMFINGER SOURCE_DIR   (run in a scratch directory)
set -u
PF="$1"; SRC="$2"
. "$(dirname "$0")/lib.sh"
rm -rf ./* 2>/dev/null
D="$SRC/datasets"
printf 'time_s,alpha1_deg\n0,30\n0.05,32\n0.1,32\n' >in.csv
S=("$PF" sensitivity --input in.csv --threads 1 --csv s.csv)

expect 2 "--samples has no effect with --method local (it is read by morris and sobol)" -- "${S[@]}" --samples 10
expect 2 "--trajectories has no effect with --method sobol (it is read by morris)" -- "${S[@]}" --method sobol --trajectories 3
expect 2 "--levels has no effect with --method sweep (it is read by morris)" -- "${S[@]}" --method sweep --levels 6
expect 2 "--boot has no effect with --method morris (it is read by sobol)" -- "${S[@]}" --method morris --boot 6
expect 2 "--seed has no effect with --method grid (it is read by morris and sobol)" -- "${S[@]}" --method grid --seed 6
expect 2 "--metric has no effect with --method local (it is read by grid)" -- "${S[@]}" --metric rmse_N
expect 2 "--samples and --trajectories are the same option" -- "${S[@]}" --method morris --samples 3 --trajectories 4
expect 2 "--method given twice ('morris' and 'sobol')" -- "${S[@]}" --method morris --method sobol
expect 2 "--vary controller.Kp=LO:HI:N: the number of points N has no effect with --method morris" -- \
  "${S[@]}" --method morris --vary controller.Kp=0.1:1:5 --vary spring.F_m0=5:20
[ -e s.csv ] && fail "a refused study wrote s.csv"
# the same options where they are read
expect 0 "" -- "${S[@]}" --method sweep --vary controller.Kp=0.1:1:3 -q
expect 0 "" -- "${S[@]}" --method morris --trajectories 2 --levels 4 --seed 3 --vary controller.Kp=0.1:1 \
  --vary spring.F_m0=5:20 -q
expect 0 "" -- "${S[@]}" --method grid --metric max_abs_error_N --vary controller.Kp=0.1:1:2 --vary spring.F_m0=5:20:2 -q

expect 2 "--setpoints has no effect with --alpha1 (one fixed set-point" -- "$PF" design --out d.csv --alpha1 30deg --setpoints 4
expect 2 "--setpoints has no effect with --drive closed" -- "$PF" design --out d.csv --drive closed --setpoints 4
expect 2 "--setpoints 8: more set-points than --levels 4" -- "$PF" design --out d.csv --levels 4 --setpoints 8
[ -e d.csv ] && fail "a refused design wrote d.csv"

R="$D/synthetic/steps_noisy.csv"
expect 2 "--seed has no effect with one start" -- "$PF" identify --data "$R" --out f.ini --seed 3
expect 2 "--loss 'none:2': the plain least squares (none) have no scale A" -- "$PF" identify --data "$R" --out f.ini --loss none:2
[ -e f.ini ] && fail "a refused fit wrote f.ini"

E=("$PF" synthesize evaluate --params "$D/table1.ini" --finger-set "$D/fingers.csv:index_p95")
for o in "--out zz.ini" "--input-out zz.csv" "--seed 2" "--popsize 10" "--generations 3" "--bound l1=30mm:90mm"; do
  # shellcheck disable=SC2086
  expect 2 "${o%% *} has no effect with synthesize evaluate" -- "${E[@]}" $o
done
expect 2 "--pip-ratio has no effect without --objective path" -- \
  "$PF" synthesize finger --finger-set "$D/fingers.csv:index_p95" --out zz.ini --pip-ratio 1
expect 2 "--mcp-range has no effect without --objective path" -- "${E[@]}" --mcp-range 10:60
ls zz* >/dev/null 2>&1 && fail "a refused synthesis wrote $(ls zz*)"

# --quiet with --verbose: one of them was ignored (quiet won, in either order)
expect 2 "--quiet and --verbose exclude each other" -- "$PF" simulate --input in.csv --output q.csv -q -v
expect 2 "--quiet and --verbose exclude each other" -- "$PF" sensitivity --input in.csv --verbose --quiet
[ -e q.csv ] && fail "a refused simulation wrote q.csv"
expect 2 "--duration '1e400': not a finite number (expected 0.001 to 600 s)" -- "$PF" design --out d.csv --duration 1e400

# an empty value: --sigma "" and --columns "" ran with the defaults as if not given
R2="$D/synthetic/steps_noisy.csv"
expect 2 "--sigma: empty value" -- "$PF" identify --data "$R2" --out f.ini --sigma ""
expect 2 "--sigma: empty value" -- "$PF" design --out d.csv --sigma ""
expect 2 "--columns: empty value" -- "$PF" simulate --input in.csv --output q.csv --columns ""
expect 2 "--set: empty value" -- "$PF" params --set ""
[ -e f.ini ] || [ -e d.csv ] || [ -e q.csv ] && fail "an empty option value wrote output"

# --force lifts the limits that --max-runs/--max-time set; a y column in another unit than
# x (x_mm, y_cm) was read in x's unit
expect 2 "--max-time has no effect with --force (which lifts both limits)" -- "${S[@]}" --force --max-time 5
printf 'x_mm,y_cm\n0,0\n1,1\n2,0.5\n3,2\n' >mixed.csv
expect 1 "mixed.csv:1: column 'y_cm' is in cm but 'x_mm' in mm: give x and y in one length unit" -- \
  "$PF" synthesize path --points mixed.csv --summary zz.csv
printf 'x,y_mm\n0,0\n1,1\n2,0.5\n3,2\n' >yunit.csv
expect 0 "" -- "$PF" synthesize path --points yunit.csv --summary yu.csv --starts 1 --maxeval 200 -q
grep -q "^r1,.*,mm$" yu.csv || fail "the unit of y_mm is not the output's: $(head -3 yu.csv)"

# --set: one value per parameter; blanks as in a parameter file
expect 2 "--set 'muscle.E=1e6' and --set ' E = 2e6' both set muscle.E; give it once" -- \
  "$PF" params --set muscle.E=1e6 --set " E = 2e6"
printf '[muscle]\nE =  1.25 MPa \n' >e.ini
"$PF" params --params e.ini --si >file.txt 2>&1 || fail "params --params e.ini: $(cat file.txt)"
"$PF" params --set " muscle.E =  1.25 MPa " --si >set.txt 2>&1 || fail "params --set with blanks: $(cat set.txt)"
a=$(awk '$1 == "muscle.E" { print $2, $3 }' file.txt); b=$(awk '$1 == "muscle.E" { print $2, $3 }' set.txt)
[ -n "$a" ] && [ "$a" = "$b" ] || fail "--set with blanks gives '$b', the file '$a'"
expect 1 "no value given for muscle.E" -- "$PF" params --set "muscle.E= "

[ "$fails" = 0 ] || { echo "$fails failure(s)"; exit 1; }
echo "all no-effect checks passed"
