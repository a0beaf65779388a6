// SPDX-License-Identifier: MIT OR Apache-2.0
//! The detection word the FPGA writes into DDR, encoded and decoded here and nowhere else.
//!
//! Format (the existing FPGA driver's): x in bits 0–14, y in bits 15–29, bit 30 = marker,
//! bit 31 = sun. A slot holds words in detection order, ended by a zero word (or by the end of
//! the slot). Pixel (0, 0) with no flag would encode as zero, so an encodable word must carry at
//! least one flag.

/// Bit position of x.
pub const X_LSB: u32 = 0;
/// Bit position of y.
pub const Y_LSB: u32 = 15;
/// Width of x and of y in bits.
pub const COORD_BITS: u32 = 15;
/// Largest encodable coordinate.
pub const COORD_MAX: u16 = (1 << COORD_BITS) - 1;
/// Marker flag.
pub const MARKER_FLAG: u32 = 1 << 30;
/// Sun flag.
pub const SUN_FLAG: u32 = 1 << 31;
/// The word that ends a list.
pub const TERMINATOR: u32 = 0;

/// Errors of encoding a detection word.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum DetectionError {
    /// A coordinate does not fit in 15 bits.
    #[error("detection at ({x}, {y}) does not fit the 15-bit coordinate fields")]
    CoordinateTooLarge {
        /// x as given.
        x: u32,
        /// y as given.
        y: u32,
    },
    /// Neither flag is set: the word would be meaningless (and zero at the origin).
    #[error("detection at ({x}, {y}) has neither the marker nor the sun flag")]
    NoFlag {
        /// x as given.
        x: u32,
        /// y as given.
        y: u32,
    },
}

/// What a detection word says about its pixel.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Kind {
    /// A marker (bit 30 only).
    Marker,
    /// A sun pixel (bit 31 only).
    Sun,
    /// Both flags: not produced by the design; post-processing counts it as malformed.
    Both,
    /// No flag but non-zero coordinates: likewise malformed.
    Neither,
}

/// A decoded, non-terminator detection word.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Detection {
    /// Column.
    pub x: u16,
    /// Row.
    pub y: u16,
    /// Flags.
    pub kind: Kind,
}

impl Detection {
    /// A marker at (x, y).
    pub const fn marker(x: u16, y: u16) -> Self {
        Self {
            x,
            y,
            kind: Kind::Marker,
        }
    }
    /// A sun pixel at (x, y).
    pub const fn sun(x: u16, y: u16) -> Self {
        Self {
            x,
            y,
            kind: Kind::Sun,
        }
    }

    /// Encode as a word. [`Kind::Neither`] is refused, and coordinates must fit 15 bits.
    pub fn encode(self) -> Result<u32, DetectionError> {
        let (x, y) = (u32::from(self.x), u32::from(self.y));
        if self.x > COORD_MAX || self.y > COORD_MAX {
            return Err(DetectionError::CoordinateTooLarge { x, y });
        }
        let flags = match self.kind {
            Kind::Marker => MARKER_FLAG,
            Kind::Sun => SUN_FLAG,
            Kind::Both => MARKER_FLAG | SUN_FLAG,
            Kind::Neither => return Err(DetectionError::NoFlag { x, y }),
        };
        Ok(x << X_LSB | y << Y_LSB | flags)
    }

    /// Decode a word; `None` for the terminator.
    #[allow(clippy::cast_possible_truncation)] // coordinates are masked to COORD_MAX (10 bits)
    pub const fn decode(word: u32) -> Option<Self> {
        if word == TERMINATOR {
            return None;
        }
        let mask = COORD_MAX as u32;
        let kind = match (word & MARKER_FLAG != 0, word & SUN_FLAG != 0) {
            (true, false) => Kind::Marker,
            (false, true) => Kind::Sun,
            (true, true) => Kind::Both,
            (false, false) => Kind::Neither,
        };
        Some(Self {
            x: ((word >> X_LSB) & mask) as u16,
            y: ((word >> Y_LSB) & mask) as u16,
            kind,
        })
    }
}

/// Decode a slot: the words before the first terminator (all of them if there is none).
pub fn decode_list(words: &[u32]) -> impl Iterator<Item = Detection> + '_ {
    words.iter().map_while(|&w| Detection::decode(w))
}

/// Number of words before the first terminator.
pub fn list_len(words: &[u32]) -> usize {
    words
        .iter()
        .position(|&w| w == TERMINATOR)
        .unwrap_or(words.len())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bit_layout_matches_the_driver_format() {
        assert_eq!(Detection::marker(1, 0).encode(), Ok(0x4000_0001));
        assert_eq!(Detection::marker(0, 1).encode(), Ok(0x4000_8000));
        assert_eq!(Detection::sun(0x7FFF, 0x7FFF).encode(), Ok(0xBFFF_FFFF));
        assert_eq!(
            Detection::sun(751, 479).encode(),
            Ok(SUN_FLAG | 751 | 479 << 15)
        );
    }

    #[test]
    fn roundtrip_over_a_grid_of_coordinates_and_kinds() {
        for x in (0..=COORD_MAX).step_by(97).chain([COORD_MAX]) {
            for y in (0..=COORD_MAX).step_by(89).chain([COORD_MAX]) {
                for kind in [Kind::Marker, Kind::Sun, Kind::Both] {
                    let d = Detection { x, y, kind };
                    let w = d.encode().unwrap();
                    assert_ne!(w, TERMINATOR);
                    assert_eq!(Detection::decode(w), Some(d));
                }
            }
        }
    }

    #[test]
    fn bad_input_gives_errors_not_garbage() {
        assert_eq!(
            Detection::marker(0x8000, 3).encode(),
            Err(DetectionError::CoordinateTooLarge { x: 0x8000, y: 3 })
        );
        assert_eq!(
            Detection {
                x: 0,
                y: 0,
                kind: Kind::Neither
            }
            .encode(),
            Err(DetectionError::NoFlag { x: 0, y: 0 })
        );
        assert_eq!(
            Detection::decode(0x0000_0005).map(|d| d.kind),
            Some(Kind::Neither)
        );
        assert_eq!(Detection::decode(0), None);
    }

    #[test]
    fn lists_end_at_the_first_zero_word() {
        let a = Detection::marker(10, 20).encode().unwrap();
        let b = Detection::sun(30, 40).encode().unwrap();
        let words = [a, b, 0, a, a];
        let got: Vec<_> = decode_list(&words).collect();
        assert_eq!(got, vec![Detection::marker(10, 20), Detection::sun(30, 40)]);
        assert_eq!(list_len(&words), 2);
        assert_eq!(list_len(&[a, b]), 2);
        assert_eq!(decode_list(&[]).count(), 0);
    }
}
