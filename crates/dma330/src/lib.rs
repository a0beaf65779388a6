// SPDX-License-Identifier: MIT OR Apache-2.0
//! ARM DMA-330 (PL330) microcode assembler, disassembler, user-space driver and interpreter
