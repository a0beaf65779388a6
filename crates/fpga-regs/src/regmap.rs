// SPDX-License-Identifier: MIT OR Apache-2.0
//! The register map of the UVDAR FPGA design, declared once.
//!
//! Every other description of the registers is derived from the constants in this file: the typed
//! accessors in [`crate::Fpga`], the C header `kmod/include/uvdar_fpga_regs.h` and
//! `docs/register-map.md` (both emitted by [`crate::codegen`], checked for staleness by the
//! `generated` test). Change a register here, then regenerate:
//! `cargo run -p fpga-regs --bin fpga-regs-gen -- --write`.
//!
//! The block sits at offset [`REGS_OFFSET`] of the lightweight HPS-to-FPGA bridge
//! ([`crate::map::LW_BRIDGE`]). All registers are 32 bits wide and must be accessed with aligned
//! 32-bit accesses (the LW bridge is a 32-bit AXI port).

use crate::regdef::{bit, bits};
pub use crate::regdef::{Access, Field, Register};

/// Offset of the register block in the lightweight HPS-to-FPGA bridge window.
pub const REGS_OFFSET: usize = 0x0;
/// Size of the register block in bytes (the span decoded by the FPGA; unused offsets read 0).
pub const REGS_SIZE: usize = 0x100;

/// The value of [`ID`] for the UVDAR design ("UVDR" in ASCII, most significant byte first).
pub const DESIGN_ID: u32 = 0x5556_4452;
/// Major version of the register interface this crate implements. A different major version
/// changes the meaning of existing registers; the daemon refuses it.
pub const VERSION_MAJOR: u16 = 1;
/// Minor version this crate implements. A newer minor only adds registers or fields and is accepted.
pub const VERSION_MINOR: u16 = 0;

/// Fields of [`VERSION`].
pub mod version {
    use super::*;
    /// Minor version (additions only).
    pub const MINOR: Field = bits("MINOR", 0, 16, "minor version: compatible additions");
    /// Major version (incompatible changes).
    pub const MAJOR: Field = bits("MAJOR", 16, 16, "major version: incompatible changes");
}

/// Fields of [`CONTROL`].
pub mod control {
    use super::*;
    /// Run: 1 = process frames, 0 = stop. The rising edge clears the frame counters.
    pub const RUN: Field = bit(
        "RUN",
        0,
        "1 = process frames; 0 = stop. 0->1 clears FRAME_COUNT and DROPPED_FRAMES",
    );
    /// Video source: 0 = camera, 1 = HPS replay through the frame BRAM.
    pub const SOURCE: Field = bit(
        "SOURCE",
        1,
        "video source: 0 = camera, 1 = HPS replay (frames written to BRAM)",
    );
    /// Pause: frames are received but neither stored nor processed (counted as dropped).
    pub const PAUSE: Field = bit(
        "PAUSE",
        2,
        "1 = pause: incoming frames are counted in DROPPED_FRAMES, not processed",
    );
}

/// Fields of [`STATUS`].
pub mod status {
    use super::*;
    /// The pipeline is running.
    pub const RUNNING: Field = bit("RUNNING", 0, "the pipeline is running (CONTROL.RUN seen)");
    /// The pipeline is paused.
    pub const PAUSED: Field = bit("PAUSED", 1, "the pipeline is paused (CONTROL.PAUSE seen)");
    /// Replay source: the last submitted replay frame has been consumed.
    pub const REPLAY_READY: Field = bit(
        "REPLAY_READY",
        2,
        "replay: the BRAM may be overwritten with the next frame",
    );
    /// The detection list of the last completed slot was truncated.
    pub const DET_OVERFLOW: Field = bit(
        "DET_OVERFLOW",
        3,
        "the last completed detection slot was truncated (full)",
    );
}

/// Fields of [`THRESHOLDS`], packed as the existing FPGA ROS driver packs them.
pub mod thresholds {
    use super::*;
    /// Marker threshold: a centre pixel must be brighter than this.
    pub const MARKER: Field = bits(
        "MARKER",
        0,
        8,
        "centre pixel must exceed this (default 120)",
    );
    /// Difference threshold between the centre and the ring pixels.
    pub const DIFF: Field = bits("DIFF", 8, 8, "centre minus ring pixel must reach this (60)");
    /// Sun threshold: a centre pixel above this may be part of a sun disc.
    pub const SUN: Field = bits("SUN", 16, 8, "centre above this may be a sun pixel (240)");
}

/// Fields of [`DET_BUF_CONFIG`].
pub mod det_buf_config {
    use super::*;
    /// Words per slot, including the terminating zero word.
    pub const SLOT_WORDS: Field = bits(
        "SLOT_WORDS",
        0,
        16,
        "32-bit words per slot incl. the zero terminator (>= 2)",
    );
    /// Number of slots in the ring.
    pub const SLOTS: Field = bits("SLOTS", 16, 8, "number of slots in the ring (>= 1)");
}

/// Fields of [`DET_LAST`].
pub mod det_last {
    use super::*;
    /// Detection words written to the slot, terminator excluded.
    pub const COUNT: Field = bits(
        "COUNT",
        0,
        16,
        "detection words in the slot (terminator excluded)",
    );
    /// Index of the slot just completed.
    pub const SLOT: Field = bits("SLOT", 16, 8, "index of the completed slot");
    /// The list was cut short because the slot was full.
    pub const TRUNCATED: Field = bit("TRUNCATED", 31, "the slot filled up; detections were lost");
}

/// Interrupt sources: the bits of [`IRQ_STATUS`], [`IRQ_MASK`] and [`IRQ_EDGE`].
///
/// Bit `n` drives FPGA-to-HPS interrupt `f2h_irq0[n]` (GIC SPI 40 + n), level-high while
/// `IRQ_EDGE[n] & IRQ_MASK[n]`.
pub mod irq {
    use super::*;
    /// A camera frame has been stored in the frame BRAM (see [`super::BRAM_FRAME`]).
    pub const FRAME: Field = bit("FRAME", 0, "a camera frame is stored in the frame BRAM");
    /// A frame's detection words have been written to DDR (see [`super::DET_LAST`]).
    pub const DETECTIONS: Field = bit(
        "DETECTIONS",
        1,
        "detection words of a frame are in DDR (DET_LAST, DET_FRAME)",
    );
    /// The replay frame in BRAM has been consumed (see [`super::REPLAY_DONE`]).
    pub const REPLAY: Field = bit("REPLAY", 2, "the replay frame in BRAM has been consumed");
    /// All interrupt sources, in bit order.
    pub const ALL: [Field; 3] = [FRAME, DETECTIONS, REPLAY];
}

/// Design identifier.
pub const ID: Register = Register {
    name: "ID",
    offset: 0x00,
    access: Access::ReadOnly,
    reset: DESIGN_ID,
    doc: "Design identifier, 0x55564452 (\"UVDR\"). Anything else: not the UVDAR bitstream (or \
          the bridge is not enabled); software must refuse to run",
    fields: &[],
};

/// Register-interface version.
pub const VERSION: Register = Register {
    name: "VERSION",
    offset: 0x04,
    access: Access::ReadOnly,
    reset: ((VERSION_MAJOR as u32) << 16) | VERSION_MINOR as u32,
    doc: "Register-interface version; software accepts its own major version and any minor",
    fields: &[version::MINOR, version::MAJOR],
};

/// Control.
pub const CONTROL: Register = Register {
    name: "CONTROL",
    offset: 0x08,
    access: Access::ReadWrite,
    reset: 0,
    doc: "Pipeline control",
    fields: &[control::RUN, control::SOURCE, control::PAUSE],
};

/// Status.
pub const STATUS: Register = Register {
    name: "STATUS",
    offset: 0x0C,
    access: Access::ReadOnly,
    reset: 0,
    doc: "Pipeline status",
    fields: &[
        status::RUNNING,
        status::PAUSED,
        status::REPLAY_READY,
        status::DET_OVERFLOW,
    ],
};

/// FAST thresholds.
pub const THRESHOLDS: Register = Register {
    name: "THRESHOLDS",
    offset: 0x10,
    access: Access::ReadWrite,
    reset: 120 | (60 << 8) | (240 << 16),
    doc: "FAST-like detector thresholds, packed marker | diff << 8 | sun << 16 as the existing \
          FPGA ROS driver writes them; takes effect at the next frame start",
    fields: &[thresholds::MARKER, thresholds::DIFF, thresholds::SUN],
};

/// Frame counter.
pub const FRAME_COUNT: Register = Register {
    name: "FRAME_COUNT",
    offset: 0x14,
    access: Access::ReadOnly,
    reset: 0,
    doc: "Frames processed since CONTROL.RUN rose (wraps at 2^32); the number of the next frame",
    fields: &[],
};

/// Dropped-frame counter.
pub const DROPPED_FRAMES: Register = Register {
    name: "DROPPED_FRAMES",
    offset: 0x18,
    access: Access::ReadOnly,
    reset: 0,
    doc: "Frames received but not processed since CONTROL.RUN rose (paused, or the pipeline was \
          busy); wraps at 2^32",
    fields: &[],
};

/// Detection-buffer overflow counter.
pub const DET_OVERFLOWS: Register = Register {
    name: "DET_OVERFLOWS",
    offset: 0x1C,
    access: Access::ReadToClear,
    reset: 0,
    doc: "Frames whose detection list was truncated since the last read; reading clears it \
          (saturates at 0xFFFFFFFF)",
    fields: &[],
};

/// Detection ring base address.
pub const DET_BUF_ADDR: Register = Register {
    name: "DET_BUF_ADDR",
    offset: 0x20,
    access: Access::ReadWrite,
    reset: 0,
    doc: "Physical DDR address of slot 0 of the detection ring (8-byte aligned; bits 2..0 read \
          as 0); write while CONTROL.RUN = 0",
    fields: &[],
};

/// Detection ring geometry.
pub const DET_BUF_CONFIG: Register = Register {
    name: "DET_BUF_CONFIG",
    offset: 0x24,
    access: Access::ReadWrite,
    reset: 0,
    doc: "Detection ring geometry: slot i starts at DET_BUF_ADDR + 4 * SLOT_WORDS * i. With \
          SLOT_WORDS < 2 or SLOTS = 0 no detections are written; write while CONTROL.RUN = 0",
    fields: &[det_buf_config::SLOT_WORDS, det_buf_config::SLOTS],
};

/// Last completed detection slot.
pub const DET_LAST: Register = Register {
    name: "DET_LAST",
    offset: 0x28,
    access: Access::ReadOnly,
    reset: 0,
    doc: "The slot completed last; updated (together with DET_FRAME) before IRQ DETECTIONS",
    fields: &[det_last::COUNT, det_last::SLOT, det_last::TRUNCATED],
};

/// Frame number of the last completed detection slot.
pub const DET_FRAME: Register = Register {
    name: "DET_FRAME",
    offset: 0x2C,
    access: Access::ReadOnly,
    reset: 0,
    doc: "FRAME_COUNT value of the frame whose detections DET_LAST describes",
    fields: &[],
};

/// Replay frame number (doorbell).
pub const REPLAY_FRAME: Register = Register {
    name: "REPLAY_FRAME",
    offset: 0x30,
    access: Access::ReadWrite,
    reset: 0,
    doc: "Replay source: after writing a frame into the frame BRAM, the HPS writes its number \
          here; the write starts processing of that frame. Reads return the last value written",
    fields: &[],
};

/// Last consumed replay frame.
pub const REPLAY_DONE: Register = Register {
    name: "REPLAY_DONE",
    offset: 0x34,
    access: Access::ReadOnly,
    reset: 0,
    doc: "Number of the last replay frame consumed (BRAM free again); IRQ REPLAY follows",
    fields: &[],
};

/// Frame number held in the frame BRAM.
pub const BRAM_FRAME: Register = Register {
    name: "BRAM_FRAME",
    offset: 0x38,
    access: Access::ReadOnly,
    reset: 0,
    doc: "Camera source: FRAME_COUNT value of the frame now in the frame BRAM; IRQ FRAME follows",
    fields: &[],
};

/// Scratch register.
pub const SCRATCH: Register = Register {
    name: "SCRATCH",
    offset: 0x3C,
    access: Access::ReadWrite,
    reset: 0,
    doc: "Free for software (bridge and bus tests); no effect on the design",
    fields: &[],
};

/// Pending interrupts (Altera PIO "data" position).
pub const IRQ_STATUS: Register = Register {
    name: "IRQ_STATUS",
    offset: 0x40,
    access: Access::ReadOnly,
    reset: 0,
    doc: "Asserted interrupt lines: IRQ_EDGE & IRQ_MASK",
    fields: &[irq::FRAME, irq::DETECTIONS, irq::REPLAY],
};

/// Interrupt mask (Altera PIO "interruptmask").
pub const IRQ_MASK: Register = Register {
    name: "IRQ_MASK",
    offset: 0x48,
    access: Access::ReadWrite,
    reset: 0,
    doc: "Interrupt enable per source (1 = enabled); Altera PIO interruptmask position",
    fields: &[irq::FRAME, irq::DETECTIONS, irq::REPLAY],
};

/// Interrupt edge capture (Altera PIO "edgecapture").
pub const IRQ_EDGE: Register = Register {
    name: "IRQ_EDGE",
    offset: 0x4C,
    access: Access::WriteOneToClear,
    reset: 0,
    doc: "Event latched per source, whatever the mask; write 1 to clear (acknowledge). Altera PIO \
          edgecapture position",
    fields: &[irq::FRAME, irq::DETECTIONS, irq::REPLAY],
};

/// Every register, in offset order.
pub const REGISTERS: &[Register] = &[
    ID,
    VERSION,
    CONTROL,
    STATUS,
    THRESHOLDS,
    FRAME_COUNT,
    DROPPED_FRAMES,
    DET_OVERFLOWS,
    DET_BUF_ADDR,
    DET_BUF_CONFIG,
    DET_LAST,
    DET_FRAME,
    REPLAY_FRAME,
    REPLAY_DONE,
    BRAM_FRAME,
    SCRATCH,
    IRQ_STATUS,
    IRQ_MASK,
    IRQ_EDGE,
];

/// The register at byte `offset`, if any.
pub fn register_at(offset: usize) -> Option<&'static Register> {
    REGISTERS.iter().find(|r| r.offset == offset)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn offsets_are_aligned_sorted_unique_and_inside_the_block() {
        for pair in REGISTERS.windows(2) {
            assert!(
                pair[0].offset < pair[1].offset,
                "{} / {}",
                pair[0].name,
                pair[1].name
            );
        }
        for r in REGISTERS {
            assert_eq!(r.offset % 4, 0, "{}", r.name);
            assert!(r.offset + 4 <= REGS_SIZE, "{}", r.name);
        }
    }

    #[test]
    fn fields_fit_and_do_not_overlap() {
        for r in REGISTERS {
            let mut used = 0u32;
            for f in r.fields {
                assert!(
                    f.width >= 1 && f.lsb + f.width <= 32,
                    "{}.{}",
                    r.name,
                    f.name
                );
                assert_eq!(used & f.mask(), 0, "{}.{} overlaps", r.name, f.name);
                used |= f.mask();
            }
            if !r.fields.is_empty() {
                assert_eq!(r.reset & !used, 0, "{} reset sets reserved bits", r.name);
            }
        }
    }

    #[test]
    fn thresholds_are_at_0x10_with_the_driver_packing() {
        assert_eq!(THRESHOLDS.offset, 0x10);
        assert_eq!(thresholds::MARKER.get(THRESHOLDS.reset), 120);
        assert_eq!(thresholds::DIFF.get(THRESHOLDS.reset), 60);
        assert_eq!(thresholds::SUN.get(THRESHOLDS.reset), 240);
        assert_eq!(THRESHOLDS.reset, 120 | 60 << 8 | 240 << 16);
    }

    #[test]
    fn field_put_get_roundtrip_and_masking() {
        let f = det_last::SLOT;
        assert_eq!(f.mask(), 0x00FF_0000);
        assert_eq!(f.max(), 255);
        let v = f.put(0xFFFF_FFFF, 0x12);
        assert_eq!(v, 0xFF12_FFFF);
        assert_eq!(f.get(v), 0x12);
        // Out-of-width bits are dropped instead of leaking into neighbours.
        assert_eq!(f.put(0, 0x1FF), 0x00FF_0000);
        assert!(det_last::TRUNCATED.is_set(0x8000_0000));
        assert!(!det_last::TRUNCATED.is_set(0x7FFF_FFFF));
    }

    #[test]
    fn irq_registers_follow_the_altera_pio_layout() {
        assert_eq!(IRQ_MASK.offset - IRQ_STATUS.offset, 0x8);
        assert_eq!(IRQ_EDGE.offset - IRQ_STATUS.offset, 0xC);
        assert_eq!(IRQ_EDGE.access, Access::WriteOneToClear);
        assert_eq!(register_at(0x4C), Some(&IRQ_EDGE));
        assert_eq!(register_at(0x44), None);
    }
}
