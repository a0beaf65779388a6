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
}
