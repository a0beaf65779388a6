// SPDX-License-Identifier: GPL-2.0-or-later
/*
 * QEMU TCG plugin (qemu-user): guest instructions per guest thread, sampled on a clock, for
 * scripts/measure-board-budget.
 *
 * qemu-user runs each guest thread as its own vCPU. Every translation block adds its
 * instruction count to the counter of the vCPU that executes it (an exec callback, since
 * translation blocks are shared between vCPUs). A thread's name is read from
 * /proc/thread-self/comm after each prctl(PR_SET_NAME) it makes (qemu-user passes the call on
 * to the host thread; Rust's std names threads that way). A host thread of the plugin writes
 * one line per period to the output file:
 *     sample <CLOCK_MONOTONIC ns> <vcpu>:<instructions so far> ...
 * and when a vCPU exits (its index may be reused by a later thread) and at exit one line per
 * thread:
 *     thread <vcpu> <name> <instructions>
 * When a vCPU starts and whenever its thread is named, in time order with the other lines:
 *     name <CLOCK_MONOTONIC ns> <vcpu> <name>
 * At every marker syscall (getppid(2) by default: the daemon makes one at the start of each
 * frame's work; nothing else in it calls getppid) it writes, at once, the counters of every
 * live vCPU, so a reader can cut exact per-frame windows:
 *     mark <CLOCK_MONOTONIC ns> <vcpu that marked> <vcpu>:<instructions so far> ...
 *
 * Arguments: out=<file> (required), period_us=<sampling period, default 1000>,
 * marker=<syscall number, default 64 (getppid on 32-bit ARM EABI); -1 = no marks>.
 */
#define _GNU_SOURCE
#include <glib.h>
#include <inttypes.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include <qemu-plugin.h>

QEMU_PLUGIN_EXPORT int qemu_plugin_version = QEMU_PLUGIN_VERSION;

#define MAX_VCPUS 256
#define PRCTL_ARM 172
#define PR_SET_NAME_ 15

static volatile uint64_t counts[MAX_VCPUS];
static volatile int live[MAX_VCPUS];
static char names[MAX_VCPUS][32];
static FILE *out;
static long period_us = 1000;
static pthread_mutex_t lock = PTHREAD_MUTEX_INITIALIZER;
static volatile int stopping;
static uint64_t monotonic_ns(void);
static pthread_t sampler;
static struct timespec start;
static int64_t marker = 64;

static void tb_exec(unsigned int vcpu, void *udata)
{
    if (vcpu < MAX_VCPUS) {
        counts[vcpu] += (uintptr_t)udata;
        if (!live[vcpu]) {
            /* A vCPU created before the plugin's init callback was registered. */
            live[vcpu] = 1;
        }
    }
}

static void tb_trans(qemu_plugin_id_t id, struct qemu_plugin_tb *tb)
{
    qemu_plugin_register_vcpu_tb_exec_cb(tb, tb_exec, QEMU_PLUGIN_CB_NO_REGS,
                                         (void *)(uintptr_t)qemu_plugin_tb_n_insns(tb));
}

static void set_name_from_proc(unsigned int vcpu)
{
    char buf[32] = {0};
    FILE *f = fopen("/proc/thread-self/comm", "r");
    if (f == NULL) {
        return;
    }
    if (fgets(buf, sizeof buf, f) != NULL) {
        buf[strcspn(buf, "\n ")] = 0;
        pthread_mutex_lock(&lock);
        snprintf(names[vcpu], sizeof names[vcpu], "%s", buf);
        if (out != NULL) {
            fprintf(out, "name %" PRIu64 " %u %s\n", monotonic_ns(), vcpu, names[vcpu]);
        }
        pthread_mutex_unlock(&lock);
    }
    fclose(f);
}

static void on_syscall_ret(qemu_plugin_id_t id, unsigned int vcpu, int64_t num, int64_t ret)
{
    (void)id;
    (void)ret;
    if (num == PRCTL_ARM && vcpu < MAX_VCPUS) {
        /* The option is not passed here; reading comm after any prctl is harmless. */
        set_name_from_proc(vcpu);
    }
}

/* Marker syscall, on entry: one line with every live vCPU's counter (the marking vCPU's
 * counter includes its translation block up to the syscall). */
static void on_syscall(qemu_plugin_id_t id, unsigned int vcpu, int64_t num, uint64_t a1,
                       uint64_t a2, uint64_t a3, uint64_t a4, uint64_t a5, uint64_t a6,
                       uint64_t a7, uint64_t a8)
{
    (void)id;
    (void)a1, (void)a2, (void)a3, (void)a4, (void)a5, (void)a6, (void)a7, (void)a8;
    if (num != marker || out == NULL) {
        return;
    }
    pthread_mutex_lock(&lock);
    if (out != NULL) {
        fprintf(out, "mark %" PRIu64 " %u", monotonic_ns(), vcpu);
        for (unsigned int i = 0; i < MAX_VCPUS; i++) {
            if (live[i]) {
                fprintf(out, " %u:%" PRIu64, i, counts[i]);
            }
        }
        fputc('\n', out);
    }
    pthread_mutex_unlock(&lock);
}

static void vcpu_init(qemu_plugin_id_t id, unsigned int vcpu)
{
    if (vcpu >= MAX_VCPUS) {
        return;
    }
    pthread_mutex_lock(&lock);
    counts[vcpu] = 0;
    live[vcpu] = 1;
    snprintf(names[vcpu], sizeof names[vcpu], vcpu == 0 ? "main" : "thread%u", vcpu);
    if (out != NULL) {
        fprintf(out, "name %" PRIu64 " %u %s\n", monotonic_ns(), vcpu, names[vcpu]);
    }
    pthread_mutex_unlock(&lock);
}

static void report_thread(unsigned int vcpu)
{
    fprintf(out, "thread %u %s %" PRIu64 "\n", vcpu, names[vcpu][0] ? names[vcpu] : "unnamed",
            counts[vcpu]);
}

static void vcpu_exit(qemu_plugin_id_t id, unsigned int vcpu)
{
    if (vcpu >= MAX_VCPUS) {
        return;
    }
    pthread_mutex_lock(&lock);
    report_thread(vcpu);
    live[vcpu] = 0;
    counts[vcpu] = 0;
    pthread_mutex_unlock(&lock);
}

static uint64_t monotonic_ns(void)
{
    struct timespec now;
    clock_gettime(CLOCK_MONOTONIC, &now);
    return (uint64_t)now.tv_sec * 1000000000u + (uint64_t)now.tv_nsec;
}

static void *sample_loop(void *arg)
{
    (void)arg;
    struct timespec next = start;
    while (!stopping) {
        next.tv_nsec += period_us * 1000;
        while (next.tv_nsec >= 1000000000) {
            next.tv_nsec -= 1000000000;
            next.tv_sec++;
        }
        clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &next, NULL);
        pthread_mutex_lock(&lock);
        fprintf(out, "sample %" PRIu64, monotonic_ns());
        for (unsigned int i = 0; i < MAX_VCPUS; i++) {
            if (live[i]) {
                fprintf(out, " %u:%" PRIu64, i, counts[i]);
            }
        }
        fputc('\n', out);
        pthread_mutex_unlock(&lock);
    }
    return NULL;
}

static void at_exit_report(qemu_plugin_id_t id, void *p)
{
    stopping = 1;
    pthread_join(sampler, NULL);
    pthread_mutex_lock(&lock);
    for (unsigned int i = 0; i < MAX_VCPUS; i++) {
        if (live[i]) {
            report_thread(i);
        }
    }
    fclose(out);
    out = NULL;
    pthread_mutex_unlock(&lock);
}

QEMU_PLUGIN_EXPORT int qemu_plugin_install(qemu_plugin_id_t id, const qemu_info_t *info,
                                           int argc, char **argv)
{
    const char *path = NULL;
    for (int i = 0; i < argc; i++) {
        if (strncmp(argv[i], "out=", 4) == 0) {
            path = argv[i] + 4;
        } else if (strncmp(argv[i], "period_us=", 10) == 0) {
            period_us = strtol(argv[i] + 10, NULL, 10);
        } else if (strncmp(argv[i], "marker=", 7) == 0) {
            marker = strtoll(argv[i] + 7, NULL, 10);
        } else {
            fprintf(stderr, "insn-threads: unknown option %s\n", argv[i]);
            return -1;
        }
    }
    if (path == NULL || period_us < 100 || period_us > 10000000) {
        fprintf(stderr, "insn-threads: out=<file> required, period_us in 100..10000000\n");
        return -1;
    }
    out = fopen(path, "w");
    if (out == NULL) {
        perror("insn-threads: out");
        return -1;
    }
    clock_gettime(CLOCK_MONOTONIC, &start);
    qemu_plugin_register_vcpu_init_cb(id, vcpu_init);
    qemu_plugin_register_vcpu_exit_cb(id, vcpu_exit);
    qemu_plugin_register_vcpu_tb_trans_cb(id, tb_trans);
    qemu_plugin_register_vcpu_syscall_ret_cb(id, on_syscall_ret);
    qemu_plugin_register_vcpu_syscall_cb(id, on_syscall);
    qemu_plugin_register_atexit_cb(id, at_exit_report, NULL);
    if (pthread_create(&sampler, NULL, sample_loop, NULL) != 0) {
        fprintf(stderr, "insn-threads: cannot start the sampler\n");
        return -1;
    }
    return 0;
}
