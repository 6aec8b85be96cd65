#!/bin/bash
# End-to-end test of `pamfinger synthesize path`: strict option checks (numbers with
# junk, out of range, negative seed, positional junk: exit 2 with the option named), a
# bad CSV (file:line), a free-timing run on the five-point benchmark with --summary in
# the file's unit (x_mm) and --report (report.md and the drawing), prescribed timing in
# degrees, and an infeasible request (exit 1 naming the point and why, no file written,
# existing outputs kept); outputs checked before the search.
set -u
PF="$1"; SRC="$2"
. "$SRC/tests/cli/lib.sh"
printf 'x_mm,y_mm\n3,3\n2.759,3.363\n2.372,3.663\n1.890,3.862\n1.355,3.943\n' > pts.csv
expect 2 "--starts '2x': expected a whole number from 1 to 1000" -- "$PF" synthesize path --points pts.csv --starts 2x
expect 2 "--starts '99999999999': expected a whole number from 1 to 1000" -- "$PF" synthesize path --points pts.csv --starts 99999999999
expect 2 "--seed 'abc': expected a whole number from 0 to 4294967295" -- "$PF" synthesize path --points pts.csv --seed abc
expect 2 "--seed '-1': expected a whole number from 0 to 4294967295" -- "$PF" synthesize path --points pts.csv --seed -1
expect 2 "--maxeval" -- "$PF" synthesize path --points pts.csv --maxeval ""
expect 2 "unexpected argument 'junk'" -- "$PF" synthesize path --points pts.csv junk
expect 2 "--timing" -- "$PF" synthesize path --points pts.csv --timing sometimes
expect 2 "--bound" -- "$PF" synthesize path --points pts.csv --bound r1=5:1
expect 2 "unknown variable" -- "$PF" synthesize path --points pts.csv --bound r9=0:1
expect 2 "--points" -- "$PF" synthesize path
expect 2 "--cyclic needs --closed" -- "$PF" synthesize path --points pts.csv --cyclic
expect 2 "--min-transmission-deg" -- "$PF" synthesize path --points pts.csv --min-transmission-deg 95
expect 2 "--min-transmission-deg" -- "$PF" synthesize path --points pts.csv --min-transmission-deg 30x
printf 'x,y\n1,0\n0.5,abc\n0,1\n' > bad.csv
expect 1 "bad.csv:3" -- "$PF" synthesize path --points bad.csv
# free timing, crank-rocker, summary with units, report
expect 0 "" -- "$PF" synthesize path --points pts.csv --timing free --crank-rocker \
  --summary s.csv --report rep
grep -q '^r1,[0-9.e+-]*,mm$' s.csv || fail "r1 row with unit mm: $(head -3 s.csv)"
grep -q '^th0,[0-9.e+-]*,deg$' s.csv || fail "th0 in deg"
grep -q '^objective,[0-9.e+-]*,mm^2$' s.csv || fail "objective unit"
# --crank-rocker allows the boundary s + l = p + q: crank-rocker (0) or change point (4);
# this problem has exact solutions there
grep -qE '^grashof_class,(0|4),' s.csv || fail "crank-rocker or change-point class expected"
grep -qi 'nan' s.csv && fail "NaN in the summary"
grep -q '^r1 .* mm$' out.txt || fail "printed r1 without unit: $(head -5 out.txt)"
[ -f rep/report.md ] && [ -f rep/path.svg ] || fail "report files"
grep -q 'Grashof class' rep/report.md || fail "report: Grashof class"
grep -q 'Transmission angle' rep/report.md || fail "report: transmission angle"
# the same problem with a minimum transmission angle: the default result has 1.4-8.8 deg
# (a change-point linkage); with 30 deg every target meets [30, 150] deg
expect 0 "" -- "$PF" synthesize path --points pts.csv --timing free --crank-rocker \
  --min-transmission-deg 30 --summary s30.csv
mu0=$(grep '^mu_min,' s30.csv | cut -d, -f2); mu1=$(grep '^mu_max,' s30.csv | cut -d, -f2)
awk -v a="$mu0" -v b="$mu1" 'BEGIN { exit !(a >= 30 && b <= 150) }' || fail "transmission $mu0 .. $mu1"
# cyclic timing on a closed path: the angles may wrap past 360 deg; the summary stays finite
printf 'x,y\n20,10\n17.66,15.142\n11.736,17.878\n5,16.928\n0.60307,12.736\n0.60307,7.2638\n5,3.0718\n11.736,2.1215\n17.66,4.8577\n' > ell.csv
expect 0 "" -- "$PF" synthesize path --points ell.csv --timing free --closed --cyclic \
  --crank-rocker --bound r1=5:80 --bound r2=5:80 --bound r3=5:80 --bound r4=5:80 \
  --bound p_along=-80:80 --bound p_perp=-80:80 --bound x0=-80:80 --bound y0=-80:80 \
  --starts 1 --summary ell_s.csv
grep -qi 'nan' ell_s.csv && fail "NaN in the cyclic summary"
obj=$(grep '^objective,' ell_s.csv | cut -d, -f2)
awk -v f="$obj" 'BEGIN { exit !(f < 0.01) }' || fail "cyclic ellipse objective $obj"
# prescribed timing in degrees with the ground fixed: the textbook optimum
printf 'x,y,theta_deg\n3,3,30\n2.759,3.363,45\n2.372,3.663,60\n1.890,3.862,75\n1.355,3.943,90\n' > ptsd.csv
expect 1 "--cyclic is for free timing" -- "$PF" synthesize path --points ptsd.csv \
  --closed --cyclic
expect 1 "--free-offset needs prescribed timing" -- "$PF" synthesize path --points pts.csv \
  --free-offset
# the same angles shifted by 100 deg with a free offset: the offset brings them back, and
# the textbook optimum (7.4e-7) is reached again
printf 'x,y,theta_deg\n3,3,130\n2.759,3.363,145\n2.372,3.663,160\n1.890,3.862,175\n1.355,3.943,190\n' > ptso.csv
expect 0 "" -- "$PF" synthesize path --points ptso.csv --free-offset --bound x0=0:0 \
  --bound y0=0:0 --bound th0=0:0 --bound r1=0:50 --bound r2=0:50 --bound r3=0:50 \
  --bound r4=0:50 --bound p_along=-50:50 --bound p_perp=-50:50 --summary so.csv
obj=$(grep '^objective,' so.csv | cut -d, -f2)
awk -v f="$obj" 'BEGIN { exit !(f < 7.5e-7) }' || fail "free-offset objective $obj"
expect 0 "" -- "$PF" synthesize path --points ptsd.csv --bound x0=0:0 --bound y0=0:0 \
  --bound th0=0:0 --bound r1=0:50 --bound r2=0:50 --bound r3=0:50 --bound r4=0:50 \
  --bound p_along=-50:50 --bound p_perp=-50:50 --summary d.csv -q
obj=$(grep '^objective,' d.csv | cut -d, -f2)
awk -v f="$obj" 'BEGIN { exit !(f < 7.5e-7) }' || fail "prescribed objective $obj"
# infeasible: every length fixed so that the linkage cannot close; exit 1, no file
rm -rf inf.csv rep
expect 1 "does not assemble" -- "$PF" synthesize path --points ptsd.csv --bound r1=10:10 \
  --bound r2=1:1 --bound r3=1:1 --bound r4=1:1 --bound x0=0:0 --bound y0=0:0 \
  --bound th0=0:0 --bound p_perp=0:0 --bound p_along=0:1 --summary inf.csv
grep -q "point 1 (3, 3)" err.txt || fail "infeasible message names the point: $(cat err.txt)"
[ -f inf.csv ] && fail "infeasible run wrote a file"
# an existing summary and report survive an infeasible run
echo keep > inf.csv
mkdir -p rep && echo old > rep/report.md
expect 1 "does not assemble" -- "$PF" synthesize path --points ptsd.csv --bound r1=10:10 \
  --bound r2=1:1 --bound r3=1:1 --bound r4=1:1 --bound x0=0:0 --bound y0=0:0 \
  --bound th0=0:0 --bound p_perp=0:0 --bound p_along=0:1 --summary inf.csv --report rep
[ "$(cat inf.csv)" = keep ] || fail "an infeasible run changed the existing summary"
[ "$(cat rep/report.md)" = old ] || fail "an infeasible run changed the existing report"
# outputs are checked before the search: a missing directory, an output that is the
# input, a report under a file; the search never starts (no evaluation count)
expect 1 "--summary nodir/s.csv" -- "$PF" synthesize path --points pts.csv --summary nodir/s.csv
grep -q "evaluations" err.txt && fail "the search ran before --summary was checked: $(cat err.txt)"
cp pts.csv pts.orig
expect 1 "refusing to overwrite an input" -- "$PF" synthesize path --points pts.csv --summary pts.csv
cmp -s pts.csv pts.orig || fail "the input points were overwritten"
touch afile
expect 1 "afile" -- "$PF" synthesize path --points pts.csv --report afile/rep
grep -q "evaluations" err.txt && fail "the search ran before --report was checked"
# an arc whose best design (seed 2) reaches the first target at the toggle position: it
# assembles there (no "does not assemble ... by 3e-16"), and the branch row and the
# warning agree
printf 'x,y\n0.766044,-0.642788\n0.866025,-0.5\n0.939693,-0.34202\n0.984808,-0.173648\n1,0\n0.984808,0.173648\n0.939693,0.34202\n0.866025,0.5\n0.766044,0.642788\n' > arc.csv
expect 0 "" -- "$PF" synthesize path --points arc.csv --seed 2 --summary arc_s.csv
grep -q '^unassembled_points,0,points$' arc_s.csv || fail "arc: $(grep unassembled arc_s.csv)"
if grep -q '^branch_ok,0,$' arc_s.csv; then
  grep -q "toggle position" err.txt || fail "branch_ok 0 without the toggle warning"
else
  grep -q '^branch_ok,1,$' arc_s.csv || fail "no branch_ok row"
  grep -q "toggle" err.txt && fail "a toggle warning with branch_ok 1"
fi
exit $((fails > 0))
