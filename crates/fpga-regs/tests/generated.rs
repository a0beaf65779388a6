// SPDX-License-Identifier: MIT OR Apache-2.0
//! The committed C header and Markdown reference must equal what the register map generates.
//!
//! Set `UVDAR_REGEN=1` to rewrite them instead of failing (or run
//! `cargo run -p fpga-regs --bin fpga-regs-gen -- --write`).

#[cfg(test)]
mod tests {
    use std::path::PathBuf;

    use fpga_regs::codegen;

    fn check(rel: &str, generated: &str) {
        let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
            .join("../..")
            .join(rel);
        if std::env::var_os("UVDAR_REGEN").is_some_and(|v| v == "1") {
            std::fs::write(&path, generated).unwrap();
            return;
        }
        let committed = std::fs::read_to_string(&path)
            .unwrap_or_else(|e| panic!("cannot read {}: {e}", path.display()));
        assert!(
            committed == generated,
            "{rel} is stale; regenerate with `cargo run -p fpga-regs --bin fpga-regs-gen -- --write` \
             or UVDAR_REGEN=1 cargo test -p fpga-regs --test generated"
        );
    }

    #[test]
    fn c_header_is_up_to_date() {
        check(codegen::HEADER_PATH, &codegen::c_header());
    }

    #[test]
    fn register_map_markdown_is_up_to_date() {
        check(codegen::MARKDOWN_PATH, &codegen::markdown());
    }

    /// The header must be valid C that agrees with the Rust constants; compiled with the host
    /// C compiler (`cc`, present wherever the armv7 cross toolchain is installed).
    #[test]
    fn c_header_compiles_and_agrees_with_rust() {
        use fpga_regs::{map, regmap};
        let dir = std::env::temp_dir().join(format!("fpga-regs-cc-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        std::fs::write(dir.join("uvdar_fpga_regs.h"), codegen::c_header()).unwrap();
        let mut c = String::from("#include \"uvdar_fpga_regs.h\"\n");
        let mut check =
            |expr: String| c.push_str(&format!("_Static_assert({expr}, \"{expr}\");\n"));
        check(format!(
            "UVDAR_FPGA_THRESHOLDS == {}",
            regmap::THRESHOLDS.offset
        ));
        check(format!(
            "UVDAR_FPGA_IRQ_EDGE == {}",
            regmap::IRQ_EDGE.offset
        ));
        check(format!("UVDAR_FPGA_DESIGN_ID == {}u", regmap::DESIGN_ID));
        check(format!(
            "UVDAR_FPGA_THRESHOLDS_RESET == {}u",
            regmap::THRESHOLDS.reset
        ));
        check(format!(
            "UVDAR_FPGA_DET_LAST_SLOT_MASK == {}u",
            regmap::det_last::SLOT.mask()
        ));
        check(format!("UVDAR_LW_BRIDGE_BASE == {}u", map::LW_BRIDGE.base));
        check(format!(
            "UVDAR_FRAME_BRAM_SIZE == {}u",
            map::FRAME_BRAM.size
        ));
        check("(UVDAR_DET_MARKER | UVDAR_DET_SUN) == 0xC0000000u".into());
        c.push_str("int main(void) { return 0; }\n");
        std::fs::write(dir.join("t.c"), c).unwrap();
        let out = std::process::Command::new("cc")
            .args([
                "-std=c11",
                "-Wall",
                "-Wextra",
                "-Werror",
                "-fsyntax-only",
                "t.c",
            ])
            .current_dir(&dir)
            .output()
            .expect("run the host C compiler `cc`");
        let _ = std::fs::remove_dir_all(&dir);
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
    }
}
