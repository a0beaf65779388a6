#!/bin/sh
# SPDX-License-Identifier: GPL-2.0
#
# The guest half of tests/qemu/run-dma, installed as /test.sh of the zynq initramfs (kmod/test/
# init runs it). /etc/dma.conf sets MACHINE (zynq or virt), ARENA (proof arena, the module's
# "ddr" window) and KREL. On virt only the self-test runs.
# Each check prints "ok: ..." or "FAIL: ..."; the status is 1 if any failed.
# shellcheck disable=SC1091 # written into the initramfs by tests/qemu/run-dma
. /etc/dma.conf
# shellcheck disable=SC1091 # kmod/test/checks.sh, installed by the host half
. /lib/checks.sh

echo "== $MACHINE: $(uname -r), $(grep -c ^processor /proc/cpuinfo) CPU, $(grep -m1 'CPU part' /proc/cpuinfo)"
t "kernel release is the headers' ($KREL)" [ "$(uname -r)" = "$KREL" ]
t "insmod uvdar_irq.ko" insmod /uvdar_irq.ko
t "/dev/uvdar-irq exists" test -c /dev/uvdar-irq

# -M virt has no PL330: only the self-test (interrupt lines), then done.
if [ "$MACHINE" = virt ]; then
	uvdar-hps selftest --platform virt-qemu > /tmp/st.out 2>&1
	rc=$?
	sed -n 's/^PASS /ok: selftest /p; s/^FAIL /FAIL: selftest /p; s/^SKIP /selftest skip: /p' /tmp/st.out
	fails=$((fails + $(grep -c '^FAIL' /tmp/st.out)))
	t "virt selftest exits 0 (got $rc)" [ "$rc" -eq 0 ]
	t "virt selftest injected all 11 lines" [ "$(grep -c '^PASS irq-' /tmp/st.out)" -eq 11 ]
	t "virt selftest skips the DMA loopback (no PL330)" grep -q '^SKIP dma-loopback' /tmp/st.out
	t "no WARNING/Oops/BUG in dmesg" sh -c '! dmesg | grep -E "WARNING|Oops|BUG"'
	[ "$fails" -eq 0 ]
	exit
fi
t "the kernel's dma-pl330 driver does not own the PL330" \
	sh -c '! ls /sys/bus/amba/drivers/dma-pl330 2>/dev/null | grep -q f8003000'
t "uvdar-irq names the PL330 event and abort lines" \
	sh -c 'grep -q uvdar-dma7 /proc/interrupts && grep -q uvdar-dma-abort /proc/interrupts'

# --- uvdar-hps selftest first, on a fresh DMAC (the proof's last cases leave QEMU's PL330
# model damaged, see docs/dma-proof.md); PASS lines become ok:, FAIL lines FAIL:
uvdar-hps selftest --platform zynq-qemu > /tmp/st.out 2>&1
rc=$?
sed -n 's/^PASS /ok: selftest /p; s/^FAIL /FAIL: selftest /p; s/^SKIP /selftest skip: /p' /tmp/st.out
n=$(grep -c '^FAIL' /tmp/st.out)
fails=$((fails + n))
t "selftest exit status $rc matches its $n FAIL lines" [ $((rc != 0)) -eq $((n != 0)) ]
t "selftest checked every interrupt line by self-injection" \
	[ "$(grep -c '^PASS irq-' /tmp/st.out)" -eq 12 ]
t "selftest ran the DMA-330 loopback" grep -q '^PASS dma-loopback' /tmp/st.out
uvdar-hps selftest --platform zynq-qemu --json > /tmp/st.json 2>&1
p=$(grep -o '"status":"pass"' /tmp/st.json | wc -l)
t "selftest --json reports the same $p passes" [ "$p" -eq "$(grep -c '^PASS' /tmp/st.out)" ]
# The board's checks on this machine must fail (no FPGA behind 0xff200000), with exit 5.
timeout 60 uvdar-hps selftest --platform cyclone5 > /tmp/st5.out 2>&1
rc=$?
t "selftest --platform cyclone5 fails here with exit 5 (got $rc)" [ "$rc" -eq 5 ]
grep '^FAIL' /tmp/st5.out | sed 's/^/  cyclone5 on zynq: /'

# --- one case list, two executors: QEMU's PL330 through the module vs dma330's interpreter
start=$(cut -d' ' -f1 /proc/uptime)
dma-proof --target qemu --platform zynq-qemu --mem /dev/uvdar-irq --irq /dev/uvdar-irq \
	--arena "$ARENA" > /tmp/proof.out 2>&1
rc=$?
cat /tmp/proof.out
n=$(grep -c '^FAIL' /tmp/proof.out)
fails=$((fails + n))
t "dma-proof exits 0 and reports 0 failed" \
	sh -c "[ $rc -eq 0 ] && grep -q '^dma-proof: [0-9]* passed, 0 failed' /tmp/proof.out"
echo "figure: dma-proof wall time $(awk -v s="$start" '{ printf "%.1f", $1 - s }' /proc/uptime) s"

# Every completion event line carried interrupts into the module (kernel's own count).
for e in 0 1 2 3 4 5 6 7; do
	c=$(awk -v n="uvdar-dma$e" '$NF == n { print $2 }' /proc/interrupts)
	t "dma$e: ${c:-0} DMASEV completion interrupts reached uvdar_irq" [ "${c:-0}" -gt 0 ]
done
c=$(awk '$NF == "uvdar-dma-abort" { print $2 }' /proc/interrupts)
t "dma-abort: ${c:-0} abort interrupts reached uvdar_irq" [ "${c:-0}" -gt 0 ]

t "rmmod uvdar_irq" rmmod uvdar_irq
t "no WARNING/Oops/BUG in dmesg" sh -c '! dmesg | grep -E "WARNING|Oops|BUG"'
[ "$fails" -eq 0 ]
