// SPDX-License-Identifier: MIT OR Apache-2.0
//! Detection word encoding (x bits 0–14, y bits 15–29, marker bit 30, sun bit 31; a zero word
//! ends a list), the existing FPGA driver's format.

/// Encode one detection.
pub fn encode(x: usize, y: usize, marker: bool, sun: bool) -> u32 {
    // Coordinates are < 752 and < 480, far inside 15 bits.
    #[allow(clippy::cast_possible_truncation)]
    let (x, y) = ((x & 0x7FFF) as u32, (y & 0x7FFF) as u32);
    x | y << 15 | u32::from(marker) << 30 | u32::from(sun) << 31
}

/// Decode one detection: (x, y, marker, sun).
pub fn decode(word: u32) -> (u32, u32, bool, bool) {
    (
        word & 0x7FFF,
        (word >> 15) & 0x7FFF,
        word & (1 << 30) != 0,
        word & (1 << 31) != 0,
    )
}
