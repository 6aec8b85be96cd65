#!/bin/bash
# End-to-end test of `pamfinger synthesize`: evaluate of the paper's linkage (infeasible:
# exit 1 with summary and report written; summary rows, placement decides whether
# interference counts), finger synthesis on a small
# budget (feasible, tracks, its LINKAGE.ini and mapped input run in `simulate` with the
# same RMSE, the report says which placement and whether it tracks, evaluate re-checks it
# as feasible), an infeasible request (exit 1, the least violating design written and
# marked INFEASIBLE, relaxation advice), an output directory that does not exist (fails
# before the work, nothing written), path synthesis and a bad CSV (file:line).
# Also: --bound takes the units of --set and refuses bare numbers; a value that is not
# available (an unassembled design's predicted RMSE) is an empty cell, never 0.
set -u
PF="$1"; SRC="$2"
. "$(dirname "$0")/lib.sh"
val() { grep "^$1," "$2" | cut -d, -f2; }
FS="$SRC/datasets/fingers.csv:paper_index"
# the paper's linkage is infeasible on its finger (workspace, monotonic): exit 1, the
# margins still written (summary feasible,0 and the report marked), the error names it
"$PF" synthesize evaluate --params "$SRC/datasets/table1.ini" --finger 40,25,20 --summary ev.csv --report evrep -q 2>everr.txt; rc=$?
[ $rc -eq 1 ] || fail "evaluate of an infeasible design: exit $rc (expected 1)"
grep -q "error: the design is INFEASIBLE: it violates constraint 'monotonic'" everr.txt || fail "evaluate infeasible message: $(cat everr.txt)"
grep -q '^feasible,0,$' ev.csv || fail "infeasible evaluate: summary lacks feasible,0"
grep -q 'INFEASIBLE' evrep/report.md || fail "infeasible evaluate: report not marked"
[ "$(head -1 ev.csv)" = "name,value,unit" ] || fail "summary header"
grep -q '^margin.workspace,-' ev.csv || fail "paper design should violate the workspace"
grep -qi 'nan' ev.csv && fail "NaN in summary"
grep -q '^margin.interference,-' ev.csv || fail "paper design should cross the finger's plane"
grep -q '^enforced.interference,0' ev.csv || fail "lateral placement must not enforce interference"
grep -q '^enforced.dorsal,0' ev.csv || fail "side rule should not be enforced by default"
"$PF" synthesize evaluate --params "$SRC/datasets/table1.ini" --finger 40,25,20 --placement sagittal --summary evs.csv -q 2>/dev/null; rc=$?
[ $rc -eq 1 ] || fail "evaluate sagittal (infeasible) exit $rc"
grep -q '^enforced.interference,1' evs.csv || fail "sagittal placement must enforce interference"
[ "$(val margin.interference ev.csv)" = "$(val margin.interference evs.csv)" ] || fail "interference margin depends on placement"
# synthesis on a small budget
"$PF" synthesize finger --finger-set "$FS" --popsize 24 --generations 60 \
  --out L.ini --summary s.csv --report rep -q || fail "finger exit $?"
for f in L.ini L_input.csv s.csv rep/report.md rep/linkage.svg rep/sim_force.svg rep/sim_force_alpha.svg; do
  [ -f "$f" ] || fail "missing $f"
done
grep -q '^feasible,1' s.csv || fail "design not feasible"
shortest s.csv L_input.csv
grep -q '^tracks,1' s.csv || fail "design does not track"
grep -q 'Placement: \*\*lateral\*\*' rep/report.md || fail "report does not say the placement"
grep -q 'the design tracks its mapped scenario' rep/report.md || fail "report does not give the verdict"
grep -q 'INFEASIBLE' L.ini && fail "feasible design marked INFEASIBLE"
# the drawing names its links (PLplot writes text as &#x..; entities): l4, l1, l2, d2
for lab in '&#x6c;&#x34;' '&#x6c;&#x31;' '&#x6c;&#x32;' '&#x64;&#x32;'; do
  tr -d '\n' <rep/linkage.svg | grep -q ">$lab</tspan>" || fail "linkage drawing lacks the link label $lab"
done
grep -q "rocker l4 turns about O" rep/report.md || fail "report does not say which link is which"
# no link name covers a hinge: every name is at least 10 px (a glyph) from every dot; a
# design with h2 ~ 0 and l2 ~ d2 (A mid-way between B and P) put d2 on A
label_gap() { # SVG: the smallest distance (px) from a link name (l1 l2 l4 d2) to a hinge dot
  tr -d '\n' <"$1" | grep -oE 'matrix\([^)]*\)"[^>]*>(<tspan[^>]*>[^<]*</tspan>)+' |
    sed -E 's/^matrix\(([^ ]+ ){4}([^ ]+) ([^)]+)\)"[^>]*>/\2 \3 /; s/<tspan[^>]*>//g; s/<\/tspan>//g' |
    awk '$3 == "&#x25cf;" { dx[++nd] = $1; dy[nd] = $2 }
         $3 ~ /^&#x(6c|64);&#x3[124];$/ { lx[++nl] = $1; ly[nl] = $2 }
         END { m = 1e9; for (i = 1; i <= nl; i++) for (j = 1; j <= nd; j++) {
                 d = sqrt((lx[i] - dx[j]) ^ 2 + (ly[i] - dy[j]) ^ 2); if (d < m) m = d }
               print (nl == 4 && nd >= 5) ? m : -1 }'
}
"$PF" synthesize evaluate --params "$SRC/datasets/table1.ini" --finger-set "$SRC/datasets/fingers.csv:index_p95" \
  --set linkage.l1=54.04mm --set linkage.l2=30.98mm --set linkage.d2=25.80mm --set linkage.h2=0.0757mm \
  --set linkage.l4=70.73mm --set linkage.l5max=120.34mm --set linkage.h0=33.17mm --set linkage.hx1=49.87mm \
  --set linkage.alpha_min=12.43deg --set linkage.alpha_max=71.07deg --report lrep -q 2>/dev/null
for svg in rep/linkage.svg lrep/linkage.svg; do
  g=$(label_gap "$svg")
  awk -v g="$g" 'BEGIN { exit !(g >= 10) }' || fail "$svg: a link name is $g px from a hinge dot (or labels missing)"
done
# from synthesis to simulation in one step: the same RMSE
"$PF" simulate --params L.ini --input L_input.csv --output sim.csv > simout.txt || fail "simulate rejected L.ini + L_input.csv"
rs=$(awk '$1 ~ /^rmse(_e)?_N$/ { print $2 }' simout.txt); rt=$(val rmse_simulated s.csv); rg=$(val rmse_target s.csv)
awk -v a="$rs" -v b="$rt" 'BEGIN { exit !(a != "" && (a - b < 1e-4 && b - a < 1e-4)) }' || fail "simulate RMSE $rs != synthesize's $rt"
awk -v a="$rt" -v b="$rg" 'BEGIN { exit !(a <= b) }' || fail "RMSE $rt above the target $rg"
"$PF" synthesize evaluate --params L.ini --finger-set "$FS" --summary sev.csv -q || fail "evaluate rejected L.ini"
grep -q '^feasible,1' sev.csv || fail "L.ini not feasible when re-evaluated"
# an unreachable sweep: exit 1, the least violating design written and marked, advice
"$PF" synthesize finger --finger-set "$FS" --popsize 24 --generations 40 --min-sweep 95 \
  --out I.ini --report irep 2> inf.txt >/dev/null; rc=$?
[ $rc -eq 1 ] || fail "infeasible exit $rc"
grep -q "relaxing constraint 'sweep' by" inf.txt || fail "no relaxation advice: $(cat inf.txt)"
grep -q 'INFEASIBLE' I.ini || fail "infeasible design not marked in I.ini"
grep -q 'INFEASIBLE' irep/report.md || fail "infeasible report not marked"
[ -f I_input.csv ] || fail "infeasible run: no mapped input"
# an output directory that does not exist: refused before any work, nothing written
start=$(date +%s%N)
"$PF" synthesize finger --finger-set "$FS" --out nodir/sub/L.ini 2> nodir.txt; rc=$?
el=$(( ($(date +%s%N) - start) / 1000000 ))
[ $rc -eq 1 ] || fail "missing output directory: exit $rc"
grep -q -- '--out' nodir.txt || fail "missing output directory message: $(cat nodir.txt)"
[ -e nodir ] && fail "missing output directory: something was created"
[ $el -lt 3000 ] || fail "missing output directory detected only after ${el} ms (after the work?)"
printf 'x,y\n1,0\n0.8,0.6\n0.3,0.95\n-0.2,0.98\n-0.6,0.8\n' > pts.csv
"$PF" synthesize path --points pts.csv --timing free --starts 2 --summary p.csv -q || fail "path exit $?"
grep -q '^rms_distance,' p.csv || fail "path summary"
printf 'x,y\n1,0\n0.5,abc\n0,1\n' > badpts.csv
"$PF" synthesize path --points badpts.csv 2> bad.txt; rc=$?
[ $rc -eq 1 ] || fail "bad csv exit $rc"
grep -q 'badpts.csv:3' bad.txt || fail "bad csv message: $(cat bad.txt)"
# each sub-mode's --help shows only what it takes; `synthesize --help` shows all modes
"$PF" synthesize finger --help > h.txt || fail "finger --help exit"
grep -q -- '--finger-set' h.txt && ! grep -q 'synthesize path\|--points' h.txt || fail "finger --help shows path"
"$PF" synthesize path --help > h.txt || fail "path --help exit"
grep -q -- '--points' h.txt && ! grep -q -- '--finger-set\|--placement' h.txt || fail "path --help shows finger"
"$PF" synthesize --help | grep -q 'synthesize path' || fail "synthesize --help lacks path"
# --bound: the unit parser of --set and the parameter files, a unit required
expect 2 "--bound l1=30:90: '30' has no unit; give one (mm, cm or m), e.g. l1=30mm:90mm" -- \
  "$PF" synthesize finger --finger 40,25,20 --out B.ini --bound l1=30:90
expect 2 "--bound alpha_min=0:40: '0' has no unit; give one (deg or rad)" -- \
  "$PF" synthesize finger --finger 40,25,20 --out B.ini --bound alpha_min=0:40
expect 2 "--bound l1=3 furlong:9cm: '3 furlong'" -- \
  "$PF" synthesize finger --finger 40,25,20 --out B.ini --bound "l1=3 furlong:9cm"
[ -e B.ini ] && fail "output written for a bad --bound"
# an unassembled design: what cannot be computed is empty (not available), never 0
"$PF" synthesize evaluate --params "$SRC/datasets/table1.ini" --set linkage.l1=150mm \
  --finger 40,25,20 --summary un.csv -q 2>/dev/null; rc=$?
[ $rc -eq 1 ] || fail "evaluate of an unassembled design: exit $rc (expected 1)"
grep -q '^margin.assembly,-' un.csv || fail "unassembled design: no negative assembly margin"
grep -q '^rmse_predicted,,N$' un.csv || fail "unassembled design: rmse_predicted is not empty: $(grep rmse_predicted un.csv)"
grep -qiE ',(nan|inf)' un.csv && fail "NaN/Inf in the summary"
for row in 'sweep,,deg' 'kF_min,,' 'loop_gain_min,,' 'tendon_travel,,mm' 'margin.force,,N' 'assembled_samples,0,'; do
  grep -qx "$row" un.csv || fail "unassembled design: no row '$row' (0 would read as measured): $(grep "^${row%%,*}," un.csv)"
done
"$PF" synthesize evaluate --params "$SRC/datasets/table1.ini" --set linkage.l1=150mm \
  --finger 40,25,20 >un.txt 2>un.err; rc=$?
[ $rc -eq 1 ] || fail "evaluate of an unassembled design (printout): exit $rc"
for row in 'sweep_deg +n/a$' 'kF +n/a$' 'loop_gain +n/a$' 'assembled +0 of 81 samples'; do
  grep -qE "^$row" un.txt || fail "unassembled design: printout lacks '$row': $(cat un.txt)"
done
grep -qE ' 0\.0+( |$)' un.txt && fail "unassembled design: a 0.000 in the printout: $(grep -E ' 0\.0+( |$)' un.txt)"
grep -q "does not assemble anywhere in its working range" un.err || fail "no reason on stderr: $(cat un.err)"
# the mapped input in shortest exact form, as every CSV (0.001, not 0.0010000000000000000)
grep -q '^0.001,' L_input.csv || fail "mapped input times not in shortest form: $(sed -n 5p L_input.csv)"

[ "$fails" = 0 ] || { echo "$fails failure(s)"; exit 1; }
echo "all synthesize CLI checks passed"
