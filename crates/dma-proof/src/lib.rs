// SPDX-License-Identifier: MIT OR Apache-2.0
//! Differential proof of `dma330` against a real DMA-330: one case list, two executors.
//!
//! Each [`case::Case`] (programs built by `dma330`'s builder and generators, memory regions,
//! steps, an oracle) runs on the reference [`model::ModelTarget`] (the `dma330` interpreter
//! behind its register-level model) and on a [`hw::HwTarget`] (the `dma330` driver over the
//! DMAC's mapped register window, completion and abort interrupts from the `uvdar_irq` kernel
//! module). [`run::check`] judges each outcome by the case's oracle and then requires the two
//! to agree on every step's report (completion registers or fault bits and PC), on the
//! interrupts that arrived, and on every byte of the regions. Known differences of QEMU's
//! model are declared per case ([`case::Divergence`]) and judged by their own oracle.
//!
//! The `dma-proof` binary runs the list; `tests/qemu/run-dma` runs it inside QEMU's
//! `xilinx-zynq-a9` machine against QEMU's PL330 (docs/dma-proof.md).

//!
//! The board binary needs only [`selftest`]: it depends on this crate without the default
//! `proof` feature, which brings the case lists, the fault injection, both executors and the
//! comparison.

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

#[cfg(feature = "proof")]
pub mod case;
#[cfg(feature = "proof")]
pub mod cases;
#[cfg(feature = "proof")]
pub mod error;
#[cfg(feature = "proof")]
pub mod faults;
pub mod fill;
#[cfg(feature = "proof")]
pub mod hw;
#[cfg(feature = "proof")]
pub mod model;
#[cfg(feature = "proof")]
pub mod outcome;
#[cfg(feature = "proof")]
pub mod run;
pub mod selftest;
mod sys;
#[cfg(feature = "proof")]
pub mod target;

#[cfg(feature = "proof")]
pub use error::ProofError;

/// The whole case list for a layout.
#[cfg(feature = "proof")]
pub fn all_cases(l: &cases::Layout) -> Result<Vec<case::Case>, ProofError> {
    let mut v = cases::copies(l)?;
    v.extend(cases::programs(l)?);
    v.extend(faults::faults(l)?);
    Ok(v)
}
