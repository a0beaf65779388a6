#!/bin/sh
# SPDX-License-Identifier: GPL-2.0
#
# The guest half of tests/qemu/run-daemon, installed as /test.sh (kmod/test/init runs it).
# /etc/daemon.conf sets KREL. Root plays the boot: the module, the nodes as udev and tmpfiles
# leave them, and the twin standing for the FPGA; the daemon runs as uvdar (uid 900).
# Each check prints "ok: ..." or "FAIL: ..."; the status is 1 if any failed.
# shellcheck disable=SC1091 # written into the initramfs by tests/qemu/run-daemon
. /etc/daemon.conf
# shellcheck disable=SC1091 # kmod/test/checks.sh, installed by the host half
. /lib/checks.sh
GICD=0x08000000
INTID_FRAME=144
CONF=/etc/uvdar/uvdar.toml

# as_uvdar CMD: run CMD as the daemon's user (busybox su as root asks no password).
as_uvdar() { su -s /bin/sh uvdar -c "$*"; }
# The daemon as the unit starts it: User=uvdar, UMask=0027, NoNewPrivileges=yes, no capabilities
# (root -> uid 900 clears them all). $dpid is the daemon itself (su and the shell exec it).
start_daemon() { # LOG
	su -s /bin/sh uvdar -c "umask 0027; exec setpriv --nnp /bin/uvdar-hps run --config $CONF" \
		> "$1" 2>&1 &
	dpid=$!
}
status_json() { as_uvdar "/bin/uvdar-hps status --json" 2> /dev/null; }
# The daemon's top-level state. serde_json sorts the keys: recording's own "state" comes
# before the top-level one, and no object after it has one.
state() { status_json | grep -o '"state": *"[a-z]*"' | tail -n1 | sed 's/.*"\([a-z]*\)"$/\1/'; }
num() { # KEY: the first numeric value of KEY in a status report on stdin (top-level keys
	# used here: only "camera", which has none of them, sorts before them)
	grep -o "\"$1\": *[0-9]*" | head -n1 | sed 's/.*: *//'
}
# more_frames: wait up to 15 s for the frame count to grow; sets f1, f2 and s2 (the last report).
more_frames() {
	f1=$(status_json | num frames)
	i=0
	while [ $i -lt 15 ]; do
		sleep 1
		i=$((i + 1))
		s2=$(status_json)
		f2=$(echo "$s2" | num frames)
		[ "${f2:-0}" -gt "${f1:-0}" ] && break
	done
	echo "figure: frames processed ${f1:-?} -> ${f2:-?} in $i s"
}
wait_running() { # SECONDS
	i=0
	while [ $i -lt "$1" ]; do
		[ "$(state)" = running ] && return 0
		kill -0 "$dpid" 2> /dev/null || return 1
		sleep 1
		i=$((i + 1))
	done
	return 1
}
# start_running LOG WHAT: start the daemon (log in LOG), wait up to 150 s for it to reach
# running and print how long WHAT took; the status is wait_running's.
start_running() {
	start=$(cut -d' ' -f1 /proc/uptime)
	start_daemon "$1"
	wait_running 150
	rc=$?
	echo "figure: $2 reached running after $(awk -v s="$start" '{ printf "%.1f", $1 - s }' /proc/uptime) s"
	return $rc
}
line_masked() { # NAME: 1 if the module has the line masked, as LINE_INFO says (uvt runs as root)
	uvt "$GICD" state /dev/uvdar-irq "$INTID_FRAME" | sed -n "s/^uvt: line [0-9]* $1 enabled=. masked=\(.\)$/\1/p"
}

echo "== $(uname -r), $(grep -c ^processor /proc/cpuinfo) CPUs, $(awk '/MemTotal/ { print $2 }' /proc/meminfo) kB"
t "kernel release is the headers' ($KREL)" [ "$(uname -r)" = "$KREL" ]
t "insmod uvdar_irq.ko" insmod /uvdar_irq.ko
t "/dev/uvdar-irq exists" test -c /dev/uvdar-irq
t "the module claims fpga, dmac and bram at the board's physical addresses" sh -c \
	"grep -q 'ff200000-ff3fffff : uvdar_irq fpga' /proc/iomem &&
	 grep -q 'ffe01000-ffe01fff : uvdar_irq dmac' /proc/iomem &&
	 grep -q 'c0000000-c0058fff : uvdar_irq bram' /proc/iomem"

# --- the unit's device policy, as udev (60-uvdar.rules) and the kernel leave the nodes
chown 900:900 /dev/uvdar-irq
chmod 0600 /dev/uvdar-irq
chown 0:0 /dev/mem
chmod 0600 /dev/mem
# u-dma-buf is not built here (its source needs a download): a 32 MiB file stands in for
# /dev/udmabuf0 and a tmpfs for its sysfs directory, with the attributes u-dma-buf prints. Its
# sync ioctls then answer ENOTTY and the daemon writes the sync attributes instead.
truncate -s 33554432 /dev/udmabuf0
chown 900:900 /dev/udmabuf0
chmod 0600 /dev/udmabuf0
mount -t tmpfs -o mode=0755 tmpfs /sys/class
a=/sys/class/u-dma-buf/udmabuf0
mkdir -p $a
echo 0x30000000 > $a/phys_addr
echo 33554432 > $a/size
echo 1 > $a/sync_mode
echo 33554432 > $a/sync_size
echo 0 > $a/dma_coherent
for f in sync_offset sync_direction sync_owner sync_for_cpu sync_for_device; do echo 0 > $a/$f; done
chown 900:900 $a/sync_*
# RuntimeDirectory=uvdar (0750), StateDirectory=uvdar (0750).
mkdir -p /run/uvdar /var/lib/uvdar
chown 900:900 /run/uvdar /var/lib/uvdar
chmod 0750 /run/uvdar /var/lib/uvdar
t "/dev/mem is root's alone (0600 root:root)" [ "$(stat -c '%a %u %g' /dev/mem)" = "600 0 0" ]
t "/dev/uvdar-irq and /dev/udmabuf0 are uvdar's alone (0600 900:900)" \
	[ "$(stat -c '%a %u %g' /dev/uvdar-irq) $(stat -c '%a %u %g' /dev/udmabuf0)" = "600 900 900 600 900 900" ]
t "the uvdar user cannot open /dev/mem" sh -c "! su -s /bin/sh uvdar -c 'head -c 4 /dev/mem' > /dev/null 2>&1"

# --- the FPGA: the twin as root over the module's windows, raising lines through the GIC
mkdir -p /run/twin
uvdar-twin twin --devroot /run/twin --guest-irq /dev/uvdar-irq --guest-udmabuf /dev/udmabuf0 \
	--gicd "$GICD" --intid-base "$INTID_FRAME" --fps 2 --sequences /etc/uvdar/sequences.txt \
	--drones 2 --leds 3 > /tmp/twin.log 2>&1 &
twin=$!
i=0
until [ -S /run/twin/i2c-1.sock ] || [ $i -ge 300 ]; do usleep 100000; i=$((i + 1)); done
t "the twin runs in guest mode (camera socket up)" [ -S /run/twin/i2c-1.sock ]
chmod 0755 /run/twin
chmod 0666 /run/twin/i2c-1.sock

# --- (a) the board binary as uvdar through the module's windows
start_running /tmp/d1.log "first daemon"
rc=$?
t "the daemon (uid 900) reaches running" [ $rc -eq 0 ]
st=$(status_json)
echo "status: $st" | cut -c1-600
t "daemon: uid 900, gid 900" sh -c \
	"grep -q '^Uid:[[:space:]]*900[[:space:]]900[[:space:]]900[[:space:]]900' /proc/$dpid/status &&
	 grep -q '^Gid:[[:space:]]*900[[:space:]]900[[:space:]]900[[:space:]]900' /proc/$dpid/status"
t "daemon: no capabilities (CapPrm, CapEff, CapAmb 0) and NoNewPrivs" sh -c \
	"grep -q '^CapPrm:[[:space:]]*0000000000000000' /proc/$dpid/status &&
	 grep -q '^CapEff:[[:space:]]*0000000000000000' /proc/$dpid/status &&
	 grep -q '^CapAmb:[[:space:]]*0000000000000000' /proc/$dpid/status &&
	 grep -q '^NoNewPrivs:[[:space:]]*1' /proc/$dpid/status"
maps=$(grep ' /dev/uvdar-irq$' /proc/$dpid/maps | awk '{ print $3 }' | sort -u | tr '\n' ' ')
echo "daemon's /dev/uvdar-irq mappings (offset = physical address): $maps"
t "daemon maps the registers, the DMAC and the BRAM through /dev/uvdar-irq" sh -c \
	"echo '$maps' | grep -q ff200000 && echo '$maps' | grep -q ffe01000 && echo '$maps' | grep -q c0000000"
t "daemon maps the u-dma-buf through /dev/udmabuf0" grep -q ' /dev/udmabuf0$' /proc/$dpid/maps
t "daemon has no /dev/mem mapping or open file" sh -c \
	"! grep -q /dev/mem /proc/$dpid/maps && ! ls -l /proc/$dpid/fd | grep -q /dev/mem"
t "status: dev_mem is empty" sh -c "echo '$st' | grep -q '\"dev_mem\": *\[\]'"
t "daemon log: no /dev/mem fallback, no permission error, DMA-330 in use" sh -c \
	"! grep -qiE 'devmem|/dev/mem|permission denied|DMA-330 unavailable|copied by the CPU' /tmp/d1.log"
more_frames
t "frames keep flowing (${f1:-?} -> ${f2:-?})" [ "${f2:-0}" -gt "${f1:-0}" ]
stored=$(echo "$s2" | num images_stored)
faults=$(echo "$s2" | num dma_faults)
echo "figure: images stored ${stored:-?}, DMA faults ${faults:-?}, interrupts $(echo "$s2" | grep -o '"interrupts":{[^}]*}')"
t "images stored by the DMA-330 copies (${stored:-?}), no DMA fault (${faults:-?})" \
	[ "${stored:-0}" -gt 0 -a "${faults:-1}" -eq 0 ]

# --- (b) SIGKILL between a record and its re-arm, with the real module's level lines
# Frozen, the daemon cannot re-arm: the twin's next frame is recorded into its queue and the
# module masks the line. The twin keeps the device open, so killing the daemon is not the last
# release: the lines stay masked, and only the new daemon's re-arm at start can free them.
kill -STOP "$dpid"
i=0
until [ "$(line_masked frame)" = 1 ] || [ $i -ge 40 ]; do usleep 250000; i=$((i + 1)); done
t "daemon stopped: the frame line is masked after its record (no re-arm)" [ "$(line_masked frame)" = 1 ]
kill -KILL "$dpid"
wait "$dpid" 2> /dev/null
sleep 1
t "after SIGKILL the frame line is still masked" [ "$(line_masked frame)" = 1 ]
uvt "$GICD" state /dev/uvdar-irq "$INTID_FRAME" | sed 's/^/  before restart: /'
start_running /tmp/d2.log "restarted daemon"
rc=$?
t "the restarted daemon reaches running" [ $rc -eq 0 ]
t "the restarted daemon re-armed the masked lines at start" grep -q 're-armed masked interrupt lines' /tmp/d2.log
grep 're-armed masked interrupt lines' /tmp/d2.log | sed 's/^/  /'
more_frames
t "frames flow after the restart (${f1:-?} -> ${f2:-?})" [ "${f2:-0}" -gt "${f1:-0}" ]

# --- stop: SIGTERM ends both cleanly; then the module unloads
kill -TERM "$dpid"
wait "$dpid"
rc=$?
t "daemon exits 0 on SIGTERM (got $rc)" [ $rc -eq 0 ]
kill -TERM "$twin"
wait "$twin"
rc=$?
head -n 1 /tmp/twin.log
tail -n 1 /tmp/twin.log | sed 's/^/figure: /'
t "twin exits 0 on SIGTERM (got $rc)" [ $rc -eq 0 ]
t "rmmod uvdar_irq" rmmod uvdar_irq
t "no WARNING/Oops/BUG in dmesg" sh -c '! dmesg | grep -E "WARNING|Oops|BUG"'
# shellcheck disable=SC2154 # fails: counted by checks.sh
if [ "$fails" -ne 0 ]; then
	echo "--- daemon logs"
	tail -n 30 /tmp/d1.log /tmp/d2.log
fi
[ "$fails" -eq 0 ]
