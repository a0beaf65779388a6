// SPDX-License-Identifier: MIT OR Apache-2.0
//! A 3×5 pixel font for the labels drawn into exported frames (digits and a few signs).

/// Rows of a glyph, top first; bit 2 is the left column.
fn glyph(c: char) -> Option<[u8; 5]> {
    Some(match c {
        '0' => [0b111, 0b101, 0b101, 0b101, 0b111],
        '1' => [0b010, 0b110, 0b010, 0b010, 0b111],
        '2' => [0b111, 0b001, 0b111, 0b100, 0b111],
        '3' => [0b111, 0b001, 0b011, 0b001, 0b111],
        '4' => [0b101, 0b101, 0b111, 0b001, 0b001],
        '5' => [0b111, 0b100, 0b111, 0b001, 0b111],
        '6' => [0b111, 0b100, 0b111, 0b101, 0b111],
        '7' => [0b111, 0b001, 0b010, 0b010, 0b010],
        '8' => [0b111, 0b101, 0b111, 0b101, 0b111],
        '9' => [0b111, 0b101, 0b111, 0b001, 0b111],
        '-' => [0b000, 0b000, 0b111, 0b000, 0b000],
        '?' => [0b111, 0b001, 0b011, 0b000, 0b010],
        '#' => [0b101, 0b111, 0b101, 0b111, 0b101],
        ' ' => [0; 5],
        _ => return None,
    })
}

/// Calls `set(x, y)` for every lit pixel of `text` drawn at (`x`, `y`) (top-left), each font
/// pixel `scale`×`scale`, one blank column between glyphs. Unknown characters draw as `?`.
pub fn draw_text(text: &str, x: i32, y: i32, scale: i32, mut set: impl FnMut(i32, i32)) {
    let mut cx = x;
    for c in text.chars() {
        let rows = glyph(c).or_else(|| glyph('?')).unwrap_or([0; 5]);
        for (ry, row) in (0i32..).zip(rows.iter()) {
            for col in 0..3 {
                if row & (0b100 >> col) != 0 {
                    for dy in 0..scale {
                        for dx in 0..scale {
                            set(cx + col * scale + dx, y + ry * scale + dy);
                        }
                    }
                }
            }
        }
        cx += 4 * scale;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn one_is_drawn_where_expected() {
        let mut lit = Vec::new();
        draw_text("1", 10, 20, 1, |x, y| lit.push((x, y)));
        assert_eq!(lit.len(), 1 + 2 + 1 + 1 + 3);
        assert!(lit.contains(&(11, 20)) && lit.contains(&(10, 24)) && lit.contains(&(12, 24)));
        let mut n = 0;
        draw_text("12", 0, 0, 2, |_, _| n += 1);
        assert_eq!(n, 4 * (8 + 11));
    }
}
