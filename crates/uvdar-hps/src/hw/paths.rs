// SPDX-License-Identifier: MIT OR Apache-2.0
//! Where the hardware backend finds its devices: the board's nodes or a twin devroot.

use std::path::{Path, PathBuf};
use std::time::Duration;

use super::udmabuf::UdmabufMap;
use crate::config::{MemAccess, UdmabufAccess};

/// Where the backend finds its devices.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct DevicePaths {
    /// Interrupt endpoint: the char device, or the twin's socket.
    pub irq: PathBuf,
    /// The file the declared windows are mapped from: the module's char device on the board
    /// (the same node as `irq`), `DEVROOT/mem` on the twin.
    pub windows: PathBuf,
    /// How the register windows, the BRAM and the DMAC are mapped.
    pub access: MemAccess,
    /// Physical memory, for `access = devmem` only.
    pub mem: PathBuf,
    /// How the u-dma-buf is mapped and synced.
    pub udmabuf: UdmabufMap,
    /// u-dma-buf attribute directory (`phys_addr`, `size`, `sync_*`).
    pub udmabuf_attrs: PathBuf,
    /// The camera's I²C bus: the i2c-dev node, or the twin's socket.
    pub i2c: PathBuf,
    /// True on the twin (the name reported by `status`).
    pub twin: bool,
    /// Deadline of one frame copy.
    pub dma_timeout: Duration,
}

impl DevicePaths {
    /// The board's devices as configured.
    pub fn board(c: &crate::config::DeviceConfig) -> Self {
        Self {
            irq: c.irq.clone(),
            windows: c.irq.clone(),
            access: c.access,
            mem: c.mem.clone(),
            udmabuf: match c.udmabuf_access {
                UdmabufAccess::Device => UdmabufMap::Device(Path::new("/dev").join(&c.udmabuf)),
                UdmabufAccess::Mem => UdmabufMap::DevMem(c.mem.clone()),
            },
            udmabuf_attrs: Path::new("/sys/class/u-dma-buf").join(&c.udmabuf),
            i2c: c.i2c.clone(),
            twin: false,
            dma_timeout: Duration::from_millis(c.dma_timeout_ms),
        }
    }

    /// A twin devroot's files. The u-dma-buf is `DEVROOT/mem` mapped cached at `phys_addr`:
    /// the twin's DMA writes land there, and its syncs take the board's path (ioctl → `ENOTTY`
    /// → attribute file), so only the map offset differs from `/dev/udmabuf0`.
    pub fn devroot(root: &Path) -> Self {
        Self {
            irq: root.join("uvdar-irq.sock"),
            windows: root.join("mem"),
            access: MemAccess::Kmod,
            mem: root.join("mem"),
            udmabuf: UdmabufMap::PhysFile(root.join("mem")),
            udmabuf_attrs: root.join("udmabuf0"),
            i2c: root.join("i2c-1.sock"),
            twin: true,
            dma_timeout: Duration::from_millis(
                crate::config::DeviceConfig::default().dma_timeout_ms,
            ),
        }
    }

    /// Apply the `[device]` settings that also hold on the twin (`access`, `dma_timeout_ms`).
    pub fn with_settings(mut self, c: &crate::config::DeviceConfig) -> Self {
        self.access = c.access;
        self.dma_timeout = Duration::from_millis(c.dma_timeout_ms);
        self
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::DeviceConfig;

    #[test]
    fn the_board_maps_the_udmabuf_node_unless_the_mem_fallback_is_chosen() {
        let mut c = DeviceConfig::default();
        let p = DevicePaths::board(&c);
        assert_eq!(p.udmabuf, UdmabufMap::Device("/dev/udmabuf0".into()));
        assert_eq!(p.udmabuf_attrs, Path::new("/sys/class/u-dma-buf/udmabuf0"));
        c.udmabuf_access = UdmabufAccess::Mem;
        assert_eq!(
            DevicePaths::board(&c).udmabuf,
            UdmabufMap::DevMem("/dev/mem".into())
        );
        assert_eq!(p.windows, Path::new("/dev/uvdar-irq"));
        assert_eq!(p.access, MemAccess::Kmod, "no /dev/mem unless configured");
        let t = DevicePaths::devroot(Path::new("/tmp/dr"));
        assert_eq!(t.udmabuf, UdmabufMap::PhysFile("/tmp/dr/mem".into()));
        assert_eq!(t.access, MemAccess::Kmod);
    }
}
