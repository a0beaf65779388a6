// SPDX-License-Identifier: MIT OR Apache-2.0
//! Write or check the files generated from the register map.
//!
//! `fpga-regs-gen --write` regenerates `kmod/include/uvdar_fpga_regs.h` and
//! `docs/register-map.md` in the repository; `fpga-regs-gen --check` (the default) exits 1 if
//! either is stale. `--root DIR` selects another repository root.

use std::path::PathBuf;
use std::process::ExitCode;

use fpga_regs::codegen;

fn main() -> ExitCode {
    let mut write = false;
    let mut root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..");
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        match a.as_str() {
            "--write" => write = true,
            "--check" => write = false,
            "--root" => match args.next() {
                Some(r) => root = PathBuf::from(r),
                None => return usage("--root needs a directory"),
            },
            other => return usage(&format!("unknown argument {other}")),
        }
    }
    let outputs = [
        (codegen::HEADER_PATH, codegen::c_header()),
        (codegen::MARKDOWN_PATH, codegen::markdown()),
    ];
    let mut stale = 0;
    for (rel, text) in outputs {
        let path = root.join(rel);
        let current = std::fs::read_to_string(&path).unwrap_or_default();
        if current == text {
            continue;
        }
        if write {
            if let Err(e) = std::fs::write(&path, text) {
                eprintln!("fpga-regs-gen: cannot write {}: {e}", path.display());
                return ExitCode::FAILURE;
            }
            println!("wrote {rel}");
        } else {
            eprintln!("fpga-regs-gen: {rel} is stale");
            stale += 1;
        }
    }
    if stale > 0 {
        eprintln!("fpga-regs-gen: run `cargo run -p fpga-regs --bin fpga-regs-gen -- --write`");
        return ExitCode::FAILURE;
    }
    ExitCode::SUCCESS
}

fn usage(msg: &str) -> ExitCode {
    eprintln!("fpga-regs-gen: {msg}\nusage: fpga-regs-gen [--check | --write] [--root DIR]");
    ExitCode::from(2)
}
