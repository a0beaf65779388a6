#!/bin/sh
# SPDX-License-Identifier: GPL-2.0
#
# The guest half of kmod/test/run, installed as /test.sh. /etc/uvt.conf sets:
#   MACHINE, KREL (expected uname -r), GICD (distributor base), INTID_FRAME,
#   INTID_DET (level lines "frame", "detections" of /dev/uvdar-irq), INTID_EDGE
#   (edge line of /dev/uvdar-edge), LINES, EDGE_LINES (expected LINE_INFO tables),
#   QMP (1: the host pulses PL061 line 3 when asked), WIN0 and WIN0_LAST (physical addresses of
#   the first and last word of /dev/uvdar-irq's window 0), STORM (injections of the storm case).
# Each check prints "ok: ..." or "FAIL: ..."; the status is 1 if any failed.
# shellcheck disable=SC1091 # written into the initramfs by kmod/test/run
. /etc/uvt.conf
# shellcheck disable=SC1091 # kmod/test/checks.sh, installed by the host half
. /lib/checks.sh
# uvt prints its own ok/FAIL lines; a non-zero exit without a FAIL line is a crash.
uvt_run() {
	uvt "$GICD" "$@" > /tmp/uvt.out 2>&1
	rc=$?
	cat /tmp/uvt.out
	n=$(grep -c '^FAIL' /tmp/uvt.out)
	fails=$((fails + n))
	[ "$rc" -ne 0 ] && [ "$n" -eq 0 ] && bad "uvt $2 $1 exited $rc"
	return 0
}
# Bound devices are symlinks named after the node: 5c000000.uvdar-irq, uvdar-edge, ...
bound() {
	n=0
	for d in /sys/bus/platform/drivers/uvdar-irq/*uvdar-*; do [ -e "$d" ] && n=$((n + 1)); done
	echo $n
}
main_dev() {
	for d in /sys/bus/platform/drivers/uvdar-irq/*.uvdar-irq; do basename "$d"; done
}

echo "== $MACHINE: $(uname -r), $(grep -c ^processor /proc/cpuinfo) CPUs, $(grep -m1 'CPU part' /proc/cpuinfo)"
t "kernel release is the headers' ($KREL)" [ "$(uname -r)" = "$KREL" ]

# --- load, probe, probe failure
t "insmod uvdar_irq.ko" insmod /uvdar_irq.ko
t "/dev/uvdar-irq and /dev/uvdar-edge exist" test -c /dev/uvdar-irq -a -c /dev/uvdar-edge
t "two devices bound, the node without interrupts is not" [ "$(bound)" -eq 2 ]
t "probe of the node without interrupts failed with a clear message" \
	sh -c "dmesg | grep -q 'uvdar-bad: .*needs 1 to 32 interrupts, has 0'"
t "probe with fewer interrupt-names than interrupts failed" \
	sh -c "dmesg | grep -q 'uvdar-badnames: .*2 interrupts but 1 interrupt-names'"
t "probe with a repeated interrupt name failed" \
	sh -c "dmesg | grep -q 'uvdar-dupnames: .*interrupt name same repeated'"
t "/proc/interrupts lists the named lines" grep -q 'uvdar-frame' /proc/interrupts
t "/proc/iomem: the windows fpga and dmac are claimed by uvdar_irq" \
	sh -c "grep -q ' : uvdar_irq fpga\$' /proc/iomem && grep -q ' : uvdar_irq dmac\$' /proc/iomem"
t "a second claim of a claimed window fails (uvdar-clash probe: claimed already)" \
	sh -c "dmesg | grep -q 'uvdar-clash: error -EBUSY: reg window .* is claimed already'"

# --- ABI, delivery, level and edge semantics, readers, read() rules
uvt_run info /dev/uvdar-irq "$LINES"
uvt_run info /dev/uvdar-edge "$EDGE_LINES"
uvt_run deliver /dev/uvdar-irq frame "$INTID_FRAME" 200
uvt_run deliver /dev/uvdar-edge edge "$INTID_EDGE" 200
uvt_run level /dev/uvdar-irq detections "$INTID_DET"
uvt_run killed /dev/uvdar-irq detections "$INTID_DET"
uvt_run edge /dev/uvdar-edge edge "$INTID_EDGE"
uvt_run readers /dev/uvdar-irq "$INTID_FRAME"
uvt_run nonblock /dev/uvdar-irq
uvt_run short /dev/uvdar-edge edge "$INTID_EDGE"
uvt_run storm /dev/uvdar-edge "$INTID_EDGE" "${STORM:-100000}"
uvt_run mmap /dev/uvdar-irq

# --- the project's Rust IrqDevice (static armv7) against the real module
# First a frame interrupt nobody reads: the level line stays masked until a client re-arms it.
uvt "$GICD" inject - "$INTID_FRAME" 1 100 /nonexistent > /dev/null
for spec in "/dev/uvdar-irq frame $INTID_FRAME" "/dev/uvdar-edge edge $INTID_EDGE"; do
	# shellcheck disable=SC2086 # split "DEV LINE INTID" on purpose
	set -- $spec
	rm -f /tmp/stop
	uvt "$GICD" inject - "$3" 500 20 /tmp/stop > /tmp/inject.out &
	inj=$!
	irqwait "$1" "$2" 10 20000 > /tmp/irqwait.out 2>&1
	rc=$?
	touch /tmp/stop
	wait $inj
	cat /tmp/irqwait.out /tmp/inject.out
	t "Rust irqwait: 10 events on $2, gapless seqnos, monotonic stamps" [ $rc -eq 0 ]
	[ "$2" = frame ] && t "Rust IrqDevice::rearm_masked re-armed the line masked with no reader" \
		grep -q 're-armed 1 masked lines' /tmp/irqwait.out
done

# --- host-driven interrupts: PL061 line 3 pulsed over QMP
if [ "$QMP" = 1 ]; then
	irqwait /dev/uvdar-edge gpio 3 30000 > /tmp/irqwait.out 2>&1 &
	w=$!
	i=0
	until grep -q READY /tmp/irqwait.out || [ $i -ge 100 ]; do usleep 100000; i=$((i + 1)); done
	echo "QMP-PULSE 3"
	wait $w
	rc=$?
	cat /tmp/irqwait.out
	t "host QMP system_powerdown x3 -> PL061 line 3 -> 3 events through IrqDevice" [ $rc -eq 0 ]
fi

# --- unload refused while open, unbind while open
uvt "$GICD" sleep /dev/uvdar-irq 3 &
holder=$!
usleep 500000
if rmmod uvdar_irq 2>/dev/null; then bad "rmmod refused while open"; else ok "rmmod refused while open (EBUSY)"; fi
wait $holder
t "module still loaded and working after the refused rmmod" [ -c /dev/uvdar-irq ]

dev=$(main_dev)
rm -f /tmp/ready
uvt "$GICD" hold /dev/uvdar-irq frame "$INTID_FRAME" /tmp/ready > /tmp/hold.out 2>&1 &
holder=$!
i=0
until [ -e /tmp/ready ] || [ $i -ge 100 ]; do usleep 100000; i=$((i + 1)); done
echo "$dev" > /sys/bus/platform/drivers/uvdar-irq/unbind
t "unbind while open: /dev/uvdar-irq removed" [ ! -e /dev/uvdar-irq ]
wait $holder
hold_rc=$?
cat /tmp/hold.out
fails=$((fails + $(grep -c '^FAIL' /tmp/hold.out)))
t "unbind while open: the holder exits cleanly" [ $hold_rc -eq 0 ]
# The unbind released the windows: /dev/mem may map them again, and shows what "uvt mmap"
# wrote through the module's mapping at the first and last word of window 0.
t "unbind released the windows (/proc/iomem has no uvdar_irq fpga)" \
	sh -c "! grep -q 'uvdar_irq fpga' /proc/iomem"
t "the module's mapping wrote the window's physical memory (read back through /dev/mem)" \
	test "$(devmem "$WIN0" 32)" = 0x11223344 -a "$(devmem "$WIN0_LAST" 32)" = 0xA5A5F00D
echo "$dev" > /sys/bus/platform/drivers/uvdar-irq/bind
t "rebind: /dev/uvdar-irq is back" [ -c /dev/uvdar-irq ]
uvt_run deliver /dev/uvdar-irq frame "$INTID_FRAME" 3

# --- unload, reload cycles
t "rmmod uvdar_irq" rmmod uvdar_irq
t "after rmmod: no device node, no requested line, no claimed window" \
	sh -c '[ ! -e /dev/uvdar-irq ] && ! grep -q uvdar /proc/interrupts && ! grep -q uvdar_irq /proc/iomem'
cycles=0
for i in 1 2 3 4 5; do
	insmod /uvdar_irq.ko && [ -c /dev/uvdar-irq ] && rmmod uvdar_irq && cycles=$((cycles + 1))
done
t "5 load/unload cycles" [ $cycles -eq 5 ]
t "no warning, oops or BUG in dmesg" sh -c '! dmesg | grep -E "WARNING|Oops|BUG|Unbalanced|use-after-free"'

echo "guest: $fails failed"
[ $fails -eq 0 ]
