#!/usr/bin/env bash
# test_paths_cli.sh: how messages spell output paths. An output directory given as "rep//"
# or "./rep/./" is reported as "wrote rep/report.md" (not "rep//report.md") by every
# subcommand with --report, and `demo --out d/` builds "d/identify", not "d//identify".
# A failed write names the output once, as the user gave it, with the system's reason:
# on a private /dev/full-like node (mknod in this scratch directory, never the machine's
# /dev) "--output full: cannot write: No space left on device", not "full: full: ...";
# over the file-size limit (ulimit -f) a report's file is named "rep/NAME.svg", never its
# staging directory or temp file (".tmp."). Whole numbers and numbers in option values
# refuse blanks around them (strtol skips leading ones: "--seed ' 5'" was 5), naming the
# option and the range, exit 2, no output.
# Usage: bash test_paths_cli.sh PAMFINGER SOURCE_DIR   (run in a scratch directory)
set -u
PF="$1"; SRC="$2"
. "$(dirname "$0")/lib.sh"
rm -rf ./* 2>/dev/null; cp "$SRC/datasets/steps.csv" in.csv
DS="$SRC/datasets"

# --- "wrote DIR/report.md", tidied, from every subcommand that writes a report
wrote() { # WHAT WANT: stderr (err.txt) has "wrote WANT" and no doubled slash
  grep -qF "wrote $2" err.txt || fail "$1: no 'wrote $2': $(cat err.txt)"
  grep -q 'wrote .*//' err.txt && fail "$1: a doubled slash: $(grep wrote err.txt)"
}
"$PF" simulate --input in.csv --report r1// --output ./t1.csv >out.txt 2>err.txt || fail "simulate: $(cat err.txt)"
wrote simulate r1/report.md
wrote simulate ./t1.csv
"$PF" simulate --input in.csv --report ./r2/./ >out.txt 2>err.txt || fail "simulate ./r2/./: $(cat err.txt)"
wrote "simulate ./r2/./" ./r2/report.md
[ -f r2/report.md ] || fail "simulate ./r2/./: no r2/report.md"
"$PF" sensitivity --input in.csv --report r3// >out.txt 2>err.txt || fail "sensitivity: $(cat err.txt)"
wrote sensitivity "r3/report.md and r3/runs.csv"
"$PF" synthesize evaluate --finger 40,25,20 --params "$DS/table1.ini" --report r4// >out.txt 2>err.txt
wrote "synthesize evaluate" r4/report.md
printf 'x,y\n0,0\n1,0.5\n2,1.2\n3,1.5\n4,1.4\n' >pts.csv
"$PF" synthesize path --points pts.csv --starts 1 --maxeval 200 --report r5// >out.txt 2>err.txt ||
  fail "synthesize path: $(cat err.txt)"
wrote "synthesize path" r5/report.md
"$PF" identify --data "$DS/synthetic/steps_noisy.csv" --fit flow.C --out f.ini --report r6// >out.txt 2>err.txt ||
  fail "identify: $(cat err.txt)"
wrote identify r6/report.md
"$PF" design --fit flow.C --duration 1s --levels 2 --evals 6 --max-corr 1 --out e.csv --report r7// \
  >out.txt 2>err.txt || fail "design: $(cat err.txt)"
wrote design r7/report.md
"$PF" params --save ./p//x.ini >out.txt 2>err.txt && fail "params --save into a missing directory succeeded"
"$PF" params --save .//p.ini >out.txt 2>err.txt || fail "params --save .//p.ini: $(cat err.txt)"
wrote params ./p.ini
# demo with --out "d/" and a broken data copy: it stops at the identification, but the
# command lines it ran show the tidied paths
mkdir -p data/synthetic && cp "$DS"/*.csv "$DS"/table1.ini data/
printf 'time_s,force_N\n' >data/synthetic/steps_noisy.csv
"$PF" demo --out d/ --data data/ >out.txt 2>err.txt && fail "demo on broken data succeeded"
grep -q -- "--report d/simulate_free_motion " err.txt || fail "demo: no tidied part directory: $(head -c 600 err.txt)"
grep -q '//' err.txt && fail "demo --out d/: a doubled slash: $(grep '//' err.txt | head -3)"
no_temps "the reports"

# --- a failed write names the output once (private device node; skipped without mknod)
if mknod full c 1 7 2>/dev/null; then
  for cmd in "simulate --input in.csv --output full" "params --save full" \
             "sensitivity --input in.csv --csv full"; do
    expect 1 "error: --${cmd##*--}: cannot write: No space left on device" -- $PF $cmd
    grep -q 'full: full' err.txt && fail "$cmd: the path is repeated: $(cat err.txt)"
  done
  rm -f full
else
  echo "note: mknod not permitted here; the device-node messages are not checked"
fi
# over the file-size limit: the report is named as given, not by its stage
( ulimit -f 4; exec "$PF" simulate --input in.csv --report big// ) >out.txt 2>err.txt
[ $? = 1 ] || fail "ulimit -f report: exit not 1: $(cat err.txt)"
grep -q "error: --report big/[a-z_]*\.svg: cannot write: File too large" err.txt ||
  fail "ulimit -f report: the file in big/ not named: $(cat err.txt)"
grep -q 'tmp\.' err.txt && fail "ulimit -f report: a stage is named: $(cat err.txt)"
grep -q "File too large" err.txt || fail "ulimit -f report: no reason: $(cat err.txt)"
( ulimit -f 4; exec "$PF" simulate --input in.csv --output big.csv ) >out.txt 2>err.txt
grep -q "^pamfinger simulate: error: --output big.csv: cannot write: File too large" err.txt ||
  fail "ulimit -f output: $(cat err.txt)"
[ -e big ] || [ -e big.csv ] && fail "ulimit -f: an output was left"
no_temps "ulimit -f"

# --- blanks around numbers in option values: refused, naming the option and the range
expect 2 "--seed ' 5': expected a whole number from 0 to 4294967295 (without spaces around it)" -- \
  "$PF" design --seed " 5" --out e2.csv
expect 2 "--seed '-1': expected a whole number from 0 to 4294967295" -- "$PF" identify --seed -1 --data in.csv --out x.ini
expect 2 "--seed '5 ': expected a whole number" -- "$PF" sensitivity --input in.csv --seed "5 "
expect 2 "--starts ' 2': expected a whole number from 1 to" -- "$PF" identify --starts " 2" --data in.csv --out x.ini
expect 2 "--threads ' 1': expected a whole number from 0 to 256" -- "$PF" sensitivity --input in.csv --threads " 1"
expect 2 "--vary controller.Kp: N ' 5': expected a whole number from 2 to 10000" -- \
  "$PF" sensitivity --input in.csv --vary "controller.Kp=0.1:0.3: 5" --method sweep
expect 2 "--maxeval '100 ': expected a whole number from 0 to 100000000" -- "$PF" synthesize path --points pts.csv --maxeval "100 "
expect 2 "--min-transmission-deg ' 5': expected a finite number in [0, 89.5)" -- \
  "$PF" synthesize path --points pts.csv --min-transmission-deg " 5"
expect 2 "--sigma force_N ' 0.05': expected a finite number in [0, inf)" -- \
  "$PF" identify --sigma "force_N= 0.05" --data in.csv --out x.ini
expect 2 "--duration ' 4s': expected a number with a unit (s), without spaces around them" -- \
  "$PF" design --duration " 4s" --out e2.csv
expect 2 "(without spaces)" -- "$PF" synthesize finger --finger "40, 25,20" --out L.ini
[ -e e2.csv ] || [ -e x.ini ] || [ -e L.ini ] && fail "a refused number wrote output"
exit $((fails > 0))
