/* SPDX-License-Identifier: GPL-2.0 WITH Linux-syscall-note */
/*
 * uvdar_irq: FPGA-to-HPS interrupts delivered to user space as timestamped records.
 *
 * This header is the one definition of the interrupt ABI. The Rust mirror lives in
 * crates/uvdar-irq and asserts the same sizes and offsets at compile time; the FPGA twin
 * sends the same records over its socket endpoints.
 *
 * Every structure has only fixed-width members and explicit padding, so its size and layout
 * are the same for 32-bit ARM, arm64 and x86-64 user space and no compat code is needed.
 */
#ifndef _UAPI_UVDAR_IRQ_H
#define _UAPI_UVDAR_IRQ_H

#include <linux/ioctl.h>
#include <linux/types.h>

/* Maximum number of interrupt lines one device node may have. */
#define UVDAR_IRQ_MAX_LINES 32
/* Maximum number of register windows (reg entries) one device node may have. */
#define UVDAR_IRQ_MAX_WINDOWS 4
/* Size of a line or window name including the terminating NUL. */
#define UVDAR_IRQ_NAME_LEN 16

/* Flags of struct uvdar_irq_event. */
/* Records for this reader were dropped before this one (queue full); see the seqno gaps. */
#define UVDAR_IRQ_EVENT_OVERFLOW	(1U << 0)
/* The line is level-triggered and has been masked until re-armed (UVDAR_IRQ_IOC_ENABLE). */
#define UVDAR_IRQ_EVENT_MASKED		(1U << 1)

/**
 * struct uvdar_irq_event - one interrupt, as returned by read()
 * @line: index of the line (position in the node's interrupt-names)
 * @flags: UVDAR_IRQ_EVENT_* flags
 * @seqno: per-line sequence number, 1 for the first interrupt after probe; a gap means
 *	records lost by this reader (its queue was full)
 * @padding: reserved, always 0
 * @timestamp_ns: CLOCK_MONOTONIC time in nanoseconds, taken in the hard interrupt handler
 *
 * read() returns only whole records; a buffer shorter than one record gives -EINVAL.
 */
struct uvdar_irq_event {
	__u32 line;
	__u32 flags;
	__u32 seqno;
	__u32 padding;
	__aligned_u64 timestamp_ns;
};

/* Trigger types of struct uvdar_irq_line_info. */
#define UVDAR_IRQ_TRIGGER_EDGE	0
#define UVDAR_IRQ_TRIGGER_LEVEL	1

/**
 * struct uvdar_irq_line_info - description of one line (UVDAR_IRQ_IOC_LINE_INFO)
 * @line: in: the line index to describe
 * @trigger: out: UVDAR_IRQ_TRIGGER_*
 * @enabled: out: 1 if the line is enabled (UVDAR_IRQ_IOC_ENABLE/DISABLE)
 * @masked: out: 1 if a level line fired and waits to be re-armed (was @padding, always 0
 *	in the first cut, so old readers and the twin stay compatible)
 * @name: out: the line's name from interrupt-names, NUL terminated
 */
struct uvdar_irq_line_info {
	__u32 line;
	__u32 trigger;
	__u32 enabled;
	__u32 masked;
	char name[UVDAR_IRQ_NAME_LEN];
};

/**
 * struct uvdar_irq_device_info - shape of the device (UVDAR_IRQ_IOC_DEVICE_INFO)
 * @num_lines: number of interrupt lines
 * @num_windows: number of register windows that can be mmap()ed
 * @queue_len: capacity of each opener's queue, in records
 * @padding: reserved, always 0
 */
struct uvdar_irq_device_info {
	__u32 num_lines;
	__u32 num_windows;
	__u32 queue_len;
	__u32 padding;
};

/**
 * struct uvdar_irq_counters - counters of one line (UVDAR_IRQ_IOC_COUNTERS)
 * @line: in: the line index
 * @padding: reserved, always 0
 * @interrupts: out: interrupts handled on this line since probe (the last seqno issued)
 * @masks: out: times the handler masked this level line until re-armed
 * @dropped: out: records of this line that this opener lost because its queue was full
 */
struct uvdar_irq_counters {
	__u32 line;
	__u32 padding;
	__aligned_u64 interrupts;
	__aligned_u64 masks;
	__aligned_u64 dropped;
};

/**
 * struct uvdar_irq_window_info - one mmap()able register window (UVDAR_IRQ_IOC_WINDOW_INFO)
 * @index: in: the window index (position in the node's reg)
 * @padding: reserved, always 0
 * @phys: out: physical base address
 * @size: out: size in bytes (a multiple of the page size)
 * @mmap_offset: out: the offset to pass to mmap() for this window; equal to @phys, the
 *	device is indexed by physical address like /dev/mem so one mapping code serves both
 * @name: out: the window's name from reg-names, NUL terminated
 *
 * A mapping must be shared and lie inside one window; it is uncached (device memory).
 * Anything else gives -EINVAL.
 */
struct uvdar_irq_window_info {
	__u32 index;
	__u32 padding;
	__aligned_u64 phys;
	__aligned_u64 size;
	__aligned_u64 mmap_offset;
	char name[UVDAR_IRQ_NAME_LEN];
};

#define UVDAR_IRQ_IOC_MAGIC 0xB7

#define UVDAR_IRQ_IOC_DEVICE_INFO \
	_IOR(UVDAR_IRQ_IOC_MAGIC, 0x00, struct uvdar_irq_device_info)
#define UVDAR_IRQ_IOC_LINE_INFO \
	_IOWR(UVDAR_IRQ_IOC_MAGIC, 0x01, struct uvdar_irq_line_info)
/* Enable a line (argument: pointer to a __u32 line index); also re-arms a masked level line. */
#define UVDAR_IRQ_IOC_ENABLE	_IOW(UVDAR_IRQ_IOC_MAGIC, 0x02, __u32)
/* Disable a line (argument: pointer to a __u32 line index); waits for a running handler. */
#define UVDAR_IRQ_IOC_DISABLE	_IOW(UVDAR_IRQ_IOC_MAGIC, 0x03, __u32)
#define UVDAR_IRQ_IOC_COUNTERS \
	_IOWR(UVDAR_IRQ_IOC_MAGIC, 0x04, struct uvdar_irq_counters)
#define UVDAR_IRQ_IOC_WINDOW_INFO \
	_IOWR(UVDAR_IRQ_IOC_MAGIC, 0x05, struct uvdar_irq_window_info)

#endif /* _UAPI_UVDAR_IRQ_H */
