// SPDX-License-Identifier: GPL-2.0-or-later
/*
 * QEMU TCG plugin: count guest instructions and report the running count at every marker
 * syscall, so a program can bracket the code it wants measured.
 *
 * The guest marks a point by calling getppid() (a syscall with no side effects that nothing
 * else in the measured program uses). At exit the plugin prints one line per mark,
 * "mark <i> <instructions so far>", to QEMU's plugin log (-d plugin [-D file]).
 *
 * Arguments: marker=<syscall number> (default 64, getppid on 32-bit ARM EABI).
 * Counts are per translation block on entry (inline add), like tests/plugin/insn.c inline=on.
 */
#include <glib.h>
#include <inttypes.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <qemu-plugin.h>

QEMU_PLUGIN_EXPORT int qemu_plugin_version = QEMU_PLUGIN_VERSION;

static uint64_t insns;
static int64_t marker = 64;
static GArray *marks;

static void tb_trans(qemu_plugin_id_t id, struct qemu_plugin_tb *tb)
{
    qemu_plugin_register_vcpu_tb_exec_inline(tb, QEMU_PLUGIN_INLINE_ADD_U64, &insns,
                                             qemu_plugin_tb_n_insns(tb));
}

static void on_syscall(qemu_plugin_id_t id, unsigned int vcpu, int64_t num, uint64_t a1,
                       uint64_t a2, uint64_t a3, uint64_t a4, uint64_t a5, uint64_t a6,
                       uint64_t a7, uint64_t a8)
{
    if (num == marker) {
        g_array_append_val(marks, insns);
    }
}

static void at_exit_report(qemu_plugin_id_t id, void *p)
{
    GString *out = g_string_new(NULL);
    for (guint i = 0; i < marks->len; i++) {
        g_string_append_printf(out, "mark %u %" PRIu64 "\n", i, g_array_index(marks, uint64_t, i));
    }
    g_string_append_printf(out, "total %" PRIu64 "\n", insns);
    qemu_plugin_outs(out->str);
    g_string_free(out, TRUE);
}

QEMU_PLUGIN_EXPORT int qemu_plugin_install(qemu_plugin_id_t id, const qemu_info_t *info,
                                           int argc, char **argv)
{
    for (int i = 0; i < argc; i++) {
        if (strncmp(argv[i], "marker=", 7) == 0) {
            marker = strtoll(argv[i] + 7, NULL, 10);
        } else {
            fprintf(stderr, "insn-marks: unknown option %s\n", argv[i]);
            return -1;
        }
    }
    marks = g_array_new(FALSE, FALSE, sizeof(uint64_t));
    qemu_plugin_register_vcpu_tb_trans_cb(id, tb_trans);
    qemu_plugin_register_vcpu_syscall_cb(id, on_syscall);
    qemu_plugin_register_atexit_cb(id, at_exit_report, NULL);
    return 0;
}
