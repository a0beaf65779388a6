// SPDX-License-Identifier: MIT OR Apache-2.0
//! Errors of the writing side (settings, writer, recorder thread).

use std::path::PathBuf;

/// Why recording failed or refused to start.
#[derive(Debug, thiserror::Error)]
pub enum RecordError {
    /// A setting is out of range.
    #[error("invalid recorder setting {name} = {value}: {reason}")]
    InvalidSetting {
        /// Setting name.
        name: &'static str,
        /// The value given.
        value: String,
        /// What is allowed.
        reason: &'static str,
    },
    /// The output directory or file could not be created.
    #[error("cannot create recording {path}")]
    Create {
        /// The file or directory.
        path: PathBuf,
        /// The OS error.
        source: std::io::Error,
    },
    /// The free space could not be read.
    #[error("cannot read free space of {path}")]
    FreeSpace {
        /// The directory.
        path: PathBuf,
        /// The OS error.
        source: std::io::Error,
    },
    /// Free space is below the floor.
    #[error("free space {free} bytes is below the floor of {floor} bytes")]
    BelowFloor {
        /// Bytes free.
        free: u64,
        /// The configured floor.
        floor: u64,
    },
    /// Writing MCAP records failed (disk full, I/O error).
    #[error("writing {path} failed")]
    Write {
        /// The file being written.
        path: PathBuf,
        /// The MCAP/IO error.
        source: mcap::McapError,
    },
    /// An image whose buffer does not match its size.
    #[error("image of frame {frame} is {width}x{height}, which is not mono8 of the buffer size")]
    BadImage {
        /// Frame number.
        frame: u64,
        /// Width.
        width: u32,
        /// Height.
        height: u32,
    },
    /// The recorder thread could not be started.
    #[error("cannot start the recorder thread")]
    Spawn {
        /// The OS error.
        source: std::io::Error,
    },
    /// The recorder thread panicked (the file is left for `review recover`).
    #[error("the recorder thread panicked while writing {path}")]
    Panicked {
        /// The file being written, if any.
        path: PathBuf,
    },
}
