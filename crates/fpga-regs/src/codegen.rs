// SPDX-License-Identifier: MIT OR Apache-2.0
//! Emit the C header and the Markdown reference from [`crate::regmap`] and [`crate::map`].
//!
//! The outputs are committed (`kmod/include/uvdar_fpga_regs.h`, `docs/register-map.md`) so FPGA
//! and kernel developers need no Rust toolchain; the `generated` integration test fails when they
//! are stale. Regenerate with `cargo run -p fpga-regs --bin fpga-regs-gen -- --write` (or run the
//! test with `UVDAR_REGEN=1`).

use std::fmt::Write as _;

use crate::detection;
use crate::map::{self, WINDOWS};
use crate::regmap::{self, Register, REGISTERS};

/// Path of the C header relative to the repository root.
pub const HEADER_PATH: &str = "kmod/include/uvdar_fpga_regs.h";
/// Path of the Markdown reference relative to the repository root.
pub const MARKDOWN_PATH: &str = "docs/register-map.md";

const REGEN: &str = "cargo run -p fpga-regs --bin fpga-regs-gen -- --write";

/// The C header.
pub fn c_header() -> String {
    let mut s = String::new();
    let p = |s: &mut String, name: &str, value: String| {
        let _ = writeln!(s, "#define {name:<40} {value}");
    };
    s.push_str("/* SPDX-License-Identifier: GPL-2.0 OR MIT */\n");
    let _ = writeln!(
        s,
        "/*\n * UVDAR FPGA register map, as seen from the HPS.\n *"
    );
    let _ = writeln!(
        s,
        " * GENERATED from crates/fpga-regs/src/regmap.rs -- do not edit."
    );
    let _ = writeln!(s, " * Regenerate: {REGEN}\n */");
    s.push_str("#ifndef _UVDAR_FPGA_REGS_H\n#define _UVDAR_FPGA_REGS_H\n\n");
    s.push_str("/* Physical address windows (MPU view). */\n");
    for w in WINDOWS {
        let _ = writeln!(s, "/* {}: {} */", w.name, w.doc);
        p(
            &mut s,
            &format!("UVDAR_{}_BASE", w.name),
            format!("0x{:08x}U", w.base),
        );
        p(
            &mut s,
            &format!("UVDAR_{}_SIZE", w.name),
            format!("0x{:08x}U", w.size),
        );
    }
    s.push_str("\n/* Frame geometry (8-bit grey, row-major). */\n");
    p(&mut s, "UVDAR_FRAME_WIDTH", map::FRAME_WIDTH.to_string());
    p(&mut s, "UVDAR_FRAME_HEIGHT", map::FRAME_HEIGHT.to_string());
    s.push_str("\n/* Interrupts: IRQ bit n is f2h_irq0[n], GIC SPI UVDAR_F2H_IRQ0_SPI + n. */\n");
    p(&mut s, "UVDAR_F2H_IRQ0_SPI", map::F2H_IRQ0_SPI.to_string());
    p(&mut s, "UVDAR_DMA_IRQ0_SPI", map::DMA_IRQ0_SPI.to_string());
    p(
        &mut s,
        "UVDAR_DMA_ABORT_SPI",
        map::DMA_ABORT_SPI.to_string(),
    );
    s.push_str(
        "\n/* Register block (offsets from UVDAR_LW_BRIDGE_BASE + UVDAR_FPGA_REGS_OFFSET). */\n",
    );
    p(
        &mut s,
        "UVDAR_FPGA_REGS_OFFSET",
        format!("0x{:03x}", regmap::REGS_OFFSET),
    );
    p(
        &mut s,
        "UVDAR_FPGA_REGS_SIZE",
        format!("0x{:03x}", regmap::REGS_SIZE),
    );
    p(
        &mut s,
        "UVDAR_FPGA_DESIGN_ID",
        format!("0x{:08x}U", regmap::DESIGN_ID),
    );
    p(
        &mut s,
        "UVDAR_FPGA_VERSION_MAJOR",
        regmap::VERSION_MAJOR.to_string(),
    );
    p(
        &mut s,
        "UVDAR_FPGA_VERSION_MINOR",
        regmap::VERSION_MINOR.to_string(),
    );
    for r in REGISTERS {
        header_register(&mut s, r);
    }
    s.push_str("\n/* Detection word: x bits 0-14, y bits 15-29; a zero word ends a slot. */\n");
    p(&mut s, "UVDAR_DET_X_SHIFT", detection::X_LSB.to_string());
    p(&mut s, "UVDAR_DET_Y_SHIFT", detection::Y_LSB.to_string());
    p(
        &mut s,
        "UVDAR_DET_COORD_MASK",
        format!("0x{:04x}U", detection::COORD_MAX),
    );
    p(
        &mut s,
        "UVDAR_DET_MARKER",
        format!("0x{:08x}U", detection::MARKER_FLAG),
    );
    p(
        &mut s,
        "UVDAR_DET_SUN",
        format!("0x{:08x}U", detection::SUN_FLAG),
    );
    s.push_str("\n#endif /* _UVDAR_FPGA_REGS_H */\n");
    s
}

fn header_register(s: &mut String, r: &Register) {
    let name = format!("UVDAR_FPGA_{}", r.name);
    let _ = writeln!(
        s,
        "\n/* {} ({}, reset 0x{:08x}) */",
        r.name,
        r.access.short(),
        r.reset
    );
    let _ = writeln!(s, "#define {name:<40} 0x{:03x}", r.offset);
    let _ = writeln!(
        s,
        "#define {:<40} 0x{:08x}U",
        format!("{name}_RESET"),
        r.reset
    );
    for f in r.fields {
        let _ = writeln!(
            s,
            "#define {:<40} {}",
            format!("{name}_{}_SHIFT", f.name),
            f.lsb
        );
        let _ = writeln!(
            s,
            "#define {:<40} 0x{:08x}U",
            format!("{name}_{}_MASK", f.name),
            f.mask()
        );
    }
}

/// The Markdown reference.
pub fn markdown() -> String {
    let mut s = String::new();
    s.push_str("<!-- GENERATED from crates/fpga-regs/src/regmap.rs -- do not edit. -->\n");
    let _ = writeln!(s, "<!-- Regenerate: {REGEN} -->\n");
    s.push_str("# UVDAR FPGA register map\n\n");
    s.push_str(
        "The FPGA design as seen from the HPS. The single source is `crates/fpga-regs/src/regmap.rs` \
         (registers) and `crates/fpga-regs/src/map.rs` (addresses); the C header \
         `kmod/include/uvdar_fpga_regs.h` is generated from the same tables.\n\n",
    );
    s.push_str("## Physical windows\n\n| window | base | size | contents |\n|---|---|---|---|\n");
    for w in WINDOWS {
        let _ = writeln!(
            s,
            "| {} | `0x{:08X}` | `0x{:X}` | {} |",
            w.name, w.base, w.size, w.doc
        );
    }
    let _ = writeln!(
        s,
        "\nFrames are {}×{} bytes, 8-bit grey, row-major, stride {}.\n",
        map::FRAME_WIDTH,
        map::FRAME_HEIGHT,
        map::FRAME_WIDTH
    );
    let _ = writeln!(
        s,
        "## Register block\n\nAt LW bridge offset `0x{:X}` (physical `0x{:08X}`), `0x{:X}` bytes; \
         aligned 32-bit accesses only; unlisted offsets read 0 and ignore writes. Design ID \
         `0x{:08X}`, interface version {}.{} (software accepts its major version, any minor).\n",
        regmap::REGS_OFFSET,
        map::REGS_PHYS,
        regmap::REGS_SIZE,
        regmap::DESIGN_ID,
        regmap::VERSION_MAJOR,
        regmap::VERSION_MINOR
    );
    s.push_str(
        "Access: RO read-only, RW read-write, RC read-to-clear, W1C write-1-to-clear.\n\n\
         | offset | register | access | reset | description |\n|---|---|---|---|---|\n",
    );
    for r in REGISTERS {
        let _ = writeln!(
            s,
            "| `0x{:02X}` | {} | {} | `0x{:08X}` | {} |",
            r.offset,
            r.name,
            r.access.short(),
            r.reset,
            cell(r.doc)
        );
    }
    for r in REGISTERS.iter().filter(|r| !r.fields.is_empty()) {
        let _ = writeln!(s, "\n### {} (`0x{:02X}`)\n", r.name, r.offset);
        s.push_str("| bits | field | description |\n|---|---|---|\n");
        for f in r.fields {
            let bits = if f.width == 1 {
                f.lsb.to_string()
            } else {
                format!("{}–{}", f.lsb + f.width - 1, f.lsb)
            };
            let _ = writeln!(s, "| {bits} | {} | {} |", f.name, cell(f.doc));
        }
    }
    s.push_str(&static_sections());
    s
}

/// Escape a table cell (a `|` in a description would end the cell).
fn cell(text: &str) -> String {
    text.replace('|', "\\|")
}

fn static_sections() -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "\n## Interrupts\n\nEach bit of IRQ_STATUS/IRQ_MASK/IRQ_EDGE drives its own \
         FPGA-to-HPS line: bit n is `f2h_irq0[n]`, GIC SPI {} + n (GIC ID 72 + n), level-high \
         while `IRQ_EDGE[n] & IRQ_MASK[n]`. An event sets its IRQ_EDGE bit whatever the mask; \
         the handler acknowledges by writing 1s to IRQ_EDGE (Altera PIO edge-capture \
         convention). DMA-330 events 0–7 are SPIs {}–{} (abort: SPI {}).\n",
        map::F2H_IRQ0_SPI,
        map::DMA_IRQ0_SPI,
        map::DMA_IRQ0_SPI + 7,
        map::DMA_ABORT_SPI
    );
    s.push_str("| bit | source | kmod line name |\n|---|---|---|\n");
    for (f, line) in regmap::irq::ALL
        .iter()
        .zip(["frame", "detections", "replay"])
    {
        let _ = writeln!(s, "| {} | {} | `{}` |", f.lsb, f.name, line);
    }
    let _ = writeln!(
        s,
        "\n## Detection words\n\nOne 32-bit word per detection: x in bits 0–14, y in bits \
         15–29, bit 30 = marker, bit 31 = sun (`0x{:08X}` / `0x{:08X}`). Exactly one flag is set \
         in a valid word. A zero word ends the list.\n\n\
         The ring has SLOTS slots of SLOT_WORDS words at DET_BUF_ADDR; slot i is at \
         `DET_BUF_ADDR + 4·SLOT_WORDS·i`. Per frame the FPGA fills the next slot (round robin), \
         at most SLOT_WORDS − 1 detection words followed by a zero word; if more detections \
         occur the rest are lost, DET_LAST.TRUNCATED and STATUS.DET_OVERFLOW are set and \
         DET_OVERFLOWS counts the frame. It then writes DET_LAST and DET_FRAME and raises \
         DETECTIONS.\n",
        detection::MARKER_FLAG,
        detection::SUN_FLAG
    );
    s.push_str(crate::postprocess::SPEC_MARKDOWN);
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn header_defines_every_register_and_field_once() {
        let h = c_header();
        for r in REGISTERS {
            let needle = format!("#define UVDAR_FPGA_{} ", r.name);
            assert_eq!(h.matches(&needle).count(), 1, "{}", r.name);
            for f in r.fields {
                assert!(h.contains(&format!("UVDAR_FPGA_{}_{}_MASK", r.name, f.name)));
            }
        }
        assert!(h.contains("#define UVDAR_FPGA_THRESHOLDS                    0x010"));
        assert!(h.contains("0x00f03c78U"));
        assert!(h.starts_with("/* SPDX-License-Identifier: GPL-2.0"));
    }

    #[test]
    fn markdown_lists_every_register() {
        let m = markdown();
        for r in REGISTERS {
            assert!(
                m.contains(&format!("| `0x{:02X}` | {} |", r.offset, r.name)),
                "{}",
                r.name
            );
        }
        assert!(m.contains("## Detection post-processing"));
        // Every register row has exactly 5 cells even if its description contains a `|`.
        for line in m.lines().filter(|l| l.starts_with("| `0x")) {
            assert_eq!(line.replace("\\|", "").matches('|').count(), 6, "{line}");
        }
    }
}
