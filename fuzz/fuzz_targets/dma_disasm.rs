// SPDX-License-Identifier: MIT OR Apache-2.0
//! `dma disasm`: any byte string disassembles or is refused, never a panic.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let _ = dma330::disasm::disassemble(data);
});
