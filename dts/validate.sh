#!/usr/bin/env bash
# SPDX-License-Identifier: MIT OR Apache-2.0
#
# dt-schema checks for our device-tree parts:
#   1. dt-doc-validate on every binding in dts/bindings (the YAML is a valid schema);
#   2. dt-validate of each blob against those bindings plus dtschema's core schemas.
# Only findings about our nodes count (uvdar-irq, udmabuf-*, our reserved-memory children):
# the base trees (socfpga.dtsi, QEMU's virt, vexpress) have no kernel bindings installed here,
# so dtschema reports their vendor properties as untyped, which says nothing about our work.
# A blob in which one of our nodes matches no schema fails too, so a missing or
# misnamed binding cannot make the check pass by checking nothing.
#
# usage: validate.sh [-v VENV] [-o WORKDIR] BLOB...
set -euo pipefail

here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
repo=$(cd "$here/.." && pwd)
venv=${UVDAR_LAB:-$repo/.lab}/venv-tools
work=${UVDAR_LAB:-$repo/.lab}/dts
while getopts "v:o:" opt; do
	case $opt in
	v) venv=$OPTARG ;;
	o) work=$OPTARG ;;
	*) echo "usage: $0 [-v VENV] [-o WORKDIR] BLOB..." >&2; exit 2 ;;
	esac
done
shift $((OPTIND - 1))
[[ $# -gt 0 ]] || { echo "usage: $0 [-v VENV] [-o WORKDIR] BLOB..." >&2; exit 2; }
[[ -x $venv/bin/dt-validate ]] || { echo "validate: no dtschema in $venv (run scripts/setup)" >&2; exit 1; }
mkdir -p "$work"

# Our nodes, by node name as dt-validate prints them.
ours='(uvdar-irq@|udmabuf-|uvdar-dma-pool@|uvdar-lab@)'
failed=0

shopt -s nullglob
bindings=("$here"/bindings/*.yaml)
for b in "${bindings[@]}"; do
	if "$venv/bin/dt-doc-validate" "$b"; then
		echo "ok:   dt-doc-validate $(basename "$b")"
	else
		echo "FAIL: dt-doc-validate $(basename "$b")"
		failed=1
	fi
done

schema=$work/processed-schema.json
"$venv/bin/dt-mk-schema" -j "${bindings[@]}" >"$schema"

for blob in "$@"; do
	log=$work/$(basename "$blob").validate.log
	# -m lists nodes whose compatible no schema matched; dt-validate itself exits 0 on findings.
	"$venv/bin/dt-validate" -m -s "$schema" "$blob" >"$log" 2>&1 || true
	bad=$(grep -E "$ours" "$log" | grep -v 'failed to match any schema' || true)
	unmatched=$(grep 'failed to match any schema' "$log" | grep -E "$ours" || true)
	if [[ -z $bad && -z $unmatched ]] && grep -qE "$ours" <(dtc -I dtb -O dts "$blob" 2>/dev/null); then
		echo "ok:   dt-validate $(basename "$blob")"
	else
		echo "FAIL: dt-validate $(basename "$blob") (log: $log)"
		[[ -n $bad ]] && echo "$bad"
		[[ -n $unmatched ]] && echo "no binding matched: $unmatched"
		failed=1
	fi
done
exit "$failed"
