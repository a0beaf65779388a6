// SPDX-License-Identifier: MIT OR Apache-2.0
//! FAST-like UV bright-spot detector, bit-exact to the UVDAR reference.
//!
//! A Rust implementation of the CPU detector of upstream uvdar_core as `detector.cpp` configures
//! it, specified in `shared/docs/fast-reference.md`: markers (bright spots standing out from both
//! rings of radius 3 or 4) in detection order, sun points (clusters of bright flat pixels), the
//! sun filter, and the "more than 100 markers ⇒ not published" rule. It reproduces every golden
//! vector in `shared/vectors/fast/` exactly (`tests/vectors.rs`).
//!
//! ```
//! use fast_detect::{Detector, DetectorConfig};
//! let (w, h) = (64, 48);
//! let mut image = vec![10u8; w * h];
//! image[20 * w + 30] = 250;
//! let mut detector = Detector::new(DetectorConfig::default(), w, h)?;
//! let found = detector.detect(&image, None)?;
//! assert_eq!((found.points[0].x, found.points[0].y), (30, 20));
//! # Ok::<(), fast_detect::DetectError>(())
//! ```
//!
//! The crate is pure (no I/O, no `unsafe`); reading PNGs and masks is the caller's job.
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
#![forbid(unsafe_code)]

mod config;
mod detector;
#[cfg(test)]
mod naive;
pub mod pattern;
mod ring;
pub mod sun;
mod swar;

pub use config::DetectorConfig;
pub use detector::{DetectError, Detections, Detector, Point};
