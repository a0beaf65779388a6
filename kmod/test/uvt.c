// SPDX-License-Identifier: GPL-2.0
/*
 * uvt - guest-side checks of the uvdar_irq module, run by kmod/test/run in QEMU.
 *
 *   uvt GICD_PHYS CASE DEV [ARGS...]
 *
 * Interrupts are injected by writing the GIC distributor's set-pending register
 * (GICD_ISPENDRn at +0x200) through /dev/mem, which the distributor accepts for
 * edge and level lines alike. Every check prints one "ok: ..." or "FAIL: ..."
 * line; the exit status is 1 if any check failed.
 */
#define _GNU_SOURCE
#include <errno.h>
#include <fcntl.h>
#include <poll.h>
#include <sched.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/ioctl.h>
#include <signal.h>
#include <sys/mman.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include "uvdar_irq.h"

#define EV_SIZE sizeof(struct uvdar_irq_event)

static int failures;
static volatile uint32_t *gicd;
static unsigned long gicd_phys;

static void check(int cond, const char *fmt, ...)
{
	va_list ap;

	printf(cond ? "ok: " : "FAIL: ");
	va_start(ap, fmt);
	vprintf(fmt, ap);
	va_end(ap);
	printf("\n");
	fflush(stdout);
	if (!cond)
		failures++;
}

static void die(const char *what)
{
	printf("FAIL: %s: %s\n", what, strerror(errno));
	exit(1);
}

static uint64_t now_ns(void)
{
	struct timespec ts;

	clock_gettime(CLOCK_MONOTONIC, &ts);
	return (uint64_t)ts.tv_sec * 1000000000u + ts.tv_nsec;
}

static void *map_phys(unsigned long phys, size_t len)
{
	int fd = open("/dev/mem", O_RDWR | O_SYNC);
	void *p;

	if (fd < 0)
		die("open /dev/mem");
	p = mmap(NULL, len, PROT_READ | PROT_WRITE, MAP_SHARED, fd, phys);
	close(fd);
	if (p == MAP_FAILED)
		die("mmap /dev/mem");
	return p;
}

static void inject(unsigned int intid)
{
	if (!gicd)
		gicd = map_phys(gicd_phys, 4096);
	gicd[0x200 / 4 + intid / 32] = 1u << (intid % 32);
}

static int open_dev(const char *dev, int flags)
{
	int fd = open(dev, O_RDWR | flags);

	if (fd < 0)
		die(dev);
	return fd;
}

static int line_index(int fd, const char *name)
{
	struct uvdar_irq_line_info li;
	unsigned int i;

	for (i = 0; i < UVDAR_IRQ_MAX_LINES; i++) {
		memset(&li, 0, sizeof(li));
		li.line = i;
		if (ioctl(fd, UVDAR_IRQ_IOC_LINE_INFO, &li))
			break;
		if (!strcmp(li.name, name))
			return i;
	}
	printf("FAIL: no line named %s\n", name);
	exit(1);
}

static struct uvdar_irq_counters counters(int fd, unsigned int line)
{
	struct uvdar_irq_counters c = { .line = line };

	if (ioctl(fd, UVDAR_IRQ_IOC_COUNTERS, &c))
		die("ioctl COUNTERS");
	return c;
}

static int set_line(int fd, unsigned int line, int enable)
{
	__u32 l = line;

	return ioctl(fd, enable ? UVDAR_IRQ_IOC_ENABLE : UVDAR_IRQ_IOC_DISABLE, &l);
}

/* Wait up to ms for one record; 1 = got it, 0 = timeout. */
static int read_one(int fd, struct uvdar_irq_event *ev, int ms)
{
	struct pollfd p = { .fd = fd, .events = POLLIN };
	ssize_t n;

	if (poll(&p, 1, ms) <= 0)
		return 0;
	n = read(fd, ev, sizeof(*ev));
	if (n != (ssize_t)sizeof(*ev)) {
		printf("FAIL: read returned %zd (%s)\n", n, strerror(errno));
		exit(1);
	}
	return 1;
}

static int case_info(int fd, int argc, char **argv)
{
	struct uvdar_irq_device_info di;
	struct uvdar_irq_line_info li = { .line = 0 };
	struct uvdar_irq_window_info wi = { .index = 0 };
	char names[512] = "", *want = argc > 0 ? argv[0] : "";
	unsigned int i;
	int r;

	r = ioctl(fd, UVDAR_IRQ_IOC_DEVICE_INFO, &di);
	check(!r && di.queue_len >= 1024, "DEVICE_INFO: %u lines, %u windows, queue %u",
	      di.num_lines, di.num_windows, di.queue_len);
	for (i = 0; i < di.num_lines; i++) {
		li.line = i;
		if (ioctl(fd, UVDAR_IRQ_IOC_LINE_INFO, &li) || li.line != i)
			break;
		snprintf(names + strlen(names), sizeof(names) - strlen(names), "%s%s:%s",
			 i ? "," : "", li.name,
			 li.trigger == UVDAR_IRQ_TRIGGER_LEVEL ? "level" : "edge");
	}
	check(!strcmp(names, want), "LINE_INFO names and triggers %s (want %s)", names, want);
	li.line = di.num_lines;
	r = ioctl(fd, UVDAR_IRQ_IOC_LINE_INFO, &li);
	check(r == -1 && errno == EINVAL, "LINE_INFO past the last line gives EINVAL");
	r = set_line(fd, di.num_lines, 1);
	check(r == -1 && errno == EINVAL, "ENABLE of a line out of range gives EINVAL");
	for (i = 0; i < di.num_windows; i++) {
		wi.index = i;
		r = ioctl(fd, UVDAR_IRQ_IOC_WINDOW_INFO, &wi);
		check(!r && wi.mmap_offset == wi.phys && wi.size % 4096 == 0,
		      "WINDOW_INFO %u: %s at %#llx, %#llx bytes", i, wi.name,
		      (unsigned long long)wi.phys, (unsigned long long)wi.size);
	}
	wi.index = di.num_windows;
	r = ioctl(fd, UVDAR_IRQ_IOC_WINDOW_INFO, &wi);
	check(r == -1 && errno == EINVAL, "WINDOW_INFO past the last window gives EINVAL");
	r = ioctl(fd, _IO(UVDAR_IRQ_IOC_MAGIC, 0x7f));
	check(r == -1 && errno == ENOTTY, "an unknown ioctl gives ENOTTY");
	return 0;
}

/* N injections, one record each: seqnos +1, timestamps inside [inject, read]. */
static int case_deliver(int fd, unsigned int line, unsigned int intid, int n)
{
	uint64_t t0, t1, prev_ts = 0, lat, lat_min = ~0ull, lat_max = 0, lat_sum = 0;
	struct uvdar_irq_event ev;
	unsigned int prev_seq = 0;
	int i, bad = 0;

	/* A level line that fired while nobody listened is still masked: re-arm first. */
	set_line(fd, line, 1);
	for (i = 0; i < n; i++) {
		t0 = now_ns();
		inject(intid);
		if (!read_one(fd, &ev, 1000)) {
			check(0, "delivery %d: no record within 1 s", i);
			return 0;
		}
		t1 = now_ns();
		if (ev.line != line || ev.timestamp_ns < t0 || ev.timestamp_ns > t1 ||
		    ev.timestamp_ns <= prev_ts || (i && ev.seqno != prev_seq + 1) || ev.padding)
			bad++;
		lat = ev.timestamp_ns - t0;
		lat_min = lat < lat_min ? lat : lat_min;
		lat_max = lat > lat_max ? lat : lat_max;
		lat_sum += lat;
		prev_ts = ev.timestamp_ns;
		prev_seq = ev.seqno;
		if (ev.flags & UVDAR_IRQ_EVENT_MASKED)
			set_line(fd, line, 1);
	}
	check(!bad, "%d deliveries: right line, seqno +1 each, CLOCK_MONOTONIC stamps between injection and read (%d bad)",
	      n, bad);
	printf("figure: inject-to-handler latency min %llu us, mean %llu us, max %llu us\n",
	       (unsigned long long)lat_min / 1000, (unsigned long long)(lat_sum / n) / 1000,
	       (unsigned long long)lat_max / 1000);
	return 0;
}

static int case_level(int fd, unsigned int line, unsigned int intid)
{
	struct uvdar_irq_line_info li = { .line = line };
	struct uvdar_irq_event ev, ev2;
	struct uvdar_irq_counters c0, c1;
	int got;

	set_line(fd, line, 1);
	c0 = counters(fd, line);
	inject(intid);
	got = read_one(fd, &ev, 1000);
	check(got && (ev.flags & UVDAR_IRQ_EVENT_MASKED), "level line: record carries MASKED");
	ioctl(fd, UVDAR_IRQ_IOC_LINE_INFO, &li);
	check(li.masked == 1 && li.enabled == 1, "level line: LINE_INFO reports masked");
	inject(intid);
	inject(intid);
	inject(intid);
	got = read_one(fd, &ev2, 300);
	c1 = counters(fd, line);
	check(!got && c1.interrupts == c0.interrupts + 1,
	      "level line: masked until re-armed (3 more injections, no record, %llu handled)",
	      (unsigned long long)(c1.interrupts - c0.interrupts));
	check(!set_line(fd, line, 1), "level line: ENABLE re-arms");
	got = read_one(fd, &ev2, 1000);
	check(got && ev2.seqno == ev.seqno + 1 && (ev2.flags & UVDAR_IRQ_EVENT_MASKED),
	      "level line: the pending assertion fires once after re-arm (seqno %u)", ev2.seqno);
	set_line(fd, line, 1);
	got = read_one(fd, &ev2, 300);
	c1 = counters(fd, line);
	check(!got && c1.masks == c0.masks + 2 && c1.interrupts == c0.interrupts + 2,
	      "level line: no storm after the second re-arm (masks +%llu)",
	      (unsigned long long)(c1.masks - c0.masks));
	return 0;
}

static int case_edge(int fd, unsigned int line, unsigned int intid)
{
	struct uvdar_irq_line_info li = { .line = line };
	struct uvdar_irq_event ev[3], e;
	int i, ok = 1;

	ioctl(fd, UVDAR_IRQ_IOC_LINE_INFO, &li);
	check(li.trigger == UVDAR_IRQ_TRIGGER_EDGE, "edge line: LINE_INFO says edge");
	for (i = 0; i < 3; i++) {
		inject(intid);
		if (!read_one(fd, &ev[i], 1000) || (ev[i].flags & UVDAR_IRQ_EVENT_MASKED) ||
		    (i && ev[i].seqno != ev[i - 1].seqno + 1))
			ok = 0;
	}
	check(ok, "edge line: 3 injections, 3 records, never masked, no re-arm needed");
	check(!set_line(fd, line, 0), "edge line: DISABLE");
	ioctl(fd, UVDAR_IRQ_IOC_LINE_INFO, &li);
	inject(intid);
	check(!read_one(fd, &e, 300) && li.enabled == 0, "edge line: disabled line delivers nothing");
	check(!set_line(fd, line, 1), "edge line: ENABLE");
	check(read_one(fd, &e, 1000) && e.seqno == ev[2].seqno + 1,
	      "edge line: the edge latched while disabled arrives after ENABLE");
	return 0;
}

static int case_readers(const char *dev, unsigned int intid)
{
	int a = open_dev(dev, 0), b = open_dev(dev, 0);
	struct uvdar_irq_event ea, eb;
	int i, same = 1;

	set_line(a, line_index(a, "frame"), 1);
	for (i = 0; i < 5; i++) {
		inject(intid);
		if (!read_one(a, &ea, 1000) || !read_one(b, &eb, 1000) ||
		    memcmp(&ea, &eb, sizeof(ea)))
			same = 0;
		if (ea.flags & UVDAR_IRQ_EVENT_MASKED)
			set_line(a, ea.line, 1);
	}
	check(same, "two readers: both get the same 5 records");
	close(b);
	inject(intid);
	check(read_one(a, &ea, 1000), "two readers: the first still receives after the second closed");
	if (ea.flags & UVDAR_IRQ_EVENT_MASKED)
		set_line(a, ea.line, 1);
	close(a);
	return 0;
}

static int case_nonblock(const char *dev)
{
	int fd = open_dev(dev, O_NONBLOCK);
	struct pollfd p = { .fd = fd, .events = POLLIN };
	struct uvdar_irq_event ev;
	ssize_t n;

	check(poll(&p, 1, 0) == 0, "O_NONBLOCK: poll reports nothing readable");
	n = read(fd, &ev, sizeof(ev));
	check(n == -1 && errno == EAGAIN, "O_NONBLOCK: read gives EAGAIN");
	close(fd);
	return 0;
}

static int case_short(int fd, unsigned int line, unsigned int intid)
{
	struct uvdar_irq_event ev[3];
	char small[EV_SIZE - 1];
	ssize_t n;

	(void)line;
	inject(intid);
	inject(intid);
	usleep(100000);
	n = read(fd, small, sizeof(small));
	check(n == -1 && errno == EINVAL, "short read: %zu-byte buffer gives EINVAL", sizeof(small));
	n = read(fd, ev, 2 * EV_SIZE + 10);
	check(n == 2 * EV_SIZE && ev[1].seqno == ev[0].seqno + 1,
	      "short read: a 58-byte buffer returns 2 whole records (%zd bytes)", n);
	return 0;
}

/* Read everything queued; count records and seqno gaps, remember the last seqno. */
static void drain(int fd, unsigned int *last, long *count, long *gaps, long *flagged)
{
	static struct uvdar_irq_event buf[1024];
	ssize_t n, i;

	while ((n = read(fd, buf, sizeof(buf))) > 0) {
		for (i = 0; i < n / (ssize_t)EV_SIZE; i++) {
			if (*count && buf[i].seqno != *last + 1)
				(*gaps)++;
			if (buf[i].flags & UVDAR_IRQ_EVENT_OVERFLOW)
				(*flagged)++;
			*last = buf[i].seqno;
			(*count)++;
		}
	}
}

static int case_storm(const char *dev, unsigned int intid, long n)
{
	int a = open_dev(dev, O_NONBLOCK), b = open_dev(dev, O_NONBLOCK);
	unsigned int line = line_index(a, "edge"), la = 0, lb = 0;
	long ca = 0, ga = 0, fa = 0, cb = 0, gb = 0, fb = 0, i, nirq, qlen;
	struct uvdar_irq_counters c0, c1, cb1;
	struct uvdar_irq_device_info di;
	struct uvdar_irq_event ev;
	uint64_t t0, t1;

	ioctl(a, UVDAR_IRQ_IOC_DEVICE_INFO, &di);
	qlen = di.queue_len;
	c0 = counters(a, line);
	t0 = now_ns();
	for (i = 1; i <= n; i++) {
		inject(intid);
		if (i % (qlen / 2) == 0)
			drain(a, &la, &ca, &ga, &fa);
	}
	usleep(10000);
	drain(a, &la, &ca, &ga, &fa);
	t1 = now_ns();
	c1 = counters(a, line);
	nirq = c1.interrupts - c0.interrupts;
	printf("figure: storm %ld injections in %llu ms, %ld handled (%.0f interrupts/s)\n", n,
	       (unsigned long long)(t1 - t0) / 1000000, nirq, nirq * 1e9 / (t1 - t0));
	check(nirq >= n * 99 / 100, "storm: %ld of %ld injections handled", nirq, n);
	check(ca == nirq && ga == 0 && fa == 0 && c1.dropped == 0 && la == c1.interrupts,
	      "storm: the draining reader got all %ld records, no gaps, no overflow", ca);
	drain(b, &lb, &cb, &gb, &fb);
	cb1 = counters(b, line);
	check(cb == qlen && gb == 0 && fb == 0 && (long)cb1.dropped == nirq - qlen,
	      "storm: the idle reader kept its first %ld records and counted %llu dropped",
	      cb, (unsigned long long)cb1.dropped);
	inject(intid);
	usleep(10000);
	check(read(b, &ev, sizeof(ev)) == EV_SIZE && (ev.flags & UVDAR_IRQ_EVENT_OVERFLOW) &&
	      ev.seqno - lb - 1 == cb1.dropped,
	      "storm: the next record is flagged OVERFLOW and its seqno gap (%u) equals the drop count",
	      ev.seqno - lb - 1);
	close(a);
	close(b);
	return 0;
}

static void *try_map(int fd, uint64_t off, size_t len, int flags)
{
	return mmap(NULL, len, PROT_READ | PROT_WRITE, flags, fd, (off_t)off);
}

static int case_mmap(int fd)
{
	struct uvdar_irq_window_info w0 = { .index = 0 }, w1 = { .index = 1 };
	volatile uint32_t *p;
	void *q;
	size_t words;
	int mem;

	if (ioctl(fd, UVDAR_IRQ_IOC_WINDOW_INFO, &w0) || ioctl(fd, UVDAR_IRQ_IOC_WINDOW_INFO, &w1))
		die("ioctl WINDOW_INFO");
	p = try_map(fd, w0.mmap_offset, w0.size, MAP_SHARED);
	check(p != MAP_FAILED, "mmap: whole window %s (%#llx bytes)", w0.name,
	      (unsigned long long)w0.size);
	if (p == MAP_FAILED)
		return 0;
	words = w0.size / 4;
	p[0] = 0x11223344;
	p[words - 1] = 0xa5a5f00d;
	/* guest.sh reads these back through /dev/mem once the unbind has released the window. */
	check(p[0] == 0x11223344 && p[words - 1] == 0xa5a5f00d,
	      "mmap: the whole window is writable and reads back");
	munmap((void *)p, w0.size);
	/* The driver claimed the window: with IO_STRICT_DEVMEM, /dev/mem may not map it. */
	mem = open("/dev/mem", O_RDWR | O_SYNC);
	q = mem < 0 ? MAP_FAILED : try_map(mem, w0.phys, 4096, MAP_SHARED);
	check(mem >= 0 && q == MAP_FAILED && errno == EPERM,
	      "mmap: /dev/mem refuses the claimed window %s (EPERM)", w0.name);
	if (mem >= 0)
		close(mem);
	check(lseek(fd, 0, SEEK_SET) == -1 && errno == ESPIPE, "lseek gives ESPIPE (nonseekable)");

	q = try_map(fd, w1.mmap_offset, w1.size, MAP_SHARED);
	check(q != MAP_FAILED, "mmap: window %s", w1.name);
	if (q != MAP_FAILED)
		munmap(q, w1.size);
	q = try_map(fd, w0.phys - 4096, 4096, MAP_SHARED);
	check(q == MAP_FAILED && errno == EINVAL, "mmap: the page before the window gives EINVAL");
	q = try_map(fd, w0.phys + w0.size - 4096, 8192, MAP_SHARED);
	check(q == MAP_FAILED && errno == EINVAL, "mmap: a range across the window end gives EINVAL");
	q = try_map(fd, w0.phys, w0.size + 4096, MAP_SHARED);
	check(q == MAP_FAILED && errno == EINVAL, "mmap: longer than the window gives EINVAL");
	q = try_map(fd, w1.phys, 8192, MAP_SHARED);
	check(q == MAP_FAILED && errno == EINVAL, "mmap: past the 4 KiB %s window gives EINVAL",
	      w1.name);
	q = try_map(fd, 0, 4096, MAP_SHARED);
	check(q == MAP_FAILED && errno == EINVAL, "mmap: offset 0 (no window) gives EINVAL");
	q = try_map(fd, w0.phys, 4096, MAP_PRIVATE);
	check(q == MAP_FAILED && errno == EINVAL, "mmap: MAP_PRIVATE gives EINVAL");
	return 0;
}

/*
 * A client dies (SIGKILL) holding a level line masked: it got the MASKED record
 * and never re-armed. Once its file is released (the last one), the module has
 * re-armed the line, so a new opener gets the next interrupt without ENABLE.
 */
static int case_killed(const char *dev, const char *name, unsigned int intid)
{
	struct uvdar_irq_line_info li;
	struct uvdar_irq_event ev, ev2;
	int pfd[2], fd, got, st;
	unsigned int line;
	pid_t pid;

	if (pipe(pfd))
		die("pipe");
	pid = fork();
	if (pid < 0)
		die("fork");
	if (pid == 0) {
		fd = open_dev(dev, 0);
		line = line_index(fd, name);
		set_line(fd, line, 1);
		inject(intid);
		memset(&ev, 0, sizeof(ev));
		read_one(fd, &ev, 1000);
		li = (struct uvdar_irq_line_info){ .line = line };
		ioctl(fd, UVDAR_IRQ_IOC_LINE_INFO, &li);
		ev.flags |= li.masked ? 0x100 : 0;
		if (write(pfd[1], &ev, sizeof(ev)) != sizeof(ev))
			_exit(1);
		pause();
		_exit(0);
	}
	close(pfd[1]);
	got = read(pfd[0], &ev, sizeof(ev)) == sizeof(ev);
	close(pfd[0]);
	check(got && (ev.flags & UVDAR_IRQ_EVENT_MASKED) && (ev.flags & 0x100),
	      "killed client: it got a MASKED record on %s and LINE_INFO said masked", name);
	kill(pid, SIGKILL);
	waitpid(pid, &st, 0);
	check(WIFSIGNALED(st) && WTERMSIG(st) == SIGKILL, "killed client: died of SIGKILL");

	fd = open_dev(dev, 0);
	line = line_index(fd, name);
	li = (struct uvdar_irq_line_info){ .line = line };
	ioctl(fd, UVDAR_IRQ_IOC_LINE_INFO, &li);
	check(!li.masked && li.enabled,
	      "killed client: the last release re-armed %s (LINE_INFO masked=%u)", name, li.masked);
	inject(intid);
	got = read_one(fd, &ev2, 1000);
	check(got && ev2.line == line && ev2.seqno == ev.seqno + 1,
	      "killed client: a new opener gets the next interrupt without ENABLE (seqno %u)",
	      got ? ev2.seqno : 0);
	set_line(fd, line, 1);
	close(fd);
	return 0;
}

/* Hold the device open across an unbind: queue one record, signal, wait for hang-up. */
static int case_hold(int fd, unsigned int line, unsigned int intid, const char *ready)
{
	struct pollfd p = { .fd = fd, .events = POLLIN };
	struct uvdar_irq_event ev;
	FILE *f;
	int r;

	set_line(fd, line, 1);
	inject(intid);
	usleep(100000);
	f = fopen(ready, "w");
	if (!f)
		die(ready);
	fclose(f);
	do {
		r = poll(&p, 1, 20000);
	} while (r == 1 && !(p.revents & POLLHUP));
	check(r == 1 && (p.revents & (POLLHUP | POLLERR)) == (POLLHUP | POLLERR) &&
	      (p.revents & POLLIN), "unbind while open: poll gives POLLHUP|POLLERR (revents %#x)",
	      p.revents);
	check(read(fd, &ev, sizeof(ev)) == EV_SIZE && ev.line == line,
	      "unbind while open: the record queued before can still be read");
	r = read(fd, &ev, sizeof(ev));
	check(r == -1 && errno == ENODEV, "unbind while open: then read gives ENODEV");
	check(set_line(fd, line, 1) == -1 && errno == ENODEV, "unbind while open: ENABLE gives ENODEV");
	check(try_map(fd, 0, 4096, MAP_SHARED) == MAP_FAILED && errno == ENODEV,
	      "unbind while open: mmap gives ENODEV");
	return 0;
}

/* Inject until the file STOP exists (at most max times, every gap_ms). */
static int case_inject(unsigned int intid, long max, long gap_ms, const char *stop)
{
	long i;

	for (i = 0; i < max && access(stop, F_OK); i++) {
		inject(intid);
		usleep(gap_ms * 1000);
	}
	printf("uvt: %ld injections on INTID %u\n", i, intid);
	return 0;
}

/* Print a line's distributor state and the driver's view of it (diagnostics). */
static int case_state(const char *dev, unsigned int intid)
{
	struct uvdar_irq_line_info li;
	unsigned int w = intid / 32, bit = 1u << (intid % 32), i;
	int fd = open_dev(dev, 0);

	if (!gicd)
		gicd = map_phys(gicd_phys, 4096);
	printf("uvt: INTID %u enabled=%d pending=%d active=%d\n", intid,
	       !!(gicd[0x100 / 4 + w] & bit), !!(gicd[0x200 / 4 + w] & bit),
	       !!(gicd[0x300 / 4 + w] & bit));
	for (i = 0; i < UVDAR_IRQ_MAX_LINES; i++) {
		memset(&li, 0, sizeof(li));
		li.line = i;
		if (ioctl(fd, UVDAR_IRQ_IOC_LINE_INFO, &li))
			break;
		printf("uvt: line %u %s enabled=%u masked=%u\n", i, li.name, li.enabled, li.masked);
	}
	close(fd);
	return 0;
}

int main(int argc, char **argv)
{
	const char *cs, *dev;
	cpu_set_t cpus;
	int fd;

	if (argc < 4) {
		fprintf(stderr, "usage: uvt GICD_PHYS CASE DEV [ARGS...]\n");
		return 2;
	}
	gicd_phys = strtoul(argv[1], NULL, 0);
	cs = argv[2];
	dev = argv[3];
	argc -= 4;
	argv += 4;
#define ARG(i) (argc > (i) ? argv[i] : "0")
#define NUM(i) strtol(ARG(i), NULL, 0)
	/*
	 * Run on CPU 0, which takes the SPIs: a write to GICD_ISPENDR then
	 * interrupts this CPU before its next instruction, so injections never
	 * coalesce in the distributor.
	 */
	CPU_ZERO(&cpus);
	CPU_SET(0, &cpus);
	sched_setaffinity(0, sizeof(cpus), &cpus);
	if (!strcmp(cs, "state"))
		return case_state(dev, NUM(0));
	if (!strcmp(cs, "inject"))
		return case_inject(NUM(0), NUM(1), NUM(2), ARG(3));
	if (!strcmp(cs, "readers"))
		return case_readers(dev, NUM(0)), failures != 0;
	if (!strcmp(cs, "killed"))
		return case_killed(dev, ARG(0), NUM(1)), failures != 0;
	if (!strcmp(cs, "nonblock"))
		return case_nonblock(dev), failures != 0;
	if (!strcmp(cs, "storm"))
		return case_storm(dev, NUM(0), NUM(1)), failures != 0;
	fd = open_dev(dev, 0);
	if (!strcmp(cs, "info"))
		case_info(fd, argc, argv);
	else if (!strcmp(cs, "deliver"))
		case_deliver(fd, line_index(fd, ARG(0)), NUM(1), NUM(2));
	else if (!strcmp(cs, "level"))
		case_level(fd, line_index(fd, ARG(0)), NUM(1));
	else if (!strcmp(cs, "edge"))
		case_edge(fd, line_index(fd, ARG(0)), NUM(1));
	else if (!strcmp(cs, "short"))
		case_short(fd, line_index(fd, ARG(0)), NUM(1));
	else if (!strcmp(cs, "mmap"))
		case_mmap(fd);
	else if (!strcmp(cs, "hold"))
		case_hold(fd, line_index(fd, ARG(0)), NUM(1), ARG(2));
	else if (!strcmp(cs, "sleep"))
		sleep(NUM(0));
	else
		return fprintf(stderr, "uvt: unknown case %s\n", cs), 2;
	close(fd);
	return failures != 0;
}
