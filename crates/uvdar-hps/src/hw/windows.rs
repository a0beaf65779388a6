// SPDX-License-Identifier: MIT OR Apache-2.0
//! Where the register windows and the frame BRAM are mapped from.
//!
//! By default (`[device] access = "kmod"`) every mapping goes through the uvdar_irq module's
//! windows: the device tree's `reg` entries of the `uvdar-irq` node (`fpga`, `dmac`, `bram`),
//! which the module reports with `UVDAR_IRQ_IOC_WINDOW_INFO` and lets an opener mmap() at the
//! window's offset, refusing anything outside them. The twin announces the same windows in its
//! socket protocol, and [`PhysMapper`] applies the same rule to its `DEVROOT/mem`: a mapping
//! that no declared window holds fails before mmap(), on the twin as on the board.
//!
//! `/dev/mem` is used only when the configuration asks for it (`access = "devmem"`, the
//! bring-up fallback): the daemon then logs a warning and `status` reports
//! `mem_access: "devmem"`.

use std::path::{Path, PathBuf};

use fpga_regs::MmioRegion;
use uvdar_irq::Window;

use crate::daemon::backend::BackendError;

/// How physical windows are mapped.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum PhysMapper {
    /// Through the module's (or the twin's) declared windows of the file at `path`.
    Windows {
        /// `/dev/uvdar-irq`, or the twin's `DEVROOT/mem`.
        path: PathBuf,
        /// The declared windows.
        windows: Vec<Window>,
    },
    /// `/dev/mem` (or another file indexed by physical address), anywhere.
    DevMem(PathBuf),
}

impl PhysMapper {
    /// The name `status` reports: `kmod` or `devmem`.
    pub fn access_name(&self) -> &'static str {
        match self {
            PhysMapper::Windows { .. } => "kmod",
            PhysMapper::DevMem(_) => "devmem",
        }
    }

    /// The file mappings are made from.
    pub fn path(&self) -> &Path {
        match self {
            PhysMapper::Windows { path, .. } | PhysMapper::DevMem(path) => path,
        }
    }

    /// The declared window holding `[phys, phys + len)`, if windows are used.
    pub fn window_of(&self, phys: u64, len: usize) -> Option<&Window> {
        match self {
            PhysMapper::Windows { windows, .. } => {
                windows.iter().find(|w| w.contains(phys, len as u64))
            }
            PhysMapper::DevMem(_) => None,
        }
    }

    /// Map `len` bytes at physical `phys` (uncached), for `what` (named in errors).
    pub fn map(
        &self,
        what: &'static str,
        phys: u64,
        len: usize,
    ) -> Result<MmioRegion, BackendError> {
        let (path, offset) = match self {
            PhysMapper::DevMem(path) => (path, phys),
            PhysMapper::Windows { path, windows } => {
                let w = self
                    .window_of(phys, len)
                    .ok_or_else(|| BackendError::OutsideWindows {
                        what,
                        phys,
                        len: len as u64,
                        device: path.display().to_string(),
                        windows: describe(windows),
                    })?;
                (path, w.mmap_offset + (phys - w.phys))
            }
        };
        MmioRegion::open(path, offset, len).map_err(|e| BackendError::Open {
            path: path.display().to_string(),
            reason: format!("{what}: {e}", e = crate::error::chain(&e)),
        })
    }
}

/// `name phys+size` of each window, for messages.
pub fn describe(windows: &[Window]) -> String {
    if windows.is_empty() {
        return "none declared".into();
    }
    windows
        .iter()
        .map(|w| format!("{} {:#x}+{:#x}", w.name, w.phys, w.size))
        .collect::<Vec<_>>()
        .join(", ")
}

#[cfg(test)]
mod tests {
    use super::*;

    fn win(name: &str, phys: u64, size: u64) -> Window {
        Window {
            index: 0,
            name: name.into(),
            phys,
            size,
            mmap_offset: phys,
        }
    }

    #[test]
    fn a_mapping_outside_every_declared_window_is_refused_before_mmap() {
        let m = PhysMapper::Windows {
            path: "/nonexistent/uvdar-irq".into(),
            windows: vec![win("dmac", 0xFFE0_1000, 0x1000)],
        };
        assert!(m.window_of(0xFFE0_1000, 0x1000).is_some());
        match m.map("the DMA-330 non-secure frame", 0xFFE0_0000, 0x1000) {
            Err(BackendError::OutsideWindows { phys, windows, .. }) => {
                assert_eq!(phys, 0xFFE0_0000);
                assert_eq!(windows, "dmac 0xffe01000+0x1000");
            }
            other => panic!("expected OutsideWindows, got {other:?}"),
        }
        // Inside a window the mapping is attempted (and fails here on the missing file).
        assert!(matches!(
            m.map("dmac", 0xFFE0_1000, 0x1000),
            Err(BackendError::Open { .. })
        ));
        assert_eq!(m.access_name(), "kmod");
        assert_eq!(
            PhysMapper::DevMem("/dev/mem".into()).access_name(),
            "devmem"
        );
    }
}
