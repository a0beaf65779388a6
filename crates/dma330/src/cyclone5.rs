// SPDX-License-Identifier: MIT OR Apache-2.0
//! Cyclone V HPS specifics of the DMA-330: addresses, resets, security and kernel ownership.
//!
//! Facts from `platform.md` §A.2–A.4: the DMAC's secure register frame is at 0xFFE0_1000 (the
//! one Linux and HWLIB use; Linux runs secure on a standard boot, so DMAGO with ns = 0 works),
//! the controller is held in reset by `permodrst` bit 28 and each FPGA request interface
//! adapter by `per2modrst` bit n (both reset to 1), and the kernel's pl330 driver claims the
//! controller unless the device tree disables `&pdma`.

use std::path::Path;

use fpga_regs::{BusError, RegisterBus};

use crate::error::IsaError;
use crate::isa::Periph;

/// Physical base of the secure register frame (what this crate drives).
pub const SECURE_FRAME: u32 = 0xffe0_1000;
/// Physical base of the non-secure register frame.
pub const NON_SECURE_FRAME: u32 = 0xffe0_0000;
/// Physical base of the reset manager.
pub const RSTMGR_BASE: u32 = 0xffd0_5000;
/// `permodrst` offset in the reset manager; bit [`PERMODRST_DMA_BIT`] resets the DMAC.
pub const PERMODRST: usize = 0x14;
/// The DMA controller's bit in `permodrst`.
pub const PERMODRST_DMA_BIT: u32 = 28;
/// `per2modrst` offset; bit n resets the FPGA DMA request interface adapter n (0..=7).
pub const PER2MODRST: usize = 0x18;
/// Physical base of the system manager; the DMA group is at +0x70 (`ctrl`) and +0x74
/// (`persecurity`), sampled only when the DMAC leaves reset.
pub const SYSMGR_BASE: u32 = 0xffd0_8000;
/// System manager `dmagrp.ctrl` offset (chansel for request lines 4..7, manager/irq security).
pub const SYSMGR_DMA_CTRL: usize = 0x70;
/// System manager `dmagrp.persecurity` offset.
pub const SYSMGR_DMA_PERSECURITY: usize = 0x74;
/// GIC interrupt id of `dma_irq0` (events 0..=7 are 136..=143).
pub const GIC_DMA_IRQ0: u32 = 136;
/// GIC interrupt id of the abort interrupt (not listed in the mainline DTS).
pub const GIC_DMA_ABORT: u32 = 144;
/// Peripheral request numbers wired to the FPGA (4..7 only while sysmgr chansel selects FPGA).
pub const FPGA_REQUEST_LINES: std::ops::Range<u8> = 0..8;

/// The peripheral request number of FPGA DMA request line `line` (0..=7).
pub fn fpga_request_line(line: u8) -> Result<Periph, IsaError> {
    if !FPGA_REQUEST_LINES.contains(&line) {
        return Err(IsaError::OutOfRange {
            what: "fpga request line",
            value: line.into(),
            max: 7,
        });
    }
    Periph::new(line.into())
}

/// The system manager `dmagrp.ctrl` value: `can_lines` bit k (k = 0..=3) gives request line
/// 4 + k to CAN instead of the FPGA, `manager_non_secure` makes the manager thread
/// non-secure, `irq_non_secure` bit n makes event/IRQ n non-secure. All zero (the reset value)
/// is what this crate expects: FPGA lines, everything secure.
pub fn sysmgr_dma_ctrl(can_lines: u8, manager_non_secure: bool, irq_non_secure: u8) -> u32 {
    u32::from(can_lines & 0xf) | u32::from(manager_non_secure) << 4 | u32::from(irq_non_secure) << 5
}

/// Take the DMAC out of reset (clear `permodrst` bit 28) through a reset-manager window.
/// Security settings in the system manager must be written before this.
pub fn release_dmac_reset(rstmgr: &dyn RegisterBus) -> Result<(), BusError> {
    let v = rstmgr.read32(PERMODRST)?;
    rstmgr.write32(PERMODRST, v & !(1 << PERMODRST_DMA_BIT))
}

/// Release the FPGA request interface adapters in `lines` (bit n = line n, 0..=7) from reset.
/// HWLIB's DMA init never does this, so FPGA-paced transfers stall without it.
pub fn release_fpga_request_resets(rstmgr: &dyn RegisterBus, lines: u8) -> Result<(), BusError> {
    let v = rstmgr.read32(PER2MODRST)?;
    rstmgr.write32(PER2MODRST, v & !u32::from(lines))
}

/// Whether the kernel's pl330 driver has bound the DMAC, looking under `sysfs` (normally
/// `/sys`). If it has, the user-space driver must not touch the controller: disable `&pdma`
/// in the board device tree (`status = "disabled"`; the UARTs then use PIO).
pub fn kernel_owns_dmac(sysfs: &Path) -> bool {
    let dir = sysfs.join("bus/platform/drivers/dma-pl330");
    std::fs::read_dir(dir)
        .map(|entries| {
            entries
                .flatten()
                .any(|e| e.file_name().to_string_lossy().starts_with("ffe01000."))
        })
        .unwrap_or(false)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::cell::Cell;

    struct Regs([Cell<u32>; 8]);
    impl RegisterBus for Regs {
        fn len(&self) -> usize {
            32
        }
        fn read32(&self, offset: usize) -> Result<u32, BusError> {
            fpga_regs::bus::check_access(offset, 32)?;
            Ok(self.0[offset / 4].get())
        }
        fn write32(&self, offset: usize, value: u32) -> Result<(), BusError> {
            fpga_regs::bus::check_access(offset, 32)?;
            self.0[offset / 4].set(value);
            Ok(())
        }
    }

    #[test]
    fn resets_clear_only_their_bits() {
        let r = Regs(std::array::from_fn(|_| Cell::new(u32::MAX)));
        release_dmac_reset(&r).unwrap();
        assert_eq!(r.read32(PERMODRST).unwrap(), !(1 << 28));
        release_fpga_request_resets(&r, 0b0000_0101).unwrap();
        assert_eq!(r.read32(PER2MODRST).unwrap(), !0b101);
    }

    #[test]
    fn request_lines_and_sysmgr_value() {
        assert_eq!(fpga_request_line(7).unwrap().get(), 7);
        assert!(fpga_request_line(8).is_err());
        assert_eq!(sysmgr_dma_ctrl(0, false, 0), 0);
        assert_eq!(
            sysmgr_dma_ctrl(0b1000, true, 0xff),
            0b1000 | 1 << 4 | 0xff << 5
        );
    }

    #[test]
    fn kernel_ownership_from_sysfs() {
        let dir = std::env::temp_dir().join(format!("dma330-sysfs-{}", std::process::id()));
        let drv = dir.join("bus/platform/drivers/dma-pl330");
        std::fs::create_dir_all(&drv).unwrap();
        assert!(!kernel_owns_dmac(&dir));
        std::fs::create_dir_all(drv.join("ffe01000.pdma")).unwrap();
        assert!(kernel_owns_dmac(&dir));
        std::fs::remove_dir_all(&dir).unwrap();
        assert!(!kernel_owns_dmac(&dir));
    }
}
