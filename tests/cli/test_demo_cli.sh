#!/usr/bin/env bash
# test_demo_cli.sh: `pamfinger demo --quick` works (every part ok, exit 0, the index says
# it was the quick variant) and its reports only mention files that exist: every link and
# every file name (.csv, .svg, .ini, .md) a report gives relative to its own directory is
# there; the sensitivity report mentions no runs CSV (the demo writes none); the design
# part's settings meet the correlation cap with other seeds too.
# Usage: bash test_demo_cli.sh PAMFINGER SOURCE_DIR   (run in a scratch directory)
set -u
PF=$1
SRC=$2
. "$(dirname "$0")/lib.sh"

rm -rf q
expect 0 "" -- "$PF" demo --quick --data "$SRC/datasets" --out q
grep -q "FAILED" err.txt && fail "a demo part failed: $(grep FAILED err.txt)"
grep -q 'Made by `pamfinger demo --quick`' q/README.md || fail "index does not say --quick"
grep -q "sensitivity grid is 5 x 5" q/README.md || fail "index does not say what --quick left out"
grep -q "map (5 x 5)" q/sensitivity/report.md || fail "quick sensitivity grid is not 5 x 5"
grep -q "runs.csv" q/sensitivity/report.md && fail "demo sensitivity report mentions runs.csv it did not write"
for rep in q/*/report.md; do
  d=$(dirname "$rep")
  # links ](NAME) and bare names of files written beside the report
  for f in $(grep -o '](\([^)/]*\))' "$rep" | sed 's/^](//; s/)$//' | sort -u); do
    [ -e "$d/$f" ] || fail "$rep links $f, which is not there"
  done
  for f in $(grep -oE '(^|[ `(])[A-Za-z0-9_]+\.(csv|svg|ini)' "$rep" | sed 's/^[ `(]//' | sort -u); do
    # or an input of the demo (a shipped data set), or a placeholder (TRACE.csv)
    [[ $f =~ ^[A-Z_]+\. ]] || [ -e "$d/$f" ] || [ -n "$(find "$SRC/datasets" -name "$f")" ] ||
      fail "$rep mentions $f, which is not written there"
  done
done
# the demo's design part meets its correlation cap robustly (the cap is active, so the
# design sits on it; what must not depend on luck is finding an input within it): its own
# command line, with a seed whose search found none at the old budget of 40 evaluations
line=$(grep -o 'running pamfinger design .*' err.txt | head -1)
[ -n "$line" ] || fail "demo: no design part in: $(head -c 300 err.txt)"
set -- ${line#running pamfinger }
args=()
while [ $# -gt 0 ]; do # the experiment and its budget; no comparison, report or summary
  case $1 in
  --compare | --report | --summary | --out) shift 2 ;;
  --verify) shift ;;
  *) args+=("$1"); shift ;;
  esac
done
# (a property of the settings, checked in the plain build: under ASan the search takes
# minutes)
if ldd "$PF" 2>/dev/null | grep -q libasan; then
  echo "SKIP: the design part's other seeds (a sanitizer build)"
else
  expect 0 "" -- "$PF" "${args[@]}" --out seed.csv --seed 13
fi
expect 2 "unknown option" -- "$PF" demo --quik --out q2
[ -e q2 ] && fail "demo created its output for a usage error"

[ "$fails" = 0 ] || { echo "$fails failure(s)"; exit 1; }
echo "all demo checks passed"
