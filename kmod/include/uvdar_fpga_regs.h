/* SPDX-License-Identifier: GPL-2.0 OR MIT */
/*
 * UVDAR FPGA register map, as seen from the HPS.
 *
 * GENERATED from crates/fpga-regs/src/regmap.rs -- do not edit.
 * Regenerate: cargo run -p fpga-regs --bin fpga-regs-gen -- --write
 */
#ifndef _UVDAR_FPGA_REGS_H
#define _UVDAR_FPGA_REGS_H

/* Physical address windows (MPU view). */
/* LW_BRIDGE: lightweight HPS-to-FPGA bridge (32-bit); UVDAR register block at +0x0 */
#define UVDAR_LW_BRIDGE_BASE                     0xff200000U
#define UVDAR_LW_BRIDGE_SIZE                     0x00200000U
/* H2F_BRIDGE: HPS-to-FPGA bridge (up to 128-bit); frame BRAM at +0x0 */
#define UVDAR_H2F_BRIDGE_BASE                    0xc0000000U
#define UVDAR_H2F_BRIDGE_SIZE                    0x3c000000U
/* FRAME_BRAM: FPGA frame block RAM: one 752x480 8-bit frame, row-major */
#define UVDAR_FRAME_BRAM_BASE                    0xc0000000U
#define UVDAR_FRAME_BRAM_SIZE                    0x00058200U
/* DMA330_NONSECURE: DMA-330 non-secure register frame */
#define UVDAR_DMA330_NONSECURE_BASE              0xffe00000U
#define UVDAR_DMA330_NONSECURE_SIZE              0x00001000U
/* DMA330_SECURE: DMA-330 secure register frame (used by UVDAR) */
#define UVDAR_DMA330_SECURE_BASE                 0xffe01000U
#define UVDAR_DMA330_SECURE_SIZE                 0x00001000U
/* L3_REGS: L3 interconnect GPV; remap register (write-only) at +0x0 */
#define UVDAR_L3_REGS_BASE                       0xff800000U
#define UVDAR_L3_REGS_SIZE                       0x00001000U
/* RSTMGR: reset manager */
#define UVDAR_RSTMGR_BASE                        0xffd05000U
#define UVDAR_RSTMGR_SIZE                        0x00000100U
/* SYSMGR: system manager */
#define UVDAR_SYSMGR_BASE                        0xffd08000U
#define UVDAR_SYSMGR_SIZE                        0x00004000U
/* GIC_DIST: GIC distributor */
#define UVDAR_GIC_DIST_BASE                      0xfffed000U
#define UVDAR_GIC_DIST_SIZE                      0x00001000U
/* GIC_CPU: GIC CPU interface */
#define UVDAR_GIC_CPU_BASE                       0xfffec100U
#define UVDAR_GIC_CPU_SIZE                       0x00000100U
/* UDMABUF_DEFAULT: default u-dma-buf region in DDR (read phys_addr/size from sysfs on the board) */
#define UVDAR_UDMABUF_DEFAULT_BASE               0x30000000U
#define UVDAR_UDMABUF_DEFAULT_SIZE               0x02000000U

/* Frame geometry (8-bit grey, row-major). */
#define UVDAR_FRAME_WIDTH                        752
#define UVDAR_FRAME_HEIGHT                       480

/* Interrupts: IRQ bit n is f2h_irq0[n], GIC SPI UVDAR_F2H_IRQ0_SPI + n. */
#define UVDAR_F2H_IRQ0_SPI                       40
#define UVDAR_DMA_IRQ0_SPI                       104
#define UVDAR_DMA_ABORT_SPI                      112

/* Register block (offsets from UVDAR_LW_BRIDGE_BASE + UVDAR_FPGA_REGS_OFFSET). */
#define UVDAR_FPGA_REGS_OFFSET                   0x000
#define UVDAR_FPGA_REGS_SIZE                     0x100
#define UVDAR_FPGA_DESIGN_ID                     0x55564452U
#define UVDAR_FPGA_VERSION_MAJOR                 1
#define UVDAR_FPGA_VERSION_MINOR                 0

/* ID (RO, reset 0x55564452) */
#define UVDAR_FPGA_ID                            0x000
#define UVDAR_FPGA_ID_RESET                      0x55564452U

/* VERSION (RO, reset 0x00010000) */
#define UVDAR_FPGA_VERSION                       0x004
#define UVDAR_FPGA_VERSION_RESET                 0x00010000U
#define UVDAR_FPGA_VERSION_MINOR_SHIFT           0
#define UVDAR_FPGA_VERSION_MINOR_MASK            0x0000ffffU
#define UVDAR_FPGA_VERSION_MAJOR_SHIFT           16
#define UVDAR_FPGA_VERSION_MAJOR_MASK            0xffff0000U

/* CONTROL (RW, reset 0x00000000) */
#define UVDAR_FPGA_CONTROL                       0x008
#define UVDAR_FPGA_CONTROL_RESET                 0x00000000U
#define UVDAR_FPGA_CONTROL_RUN_SHIFT             0
#define UVDAR_FPGA_CONTROL_RUN_MASK              0x00000001U
#define UVDAR_FPGA_CONTROL_SOURCE_SHIFT          1
#define UVDAR_FPGA_CONTROL_SOURCE_MASK           0x00000002U
#define UVDAR_FPGA_CONTROL_PAUSE_SHIFT           2
#define UVDAR_FPGA_CONTROL_PAUSE_MASK            0x00000004U

/* STATUS (RO, reset 0x00000000) */
#define UVDAR_FPGA_STATUS                        0x00c
#define UVDAR_FPGA_STATUS_RESET                  0x00000000U
#define UVDAR_FPGA_STATUS_RUNNING_SHIFT          0
#define UVDAR_FPGA_STATUS_RUNNING_MASK           0x00000001U
#define UVDAR_FPGA_STATUS_PAUSED_SHIFT           1
#define UVDAR_FPGA_STATUS_PAUSED_MASK            0x00000002U
#define UVDAR_FPGA_STATUS_REPLAY_READY_SHIFT     2
#define UVDAR_FPGA_STATUS_REPLAY_READY_MASK      0x00000004U
#define UVDAR_FPGA_STATUS_DET_OVERFLOW_SHIFT     3
#define UVDAR_FPGA_STATUS_DET_OVERFLOW_MASK      0x00000008U

/* THRESHOLDS (RW, reset 0x00f03c78) */
#define UVDAR_FPGA_THRESHOLDS                    0x010
#define UVDAR_FPGA_THRESHOLDS_RESET              0x00f03c78U
#define UVDAR_FPGA_THRESHOLDS_MARKER_SHIFT       0
#define UVDAR_FPGA_THRESHOLDS_MARKER_MASK        0x000000ffU
#define UVDAR_FPGA_THRESHOLDS_DIFF_SHIFT         8
#define UVDAR_FPGA_THRESHOLDS_DIFF_MASK          0x0000ff00U
#define UVDAR_FPGA_THRESHOLDS_SUN_SHIFT          16
#define UVDAR_FPGA_THRESHOLDS_SUN_MASK           0x00ff0000U

/* FRAME_COUNT (RO, reset 0x00000000) */
#define UVDAR_FPGA_FRAME_COUNT                   0x014
#define UVDAR_FPGA_FRAME_COUNT_RESET             0x00000000U

/* DROPPED_FRAMES (RO, reset 0x00000000) */
#define UVDAR_FPGA_DROPPED_FRAMES                0x018
#define UVDAR_FPGA_DROPPED_FRAMES_RESET          0x00000000U

/* DET_OVERFLOWS (RC, reset 0x00000000) */
#define UVDAR_FPGA_DET_OVERFLOWS                 0x01c
#define UVDAR_FPGA_DET_OVERFLOWS_RESET           0x00000000U

/* DET_BUF_ADDR (RW, reset 0x00000000) */
#define UVDAR_FPGA_DET_BUF_ADDR                  0x020
#define UVDAR_FPGA_DET_BUF_ADDR_RESET            0x00000000U

/* DET_BUF_CONFIG (RW, reset 0x00000000) */
#define UVDAR_FPGA_DET_BUF_CONFIG                0x024
#define UVDAR_FPGA_DET_BUF_CONFIG_RESET          0x00000000U
#define UVDAR_FPGA_DET_BUF_CONFIG_SLOT_WORDS_SHIFT 0
#define UVDAR_FPGA_DET_BUF_CONFIG_SLOT_WORDS_MASK 0x0000ffffU
#define UVDAR_FPGA_DET_BUF_CONFIG_SLOTS_SHIFT    16
#define UVDAR_FPGA_DET_BUF_CONFIG_SLOTS_MASK     0x00ff0000U

/* DET_LAST (RO, reset 0x00000000) */
#define UVDAR_FPGA_DET_LAST                      0x028
#define UVDAR_FPGA_DET_LAST_RESET                0x00000000U
#define UVDAR_FPGA_DET_LAST_COUNT_SHIFT          0
#define UVDAR_FPGA_DET_LAST_COUNT_MASK           0x0000ffffU
#define UVDAR_FPGA_DET_LAST_SLOT_SHIFT           16
#define UVDAR_FPGA_DET_LAST_SLOT_MASK            0x00ff0000U
#define UVDAR_FPGA_DET_LAST_TRUNCATED_SHIFT      31
#define UVDAR_FPGA_DET_LAST_TRUNCATED_MASK       0x80000000U

/* DET_FRAME (RO, reset 0x00000000) */
#define UVDAR_FPGA_DET_FRAME                     0x02c
#define UVDAR_FPGA_DET_FRAME_RESET               0x00000000U

/* REPLAY_FRAME (RW, reset 0x00000000) */
#define UVDAR_FPGA_REPLAY_FRAME                  0x030
#define UVDAR_FPGA_REPLAY_FRAME_RESET            0x00000000U

/* REPLAY_DONE (RO, reset 0x00000000) */
#define UVDAR_FPGA_REPLAY_DONE                   0x034
#define UVDAR_FPGA_REPLAY_DONE_RESET             0x00000000U

/* BRAM_FRAME (RO, reset 0x00000000) */
#define UVDAR_FPGA_BRAM_FRAME                    0x038
#define UVDAR_FPGA_BRAM_FRAME_RESET              0x00000000U

/* SCRATCH (RW, reset 0x00000000) */
#define UVDAR_FPGA_SCRATCH                       0x03c
#define UVDAR_FPGA_SCRATCH_RESET                 0x00000000U

/* IRQ_STATUS (RO, reset 0x00000000) */
#define UVDAR_FPGA_IRQ_STATUS                    0x040
#define UVDAR_FPGA_IRQ_STATUS_RESET              0x00000000U
#define UVDAR_FPGA_IRQ_STATUS_FRAME_SHIFT        0
#define UVDAR_FPGA_IRQ_STATUS_FRAME_MASK         0x00000001U
#define UVDAR_FPGA_IRQ_STATUS_DETECTIONS_SHIFT   1
#define UVDAR_FPGA_IRQ_STATUS_DETECTIONS_MASK    0x00000002U
#define UVDAR_FPGA_IRQ_STATUS_REPLAY_SHIFT       2
#define UVDAR_FPGA_IRQ_STATUS_REPLAY_MASK        0x00000004U

/* IRQ_MASK (RW, reset 0x00000000) */
#define UVDAR_FPGA_IRQ_MASK                      0x048
#define UVDAR_FPGA_IRQ_MASK_RESET                0x00000000U
#define UVDAR_FPGA_IRQ_MASK_FRAME_SHIFT          0
#define UVDAR_FPGA_IRQ_MASK_FRAME_MASK           0x00000001U
#define UVDAR_FPGA_IRQ_MASK_DETECTIONS_SHIFT     1
#define UVDAR_FPGA_IRQ_MASK_DETECTIONS_MASK      0x00000002U
#define UVDAR_FPGA_IRQ_MASK_REPLAY_SHIFT         2
#define UVDAR_FPGA_IRQ_MASK_REPLAY_MASK          0x00000004U

/* IRQ_EDGE (W1C, reset 0x00000000) */
#define UVDAR_FPGA_IRQ_EDGE                      0x04c
#define UVDAR_FPGA_IRQ_EDGE_RESET                0x00000000U
#define UVDAR_FPGA_IRQ_EDGE_FRAME_SHIFT          0
#define UVDAR_FPGA_IRQ_EDGE_FRAME_MASK           0x00000001U
#define UVDAR_FPGA_IRQ_EDGE_DETECTIONS_SHIFT     1
#define UVDAR_FPGA_IRQ_EDGE_DETECTIONS_MASK      0x00000002U
#define UVDAR_FPGA_IRQ_EDGE_REPLAY_SHIFT         2
#define UVDAR_FPGA_IRQ_EDGE_REPLAY_MASK          0x00000004U

/* Detection word: x bits 0-14, y bits 15-29; a zero word ends a slot. */
#define UVDAR_DET_X_SHIFT                        0
#define UVDAR_DET_Y_SHIFT                        15
#define UVDAR_DET_COORD_MASK                     0x7fffU
#define UVDAR_DET_MARKER                         0x40000000U
#define UVDAR_DET_SUN                            0x80000000U

#endif /* _UVDAR_FPGA_REGS_H */
