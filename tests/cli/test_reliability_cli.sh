#!/usr/bin/env bash
# test_reliability_cli.sh: a user's files are never destroyed or left half-written
# (issue 13): outputs equal to inputs are refused, device nodes and FIFOs are written
# through (never replaced by a regular file), symlinks keep pointing at their updated
# target, a disk-full device gives "No space left on device", a failed run leaves the
# existing outputs unchanged and no new ones, stdout write errors fail the run.
# Device nodes are PRIVATE (mknod in this scratch directory, as root only), never /dev.
# Usage: bash test_reliability_cli.sh PAMFINGER SOURCE_DIR   (run in a scratch directory)
set -u
PF=$1
SRC=$2
. "$(dirname "$0")/lib.sh"
rm -rf ./* 2>/dev/null
cp "$SRC/datasets/steps.csv" in.csv
same() { cmp -s "$1" "$2" || fail "$1 changed ($3)"; }

# --- an output that is an input (compared as files, not strings) is refused
cp in.csv in.orig
expect 1 "is the input file" -- "$PF" simulate --input in.csv --output in.csv
expect 1 "is the input file" -- "$PF" simulate --input in.csv --output ./in.csv
ln -s in.csv alias.csv
ln in.csv hard.csv
expect 1 "is the input file" -- "$PF" simulate --input alias.csv --output hard.csv
same in.csv in.orig "simulate --output = input"
"$PF" params --save p.ini -q >out.txt || fail "params --save"
cp p.ini p.orig
expect 1 "is the input file" -- "$PF" params --params p.ini --save ./p.ini
same p.ini p.orig "params --save = --params"
expect 1 "is the input file" -- "$PF" simulate --params p.ini --input in.csv --output p.ini
same p.ini p.orig "simulate --output = --params"
no_temps "output = input"

# --- a failed run leaves the existing outputs as they were and creates none
echo keep >t.csv
touch notadir
expect 1 "'notadir' exists and is not a directory" -- "$PF" simulate --input in.csv --output t.csv --report notadir
[ "$(cat t.csv)" = keep ] || fail "t.csv changed by a failed run"
expect 1 "not a directory" -- "$PF" simulate --input in.csv --output new.csv --report notadir/sub
[ -e new.csv ] && fail "new.csv created by a failed run"
expect 1 "--output nodir/x.csv: cannot be created: the directory 'nodir' does not exist" -- "$PF" simulate --input in.csv --output nodir/x.csv --report rep1
[ -e rep1 ] && fail "rep1 created by a failed run"
# a simulation failure (bad parameter for this input) after the outputs were checked
expect 1 "" -- "$PF" simulate --input in.csv --output t.csv --report rep2 --set solver.max_steps=1
[ "$(cat t.csv)" = keep ] || fail "t.csv changed by a failed simulation"
[ -e rep2 ] && fail "rep2 created by a failed simulation"
no_temps "failed runs"

# --- identify: outputs = inputs, failed runs keep old files, no confident nonsense
head -n 2006 "$SRC/datasets/synthetic/steps_noisy.csv" >run.csv
cp run.csv run.orig
expect 1 "is the input file" -- "$PF" identify --data run.csv --out run.csv
expect 1 "is the input file" -- "$PF" identify --data run.csv --out fit.ini --summary ./run.csv
same run.csv run.orig "identify --out = --data"
expect 1 "already an output" -- "$PF" identify --data run.csv --out same.ini --summary ./same.ini
echo "# old fit" >fit.ini
expect 1 "'notadir' exists and is not a directory" -- "$PF" identify --data run.csv --out fit.ini --report notadir
[ "$(cat fit.ini)" = "# old fit" ] || fail "identify --report notadir changed fit.ini"
expect 2 "solver.rtol is a solver setting" -- "$PF" identify --data run.csv --fit solver.rtol --out x.ini
expect 2 "linkage.assembly is a solver setting or a discrete option" -- "$PF" identify --data run.csv --fit linkage.assembly --out x.ini
expect 2 "--min-fit 'nan'" -- "$PF" identify --data run.csv --min-fit nan --out x.ini
# a fit that stops at its iteration limit is not a result
expect 1 "the fit did not converge: the solver stopped with NO_CONVERGENCE" -- \
  "$PF" identify --data run.csv --out fit.ini --max-iterations 1
# a constant force and pure noise: exit 1, no file
awk -F, '/^#/ {next} $1 == "time_s" {print "time_s,alpha1_rad,force_N"; next} {print $1 "," $2 ",3"}' run.csv >const.csv
expect 1 "const.csv: the measured force_N varies by only 0 N" -- "$PF" identify --data const.csv --out fit.ini
awk -F, 'BEGIN {srand(3)} /^#/ {next} $1 == "time_s" {print "time_s,alpha1_rad,force_N"; next}
  {printf "%s,%s,%.5f\n", $1, $2, 5 + 30 * (rand() - 0.5)}' run.csv >noise.csv
expect 1 "the data look like noise to this model; no file written" -- "$PF" identify --data noise.csv --fit E,C --out fit.ini
[ "$(cat fit.ini)" = "# old fit" ] || fail "a failed identify changed fit.ini"
[ -e x.ini ] && fail "x.ini written by a refused run"
no_temps "identify"

# --- sensitivity: cost planned before running, no solver settings varied, outputs safe
expect 2 "the study needs 117440513 simulations" -- "$PF" sensitivity --input in.csv --method sobol --samples 16777216
grep -q "raise the limits with --max-runs N" err.txt || fail "sobol cost message: $(cat err.txt)"
expect 2 "the study needs 100000001 simulations" -- "$PF" sensitivity --input in.csv --method grid \
  --vary controller.Kp=0.1:1:10000 --vary spring.F_m0=5:20:10000
expect 2 "above the limit of 10 simulations" -- "$PF" sensitivity --input in.csv --method sweep --max-runs 10
expect 2 "linkage.assembly is a solver setting or a discrete option" -- "$PF" sensitivity --input in.csv --vary linkage.assembly=-1:1
expect 2 "solver.max_steps is a solver setting" -- "$PF" sensitivity --input in.csv --vary solver.max_steps=1:10
expect 1 "is the input file" -- "$PF" sensitivity --input in.csv --csv in.csv
same in.csv in.orig "sensitivity --csv = --input"
echo keep >s.csv
expect 1 "'notadir' exists and is not a directory" -- "$PF" sensitivity --input in.csv --csv s.csv --report notadir
[ "$(cat s.csv)" = keep ] || fail "sensitivity --report notadir changed s.csv"
# a Sobol study far too small: stated as tentative first, never "dominates"
expect 0 "" -- "$PF" sensitivity --input in.csv --method sobol --samples 2 --threads 1
grep -q "^reading     N = 2 is too small for firm numbers: [0-9]* index estimates lie outside \[0, 1\], so the ranking below is tentative" out.txt ||
  fail "sobol --samples 2 reading: $(grep reading out.txt)"
grep -q "dominates" out.txt && fail "sobol --samples 2 claims a dominant parameter: $(grep reading out.txt)"
no_temps "sensitivity"

# --- synthesize: meaningless option values refused with the option and the range
for o in "--mu-range 30:nan|--mu-range '30:nan'" "--p-max 1e308|--p-max '1e308'" "--margin nan|--margin 'nan'" \
  "--interference-clearance -1000|--interference-clearance '-1000'" "--margin -100|in [0, 100]" \
  "--force-req -5|--force-req '-5': expected a finite number in (0, 1000]" \
  "--bound l1=-10mm:5mm|linkage.l1 = -10 mm is out of range"; do
  expect 2 "${o#*|}" -- "$PF" synthesize finger --finger 40,25,20 --out syn.ini ${o%%|*}
done
[ -e syn.ini ] && fail "synthesize wrote a design for meaningless options"
# a failed synthesize (its --report is not a directory) keeps the existing outputs
echo keep >ev.csv
expect 1 "'notadir' exists and is not a directory" -- "$PF" synthesize evaluate --params p.ini --finger 40,25,20 --summary ev.csv --report notadir
[ "$(cat ev.csv)" = keep ] || fail "synthesize evaluate --report notadir changed ev.csv"
echo keep >L.ini
expect 1 "'notadir' exists and is not a directory" -- "$PF" synthesize finger --finger 40,25,20 --out L.ini --summary ev.csv --report notadir
[ "$(cat L.ini)" = keep ] || fail "synthesize finger --report notadir changed L.ini"
[ "$(cat ev.csv)" = keep ] || fail "synthesize finger --report notadir changed ev.csv"
[ -e L_input.csv ] && fail "synthesize finger --report notadir created L_input.csv"
expect 2 "--popsize '2147483648': expected a whole number from 5 to 100000" -- "$PF" synthesize finger --finger 40,25,20 --out L.ini --popsize 2147483648
expect 2 "--generations '99999999999'" -- "$PF" synthesize finger --finger 40,25,20 --out L.ini --generations 99999999999
# --finger-set through the libcsv table reader: BOM and a 2000-character comment are fine,
# a duplicated column, a duplicated row and a directory are errors
printf '\xef\xbb\xbfname,proximal_mm,middle_mm,distal_mm\n# %02000d\nidx,40,25,"20"\n' 0 >fs1.csv
# (read: the paper's linkage on this finger is evaluated, and is infeasible: exit 1)
expect 1 "the design is INFEASIBLE" -- "$PF" synthesize evaluate --params p.ini --finger-set fs1.csv:idx
grep -q "idx (40.00/25.00/20.00 mm)" out.txt || fail "finger-set values: $(head -3 out.txt)"
printf 'name,proximal_mm,middle_mm,distal_mm,middle_mm\nidx,40,25,20,30\n' >fs2.csv
expect 1 "fs2.csv:1:5: column 'middle_mm' appears twice (also column 3)" -- "$PF" synthesize evaluate --params p.ini --finger-set fs2.csv:idx
printf 'name,proximal_mm,middle_mm,distal_mm\nidx,40,25,20\nidx,41,25,20\n' >fs3.csv
expect 1 "fs3.csv:3: row 'idx' appears twice (also line 2)" -- "$PF" synthesize evaluate --params p.ini --finger-set fs3.csv:idx
mkdir -p fsdir
expect 1 "fsdir: is a directory" -- "$PF" synthesize evaluate --params p.ini --finger-set fsdir:idx
# --points through the same reader
printf '\xef\xbb\xbfx,y\n# %02000d\n0,0\n1,0.5\n2,1.5\n3,3\n' 0 >pts1.csv
"$PF" synthesize path --points pts1.csv --starts 1 >out.txt 2>err.txt || fail "points with BOM/long comment: $(cat err.txt)"
printf 'x,y,x_mm\n0,0,1\n1,1,1\n2,2,2\n' >pts2.csv
expect 1 "pts2.csv:1:3: column 'x_mm' names the same coordinate as column 1" -- "$PF" synthesize path --points pts2.csv
expect 1 "fsdir: is a directory" -- "$PF" synthesize path --points fsdir
no_temps "synthesize"

# --- every parameter has a physical range; the message names the quantity and the range
expect 1 "muscle.p_mu0 = 1e300 is out of range (expected >= 0 Pa and <= 10000000 Pa)" -- \
  "$PF" simulate --input in.csv --output t.csv --set muscle.p_mu0=1e300
expect 1 "environment.g = 1e300 is out of range (expected >= 0 m/s^2 and <= 100 m/s^2)" -- \
  "$PF" simulate --input in.csv --output t.csv --set environment.g=1e300
expect 1 "muscle.n_i = 1e-300 is out of range (expected >= 0.1 and <= 50)" -- \
  "$PF" simulate --input in.csv --output t.csv --set muscle.n_i=1e-300
grep -q "state component" err.txt && fail "n_i message names a state index: $(cat err.txt)"
[ "$(cat t.csv)" = keep ] || fail "t.csv changed by an out-of-range parameter"

# --- run CSV header comments: any number, any length, a duplicate key is an error, a NUL
# byte in a cell is not a number; --set text of any length
grep -v '^#' in.csv >plain.csv
{ for i in $(seq 20); do echo "# note$i = $i"; done
  printf '# controller.Kp = 1%140s mV/N\n' ''; cat plain.csv; } >meta.csv
"$PF" simulate --input meta.csv --report mrep -q >out.txt 2>err.txt || fail "21 header comments: $(cat err.txt)"
grep -q '^| controller.Kp *| 0.001 *| V/N *| meta.csv (header)' mrep/report.md ||
  fail "header comment after 20 others with a 140-blank value: $(grep controller.Kp mrep/report.md)"
{ echo "# controller.Kp = 1"; echo "# controller.Kp = 2"; cat plain.csv; } >dupk.csv
expect 1 "dupk.csv:2: header comment 'controller.Kp' given twice" -- "$PF" simulate --input dupk.csv --output t.csv
printf 'time_s,alpha1_deg\n0,20\n0.001,0.3\0junk\n' >nul.csv
expect 1 "nul.csv:3:2: the cell contains a NUL byte" -- "$PF" simulate --input nul.csv --output t.csv
[ "$(cat t.csv)" = keep ] || fail "t.csv changed by a refused input"
"$PF" params --set "controller.Kp=1$(printf '%600s' '')mV/N" >out.txt 2>err.txt || fail "--set with 600 blanks: $(cat err.txt)"
grep -q '^controller.Kp  *0.001  *V/N  *--set' out.txt || fail "--set with 600 blanks: $(grep controller.Kp out.txt)"

# --- overflowing input angles: refused naming the samples, no NaN message, no output
printf 'time_s,alpha1_deg\n0,20\n0.001,1e308\n0.002,20\n' >big.csv
echo keep >big_out.csv
expect 1 "big.csv: input samples 0 and 1 (t = 0 s and 0.001 s): alpha1 goes from 0.349066 to 1.74533e+306 rad, too steep" -- \
  "$PF" simulate --input big.csv --output big_out.csv
grep -qi nan err.txt && fail "overflowing angle reported as NaN: $(cat err.txt)"
[ "$(cat big_out.csv)" = keep ] || fail "big_out.csv changed"
awk -F, '/^#/ || $1 == "time_s" {print; next} {n++} n == 6 {$2 = "1e308"} {print}' OFS=, run.csv >runbig.csv
expect 1 "runbig.csv: input samples 4 and 5" -- "$PF" identify --data runbig.csv --out fit.ini
grep -q "runbig.csv: runbig.csv" err.txt && fail "identify message repeats its own prefix: $(cat err.txt)"
[ "$(cat fit.ini)" = "# old fit" ] || fail "identify on an overflowing angle changed fit.ini"
# a time column that does not increase: one file:line:column message, no doubled prefix
awk -F, '/^#/ || $1 == "time_s" {print; next} {n++} n == 6 {$1 = "0.001"} {print}' OFS=, run.csv >mono.csv
expect 1 "mono.csv:12:1: time_s 0.001 is not greater than the previous 0.004 (time must increase strictly)" -- \
  "$PF" identify --data mono.csv --out fit.ini
grep -q "mono.csv: mono.csv" err.txt && fail "identify message repeats its prefix: $(cat err.txt)"
no_temps "overflowing input"

# --- success: outputs committed, report directory created, old report replaced
"$PF" simulate --input in.csv --output t.csv --report rep -q || fail "simulate with report"
[ -f rep/report.md ] && [ -f rep/force_time.svg ] || fail "report files"
head -1 t.csv | grep -q '^time_s,' || fail "t.csv not written"
no_temps "success"

# --- symlinks: the target is updated, the link stays a link
echo old >target.csv
ln -s target.csv link.csv
"$PF" simulate --input in.csv --output link.csv -q || fail "simulate through a symlink"
[ -L link.csv ] || fail "link.csv is no longer a symlink"
head -1 target.csv | grep -q '^time_s,' || fail "symlink target not updated"
ln -s sub/dangling.csv dangling.csv
mkdir sub
"$PF" params --save dangling.csv -q >out.txt || fail "params --save through a dangling symlink"
[ -L dangling.csv ] && [ -f sub/dangling.csv ] || fail "dangling symlink target not created"
no_temps "symlinks"

# --- stdout: a lost result is a failure
if mknod full c 1 7 2>/dev/null && mknod null c 1 3 2>/dev/null; then
  # device nodes: written through, never turned into regular files
  expect 1 "No space left on device" -- "$PF" simulate --input in.csv --output full
  [ -c full ] || fail "full is no longer a character device"
  "$PF" simulate --input in.csv --output null -q || fail "simulate --output null"
  [ -c null ] || fail "null is no longer a character device"
  expect 0 "" -- "$PF" params --save null -q
  [ -c null ] || fail "params --save turned null into a file"
  expect 1 "No space left on device" -- "$PF" params --save full -q
  [ -c full ] || fail "params --save turned full into a file"
  "$PF" params >full 2>err.txt
  rc=$?
  [ "$rc" = 1 ] || fail "params > full: exit $rc"
  grep -q "cannot write to standard output: No space left on device" err.txt || fail "params > full message: $(cat err.txt)"
  "$PF" simulate --input in.csv --output t3.csv >full 2>err.txt
  [ $? = 1 ] || fail "simulate > full: exit code"
  no_temps "device nodes"
else
  echo "SKIP: mknod not permitted (not root): device-node checks skipped"
fi
if mkfifo fifo 2>/dev/null; then
  cat fifo >fifo.out &
  "$PF" params --save fifo -q >out.txt || fail "params --save fifo"
  wait
  [ -p fifo ] || fail "fifo replaced by a file"
  grep -q '^\[linkage\]' fifo.out || fail "nothing came through the fifo"
fi
no_temps "all"

[ "$fails" = 0 ] || { echo "$fails failure(s)"; exit 1; }
echo "all reliability CLI checks passed"
