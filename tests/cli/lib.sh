# lib.sh: helpers shared by the CLI test scripts (sourced, not a test itself).
# fail MSG...            record a failure
# expect CODE SUB -- CMD run CMD; its exit code must be CODE and stderr contain SUB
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
