#!/usr/bin/env bash
# SPDX-License-Identifier: MIT OR Apache-2.0
#
# Device tree: build every blob with dtc's warnings as errors, check what the blobs say
# (interrupt lines, windows, the DMA pool, pdma off, bridges on), run dt-schema, and prove the
# checks can fail by feeding them broken variants. About 35 s; needs scripts/setup.d/30 and 35.
set -uo pipefail

repo=$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)
lab=${UVDAR_LAB:-$repo/.lab}
out=$lab/dts
passed=0 failed=0

ok() { echo "ok:   $1"; passed=$((passed + 1)); }
bad() { echo "FAIL: $1"; failed=$((failed + 1)); }
# expect NAME CMD...: CMD must succeed
expect() { local n=$1; shift; if "$@" >"$lab/50-dts.last" 2>&1; then ok "$n"; else bad "$n"; cat "$lab/50-dts.last"; fi; }
# reject NAME PATTERN CMD...: CMD must fail, and for the expected reason (its output matches
# the extended regex PATTERN), so an unrelated failure cannot pass for detection
reject() {
	local n=$1 pat=$2; shift 2
	if "$@" >"$lab/50-dts.last" 2>&1; then
		bad "$n (not detected)"
	elif grep -qE "$pat" "$lab/50-dts.last"; then
		ok "$n"
	else
		bad "$n (failed, but not with /$pat/)"; cat "$lab/50-dts.last"
	fi
}
# prop BLOB NODE PROP WANT [fdtget type]: a property's value
prop() {
	local got
	got=$(fdtget ${5:+-t "$5"} "$1" "$2" "$3" 2>&1)
	if [[ $got == "$4" ]]; then ok "$(basename "$1") $2 $3"; else bad "$(basename "$1") $2 $3: got '$got', want '$4'"; fi
}

mkdir -p "$lab"
rm -rf "$out"
expect "make -C dts: all blobs, no dtc warnings" make -s -C "$repo/dts" UVDAR_LAB="$lab"

# Every waiver in dts/upstream-warnings.txt must still match a warning dtc gives, so a waiver
# cannot outlive the upstream problem it covers (and nothing else is waived: the build passed).
waivers_in_use() {
	local log=$out/socfpga_cyclone5_de10nano_uvdar.dtb.log w rc=0
	while IFS= read -r w; do
		grep -qE "$w" "$log" || { echo "unused waiver: $w"; rc=1; }
	done <"$repo/dts/upstream-warnings.txt"
	return $rc
}
expect "every upstream warning waiver still matches a dtc warning" waivers_in_use

B=$out/socfpga_cyclone5_de10nano_uvdar.dtb
U=/soc/uvdar-irq@ff200000
names="frame detections replay dma0 dma1 dma2 dma3 dma4 dma5 dma6 dma7"
# f2h_irq0[0..2] -> SPI 40..42, DMA-330 irq0..7 -> SPI 104..111, all level-high
prop "$B" $U interrupts "0 40 4 0 41 4 0 42 4 0 104 4 0 105 4 0 106 4 0 107 4 0 108 4 0 109 4 0 110 4 0 111 4" i
prop "$B" $U interrupt-names "$names"
prop "$B" $U compatible "uvdar,uvdar-irq"
prop "$B" $U reg "ff200000 200000 ffe01000 1000 c0000000 59000" x
prop "$B" $U reg-names "fpga dmac bram"
prop "$B" /soc/amba/pdma@ffe01000 status disabled
for br in fpga_bridge@ff400000 fpga_bridge@ff500000 fpga-bridge@ff600000 fpga-bridge@ffc25080; do
	prop "$B" "/soc/$br" status okay
	prop "$B" "/soc/$br" bridge-enable 1 i
done
# The pool and the buffer at the FPGA twin's default: 32 MiB at 0x3000_0000, CMA (reusable).
prop "$B" /reserved-memory/uvdar-dma-pool@30000000 reg "30000000 2000000" x
prop "$B" /reserved-memory/uvdar-dma-pool@30000000 compatible shared-dma-pool
expect "uvdar pool is reusable (CMA)" fdtget -l "$B" /reserved-memory/uvdar-dma-pool@30000000
reusable() { fdtget -p "$B" /reserved-memory/uvdar-dma-pool@30000000 | grep -qx reusable; }
expect "uvdar pool has the reusable flag" reusable
prop "$B" /udmabuf-uvdar size 2000000 x
prop "$B" /udmabuf-uvdar device-name udmabuf0
pool_phandle() { [[ $(fdtget "$B" /udmabuf-uvdar memory-region) == $(fdtget "$B" /reserved-memory/uvdar-dma-pool@30000000 phandle) ]]; }
expect "u-dma-buf allocates from the uvdar pool" pool_phandle
prop "$B" / model "Terasic DE10-Nano"
prop "$B" /aliases i2c1 /soc/i2c@ffc05000

# QEMU blobs: the same line table as the board and the twin, on each machine's free SPIs.
prop "$out/qemu-virt-uvdar.dtb" /uvdar-irq@5c000000 interrupt-names "$names"
prop "$out/qemu-virt-uvdar.dtb" /uvdar-irq@5c000000 interrupts \
	"0 112 4 0 113 4 0 114 4 0 115 4 0 116 4 0 117 4 0 118 4 0 119 4 0 120 4 0 121 4 0 122 4" i
prop "$out/qemu-vexpress-a9-uvdar.dtb" /uvdar-irq@7c000000 interrupt-names "$names"
prop "$out/qemu-vexpress-a9-uvdar.dtb" /reserved-memory/uvdar-lab@7c000000 reg "7c000000 4000000" x
prop "$out/qemu-zynq-a9-uvdar.dtb" /uvdar-irq@1c000000 interrupt-names "$names"
prop "$out/qemu-zynq-a9-uvdar.dtb" /uvdar-irq@1c000000 reg "1c000000 200000 f8003000 1000" x
prop "$out/qemu-zynq-a9-uvdar.dtb" /soc/dma-controller@f8003000 status disabled
# The overlays kept the base trees: virt's interrupt parent and vexpress's own reserved region.
prop "$out/qemu-virt-uvdar.dtb" / compatible linux,dummy-virt
expect "vexpress base reserved-memory kept" fdtget -l "$out/qemu-vexpress-a9-uvdar.dtb" /reserved-memory/vram@4c000000

expect "dt-schema: dt-doc-validate + dt-validate" make -s -C "$repo/dts" UVDAR_LAB="$lab" validate

# Negative checks on a scratch copy of dts/: each breakage must be caught.
scratch=$lab/50-dts-scratch
mutate() { # mutate FILE SED-EXPR: fresh copy of dts/ with one edit
	rm -rf "$scratch" && cp -r "$repo/dts" "$scratch" && sed -i "$2" "$scratch/$1"
}
mutate socfpga/socfpga_cyclone5_uvdar.dtsi 's/uvdar-irq@ff200000/uvdar-irq@ff200004/'
reject "dtc warning (unit address vs reg) fails the build" "Warning \\(simple_bus_reg\\): /soc/uvdar-irq@ff200004" make -s -C "$scratch" UVDAR_LAB="$lab" O="$scratch/out"
# validate_board: build only the board blob of the scratch copy and dt-validate it
validate_board() {
	make -s -C "$scratch" UVDAR_LAB="$lab" O="$scratch/out" "$scratch/out/socfpga_cyclone5_de10nano_uvdar.dtb" &&
		"$scratch/validate.sh" -v "$lab/venv-tools" -o "$scratch/out" "$scratch/out/socfpga_cyclone5_de10nano_uvdar.dtb"
}
mutate socfpga/socfpga_cyclone5_uvdar.dtsi 's/sync-mode = <1>/sync-mode = <7>/'
reject "dt-validate catches a bad u-dma-buf property" "udmabuf-uvdar.*sync-mode" validate_board
mutate socfpga/socfpga_cyclone5_uvdar.dtsi 's/reg-names = "fpga", "dmac", "bram"/reg-names = "fpga", "dmac", "ram"/'
reject "dt-validate catches a window name the binding does not know" "uvdar-irq@ff200000.*reg-names" validate_board
mutate socfpga/socfpga_cyclone5_uvdar.dtsi 's/"frame", "detections"/"frame", "Detections"/'
reject "dt-validate catches a malformed line name" "uvdar-irq@ff200000.*interrupt-names" validate_board
# One name per interrupt and per window: dt-schema cannot compare two properties' lengths and
# uvdar_irq's probe would fail on the board, so count them here, in every blob.
names_match() { # names_match BLOB NODE
	local n_irq n_names n_reg n_rnames cells
	cells=$(fdtget "$1" / '#address-cells')
	n_irq=$(($(fdtget "$1" "$2" interrupts | wc -w) / 3))
	n_names=$(fdtget "$1" "$2" interrupt-names | wc -w)
	n_reg=$(($(fdtget "$1" "$2" reg | wc -w) / (2 * cells)))
	n_rnames=$(fdtget "$1" "$2" reg-names | wc -w)
	[[ $n_irq -eq $n_names && $n_reg -eq $n_rnames ]] || {
		echo "$2: $n_irq interrupts / $n_names names, $n_reg windows / $n_rnames names"; return 1; }
}
for pair in "$B:$U" "$out/qemu-virt-uvdar.dtb:/uvdar-irq@5c000000" \
	"$out/qemu-vexpress-a9-uvdar.dtb:/uvdar-irq@7c000000" "$out/qemu-zynq-a9-uvdar.dtb:/uvdar-irq@1c000000"; do
	expect "$(basename "${pair%%:*}"): one name per interrupt and per window" names_match "${pair%%:*}" "${pair#*:}"
done
mutate socfpga/socfpga_cyclone5_uvdar.dtsi 's/"dma4", "dma5", "dma6", "dma7"/"dma4", "dma5", "dma6"/'
count_mutant() {
	make -s -C "$scratch" UVDAR_LAB="$lab" O="$scratch/out" "$scratch/out/socfpga_cyclone5_de10nano_uvdar.dtb" &&
		names_match "$scratch/out/socfpga_cyclone5_de10nano_uvdar.dtb" $U
}
reject "the count check catches a missing interrupt name" "11 interrupts / 10 names" count_mutant
mutate socfpga/socfpga_cyclone5_uvdar.dtsi 's/compatible = "uvdar,uvdar-irq"/compatible = "uvdar,uvdar-irqx"/'
reject "dt-validate fails a node no binding matches" "no binding matched.*uvdar,uvdar-irqx" validate_board
rm -rf "$scratch"

echo "50-dts: $passed passed, $failed failed"
[[ $failed -eq 0 ]]
