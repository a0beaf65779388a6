#!/usr/bin/env bash
# SPDX-License-Identifier: MIT OR Apache-2.0
# Build QEMU's instruction-counting TCG plugin (libinsn.so) from Debian's qemu source, matching
# the installed qemu-user (Debian ships no plugin binaries; docs qemu-lab §8). Only the plugin
# header and tests/plugin are extracted. Idempotent: does nothing once the plugins exist and are
# newer than their sources.
# Also builds crates/ht4d/tools/insn-marks.c (instruction counts at marker syscalls) against the
# same header, and scripts/setup.d/insn-threads.c (instructions per guest thread, sampled on a
# clock: scripts/measure-board-budget).
# Output: ${UVDAR_LAB:-<repo>/.lab}/insn-plugin/{libinsn.so,libinsn-marks.so,libinsn-threads.so}
set -euo pipefail

ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)
LAB=${UVDAR_LAB:-$ROOT/.lab}
OUT=$LAB/insn-plugin
# Up to date when every plugin exists and is newer than its source (a changed plugin source,
# e.g. after a merge, rebuilds them).
if [[ -f $OUT/libinsn.so && $OUT/libinsn-marks.so -nt $ROOT/crates/ht4d/tools/insn-marks.c &&
    $OUT/libinsn-threads.so -nt $ROOT/scripts/setup.d/insn-threads.c ]]; then
    echo "insn-plugin: $OUT/libinsn.so, libinsn-marks.so and libinsn-threads.so present"
    exit 0
fi
mkdir -p "$OUT/aptsrc/lists/partial"
cd "$OUT"

# The binary version may carry a binNMU suffix (+bN) that the source package does not have.
bin_ver=$(dpkg-query -W -f='${Version}' qemu-user)
src_ver=${bin_ver%+b[0-9]*}

# A private deb-src list: /etc/apt is left untouched.
printf 'deb-src http://deb.debian.org/debian bookworm main\ndeb-src http://deb.debian.org/debian-security bookworm-security main\ndeb-src http://deb.debian.org/debian bookworm-updates main\n' \
    >aptsrc/sources.list
O=(-o "Dir::Etc::SourceList=$OUT/aptsrc/sources.list" -o Dir::Etc::SourceParts=/nonexistent
   -o "Dir::State::Lists=$OUT/aptsrc/lists")
shopt -s nullglob
origs=(qemu_*.orig.tar.xz)
if ((${#origs[@]} == 0)); then
    apt-get "${O[@]}" update -qq
    apt-get "${O[@]}" source --download-only "qemu=$src_ver"
    origs=(qemu_*.orig.tar.xz)
fi
tar -xJf "${origs[0]}" --wildcards '*/include/qemu/qemu-plugin.h' '*/tests/plugin/insn.c'
srcdirs=(qemu-*/)
src=${srcdirs[0]}
read -r -a glib_cflags <<<"$(pkg-config --cflags glib-2.0)"
read -r -a glib_libs <<<"$(pkg-config --libs glib-2.0)"
build() { # build <output> <source> [libraries...]
    gcc -O2 -Wall -shared -fPIC -I"$src/include/qemu" "${glib_cflags[@]}" -o "$1.tmp" "$2" \
        "${glib_libs[@]}" "${@:3}"
    mv "$1.tmp" "$1"
}
build libinsn.so "$src/tests/plugin/insn.c"
build libinsn-marks.so "$ROOT/crates/ht4d/tools/insn-marks.c"
build libinsn-threads.so "$ROOT/scripts/setup.d/insn-threads.c" -lpthread
echo "insn-plugin: built $OUT/libinsn.so, libinsn-marks.so and libinsn-threads.so for qemu $bin_ver"
