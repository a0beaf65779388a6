// SPDX-License-Identifier: MIT OR Apache-2.0
//! Tracker parameters and their validation.
//!
//! [`Params`] mirrors the blink_processor ROS parameters (ht4d-reference §1); [`Config`] is the
//! validated form that every engine takes. Validation rejects everything the reference would
//! silently misbehave on (8-bit index overflow, empty or ragged sequence sets, sequences shorter
//! than the accumulator, which can throw in the matcher) so that an engine never has to.

/// Largest accepted `pitch_steps · yaw_steps`: the best cell index is stored in 8 bits.
pub const MAX_CELLS: usize = 256;
/// Largest accepted accumulator length: a signal is kept as one `u64` bit set.
pub const MAX_ACCUMULATOR_LENGTH: usize = 64;
/// Largest accepted image side in pixels (keeps all pixel arithmetic well inside `i32`).
pub const MAX_IMAGE_SIDE: u32 = 16_384;
/// Largest accepted Hough mask side (`1 + 2·S·(frame_scale − 1)`), bounding memory use.
pub const MAX_MASK_WIDTH: usize = 1_023;

/// Raw tracker parameters, named as in blink_processor (ht4d-reference §1).
///
/// The [`Default`] is the FPGA launch file's configuration on a 752×480 image.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Params {
    /// `accumulator_length` M: number of past frames kept.
    pub accumulator_length: usize,
    /// `pitch_steps` P: speed bins.
    pub pitch_steps: usize,
    /// `yaw_steps` Y: direction bins.
    pub yaw_steps: usize,
    /// `max_pixel_shift` S: largest expected motion in pixels per frame.
    pub max_pixel_shift: u32,
    /// `nullify_radius`: half side of the suppression squares around origins.
    pub nullify_radius: u32,
    /// `reasonable_radius`: outlier distance in signal retrieval.
    pub reasonable_radius: u32,
    /// `allowed_BER_per_seq`: bit errors tolerated when matching a sequence.
    pub allowed_ber_per_seq: u32,
    /// Image width in pixels.
    pub image_width: u32,
    /// Image height in pixels.
    pub image_height: u32,
    /// The tracker constructor's framerate (upstream always uses 72); it only sets `frame_scale`.
    pub constructor_framerate: f64,
}

impl Default for Params {
    fn default() -> Self {
        Self {
            accumulator_length: 14,
            pitch_steps: 16,
            yaw_steps: 16,
            max_pixel_shift: 4,
            nullify_radius: 5,
            reasonable_radius: 6,
            allowed_ber_per_seq: 0,
            image_width: 752,
            image_height: 480,
            constructor_framerate: 72.0,
        }
    }
}

/// Why a [`Params`] / sequence set combination was rejected.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ConfigError {
    /// Pitch or yaw steps are zero.
    #[error("pitch_steps ({pitch_steps}) and yaw_steps ({yaw_steps}) must be at least 1")]
    NoSteps {
        /// The rejected pitch steps.
        pitch_steps: usize,
        /// The rejected yaw steps.
        yaw_steps: usize,
    },
    /// `P·Y` does not fit the 8-bit cell index.
    #[error("pitch_steps × yaw_steps = {pitch_steps} × {yaw_steps} exceeds {max}")]
    TooManyCells {
        /// The rejected pitch steps.
        pitch_steps: usize,
        /// The rejected yaw steps.
        yaw_steps: usize,
        /// The limit ([`MAX_CELLS`]).
        max: usize,
    },
    /// The accumulator must hold at least two frames.
    #[error("accumulator_length {length} is below the minimum of 2")]
    AccumulatorTooShort {
        /// The rejected length.
        length: usize,
    },
    /// The accumulator is longer than a signal can be.
    #[error("accumulator_length {length} exceeds the maximum of {max}")]
    AccumulatorTooLong {
        /// The rejected length.
        length: usize,
        /// The limit ([`MAX_ACCUMULATOR_LENGTH`]).
        max: usize,
    },
    /// `max_pixel_shift` must be at least 1.
    #[error("max_pixel_shift must be at least 1, got {max_pixel_shift}")]
    NoPixelShift {
        /// The rejected shift.
        max_pixel_shift: u32,
    },
    /// Width or height is zero or too large.
    #[error("image size {width}×{height} is not within 1..={max} on each side")]
    BadImageSize {
        /// The rejected width.
        width: u32,
        /// The rejected height.
        height: u32,
        /// The limit ([`MAX_IMAGE_SIDE`]).
        max: u32,
    },
    /// The constructor framerate is not a finite value giving a frame scale of at least 1.
    #[error(
        "constructor_framerate {framerate} must be finite and give a frame scale of at least 1"
    )]
    BadFramerate {
        /// The rejected framerate.
        framerate: f64,
    },
    /// The Hough mask would be too large.
    #[error(
        "hough mask width {mask_width} exceeds {max} (reduce max_pixel_shift or the framerate)"
    )]
    MaskTooLarge {
        /// `1 + 2·S·(frame_scale − 1)`.
        mask_width: usize,
        /// The limit ([`MAX_MASK_WIDTH`]).
        max: usize,
    },
    /// The sequence set is empty.
    #[error("the sequence set is empty")]
    NoSequences,
    /// A sequence differs in length from the first one.
    #[error("sequence {index} has length {length}, expected {expected} like the first one")]
    SequenceLengthMismatch {
        /// 0-based index of the sequence.
        index: usize,
        /// Its length.
        length: usize,
        /// The first sequence's length.
        expected: usize,
    },
    /// Sequences must be at least as long as the accumulator (otherwise the matcher can index
    /// past its cyclic extension, ht4d-reference §10).
    #[error(
        "sequences have length {length}, shorter than accumulator_length {accumulator_length}"
    )]
    SequencesTooShort {
        /// The sequence length.
        length: usize,
        /// The accumulator length.
        accumulator_length: usize,
    },
}

/// A validated tracker configuration: parameters plus the blink sequences.
#[derive(Debug, Clone, PartialEq)]
pub struct Config {
    params: Params,
    sequences: Vec<Vec<bool>>,
    frame_scale: u32,
}

impl Config {
    /// Validate `params` and `sequences` (each sequence: bits in time order, as read from the
    /// sequence file) and build the configuration.
    pub fn new(params: Params, sequences: Vec<Vec<bool>>) -> Result<Self, ConfigError> {
        let p = &params;
        if p.pitch_steps == 0 || p.yaw_steps == 0 {
            return Err(ConfigError::NoSteps {
                pitch_steps: p.pitch_steps,
                yaw_steps: p.yaw_steps,
            });
        }
        if p.pitch_steps
            .checked_mul(p.yaw_steps)
            .is_none_or(|c| c > MAX_CELLS)
        {
            return Err(ConfigError::TooManyCells {
                pitch_steps: p.pitch_steps,
                yaw_steps: p.yaw_steps,
                max: MAX_CELLS,
            });
        }
        if p.accumulator_length < 2 {
            return Err(ConfigError::AccumulatorTooShort {
                length: p.accumulator_length,
            });
        }
        if p.accumulator_length > MAX_ACCUMULATOR_LENGTH {
            return Err(ConfigError::AccumulatorTooLong {
                length: p.accumulator_length,
                max: MAX_ACCUMULATOR_LENGTH,
            });
        }
        if p.max_pixel_shift == 0 {
            return Err(ConfigError::NoPixelShift {
                max_pixel_shift: p.max_pixel_shift,
            });
        }
        let side_ok = |s: u32| (1..=MAX_IMAGE_SIDE).contains(&s);
        if !side_ok(p.image_width) || !side_ok(p.image_height) {
            return Err(ConfigError::BadImageSize {
                width: p.image_width,
                height: p.image_height,
                max: MAX_IMAGE_SIDE,
            });
        }
        let frame_scale =
            frame_scale_of(p.constructor_framerate).ok_or(ConfigError::BadFramerate {
                framerate: p.constructor_framerate,
            })?;
        let mask_width = 1 + 2 * (p.max_pixel_shift as u64) * (u64::from(frame_scale) - 1);
        if mask_width > MAX_MASK_WIDTH as u64 {
            return Err(ConfigError::MaskTooLarge {
                mask_width: usize::try_from(mask_width).unwrap_or(usize::MAX),
                max: MAX_MASK_WIDTH,
            });
        }
        let first = sequences.first().ok_or(ConfigError::NoSequences)?;
        let expected = first.len();
        if let Some((index, s)) = sequences
            .iter()
            .enumerate()
            .find(|(_, s)| s.len() != expected)
        {
            return Err(ConfigError::SequenceLengthMismatch {
                index,
                length: s.len(),
                expected,
            });
        }
        if expected < p.accumulator_length {
            return Err(ConfigError::SequencesTooShort {
                length: expected,
                accumulator_length: p.accumulator_length,
            });
        }
        Ok(Self {
            params,
            sequences,
            frame_scale,
        })
    }

    /// The parameters.
    pub fn params(&self) -> &Params {
        &self.params
    }

    /// The blink sequences, in file order (a matched id indexes this list).
    pub fn sequences(&self) -> &[Vec<bool>] {
        &self.sequences
    }

    /// `frame_scale`: `round(3·framerate/10)` (22 for upstream's fixed 72).
    pub fn frame_scale(&self) -> u32 {
        self.frame_scale
    }

    /// Number of Hough cells per pixel, `P·Y`.
    pub fn cells(&self) -> usize {
        self.params.pitch_steps * self.params.yaw_steps
    }

    /// Image width as `usize`.
    pub fn width(&self) -> usize {
        self.params.image_width as usize
    }

    /// Image height as `usize`.
    pub fn height(&self) -> usize {
        self.params.image_height as usize
    }

    /// `hough_thresh`: the minimum flattened value of a Hough peak, `trunc(M·0.5)`.
    pub fn hough_thresh(&self) -> u32 {
        // M ≤ 64 (validated), so the truncating conversion of the exact half is lossless.
        #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
        let thresh = (self.params.accumulator_length as f64 * 0.5) as u32;
        thresh
    }
}

/// `round(3·framerate/10)` with C `round` semantics, or `None` if it is not a positive integer.
fn frame_scale_of(framerate: f64) -> Option<u32> {
    let scaled = (3.0 * framerate / 10.0).round();
    // The checks bound `scaled` to the integers 1..=65535 before it is converted.
    #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
    let scale = scaled as u32;
    (scaled.is_finite() && scaled >= 1.0 && scaled <= f64::from(u16::MAX)).then_some(scale)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn seqs(n: usize, len: usize) -> Vec<Vec<bool>> {
        (0..n)
            .map(|i| (0..len).map(|j| (i + j) % 3 == 0).collect())
            .collect()
    }

    #[test]
    fn default_fpga_config_is_valid() {
        let c = Config::new(Params::default(), seqs(21, 14)).unwrap();
        assert_eq!(c.frame_scale(), 22);
        assert_eq!(c.hough_thresh(), 7);
        assert_eq!(c.cells(), 256);
    }

    #[test]
    fn blink_processor_defaults_thresh() {
        let p = Params {
            accumulator_length: 23,
            yaw_steps: 8,
            max_pixel_shift: 1,
            ..Params::default()
        };
        let c = Config::new(p, seqs(12, 24)).unwrap();
        assert_eq!(c.hough_thresh(), 11);
    }

    #[test]
    fn rejects_each_bad_parameter() {
        let ok = seqs(3, 14);
        let bad = |p: Params| Config::new(p, ok.clone()).unwrap_err();
        let d = Params::default();
        assert_eq!(
            bad(Params { yaw_steps: 17, ..d }),
            ConfigError::TooManyCells {
                pitch_steps: 16,
                yaw_steps: 17,
                max: 256
            }
        );
        assert!(matches!(
            bad(Params {
                pitch_steps: 0,
                ..d
            }),
            ConfigError::NoSteps { .. }
        ));
        assert_eq!(
            bad(Params {
                accumulator_length: 1,
                ..d
            }),
            ConfigError::AccumulatorTooShort { length: 1 }
        );
        assert_eq!(
            bad(Params {
                max_pixel_shift: 0,
                ..d
            }),
            ConfigError::NoPixelShift { max_pixel_shift: 0 }
        );
        assert!(matches!(
            bad(Params {
                image_width: 0,
                ..d
            }),
            ConfigError::BadImageSize { .. }
        ));
        assert!(matches!(
            bad(Params {
                image_height: 0,
                ..d
            }),
            ConfigError::BadImageSize { .. }
        ));
        assert!(matches!(
            bad(Params {
                constructor_framerate: f64::NAN,
                ..d
            }),
            ConfigError::BadFramerate { .. }
        ));
        assert!(matches!(
            bad(Params {
                constructor_framerate: 1.0,
                ..d
            }),
            ConfigError::BadFramerate { .. }
        ));
        assert!(matches!(
            bad(Params {
                max_pixel_shift: 100,
                ..d
            }),
            ConfigError::MaskTooLarge { .. }
        ));
    }

    #[test]
    fn rejects_bad_sequence_sets() {
        let d = Params::default();
        assert_eq!(
            Config::new(d, vec![]).unwrap_err(),
            ConfigError::NoSequences
        );
        let mut ragged = seqs(3, 14);
        ragged[2].pop();
        assert_eq!(
            Config::new(d, ragged).unwrap_err(),
            ConfigError::SequenceLengthMismatch {
                index: 2,
                length: 13,
                expected: 14
            }
        );
        assert_eq!(
            Config::new(d, seqs(3, 13)).unwrap_err(),
            ConfigError::SequencesTooShort {
                length: 13,
                accumulator_length: 14
            }
        );
        let too_long = Params {
            accumulator_length: 65,
            ..d
        };
        assert_eq!(
            Config::new(too_long, seqs(2, 70)).unwrap_err(),
            ConfigError::AccumulatorTooLong {
                length: 65,
                max: 64
            }
        );
    }

    #[test]
    fn error_messages_are_lower_case_without_period() {
        let e = ConfigError::AccumulatorTooShort { length: 1 }.to_string();
        assert!(
            e.starts_with(char::is_lowercase) && !e.ends_with('.'),
            "{e}"
        );
    }
}
