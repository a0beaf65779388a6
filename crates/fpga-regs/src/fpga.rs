// SPDX-License-Identifier: MIT OR Apache-2.0
//! Typed access to the UVDAR register block over any [`RegisterBus`].
//!
//! Access types are enforced by the method set: read-only registers have only getters,
//! write-one-to-clear registers are cleared with [`Fpga::ack_irq`] (never read-modify-written),
//! and the read-to-clear counter is read through `&mut self` because reading changes it.

use crate::bus::{BusError, RegisterBus};
use crate::regmap::{self, Register};
use crate::thresholds::Thresholds;
use crate::values::{Control, DetBufConfig, DetLast, IrqSet, Status, Version};

/// Errors of the register block.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum FpgaError {
    /// A register access failed.
    #[error("fpga register access failed")]
    Bus {
        /// The bus error.
        #[from]
        source: BusError,
    },
    /// The window handed to [`Fpga::new`] is smaller than the register block.
    ///
    /// The mapping was created with the wrong length; map [`regmap::REGS_SIZE`] bytes at
    /// [`crate::map::REGS_PHYS`].
    #[error("register window of {len:#x} bytes is smaller than the {needed:#x}-byte block")]
    WindowTooSmall {
        /// Length of the window.
        len: usize,
        /// Bytes needed.
        needed: usize,
    },
    /// The ID register does not hold the UVDAR design identifier.
    ///
    /// Usually the UVDAR bitstream is not loaded (another design, or none), or the lightweight
    /// HPS-to-FPGA bridge is held in reset / not remapped, so reads return 0 or garbage. Load
    /// the bitstream and enable the `lwhps2fpga` bridge (U-Boot `bridge enable`, or the DT
    /// overlay), then retry.
    #[error(
        "unknown fpga design id {id:#010x} (expected {expected:#010x}); is the uvdar bitstream \
         loaded and the lwhps2fpga bridge enabled"
    )]
    UnknownDesign {
        /// The value read.
        id: u32,
        /// [`regmap::DESIGN_ID`].
        expected: u32,
    },
    /// The design is UVDAR but its register interface has an incompatible major version.
    ///
    /// Update the software or the bitstream so both speak the same major version.
    #[error("fpga register interface version {found} is not supported (this software speaks {supported_major}.x)")]
    UnsupportedVersion {
        /// Version read.
        found: Version,
        /// [`regmap::VERSION_MAJOR`].
        supported_major: u16,
    },
    /// The detection ring geometry cannot be used by the FPGA.
    #[error("detection ring of {slots} slots x {slot_words} words is unusable (need >= 1 slot of >= 2 words)")]
    BadDetBuffer {
        /// Words per slot requested.
        slot_words: u16,
        /// Slots requested.
        slots: u8,
    },
    /// The detection ring base address is not 8-byte aligned.
    #[error("detection ring address {addr:#010x} is not 8-byte aligned")]
    MisalignedDetBuffer {
        /// The address requested.
        addr: u32,
    },
}

/// The UVDAR register block.
#[derive(Debug)]
pub struct Fpga<B> {
    bus: B,
}

impl<B: RegisterBus> Fpga<B> {
    /// Wrap a bus whose offset 0 is the block base. Does not touch the hardware.
    pub fn new(bus: B) -> Result<Self, FpgaError> {
        if bus.len() < regmap::REGS_SIZE {
            return Err(FpgaError::WindowTooSmall {
                len: bus.len(),
                needed: regmap::REGS_SIZE,
            });
        }
        Ok(Self { bus })
    }

    /// [`Fpga::new`] followed by [`Fpga::check_design`]: what the daemon does at start-up.
    pub fn probe(bus: B) -> Result<(Self, Version), FpgaError> {
        let fpga = Self::new(bus)?;
        let version = fpga.check_design()?;
        Ok((fpga, version))
    }

    /// The underlying bus.
    pub fn bus(&self) -> &B {
        &self.bus
    }

    /// Give the bus back.
    pub fn into_bus(self) -> B {
        self.bus
    }

    fn read(&self, reg: Register) -> Result<u32, FpgaError> {
        Ok(self.bus.read32(reg.offset)?)
    }

    fn write(&self, reg: Register, value: u32) -> Result<(), FpgaError> {
        debug_assert!(matches!(
            reg.access,
            regmap::Access::ReadWrite | regmap::Access::WriteOneToClear
        ));
        Ok(self.bus.write32(reg.offset, value)?)
    }

    /// Raw ID register.
    pub fn design_id(&self) -> Result<u32, FpgaError> {
        self.read(regmap::ID)
    }

    /// Register-interface version.
    pub fn version(&self) -> Result<Version, FpgaError> {
        Ok(Version::from_bits(self.read(regmap::VERSION)?))
    }

    /// Refuse a bitstream this software does not know: the ID must be [`regmap::DESIGN_ID`] and
    /// the major version [`regmap::VERSION_MAJOR`] (any minor is accepted).
    pub fn check_design(&self) -> Result<Version, FpgaError> {
        let id = self.design_id()?;
        if id != regmap::DESIGN_ID {
            return Err(FpgaError::UnknownDesign {
                id,
                expected: regmap::DESIGN_ID,
            });
        }
        let found = self.version()?;
        if found.major != regmap::VERSION_MAJOR {
            return Err(FpgaError::UnsupportedVersion {
                found,
                supported_major: regmap::VERSION_MAJOR,
            });
        }
        Ok(found)
    }

    /// Current control value.
    pub fn control(&self) -> Result<Control, FpgaError> {
        Ok(Control::from_bits(self.read(regmap::CONTROL)?))
    }

    /// Write the control register.
    pub fn set_control(&self, control: Control) -> Result<(), FpgaError> {
        self.write(regmap::CONTROL, control.to_bits())
    }

    /// Pipeline status.
    pub fn status(&self) -> Result<Status, FpgaError> {
        Ok(Status::from_bits(self.read(regmap::STATUS)?))
    }

    /// FAST thresholds.
    pub fn thresholds(&self) -> Result<Thresholds, FpgaError> {
        Ok(Thresholds::from_bits(self.read(regmap::THRESHOLDS)?))
    }

    /// Set the FAST thresholds (effective from the next frame).
    pub fn set_thresholds(&self, t: Thresholds) -> Result<(), FpgaError> {
        self.write(regmap::THRESHOLDS, t.to_bits())
    }

    /// Frames processed since the pipeline started.
    pub fn frame_count(&self) -> Result<u32, FpgaError> {
        self.read(regmap::FRAME_COUNT)
    }

    /// Frames dropped since the pipeline started.
    pub fn dropped_frames(&self) -> Result<u32, FpgaError> {
        self.read(regmap::DROPPED_FRAMES)
    }

    /// Frames with truncated detection lists since the last call. Reading clears the counter,
    /// hence `&mut self`.
    pub fn take_det_overflows(&mut self) -> Result<u32, FpgaError> {
        self.read(regmap::DET_OVERFLOWS)
    }

    /// Program the detection ring (do it while stopped).
    pub fn set_det_buffer(&self, addr: u32, config: DetBufConfig) -> Result<(), FpgaError> {
        if addr % 8 != 0 {
            return Err(FpgaError::MisalignedDetBuffer { addr });
        }
        if !config.is_usable() {
            return Err(FpgaError::BadDetBuffer {
                slot_words: config.slot_words,
                slots: config.slots,
            });
        }
        self.write(regmap::DET_BUF_ADDR, addr)?;
        self.write(regmap::DET_BUF_CONFIG, config.to_bits())
    }

    /// The programmed detection ring: base address and geometry.
    pub fn det_buffer(&self) -> Result<(u32, DetBufConfig), FpgaError> {
        let addr = self.read(regmap::DET_BUF_ADDR)?;
        Ok((
            addr,
            DetBufConfig::from_bits(self.read(regmap::DET_BUF_CONFIG)?),
        ))
    }

    /// The slot completed last and the frame number it belongs to.
    pub fn det_last(&self) -> Result<(DetLast, u32), FpgaError> {
        let last = DetLast::from_bits(self.read(regmap::DET_LAST)?);
        Ok((last, self.read(regmap::DET_FRAME)?))
    }

    /// Replay: announce that frame `number` is in the frame BRAM and start processing it.
    pub fn submit_replay_frame(&self, number: u32) -> Result<(), FpgaError> {
        self.write(regmap::REPLAY_FRAME, number)
    }

    /// Replay: number of the last replay frame consumed.
    pub fn replay_done(&self) -> Result<u32, FpgaError> {
        self.read(regmap::REPLAY_DONE)
    }

    /// Camera: number of the frame held in the frame BRAM.
    pub fn bram_frame(&self) -> Result<u32, FpgaError> {
        self.read(regmap::BRAM_FRAME)
    }

    /// Scratch register.
    pub fn scratch(&self) -> Result<u32, FpgaError> {
        self.read(regmap::SCRATCH)
    }

    /// Write the scratch register.
    pub fn set_scratch(&self, value: u32) -> Result<(), FpgaError> {
        self.write(regmap::SCRATCH, value)
    }

    /// Asserted interrupt lines (latched and enabled).
    pub fn irq_status(&self) -> Result<IrqSet, FpgaError> {
        Ok(IrqSet::from_bits(self.read(regmap::IRQ_STATUS)?))
    }

    /// Enabled interrupt sources.
    pub fn irq_mask(&self) -> Result<IrqSet, FpgaError> {
        Ok(IrqSet::from_bits(self.read(regmap::IRQ_MASK)?))
    }

    /// Enable exactly the sources in `mask`.
    pub fn set_irq_mask(&self, mask: IrqSet) -> Result<(), FpgaError> {
        self.write(regmap::IRQ_MASK, mask.bits())
    }

    /// Latched events, whatever the mask.
    pub fn irq_pending(&self) -> Result<IrqSet, FpgaError> {
        Ok(IrqSet::from_bits(self.read(regmap::IRQ_EDGE)?))
    }

    /// Acknowledge the events in `which` (write-1-to-clear; other latched events stay).
    pub fn ack_irq(&self, which: IrqSet) -> Result<(), FpgaError> {
        self.write(regmap::IRQ_EDGE, which.bits())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bus::check_access;
    use std::cell::RefCell;

    /// A minimal plain-memory bus; the side-effect-modelling fakes live in `testing`.
    #[derive(Debug)]
    struct Mem(RefCell<Vec<u32>>);
    impl RegisterBus for Mem {
        fn len(&self) -> usize {
            self.0.borrow().len() * 4
        }
        fn read32(&self, offset: usize) -> Result<u32, BusError> {
            check_access(offset, self.len())?;
            Ok(self.0.borrow()[offset / 4])
        }
        fn write32(&self, offset: usize, value: u32) -> Result<(), BusError> {
            check_access(offset, self.len())?;
            self.0.borrow_mut()[offset / 4] = value;
            Ok(())
        }
    }

    fn mem() -> Mem {
        let m = Mem(RefCell::new(vec![0; regmap::REGS_SIZE / 4]));
        for r in regmap::REGISTERS {
            m.0.borrow_mut()[r.offset / 4] = r.reset;
        }
        m
    }

    #[test]
    fn probe_accepts_the_known_design_and_newer_minors() {
        let m = mem();
        assert_eq!(Fpga::probe(&m).unwrap().1, Version { major: 1, minor: 0 });
        m.write32(regmap::VERSION.offset, 0x0001_0007).unwrap();
        assert_eq!(Fpga::probe(&m).unwrap().1, Version { major: 1, minor: 7 });
    }

    #[test]
    fn probe_refuses_unknown_ids_and_majors() {
        let m = mem();
        m.write32(regmap::ID.offset, 0).unwrap();
        let e = Fpga::probe(&m).unwrap_err();
        assert_eq!(
            e,
            FpgaError::UnknownDesign {
                id: 0,
                expected: regmap::DESIGN_ID
            }
        );
        assert!(e.to_string().contains("lwhps2fpga bridge"), "{e}");
        m.write32(regmap::ID.offset, regmap::DESIGN_ID).unwrap();
        m.write32(regmap::VERSION.offset, 0x0002_0000).unwrap();
        assert!(matches!(
            Fpga::probe(&m),
            Err(FpgaError::UnsupportedVersion {
                found: Version { major: 2, minor: 0 },
                ..
            })
        ));
    }

    #[test]
    fn small_window_and_bad_ring_are_rejected() {
        let m = Mem(RefCell::new(vec![0; 4]));
        assert_eq!(
            Fpga::new(&m).unwrap_err(),
            FpgaError::WindowTooSmall {
                len: 16,
                needed: regmap::REGS_SIZE
            }
        );
        let m = mem();
        let f = Fpga::new(&m).unwrap();
        let cfg = DetBufConfig {
            slot_words: 1,
            slots: 2,
        };
        assert!(matches!(
            f.set_det_buffer(0, cfg),
            Err(FpgaError::BadDetBuffer { .. })
        ));
        let cfg = DetBufConfig {
            slot_words: 64,
            slots: 2,
        };
        assert_eq!(
            f.set_det_buffer(0x3000_0004, cfg),
            Err(FpgaError::MisalignedDetBuffer { addr: 0x3000_0004 })
        );
        f.set_det_buffer(0x3010_0000, cfg).unwrap();
        assert_eq!(f.det_buffer().unwrap(), (0x3010_0000, cfg));
    }

    #[test]
    fn typed_setters_hit_the_right_offsets() {
        let m = mem();
        let f = Fpga::new(&m).unwrap();
        f.set_thresholds(Thresholds {
            marker: 1,
            diff: 2,
            sun: 3,
        })
        .unwrap();
        assert_eq!(m.read32(0x10).unwrap(), 0x0003_0201);
        f.set_control(Control {
            run: true,
            ..Control::default()
        })
        .unwrap();
        assert_eq!(m.read32(regmap::CONTROL.offset).unwrap(), 1);
        f.set_irq_mask(IrqSet::DETECTIONS).unwrap();
        assert_eq!(m.read32(regmap::IRQ_MASK.offset).unwrap(), 0b010);
        f.submit_replay_frame(42).unwrap();
        assert_eq!(m.read32(regmap::REPLAY_FRAME.offset).unwrap(), 42);
    }
}
