#!/usr/bin/env bash
# test_ux_cli.sh: what a demanding new user runs into. A write over the file-size limit
# (ulimit -f) fails like a full disk (exit 1, "File too large", the existing output kept,
# no temp file left) instead of the process being killed by SIGXFSZ. A bad option is one
# usage error (exit 2) that names it and says what is wrong: a missing value is not
# "unknown option", an abbreviation that fits several options lists them; a single-valued
# option given twice is refused (the first would be lost silently), and so is an output
# file that is also the output directory (demo's --out and --data too). `demo` is one
# transaction: a part that fails (here the identification, on a broken copy of its data)
# stops the demo, exit 1 naming the part, and leaves DIR exactly as it was: the earlier
# parts' reports (which ran fine) are not committed, the old index and reports stay, no
# temp file, no new directory. An empty file name, a physically absurd environment
# value (p_atm = 1 Pa) are clear errors; the usage lists the exit statuses 130 and 143.
# Usage: bash test_ux_cli.sh PAMFINGER SOURCE_DIR   (run in a scratch directory)
set -u
PF="$1"; SRC="$2"
. "$(dirname "$0")/lib.sh"
rm -rf ./* 2>/dev/null; cp "$SRC/datasets/steps.csv" in.csv

# --- over the file-size limit: a clean failure, not SIGXFSZ (the trace is ~1.7 MB)
echo keep >big.csv
( ulimit -f 64; exec "$PF" simulate --input in.csv --output big.csv --report rep ) >out.txt 2>err.txt
rc=$?
[ $rc = 1 ] || fail "ulimit -f: exit $rc (expected 1; 153 = killed by SIGXFSZ)"
grep -q "File too large" err.txt || fail "ulimit -f: no 'File too large': $(cat err.txt)"
[ "$(cat big.csv)" = keep ] || fail "ulimit -f: the existing output changed"
[ -e rep ] && fail "ulimit -f: a report directory was created"
no_temps "ulimit -f"

# --- option errors: one message, from pamfinger, naming the option (exit 2)
one_msg() { # exactly one error line (getopt's own "params: ..." line is off)
  [ "$(grep -c . err.txt)" = 2 ] || fail "$*: not one error + hint: $(cat err.txt)"
  grep -q '^pamfinger ' err.txt && ! grep -qv '^pamfinger \|^Try ' err.txt || fail "$*: stray message: $(cat err.txt)"
}
expect 2 "pamfinger params: error: option '--save' needs a value" -- "$PF" params --save; one_msg "params --save"
expect 2 "pamfinger simulate: error: option '--output' needs a value" -- "$PF" simulate --input in.csv --output; one_msg "simulate --output"
expect 2 "pamfinger identify: error: option '--data' needs a value" -- "$PF" identify --data; one_msg "identify --data"
expect 2 "pamfinger design: error: option '--fit' needs a value" -- "$PF" design --fit
expect 2 "pamfinger synthesize finger: error: option '--out' needs a value" -- "$PF" synthesize finger --finger 40,25,20 --out
expect 2 "pamfinger synthesize path: error: option '--points' needs a value" -- "$PF" synthesize path --points
expect 2 "pamfinger sensitivity: error: option '--vary' needs a value" -- "$PF" sensitivity --input in.csv --vary
expect 2 "pamfinger demo: error: unknown option '--zzz'" -- "$PF" demo --zzz; one_msg "demo --zzz"
expect 2 "unknown option '--bogus'" -- "$PF" params --bogus=3
expect 2 "unknown option '-x'" -- "$PF" params -qx
expect 2 "ambiguous option '--s' (--set, --save, --si)" -- "$PF" params --s x
expect 2 "option '--closed-loop' takes no value (got '--clo=1')" -- "$PF" simulate --input in.csv --output q.csv --clo=1
[ -e q.csv ] && fail "an option error wrote q.csv"

# --- a single-valued option given twice: a usage error, not the first one silently lost
expect 2 "--params given twice ('a.ini' and 'b.ini'); it takes one value" -- "$PF" simulate --params a.ini --params b.ini --input in.csv --output q.csv
expect 2 "--output given twice" -- "$PF" simulate --input in.csv --output q.csv --output q2.csv
expect 2 "--columns given twice ('time_s=t' and 'alpha1_deg=Angle'): give one mapping, e.g. --columns time_s=t,alpha1_deg=Angle" -- \
  "$PF" simulate --input in.csv --output q.csv --columns time_s=t --columns alpha1_deg=Angle
expect 2 "--base given twice" -- "$PF" synthesize finger --finger 40,25,20 --base a.ini --base b.ini --out L.ini
expect 2 "--out given twice" -- "$PF" identify --data in.csv --out a.ini --out b.ini
expect 2 "--fit given twice" -- "$PF" design --fit E --fit n_i --out e.csv
expect 2 "--save given twice" -- "$PF" params --save a.ini --save b.ini
expect 2 "--points given twice" -- "$PF" synthesize path --points a.csv --points b.csv
expect 2 "--input given twice" -- "$PF" sensitivity --input in.csv --input in.csv
# demo too (its --out and --data kept the second value silently); nothing is created
expect 2 "pamfinger demo: error: --out given twice ('d1' and 'd2'); it takes one value" -- "$PF" demo --out d1 --out d2
expect 2 "--data given twice ('$SRC/datasets' and 'nodata')" -- "$PF" demo --data "$SRC/datasets" --data nodata --out d1
expect 2 "pamfinger demo: error: --out: empty value" -- "$PF" demo --out ""
[ -e d1 ] || [ -e d2 ] || [ -e out ] && fail "demo with an option given twice created a directory"
[ -e q.csv ] || [ -e q2.csv ] || [ -e L.ini ] || [ -e a.ini ] && fail "an option given twice wrote output"

# --- an output file and an output directory of the same name: refused before the work
# (was: the fit ran, then the commit failed with "cannot move into place: Is a directory")
head -n 2006 "$SRC/datasets/synthetic/steps_noisy.csv" >run.csv
expect 1 "--report ./o.ini/: is already an output file of this run (o.ini)" -- \
  "$PF" identify --data run.csv --fit zeta --out o.ini --report ./o.ini/
grep -q "identification:" out.txt && fail "out = report: the fit ran before the refusal"
expect 1 "--report y.csv: is already an output file of this run (y.csv)" -- \
  "$PF" simulate --input in.csv --output y.csv --report y.csv
[ -e o.ini ] || [ -e y.csv ] && fail "out = report: something was written"
no_temps "out = report"

# --- an option that would be ignored, a malformed spec: usage errors (exit 2)
expect 2 "--robust-box needs --robust N with N >= 2" -- "$PF" design --out e.csv --robust-box 1.5
expect 2 "--finger-set $SRC/datasets/fingers.csv: expected FILE.csv:ROW" -- \
  "$PF" synthesize finger --finger-set "$SRC/datasets/fingers.csv" --out L.ini
[ -e e.csv ] || [ -e L.ini ] && fail "a usage error wrote output"

# --- demo: all or nothing
cp -r "$SRC/datasets" data && echo garbage >data/synthetic/steps_noisy.csv
mkdir -p o/simulate_steps && echo "old report" >o/simulate_steps/report.md && printf '# pamfinger demo\nold index\n' >o/README.md
(find o -print; cat o/README.md o/simulate_steps/report.md) >o.before
expect 1 "part 'Identification on synthetic recorded runs' failed (exit 1): the demo stopped and changed nothing under o/" -- \
  "$PF" demo --quick --data data --out o
grep -q "data/synthetic/steps_noisy.csv:1: missing column" err.txt || fail "demo: the part's own error is not shown: $(head -c 300 err.txt)"
grep -q "running pamfinger simulate" err.txt || fail "demo: the simulate parts did not run first"
grep -q "running pamfinger design" err.txt && fail "demo: a part ran after the failed one"
(find o -print; cat o/README.md o/simulate_steps/report.md) >o.after
cmp -s o.before o.after || fail "demo: a failed demo changed o/: $(diff o.before o.after | head -5)"
expect 1 "failed (exit 1)" -- "$PF" demo --quick --data data --out newo
[ -e newo ] && fail "demo: a failed demo left its new output directory: $(find newo | head -3)"
no_temps "a failed demo"

# --- an empty file name names the option (not ": cannot open"); so does a repeatable
# file option (--data): no option takes an empty value
expect 2 "pamfinger simulate: error: --input: empty value" -- "$PF" simulate --input "" --output e.csv
expect 2 "--params: empty value" -- "$PF" params --params ""
expect 2 "--data: empty value" -- "$PF" identify --data "" --out e.ini
grep -q ": cannot open" err.txt && fail "identify --data '': $(cat err.txt)"
[ -e e.csv ] || [ -e e.ini ] && fail "empty file name: an output was written"

# --- physically absurd environment values are refused with the range
expect 1 "environment.p_atm = 1Pa is out of range (expected >= 10000 Pa" -- "$PF" params --set environment.p_atm=1Pa
expect 1 "environment.T" -- "$PF" params --set environment.T=2000K
expect 0 "" -- "$PF" params --set environment.p_atm=33.7kPa --set environment.T=250K

# --- the top-level usage documents every exit status, the signal ones included
"$PF" --help >out.txt 2>&1
grep -q "130" out.txt && grep -q "143" out.txt || fail "usage: no exit status 130/143: $(tail -3 out.txt)"

[ "$fails" = 0 ] || { echo "$fails failure(s)"; exit 1; }
echo "all ux CLI checks passed"
