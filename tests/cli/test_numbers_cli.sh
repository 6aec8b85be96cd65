#!/usr/bin/env bash
# test_numbers_cli.sh: every number a user writes is a decimal number. strtod alone would
# read 0x14 as 20 and inf as a value; here a CSV cell 0x14, a parameter file value
# 0x37mm, a --set value 0x1 and a --duration 0x8s are each refused with a clear error
# naming the file:line:column or the parameter/option (exit 1 for a file, 2 for an
# option), and no output file is written. Decimal forms (.5, 5., 1e-3) still read.
# Usage: bash test_numbers_cli.sh PAMFINGER SOURCE_DIR   (run in a scratch directory)
set -u
PF="$1"; SRC="$2"
. "$(dirname "$0")/lib.sh"
rm -rf ./* 2>/dev/null

# --- a CSV cell: file:line:column
printf 'time_s,alpha1_rad\n0,0.26\n0.001,0x14\n0.002,0.26\n' >hex.csv
expect 1 "hex.csv:3:2: '0x14' is not a number (column alpha1_rad)" -- "$PF" simulate --input hex.csv --output o.csv
[ -e o.csv ] && fail "CSV 0x14: an output file was written"
printf 'time_s,alpha1_rad\n0,0.26\n.001,.26\n2e-3,0.26\n' >dec.csv
expect 0 "" -- "$PF" simulate --input dec.csv --output o.csv -q

# --- a parameter file: file:line, the parameter and what it needs
printf '[linkage]\nl1 = 0x37mm\n' >hex.ini
expect 1 "hex.ini:2: '0x37mm' is not a number (linkage.l1 needs a length)" -- "$PF" params --params hex.ini
printf '[linkage]\nl1 = 55.mm\n' >dec.ini
expect 0 "" -- "$PF" params --params dec.ini
grep -q '^linkage.l1  *55  *mm' out.txt || fail "55.mm not read as 55 mm: $(grep l1 out.txt)"

# --- --set, and inf/nan spellings
expect 1 "--set muscle.E=0x1: '0x1' is not a number" -- "$PF" params --set muscle.E=0x1
expect 1 "non-finite value 'inf' for linkage.l1" -- "$PF" params --set linkage.l1=inf
expect 1 "non-finite value 'nan' for linkage.l1" -- "$PF" params --set linkage.l1=nan
expect 1 "'0x1p3' is not a number (linkage.l1" -- "$PF" params --set linkage.l1=0x1p3
expect 1 "'info' is not a number (linkage.l1" -- "$PF" params --set linkage.l1=info
expect 1 "non-finite value 'inf mm' for linkage.l1" -- "$PF" params --set 'linkage.l1=inf mm'

# --- an option with a unit
expect 2 "--duration '0x8s': expected a number with a unit (s)" -- "$PF" design --duration 0x8s --out d.ini
[ -e d.ini ] && fail "--duration 0x8s: an output file was written"
# plain numeric options and number lists
expect 2 "--max-corr '0x1'" -- "$PF" design --max-corr 0x1 --out d.ini
expect 2 "--finger '0x28,25,20'" -- "$PF" synthesize finger --finger 0x28,25,20 --out l.ini

[ $fails = 0 ] || exit 1
echo "numbers: ok"
