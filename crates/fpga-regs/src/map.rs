// SPDX-License-Identifier: MIT OR Apache-2.0
//! Physical memory map of the Cyclone V HPS as far as the UVDAR software uses it.
//!
//! Addresses are MPU physical addresses (what `/dev/mem` and the twin's `DEVROOT/mem` are indexed
//! by). Sources: `shared/docs/platform.md` §A.1 (Cyclone V TRM "MPU Address Space", HWLIB
//! `hps.h`, Linux `socfpga.dtsi`), §A.2 (interrupts), §A.4 (reset/system manager), §C (u-dma-buf).

/// A physical address window.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Window {
    /// Short identifier (used in generated names: `UVDAR_<NAME>_BASE`).
    pub name: &'static str,
    /// Physical base address.
    pub base: u64,
    /// Size in bytes.
    pub size: u64,
    /// What lives there.
    pub doc: &'static str,
}

impl Window {
    /// One past the last address.
    pub const fn end(&self) -> u64 {
        self.base + self.size
    }

    /// Whether `[addr, addr + len)` lies inside the window.
    pub const fn contains(&self, addr: u64, len: u64) -> bool {
        addr >= self.base && len <= self.size && addr - self.base <= self.size - len
    }
}

/// Width of a camera frame in pixels (MT9V034-class sensor, as upstream UVDAR).
pub const FRAME_WIDTH: usize = 752;
/// Height of a camera frame in pixels.
pub const FRAME_HEIGHT: usize = 480;
/// Bytes of one 8-bit grey frame.
pub const FRAME_BYTES: usize = FRAME_WIDTH * FRAME_HEIGHT;

/// Lightweight HPS-to-FPGA bridge data window (TRM; HWLIB `ALT_LWFPGASLVS_OFST`). Holds the
/// UVDAR register block at [`crate::regmap::REGS_OFFSET`].
pub const LW_BRIDGE: Window = Window {
    name: "LW_BRIDGE",
    base: 0xFF20_0000,
    size: 0x20_0000,
    doc: "lightweight HPS-to-FPGA bridge (32-bit); UVDAR register block at +0x0",
};

/// HPS-to-FPGA bridge data window (TRM; visible when `remap.hps2fpga` is set). 960 MiB.
pub const H2F_BRIDGE: Window = Window {
    name: "H2F_BRIDGE",
    base: 0xC000_0000,
    size: 0x3C00_0000,
    doc: "HPS-to-FPGA bridge (up to 128-bit); frame BRAM at +0x0",
};

/// The FPGA's frame block RAM behind the H2F bridge: one 752×480 8-bit frame, row-major,
/// row stride 752. The DMA-330 copies it to the DDR frame ring (camera source) or from DDR into
/// it (replay source).
pub const FRAME_BRAM: Window = Window {
    name: "FRAME_BRAM",
    base: 0xC000_0000,
    size: FRAME_BYTES as u64,
    doc: "FPGA frame block RAM: one 752x480 8-bit frame, row-major",
};

/// DMA-330 non-secure register frame (HWLIB `ALT_DMANONSECURE_OFST`).
pub const DMA330_NONSECURE: Window = Window {
    name: "DMA330_NONSECURE",
    base: 0xFFE0_0000,
    size: 0x1000,
    doc: "DMA-330 non-secure register frame",
};

/// DMA-330 secure register frame (HWLIB `ALT_DMASECURE_OFST`; the one Linux's DTS uses and the
/// one a Linux in the Secure world, the standard Cyclone V boot, must use).
pub const DMA330_SECURE: Window = Window {
    name: "DMA330_SECURE",
    base: 0xFFE0_1000,
    size: 0x1000,
    doc: "DMA-330 secure register frame (used by UVDAR)",
};

/// L3 interconnect GPV; the write-only remap register is at offset 0.
pub const L3_REGS: Window = Window {
    name: "L3_REGS",
    base: 0xFF80_0000,
    size: 0x1000,
    doc: "L3 interconnect GPV; remap register (write-only) at +0x0",
};

/// Reset manager (HWLIB `ALT_RSTMGR_OFST`).
pub const RSTMGR: Window = Window {
    name: "RSTMGR",
    base: 0xFFD0_5000,
    size: 0x100,
    doc: "reset manager",
};

/// System manager (HWLIB `ALT_SYSMGR_OFST`), 16 KiB.
pub const SYSMGR: Window = Window {
    name: "SYSMGR",
    base: 0xFFD0_8000,
    size: 0x4000,
    doc: "system manager",
};

/// GIC distributor (`socfpga.dtsi` `interrupt-controller@fffed000`).
pub const GIC_DIST: Window = Window {
    name: "GIC_DIST",
    base: 0xFFFE_D000,
    size: 0x1000,
    doc: "GIC distributor",
};

/// GIC CPU interface.
pub const GIC_CPU: Window = Window {
    name: "GIC_CPU",
    base: 0xFFFE_C100,
    size: 0x100,
    doc: "GIC CPU interface",
};

/// Default u-dma-buf region in DDR (frame ring, detection slots, DMA microcode). The real
/// address comes from u-dma-buf's `phys_addr` attribute; this is the twin's and the DTS default.
pub const UDMABUF_DEFAULT: Window = Window {
    name: "UDMABUF_DEFAULT",
    base: 0x3000_0000,
    size: 32 << 20,
    doc: "default u-dma-buf region in DDR (read phys_addr/size from sysfs on the board)",
};

/// Every window, for generated documentation.
pub const WINDOWS: &[Window] = &[
    LW_BRIDGE,
    H2F_BRIDGE,
    FRAME_BRAM,
    DMA330_NONSECURE,
    DMA330_SECURE,
    L3_REGS,
    RSTMGR,
    SYSMGR,
    GIC_DIST,
    GIC_CPU,
    UDMABUF_DEFAULT,
];

/// Physical address of the UVDAR register block.
pub const REGS_PHYS: u64 = LW_BRIDGE.base + crate::regmap::REGS_OFFSET as u64;

/// Reset manager `permodrst` offset; bit 28 holds the DMA controller in reset.
pub const RSTMGR_PERMODRST: usize = 0x14;
/// `permodrst` bit of the DMA controller.
pub const RSTMGR_PERMODRST_DMA_BIT: u32 = 28;
/// Reset manager `per2modrst` offset; bit n holds FPGA DMA request interface n in reset.
pub const RSTMGR_PER2MODRST: usize = 0x18;
/// Reset manager `brgmodrst` offset; bit 0 hps2fpga, bit 1 lwhps2fpga, bit 2 fpga2hps.
pub const RSTMGR_BRGMODRST: usize = 0x1C;
/// System manager DMA group `ctrl` offset (chansel, mgrnonsecure, irqnonsecure).
pub const SYSMGR_DMA_CTRL: usize = 0x70;
/// System manager DMA group `persecurity` offset.
pub const SYSMGR_DMA_PERSECURITY: usize = 0x74;
/// L3 remap bit making the H2F bridge visible.
pub const L3_REMAP_H2F_BIT: u32 = 3;
/// L3 remap bit making the LW H2F bridge visible.
pub const L3_REMAP_LWH2F_BIT: u32 = 4;

/// GIC SPI number of `f2h_irq0[0]`; the UVDAR interrupt source with bit n of
/// [`crate::regmap::IRQ_EDGE`] is SPI `F2H_IRQ0_SPI + n` (GIC ID = SPI + 32).
pub const F2H_IRQ0_SPI: u32 = 40;
/// GIC SPI number of DMA-330 `dma_irq0` (events 0..7 are SPIs 104..111).
pub const DMA_IRQ0_SPI: u32 = 104;
/// GIC SPI number of DMA-330 `dma_irq_abort`.
pub const DMA_ABORT_SPI: u32 = 112;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn register_block_and_bram_fit_their_bridges() {
        assert!(LW_BRIDGE.contains(REGS_PHYS, crate::regmap::REGS_SIZE as u64));
        assert!(H2F_BRIDGE.contains(FRAME_BRAM.base, FRAME_BRAM.size));
        assert_eq!(FRAME_BRAM.size, 360_960);
        assert_eq!(LW_BRIDGE.end(), 0xFF40_0000);
    }

    #[test]
    fn contains_rejects_overhang_and_does_not_overflow() {
        assert!(DMA330_SECURE.contains(0xFFE0_1000, 0x1000));
        assert!(!DMA330_SECURE.contains(0xFFE0_1004, 0x1000));
        assert!(!DMA330_SECURE.contains(0xFFE0_0FFC, 4));
        assert!(!DMA330_SECURE.contains(u64::MAX, 2));
        assert!(!DMA330_SECURE.contains(0xFFE0_1000, u64::MAX));
    }
}
