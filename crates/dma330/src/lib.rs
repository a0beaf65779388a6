// SPDX-License-Identifier: MIT OR Apache-2.0
//! ARM DMA-330 (PL330) microcode assembler, disassembler, user-space driver and interpreter.
//!
//! Layers, bottom up:
//! - [`isa`]: the instruction set as a typed enum with byte-exact encode/decode;
//!   [`ccr`]: the channel control register.
//! - [`asm`]: a program builder with labels and loop patching; [`gen`]: copy, frame-copy,
//!   peripheral-paced and completion-event programs; [`text`] / [`disasm`]: the text syntax.
//! - [`regs`]: the register map; [`driver`]: starting channels through the debug interface,
//!   waiting for completion, decoding and clearing faults, over a [`fpga_regs::RegisterBus`].
//! - [`interp`]: executes programs against a [`interp::Memory`] with the semantics of QEMU's
//!   PL330 model; [`sim`]: the whole DMAC as a register-level model built on it, for tests
//!   and the FPGA twin.
//!
//! Cyclone V specifics (secure frame 0xFFE0_1000, resets, the kernel's pl330 driver) are in
//! [`cyclone5`] and `docs/dma330.md`.

// The board is 32-bit: every narrowing or sign-changing cast is checked (issue 14); the few
// that remain say why they cannot lose bits. Test code is exempt.
#![cfg_attr(
    not(test),
    warn(
        clippy::cast_possible_truncation,
        clippy::cast_sign_loss,
        clippy::cast_possible_wrap
    )
)]

pub mod asm;
mod barrier;
pub mod ccr;
pub mod cyclone5;
pub mod disasm;
pub mod driver;
pub mod error;
pub mod gen;
pub mod interp;
pub mod isa;
pub mod regs;
pub mod sim;
pub mod text;

pub use asm::{AsmError, ProgramBuilder};
pub use error::{DecodeError, IsaError};
pub use isa::{Channel, Event, Insn, Periph};
