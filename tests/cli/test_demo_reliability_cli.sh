#!/usr/bin/env bash
# test_demo_reliability_cli.sh: `pamfinger demo --quick` with a 1200-byte --out path (issue 13: 1024-byte
# buffers silently cut the names) writes every report under the full path, with the
# synthesis' mapped input named after its LINKAGE file, the index page linking all
# parts and no temp file; a SIGINT stops the demo at once (exit 130): no later part
# runs, no temp file is left and the index page of an earlier demo stays as it was.
# Usage: bash test_demo_reliability_cli.sh PAMFINGER SOURCE_DIR   (run in a scratch directory)
set -u
PF=$1
SRC=$2
. "$(dirname "$0")/lib.sh"
rm -rf ./* 2>/dev/null
L=$(printf 'd%.0s' $(seq 200))
long=$PWD/$L/$L/$L/$L/$L/$L/out
mkdir -p "$(dirname "$long")"
[ ${#long} -gt 1200 ] || fail "the long path is only ${#long} bytes"
(cd "$SRC" && "$PF" demo --quick --out "$long" -q) >out.txt 2>err.txt || fail "demo --out LONG: exit $?: $(head -c 300 err.txt)"
for d in simulate_free_motion simulate_steps identify design sensitivity synthesis; do
  [ -f "$long/$d/report.md" ] || fail "demo --out LONG: $d/report.md missing"
  grep -q "($d/report.md)" "$long/README.md" 2>/dev/null || fail "index does not link $d"
done
[ -f "$long/synthesis/LINKAGE_index_p95_input.csv" ] || fail "mapped input name cut: $(ls "$long/synthesis" | head -3)"
grep -q FAILED "$long/README.md" && fail "a demo part failed: $(cat "$long/README.md")"
[ -z "$(find . -name '*.tmp.*' | head -1)" ] || fail "temp files left by demo --out LONG"

# SIGINT: stop, keep the old index, leave nothing behind
mkdir -p o2 && printf '# pamfinger demo\nold index\n' >o2/README.md
(cd "$SRC" && exec "$PF" demo --quick --out "$OLDPWD/o2") >out.txt 2>err.txt &
pid=$!
for _ in $(seq 100); do compgen -G 'o2/simulate_free_motion/*.tmp.*' >/dev/null && break; sleep 0.05; done
kill -s INT $pid
wait $pid
rc=$?
[ "$rc" = 130 ] || fail "demo SIGINT: exit $rc: $(tail -c 300 err.txt)"
[ "$(tail -n 1 o2/README.md)" = "old index" ] || fail "demo SIGINT: the old index was replaced"
grep -q "running pamfinger identify" err.txt && fail "demo SIGINT: later parts still ran"
[ -z "$(find o2 -name '*.tmp.*' | head -1)" ] || fail "demo SIGINT: temp files left: $(find o2 -name '*.tmp.*')"

[ "$fails" = 0 ] || { echo "$fails failure(s)"; exit 1; }
echo "all demo checks passed"
