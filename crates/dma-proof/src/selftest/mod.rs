// SPDX-License-Identifier: MIT OR Apache-2.0
//! Bring-up self-test of the HPS side, for `uvdar-hps selftest`: the FPGA design ID, the
//! bridges, every interrupt line by self-injection through the GIC distributor's set-pending
//! register, a DMA-330 DDR→DDR loopback with a checksum and a u-dma-buf sync round trip. The
//! camera's I²C chip ID is checked by `uvdar-hps selftest` itself, with the daemon's camera
//! driver. Checks that cannot apply on a platform are skipped with a reason.
//!
//! It lives here, next to the DMA proof, because the loopback starts the DMAC on raw physical
//! addresses (`unsafe`, confined to [`crate::sys`]) and shares the proof's hardware plumbing.
//!
//! Run it with the daemon stopped: it injects interrupts the daemon would take for real and
//! uses DMA channel 7 / event 7.

mod checks;
mod dma;

use std::path::PathBuf;

/// Where the self-test runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Platform {
    /// The DE10-Nano (Cyclone V SoC).
    Cyclone5,
    /// QEMU `-M xilinx-zynq-a9` with tests/qemu's device tree (a PL330, no FPGA).
    ZynqQemu,
    /// QEMU `-M virt` with dts/qemu's uvdar-irq node (no PL330, no FPGA).
    VirtQemu,
}

impl Platform {
    /// The name used on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Platform::Cyclone5 => "cyclone5",
            Platform::ZynqQemu => "zynq-qemu",
            Platform::VirtQemu => "virt-qemu",
        }
    }
    /// Physical base of the GIC distributor.
    pub fn gicd(self) -> u64 {
        match self {
            Platform::Cyclone5 => fpga_regs::map::GIC_DIST.base,
            Platform::ZynqQemu => 0xf8f0_1000,
            Platform::VirtQemu => 0x0800_0000,
        }
    }
    /// Physical base of the DMA-330 register frame the daemon uses, if there is one.
    pub fn dmac(self) -> Option<u64> {
        match self {
            Platform::Cyclone5 => Some(fpga_regs::map::DMA330_SECURE.base),
            Platform::ZynqQemu => Some(0xf800_3000),
            Platform::VirtQemu => None,
        }
    }
    /// Whether an FPGA (design ID, bridges, camera) is there at all.
    pub fn has_fpga(self) -> bool {
        self == Platform::Cyclone5
    }
}

/// Device paths the checks use (defaults: the board's).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Paths {
    /// The uvdar_irq char device.
    pub irq: PathBuf,
    /// Physical memory.
    pub mem: PathBuf,
    /// The u-dma-buf sysfs directory.
    pub udmabuf_attrs: PathBuf,
    /// The u-dma-buf char device.
    pub udmabuf_dev: PathBuf,
    /// The camera's I²C bus (for the camera check of `uvdar-hps selftest`).
    pub i2c: PathBuf,
    /// The camera's 7-bit I²C address (MT9V034 with its address pins low: 0x48).
    pub i2c_addr: u16,
    /// The device tree as the kernel exposes it.
    pub dt: PathBuf,
    /// The fpga-bridge class.
    pub bridges: PathBuf,
}

impl Default for Paths {
    fn default() -> Self {
        Paths {
            irq: "/dev/uvdar-irq".into(),
            mem: "/dev/mem".into(),
            udmabuf_attrs: "/sys/class/u-dma-buf/udmabuf0".into(),
            udmabuf_dev: "/dev/udmabuf0".into(),
            i2c: "/dev/i2c-1".into(),
            i2c_addr: 0x48,
            dt: "/sys/firmware/devicetree/base".into(),
            bridges: fpga_regs::bridge::SYSFS_CLASS_DIR.into(),
        }
    }
}

/// Result of one check.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Status {
    /// It worked.
    Pass,
    /// It did not.
    Fail,
    /// It does not apply here.
    Skip,
}

impl Status {
    /// `PASS`, `FAIL`, `SKIP`.
    pub fn word(self) -> &'static str {
        match self {
            Status::Pass => "PASS",
            Status::Fail => "FAIL",
            Status::Skip => "SKIP",
        }
    }
}

/// One check's name, status and what it saw (or why it was skipped).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Check {
    /// `fpga-design-id`, `bridges`, `irq-<line>`, `dma-loopback`, `udmabuf-sync` (and, from
    /// `uvdar-hps selftest`, `camera-i2c-id`).
    pub name: String,
    /// The status.
    pub status: Status,
    /// Details or the reason.
    pub detail: String,
}

impl Check {
    /// A check with its status and detail.
    pub fn new(name: impl Into<String>, status: Status, detail: impl Into<String>) -> Self {
        Check {
            name: name.into(),
            status,
            detail: detail.into(),
        }
    }
    /// A pass or a fail from a result.
    pub fn from_result(name: impl Into<String>, r: Result<String, String>) -> Self {
        match r {
            Ok(d) => Check::new(name, Status::Pass, d),
            Err(d) => Check::new(name, Status::Fail, d),
        }
    }
    /// `PASS name: detail`.
    pub fn line(&self) -> String {
        format!("{} {}: {}", self.status.word(), self.name, self.detail)
    }
}

/// Run every check for `platform`, in order.
pub fn run_all(platform: Platform, paths: &Paths) -> Vec<Check> {
    let mut out = Vec::new();
    let bridges = checks::bridges(platform, paths);
    let bridges_ok = bridges.status != Status::Fail;
    out.push(bridges);
    out.push(checks::design_id(platform, paths, bridges_ok));
    out.extend(checks::interrupts(platform, paths));
    out.push(dma::loopback(platform, paths));
    out.push(dma::udmabuf_sync(platform, paths));
    out
}

/// FNV-1a over `bytes` (the loopback's checksum).
pub fn fnv1a(bytes: &[u8]) -> u32 {
    bytes.iter().fold(0x811c_9dc5, |h, &b| {
        (h ^ u32::from(b)).wrapping_mul(0x0100_0193)
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fnv1a_matches_the_published_vectors() {
        assert_eq!(fnv1a(b""), 0x811c_9dc5);
        assert_eq!(fnv1a(b"a"), 0xe40c_292c);
        assert_eq!(fnv1a(b"foobar"), 0xbf9c_f968);
    }

    #[test]
    fn platforms_know_their_gic_and_dmac() {
        assert_eq!(Platform::Cyclone5.gicd(), 0xfffe_d000);
        assert_eq!(Platform::Cyclone5.dmac(), Some(0xffe0_1000));
        assert_eq!(Platform::VirtQemu.dmac(), None);
        assert!(!Platform::ZynqQemu.has_fpga());
    }

    #[test]
    fn check_lines_have_the_contract_format() {
        let c = Check::new("dma-loopback", Status::Skip, "no dma-330 on virt");
        assert_eq!(c.line(), "SKIP dma-loopback: no dma-330 on virt");
    }
}
