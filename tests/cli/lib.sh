# lib.sh: helpers shared by the CLI test scripts (sourced, not a test itself).
# fail MSG...            record a failure
# expect CODE SUB -- CMD run CMD; its exit code must be CODE and stderr contain SUB
# sigint_long PID GLOB WHAT [S]  once GLOB exists (the run has staged its outputs; ~10 s
#                        at most), SIGINT to the background job PID, which must end within S
#                        seconds (default 15; else killed, a failure), exit 130 and say
#                        "interrupted by SIGINT" on err.txt (its stderr); sets rc to its exit
#                        code and stop_s to the seconds from the signal to the end
# no_temps WHAT          no pamfinger temp file (NAME.tmp. and six random characters, mkstemp's template) anywhere below .
fails=0
fail() { echo "FAIL: $*"; fails=$((fails + 1)); }
# shortest FILE...       every number of the CSV files (comment lines skipped) is the
#                        shortest text that reads back to the same double: 0.28, not
#                        0.28000000000000003 (awk reads numbers with strtod, as we do)
shortest() {
  local f bad
  for f in "$@"; do
    bad=$(awk -F, '/^#/ { next } {
      for (i = 1; i <= NF; i++) {
        v = $i; gsub(/"/, "", v)
        if (v !~ /^-?[0-9.]+([eE][-+]?[0-9]+)?$/) continue
        m = v; sub(/[eE].*/, "", m); gsub(/[-.]/, "", m); sub(/^0+/, "", m); sub(/0+$/, "", m)
        n = length(m); x = v + 0
        if (n > 1 && sprintf("%." (n - 1) "g", x) + 0 == x) { print FILENAME ":" NR ": " v; exit }
      } }' "$f")
    [ -z "$bad" ] || fail "not the shortest exact form: $bad"
  done
}
expect() {
  local code=$1 sub=$2
  shift 3
  "$@" >out.txt 2>err.txt
  local rc=$?
  [ "$rc" = "$code" ] || fail "exit $rc (expected $code): $* ; stderr: $(head -c 300 err.txt)"
  if [ -n "$sub" ] && ! grep -qF -- "$sub" err.txt; then
    fail "missing '$sub' in stderr of: $* ; got: $(head -c 300 err.txt)"
  fi
}
no_temps() {
  local t
  t=$(find . -name '*.tmp.*' | head -3)
  [ -z "$t" ] || fail "temp files left after $1: $t"
}
sigint_long() {
  local pid=$1 glob=$2 what=$3 lim=${4:-15} t0
  for _ in $(seq 100); do compgen -G "$glob" >/dev/null && break; sleep 0.1; done
  compgen -G "$glob" >/dev/null || fail "$what never staged its output ($glob)"
  sleep 0.5
  kill -s INT "$pid"
  t0=$(date +%s.%N)
  for _ in $(seq $((lim * 10))); do kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
  stop_s=$(echo "$(date +%s.%N) - $t0" | bc)
  if kill -0 "$pid" 2>/dev/null; then
    fail "$what still running $lim s after SIGINT (no cancellation point)"
    kill -s KILL "$pid"
  fi
  wait "$pid"
  rc=$?
  [ "$rc" = 130 ] || fail "$what SIGINT: exit $rc: $(cat err.txt)"
  grep -q "interrupted by SIGINT" err.txt || fail "$what SIGINT message: $(cat err.txt)"
}
