// SPDX-License-Identifier: MIT OR Apache-2.0
//! 4D Hough-transform blinker tracker of UVDAR (reference and production engines).
//!
//! UVDAR markers blink known binary sequences. Each frame the detector reports bright points;
//! this crate keeps the last M frames, finds for each visible point (and for each marker that is
//! currently off) the straight-line motion that best explains older points, reads the blink
//! signal along that line and matches it against the sequence set. The algorithm, with a
//! diagram, is explained in `docs/ht4d.md`; the exact behaviour, including every upstream quirk,
//! is specified in the project's `ht4d-reference.md`, which this crate reproduces bit for bit.
//!
//! ```text
//!  points ──► [TimingFeeder] ──► Engine::insert_frame ──► Engine::compute ──► Results
//!             (gap logic)        (accumulator, M frames)  (vote, flatten,     (tracks: x, y,
//!                                                          peaks, signals,     id, signal,
//!                                                          matching)           yaw, pitch)
//! ```
//!
//! Two engines implement [`Engine`] with identical outputs:
//! - [`Tracker`], the production engine (used by the daemon): never materialises the
//!   image-sized 4D Hough space;
//! - [`ReferenceEngine`], a literal, slow transcription of the reference used as test oracle.
//!
//! The crate does no I/O; [`parse_sequences`] takes the file's text.
#![forbid(unsafe_code)]
// The board is 32-bit: every narrowing or sign-changing cast is checked (issue 14); the few
// that remain say why they cannot lose bits. Test code is exempt. The hot path allows them per
// function, each with a comment naming its bound; the bounds all come from `Config` validation:
// image sides ≤ `MAX_IMAGE_SIDE` = 2^14 (coordinates fit i32 both ways, pixel indices < 2^28),
// mask width ≤ `MAX_MASK_WIDTH` = 1023, M ≤ `MAX_ACCUMULATOR_LENGTH` = 64, cells ≤ `MAX_CELLS`
// = 256 (cell indices fit u8).
#![cfg_attr(
    not(test),
    warn(
        clippy::cast_possible_truncation,
        clippy::cast_sign_loss,
        clippy::cast_possible_wrap
    )
)]

mod accumulator;
pub mod config;
mod engine;
mod lazy;
pub mod mask;
mod matcher;
mod reference;
mod result;
pub mod sequence;
mod signal;
mod slots;
pub mod tables;
mod timing;
mod tracker;

pub use config::{Config, ConfigError, Params};
pub use engine::{Engine, FrameError, MAX_FRAME_POINTS};
pub use reference::ReferenceEngine;
pub use result::{Diagnostics, FlatStats, Results, Signal, Source, Track, FLAT_HASH_START};
pub use sequence::{parse_sequences, parse_sequences_raw, SequenceError, SequenceFormat};
pub use timing::{seconds_to_ns, TimingFeeder};
pub use tracker::Tracker;

/// An integer image point (x to the right, y down).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct Point {
    /// Column.
    pub x: i32,
    /// Row.
    pub y: i32,
}

impl Point {
    /// The point `(x, y)`.
    pub const fn new(x: i32, y: i32) -> Self {
        Self { x, y }
    }
}
