// SPDX-License-Identifier: MIT OR Apache-2.0
//! FPGA design ID, bridges and interrupt self-injection.

use std::fs;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use fpga_regs::bridge::{check_bridge, H2F_BRIDGE_NAME, LW_BRIDGE_NAME};
use fpga_regs::{map, regmap, Fpga, MmioRegion, RegisterBus};
use uvdar_irq::IrqDevice;

use super::{Check, Paths, Platform, Status};

/// GICD_ISPENDRn: writing 1 to bit n%32 of register n/32 makes interrupt n pending.
const GICD_ISPENDR: usize = 0x200;

pub(super) fn bridges(p: Platform, paths: &Paths) -> Check {
    if !p.has_fpga() {
        return Check::new("bridges", Status::Skip, "no FPGA bridges in QEMU");
    }
    let mut seen = Vec::new();
    for name in [LW_BRIDGE_NAME, H2F_BRIDGE_NAME] {
        match check_bridge(&paths.bridges, name) {
            Ok(true) => seen.push(format!("{name} enabled")),
            Ok(false) => seen.push(format!("{name} not listed (no bridge driver)")),
            Err(e) => return Check::new("bridges", Status::Fail, error_report::chain(&e)),
        }
    }
    Check::new("bridges", Status::Pass, seen.join(", "))
}

pub(super) fn design_id(p: Platform, paths: &Paths, bridges_ok: bool) -> Check {
    const NAME: &str = "fpga-design-id";
    if !p.has_fpga() {
        return Check::new(NAME, Status::Skip, "no FPGA fabric in QEMU");
    }
    if !bridges_ok {
        return Check::new(
            NAME,
            Status::Fail,
            "not read: a bridge is disabled (see bridges)",
        );
    }
    let r = MmioRegion::open(&paths.mem, map::REGS_PHYS, regmap::REGS_SIZE)
        .map_err(|e| error_report::chain(&e))
        .and_then(|bus| Fpga::probe(bus).map_err(|e| error_report::chain(&e)))
        .map(|(_, v)| format!("design {:#010x}, version {v:?}", regmap::DESIGN_ID));
    Check::from_result(NAME, r)
}

/// The uvdar-irq node's interrupts as (name, GIC INTID), from the kernel's device tree.
pub(super) fn dt_lines(dt: &Path) -> Result<Vec<(String, u32)>, String> {
    let node = find_node(dt, b"uvdar,uvdar-irq")
        .ok_or_else(|| format!("no uvdar,uvdar-irq node under {}", dt.display()))?;
    let cells = fs::read(node.join("interrupts"))
        .map_err(|e| format!("{}: {e}", node.display(), e = error_report::chain(&e)))?;
    let names = fs::read(node.join("interrupt-names"))
        .map_err(|e| format!("{}: {e}", node.display(), e = error_report::chain(&e)))?;
    let names: Vec<String> = names
        .split(|&b| b == 0)
        .filter(|s| !s.is_empty())
        .map(|s| String::from_utf8_lossy(s).into_owned())
        .collect();
    let words: Vec<u32> = cells
        .chunks_exact(4)
        .map(|c| u32::from_be_bytes([c[0], c[1], c[2], c[3]]))
        .collect();
    if words.len() != 3 * names.len() {
        return Err(format!(
            "{} interrupt cells for {} names",
            words.len(),
            names.len()
        ));
    }
    Ok(names
        .into_iter()
        .zip(words.chunks_exact(3))
        // GIC bindings: type 0 = SPI (INTID 32 + n), 1 = PPI (INTID 16 + n).
        .map(|(n, c)| (n, if c[0] == 0 { 32 + c[1] } else { 16 + c[1] }))
        .collect())
}

fn find_node(dir: &Path, compatible: &[u8]) -> Option<PathBuf> {
    if let Ok(c) = fs::read(dir.join("compatible")) {
        if c.split(|&b| b == 0).any(|s| s == compatible) {
            return Some(dir.to_path_buf());
        }
    }
    let entries = fs::read_dir(dir).ok()?;
    entries
        .flatten()
        .filter(|e| e.file_type().is_ok_and(|t| t.is_dir()))
        .find_map(|e| find_node(&e.path(), compatible))
}

pub(super) fn interrupts(p: Platform, paths: &Paths) -> Vec<Check> {
    let fail = |d: String| vec![Check::new("irq", Status::Fail, d)];
    let lines = match dt_lines(&paths.dt) {
        Ok(l) => l,
        Err(e) => return fail(e),
    };
    let mut dev = match IrqDevice::open(&paths.irq) {
        Ok(d) => d,
        Err(e) => {
            return fail(format!(
                "{}: {e}",
                paths.irq.display(),
                e = error_report::chain(&e)
            ))
        }
    };
    let gicd = match MmioRegion::open(&paths.mem, p.gicd(), 0x1000) {
        Ok(g) => g,
        Err(e) => return fail(format!("gic distributor: {e}", e = error_report::chain(&e))),
    };
    if let Err(e) = dev.rearm_masked() {
        return fail(format!("re-arm: {e}", e = error_report::chain(&e)));
    }
    lines
        .iter()
        .map(|(name, intid)| {
            Check::from_result(format!("irq-{name}"), inject(&mut dev, &gicd, name, *intid))
        })
        .collect()
}

/// Make `intid` pending and wait for the module's record on line `name`.
fn inject(
    dev: &mut IrqDevice,
    gicd: &MmioRegion,
    name: &str,
    intid: u32,
) -> Result<String, String> {
    let line = dev.line(name).map_err(|e| error_report::chain(&e))?.index;
    // Drop records queued before (a DMA completion, an earlier injection).
    while dev
        .next_event(Some(Duration::ZERO))
        .map_err(|e| error_report::chain(&e))?
        .is_some()
    {}
    let reg = GICD_ISPENDR + 4 * (intid as usize / 32);
    let t = Instant::now();
    gicd.write32(reg, 1 << (intid % 32))
        .map_err(|e| error_report::chain(&e))?;
    let deadline = t + Duration::from_millis(500);
    loop {
        let left = deadline.saturating_duration_since(Instant::now());
        match dev
            .next_event(Some(left))
            .map_err(|e| error_report::chain(&e))?
        {
            Some(ev) if ev.line == line => {
                if ev.masked {
                    dev.enable(line)
                        .map_err(|e| format!("re-arm: {e}", e = error_report::chain(&e)))?;
                }
                return Ok(format!(
                    "INTID {intid} injected, record seqno {} after {} us",
                    ev.seqno,
                    t.elapsed().as_micros()
                ));
            }
            Some(_) => continue,
            None => return Err(format!("INTID {intid} injected, no record within 500 ms")),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dt_lines_reads_names_and_spis_from_a_kernel_style_tree() {
        let root = std::env::temp_dir().join(format!("dma-proof-dt-{}", std::process::id()));
        let node = root.join("soc").join("uvdar-irq@1c000000");
        fs::create_dir_all(&node).unwrap();
        fs::write(root.join("compatible"), b"xlnx,zynq-7000\0").unwrap();
        fs::write(node.join("compatible"), b"uvdar,uvdar-irq\0").unwrap();
        fs::write(node.join("interrupt-names"), b"frame\0dma0\0").unwrap();
        let cells: Vec<u8> = [0u32, 29, 4, 0, 14, 4]
            .iter()
            .flat_map(|w| w.to_be_bytes())
            .collect();
        fs::write(node.join("interrupts"), cells).unwrap();
        let lines = dt_lines(&root).unwrap();
        assert_eq!(lines, [("frame".to_string(), 61), ("dma0".to_string(), 46)]);
        fs::write(node.join("interrupt-names"), b"frame\0").unwrap();
        assert!(dt_lines(&root)
            .unwrap_err()
            .contains("6 interrupt cells for 1 names"));
        fs::remove_dir_all(&root).unwrap();
        assert!(dt_lines(&root).is_err());
    }
}
