// SPDX-License-Identifier: GPL-2.0-or-later
/*
 * QEMU TCG plugin: where the guest instructions go between marker syscalls, per translation
 * block, to find the hot code of one computation (docs/performance.md, HT4D).
 *
 * Counting is switched on and off by every marker syscall (getppid, as in insn-marks.c), so with
 * `insn_probe` only the instructions inside the bracketed computations count. At exit the plugin
 * prints one line per executed block, "<guest pc hex> <instructions in the block> <executions>",
 * to QEMU's plugin log (-d plugin -D file). Map the pcs to functions and lines with
 * `addr2line -f -C -e BINARY`; build the binary with `RUSTFLAGS="-C relocation-model=static"`
 * (not position-independent, so the guest pcs are the addresses in the file).
 *
 * Build as insn-marks.c is built in scripts/setup.d/50-insn-plugin.sh (gcc -O2 -shared -fPIC with
 * QEMU's include/qemu and glib's flags). Slower than insn-marks (a callback per block).
 */
#include <glib.h>
#include <inttypes.h>
#include <stdio.h>

#include <qemu-plugin.h>

QEMU_PLUGIN_EXPORT int qemu_plugin_version = QEMU_PLUGIN_VERSION;

/* getppid on 32-bit ARM EABI. */
#define MARKER 64

typedef struct {
    uint64_t pc;
    uint64_t insns;
    uint64_t execs;
} Block;

static GHashTable *blocks;
static gboolean counting;

static void on_exec(unsigned int vcpu, void *data)
{
    Block *b = data;
    if (counting) {
        b->execs++;
    }
}

static void on_trans(qemu_plugin_id_t id, struct qemu_plugin_tb *tb)
{
    uint64_t pc = qemu_plugin_tb_vaddr(tb);
    Block *b = g_hash_table_lookup(blocks, &pc);
    if (b == NULL) {
        /* A block retranslated at the same pc is counted in the same entry. */
        b = g_new0(Block, 1);
        b->pc = pc;
        b->insns = qemu_plugin_tb_n_insns(tb);
        g_hash_table_insert(blocks, &b->pc, b);
    }
    qemu_plugin_register_vcpu_tb_exec_cb(tb, on_exec, QEMU_PLUGIN_CB_NO_REGS, b);
}

static void on_syscall(qemu_plugin_id_t id, unsigned int vcpu, int64_t num, uint64_t a1,
                       uint64_t a2, uint64_t a3, uint64_t a4, uint64_t a5, uint64_t a6,
                       uint64_t a7, uint64_t a8)
{
    if (num == MARKER) {
        counting = !counting;
    }
}

static void print_block(gpointer key, gpointer value, gpointer out)
{
    Block *b = value;
    if (b->execs > 0) {
        g_string_append_printf(out, "%" PRIx64 " %" PRIu64 " %" PRIu64 "\n", b->pc, b->insns,
                               b->execs);
    }
}

static void at_exit_report(qemu_plugin_id_t id, void *p)
{
    GString *out = g_string_new(NULL);
    g_hash_table_foreach(blocks, print_block, out);
    qemu_plugin_outs(out->str);
    g_string_free(out, TRUE);
}

QEMU_PLUGIN_EXPORT int qemu_plugin_install(qemu_plugin_id_t id, const qemu_info_t *info,
                                           int argc, char **argv)
{
    blocks = g_hash_table_new(g_int64_hash, g_int64_equal);
    qemu_plugin_register_vcpu_tb_trans_cb(id, on_trans);
    qemu_plugin_register_vcpu_syscall_cb(id, on_syscall);
    qemu_plugin_register_atexit_cb(id, at_exit_report, NULL);
    return 0;
}
