// SPDX-License-Identifier: MIT OR Apache-2.0
//! Annotated PNG frames and contact sheets for `uvdar-hps review export|sheet`.

use image::{Rgb, RgbImage};

use crate::encode::blinker_rgb;
use crate::font::draw_text;
use crate::read::Frame;

/// Why a frame could not be drawn.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum RenderError {
    /// The image is not mono8 of its stated size.
    #[error("image at {log_time_ns} ns is not mono8 {width}x{height} ({len} bytes, encoding {encoding:?})")]
    BadImage {
        /// Log time of the frame.
        log_time_ns: u64,
        /// Stated width.
        width: u32,
        /// Stated height.
        height: u32,
        /// Bytes present.
        len: usize,
        /// Stated encoding.
        encoding: String,
    },
}

fn rgb8(c: (f64, f64, f64)) -> Rgb<u8> {
    // Clamped to 0..=255 first.
    #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
    let q = |v: f64| (v.clamp(0.0, 1.0) * 255.0).round() as u8;
    Rgb([q(c.0), q(c.1), q(c.2)])
}

fn put(img: &mut RgbImage, x: i32, y: i32, c: Rgb<u8>) {
    if let (Ok(x), Ok(y)) = (u32::try_from(x), u32::try_from(y)) {
        if x < img.width() && y < img.height() {
            img.put_pixel(x, y, c);
        }
    }
}

/// A circle outline of radius `r` around (`cx`, `cy`).
fn ring(img: &mut RgbImage, cx: i32, cy: i32, r: i32, c: Rgb<u8>) {
    for dy in -r - 1..=r + 1 {
        for dx in -r - 1..=r + 1 {
            let d2 = dx * dx + dy * dy;
            if d2 >= (r - 1) * (r - 1) && d2 <= r * r + r {
                put(img, cx + dx, cy + dy, c);
            }
        }
    }
}

fn cross(img: &mut RgbImage, cx: i32, cy: i32, c: Rgb<u8>) {
    for d in -3..=3 {
        put(img, cx + d, cy, c);
        put(img, cx, cy + d, c);
    }
}

/// The frame's image with its overlay: markers (green rings), sun points (yellow, larger),
/// blinkers (a ring in the id's colour and the id, `?` when unmatched), twin truth (grey
/// crosses) and the frame number. `None` when the frame has no image.
pub fn annotate(frame: &Frame) -> Result<Option<RgbImage>, RenderError> {
    let Some(raw) = &frame.image else {
        return Ok(None);
    };
    let (w, h) = (raw.width, raw.height);
    let step = raw.step as usize;
    let ok = raw.encoding == "mono8"
        && w > 0
        && step >= w as usize
        && raw.data.len() >= step * (h as usize).saturating_sub(1) + w as usize;
    if !ok {
        return Err(RenderError::BadImage {
            log_time_ns: frame.log_time_ns,
            width: w,
            height: h,
            len: raw.data.len(),
            encoding: raw.encoding.clone(),
        });
    }
    let mut img = RgbImage::from_fn(w, h, |x, y| {
        let v = raw.data[y as usize * step + x as usize];
        Rgb([v, v, v])
    });
    if let Some(t) = &frame.truth {
        for e in t.emitters.iter().filter(|e| e.visible) {
            // `as` saturates: an emitter far outside the image is drawn nowhere.
            #[allow(clippy::cast_possible_truncation)]
            cross(
                &mut img,
                e.x.round() as i32,
                e.y.round() as i32,
                Rgb([160, 160, 160]),
            );
        }
    }
    if let Some(d) = &frame.detections {
        for m in &d.markers {
            ring(&mut img, m.x, m.y, 4, Rgb([50, 255, 50]));
        }
        for s in &d.sun_points {
            ring(&mut img, s.x, s.y, 8, Rgb([255, 230, 25]));
        }
    }
    if let Some(b) = &frame.blinkers {
        for bl in &b.blinkers {
            let c = rgb8(blinker_rgb(bl.id));
            ring(&mut img, bl.x, bl.y, 6, c);
            let label = if bl.id >= 0 {
                bl.id.to_string()
            } else {
                "?".into()
            };
            draw_text(&label, bl.x + 8, bl.y - 12, 2, |x, y| {
                put(&mut img, x, y, c)
            });
        }
    }
    if let Some(n) = frame.number() {
        draw_text(&format!("#{n}"), 4, 4, 2, |x, y| {
            put(&mut img, x, y, Rgb([255, 255, 255]))
        });
    }
    Ok(Some(img))
}

/// Halves an image (2×2 box average), for sheet thumbnails.
pub fn half(img: &RgbImage) -> RgbImage {
    let (w, h) = ((img.width() / 2).max(1), (img.height() / 2).max(1));
    RgbImage::from_fn(w, h, |x, y| {
        let mut acc = [0u32; 3];
        for (dx, dy) in [(0, 0), (1, 0), (0, 1), (1, 1)] {
            let p = img.get_pixel(
                (2 * x + dx).min(img.width() - 1),
                (2 * y + dy).min(img.height() - 1),
            );
            for (a, v) in acc.iter_mut().zip(p.0) {
                *a += u32::from(v);
            }
        }
        // The mean of four bytes is a byte.
        #[allow(clippy::cast_possible_truncation)]
        let mean = acc.map(|v| (v / 4) as u8);
        Rgb(mean)
    })
}

/// Lays thumbnails out `columns` wide with a 4-pixel dark gap; all must have the first's size.
pub fn sheet(thumbs: &[RgbImage], columns: u32) -> Option<RgbImage> {
    let first = thumbs.first()?;
    let (tw, th) = (first.width(), first.height());
    let count = u32::try_from(thumbs.len()).ok()?;
    let columns = columns.clamp(1, count);
    let rows = count.div_ceil(columns);
    let gap = 4;
    let mut out = RgbImage::from_pixel(
        columns * (tw + gap) + gap,
        rows * (th + gap) + gap,
        Rgb([24, 24, 32]),
    );
    for (i, t) in (0u32..).zip(thumbs) {
        let (col, row) = (i % columns, i / columns);
        let (ox, oy) = (gap + col * (tw + gap), gap + row * (th + gap));
        for (x, y, p) in t.enumerate_pixels() {
            if x < tw && y < th {
                out.put_pixel(ox + x, oy + y, *p);
            }
        }
    }
    Some(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::proto::{foxglove, uvdar};

    fn frame() -> Frame {
        Frame {
            log_time_ns: 1,
            image: Some(foxglove::RawImage {
                width: 64,
                height: 48,
                step: 64,
                encoding: "mono8".into(),
                data: vec![10; 64 * 48],
                ..Default::default()
            }),
            detections: Some(uvdar::Detections {
                frame: 5,
                markers: vec![uvdar::Point { x: 20, y: 20 }],
                ..Default::default()
            }),
            blinkers: Some(uvdar::Blinkers {
                frame: 5,
                blinkers: vec![uvdar::Blinker {
                    x: 40,
                    y: 30,
                    id: 3,
                    ..Default::default()
                }],
                ..Default::default()
            }),
            ..Default::default()
        }
    }

    #[test]
    fn overlay_colours_marker_and_blinker_pixels() {
        let img = annotate(&frame()).expect("draws").expect("has image");
        assert_eq!(
            *img.get_pixel(24, 20),
            Rgb([50, 255, 50]),
            "marker ring, radius 4"
        );
        assert_eq!(
            *img.get_pixel(20, 20),
            Rgb([10, 10, 10]),
            "centre untouched"
        );
        assert_eq!(
            *img.get_pixel(46, 30),
            rgb8(blinker_rgb(3)),
            "blinker ring, radius 6"
        );
        // The "3" label: top row of the glyph at (48..54, 18..20).
        assert_eq!(*img.get_pixel(48, 18), rgb8(blinker_rgb(3)));
    }

    #[test]
    fn bad_images_are_errors_not_panics() {
        let mut f = frame();
        if let Some(i) = f.image.as_mut() {
            i.data.truncate(100);
        }
        assert!(annotate(&f).is_err());
        f.image = None;
        assert_eq!(annotate(&f), Ok(None));
    }

    #[test]
    fn sheet_places_thumbnails_in_a_grid() {
        let a = RgbImage::from_pixel(10, 6, Rgb([255, 0, 0]));
        let s = sheet(&[a.clone(), a.clone(), a], 2).expect("sheet");
        assert_eq!((s.width(), s.height()), (2 * 14 + 4, 2 * 10 + 4));
        assert_eq!(*s.get_pixel(4, 4), Rgb([255, 0, 0]));
        assert_eq!(
            *s.get_pixel(18, 4),
            Rgb([255, 0, 0]),
            "second goes right of the first"
        );
        assert_eq!(*s.get_pixel(4, 14), Rgb([255, 0, 0]), "third starts row 2");
        assert_eq!(*s.get_pixel(18, 14), Rgb([24, 24, 32]), "empty cell");
        assert_eq!(half(&RgbImage::new(10, 6)).dimensions(), (5, 3));
    }
}
