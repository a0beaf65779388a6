/* SPDX-License-Identifier: GPL-2.0 WITH Linux-syscall-note */
/*
 * uvdar_irq: FPGA-to-HPS interrupts delivered to user space as timestamped records.
 *
 * This header is the one definition of the interrupt ABI. The Rust mirror lives in
 * crates/uvdar-irq and asserts the same sizes and offsets at compile time; the FPGA twin
 * sends the same records over its socket endpoints.
 */
#ifndef _UAPI_UVDAR_IRQ_H
#define _UAPI_UVDAR_IRQ_H

#include <linux/ioctl.h>
#include <linux/types.h>

/** Maximum number of interrupt lines one device node may have. */
#define UVDAR_IRQ_MAX_LINES 32
/** Size of a line name including the terminating NUL. */
#define UVDAR_IRQ_NAME_LEN 16

/* Flags of struct uvdar_irq_event. */
/** Records for this reader were dropped before this one (queue full); see seqno gaps. */
#define UVDAR_IRQ_EVENT_OVERFLOW	(1U << 0)
/** The line is level-triggered and has been masked until re-armed (UVDAR_IRQ_IOC_ENABLE). */
#define UVDAR_IRQ_EVENT_MASKED		(1U << 1)

/**
 * struct uvdar_irq_event - one interrupt, as returned by read()
 * @line: index of the line (position in the node's interrupt-names)
 * @flags: UVDAR_IRQ_EVENT_* flags
 * @seqno: per-line sequence number, 1 for the first interrupt after probe; a gap means lost records
 * @padding: reserved, always 0
 * @timestamp_ns: CLOCK_MONOTONIC time in nanoseconds, taken in the hard interrupt handler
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
 * @enabled: out: 1 if the line is enabled
 * @padding: reserved, always 0
 * @name: out: the line's name from interrupt-names, NUL terminated
 */
struct uvdar_irq_line_info {
	__u32 line;
	__u32 trigger;
	__u32 enabled;
	__u32 padding;
	char name[UVDAR_IRQ_NAME_LEN];
};

#define UVDAR_IRQ_IOC_MAGIC 0xB7

#endif /* _UAPI_UVDAR_IRQ_H */
