// SPDX-License-Identifier: MIT OR Apache-2.0
//! Turns a [`FrameRecord`] into the protobuf messages of each channel.

use prost_types::Timestamp;

use crate::proto::foxglove::{
    self, points_annotation, CircleAnnotation, Color, ImageAnnotations, Point2, PointsAnnotation,
    TextAnnotation,
};
use crate::proto::uvdar;
use crate::record::{
    BlinkerRecord, EmitterRecord, FrameRecord, Image, LogLevel, LogRecord, Pixel, StatusRecord,
    IMAGE_HEADROOM,
};
use crate::writer::Topic;

/// `frame_id` of the camera image (and its annotations).
pub const CAMERA_FRAME_ID: &str = "uvdar_camera";

/// A log time in nanoseconds as a protobuf timestamp.
pub fn timestamp(ns: u64) -> Timestamp {
    // Both parts fit: u64 ns / 1e9 < 2^35 and the remainder < 1e9.
    Timestamp {
        seconds: (ns / 1_000_000_000) as i64,
        nanos: (ns % 1_000_000_000) as i32,
    }
}

/// The inverse of [`timestamp`] (negative times clamp to 0).
pub fn timestamp_ns(t: &Timestamp) -> u64 {
    let s = u64::try_from(t.seconds).unwrap_or(0);
    let n = u64::try_from(t.nanos).unwrap_or(0);
    s.saturating_mul(1_000_000_000).saturating_add(n)
}

/// A small byte buffer on the stack (the image header is built without the heap).
struct StackBuf {
    bytes: [u8; IMAGE_HEADROOM],
    len: usize,
}

impl StackBuf {
    fn new() -> Self {
        Self {
            bytes: [0; IMAGE_HEADROOM],
            len: 0,
        }
    }

    fn push(&mut self, b: u8) {
        self.bytes[self.len] = b;
        self.len += 1;
    }

    fn extend_from_slice(&mut self, b: &[u8]) {
        self.bytes[self.len..self.len + b.len()].copy_from_slice(b);
        self.len += b.len();
    }

    fn as_slice(&self) -> &[u8] {
        &self.bytes[..self.len]
    }
}

fn put_varint(out: &mut StackBuf, mut v: u64) {
    while v >= 0x80 {
        out.push((v as u8) | 0x80);
        v >>= 7;
    }
    out.push(v as u8);
}

/// Encodes `foxglove.RawImage` (mono8) in place: the header is written into the image's
/// headroom right before the pixels, and the returned slice (header + pixels) is the message.
///
/// This is the recorder's hot path: 360 960 pixel bytes per frame are never copied by the
/// encoder, and nothing is allocated. Fields are written in the order 1, 2, 3, 4, 5, 7, 6 —
/// protobuf allows any order.
pub fn raw_image_in_place(image: &mut Image, log_time_ns: u64) -> &[u8] {
    let mut head = StackBuf::new();
    let ts = timestamp(log_time_ns);
    let mut ts_bytes = StackBuf::new();
    if ts.seconds != 0 {
        ts_bytes.push(0x08);
        put_varint(&mut ts_bytes, ts.seconds as u64);
    }
    if ts.nanos != 0 {
        ts_bytes.push(0x10);
        put_varint(&mut ts_bytes, ts.nanos as u64);
    }
    head.push(0x0a);
    put_varint(&mut head, ts_bytes.len as u64);
    head.extend_from_slice(ts_bytes.as_slice());
    for (tag, v) in [(0x15u8, image.width()), (0x1d, image.height())] {
        head.push(tag);
        head.extend_from_slice(&v.to_le_bytes());
    }
    head.push(0x22);
    head.push(5);
    head.extend_from_slice(b"mono8");
    head.push(0x2d);
    head.extend_from_slice(&image.width().to_le_bytes());
    head.push(0x3a);
    head.push(CAMERA_FRAME_ID.len() as u8);
    head.extend_from_slice(CAMERA_FRAME_ID.as_bytes());
    head.push(0x32);
    put_varint(&mut head, image.pixels().len() as u64);
    // The header is at most 12 (timestamp) + 10 + 7 + 5 + 14 + 6 bytes = 54 < IMAGE_HEADROOM.
    let start = IMAGE_HEADROOM - head.len;
    let buf = image.buffer_mut();
    buf[start..IMAGE_HEADROOM].copy_from_slice(head.as_slice());
    &buf[start..]
}

fn color(r: f64, g: f64, b: f64) -> Option<Color> {
    Some(Color { r, g, b, a: 1.0 })
}

fn point2(p: Pixel) -> Option<Point2> {
    // Pixel centres: the annotation origin is the top-left corner of the top-left pixel.
    Some(Point2 {
        x: f64::from(p.x) + 0.5,
        y: f64::from(p.y) + 0.5,
    })
}

fn circle(ts: Timestamp, at: Pixel, diameter: f64, rgb: (f64, f64, f64)) -> CircleAnnotation {
    CircleAnnotation {
        timestamp: Some(ts),
        position: point2(at),
        diameter,
        thickness: 1.5,
        fill_color: Some(Color {
            r: 0.0,
            g: 0.0,
            b: 0.0,
            a: 0.0,
        }),
        outline_color: color(rgb.0, rgb.1, rgb.2),
        metadata: Vec::new(),
    }
}

/// Colour of a blinker label: unmatched red, matched ones from a fixed palette by id.
pub fn blinker_rgb(id: i32) -> (f64, f64, f64) {
    const PALETTE: [(f64, f64, f64); 6] = [
        (0.2, 0.6, 1.0),
        (1.0, 0.4, 1.0),
        (0.3, 1.0, 1.0),
        (1.0, 0.6, 0.2),
        (0.6, 0.4, 1.0),
        (0.4, 1.0, 0.4),
    ];
    match usize::try_from(id) {
        Ok(i) => PALETTE[i % PALETTE.len()],
        Err(_) => (1.0, 0.2, 0.2),
    }
}

/// `foxglove.ImageAnnotations`: markers (green circles), sun points (yellow, larger, plus one
/// POINTS annotation with all of them), blinkers (circle and an id label, `?` when unmatched).
pub fn annotations(rec: &FrameRecord) -> ImageAnnotations {
    let ts = timestamp(rec.log_time_ns);
    let mut a = ImageAnnotations {
        timestamp: Some(ts),
        ..Default::default()
    };
    for &m in &rec.markers {
        a.circles.push(circle(ts, m, 7.0, (0.2, 1.0, 0.2)));
    }
    for &s in &rec.sun_points {
        a.circles.push(circle(ts, s, 14.0, (1.0, 0.9, 0.1)));
    }
    if !rec.sun_points.is_empty() {
        a.points.push(PointsAnnotation {
            timestamp: Some(ts),
            r#type: points_annotation::Type::Points as i32,
            points: rec.sun_points.iter().filter_map(|&p| point2(p)).collect(),
            outline_color: color(1.0, 0.9, 0.1),
            thickness: 3.0,
            ..Default::default()
        });
    }
    for b in rec.blinkers.iter().flatten() {
        let at = Pixel { x: b.x, y: b.y };
        let rgb = blinker_rgb(b.id);
        a.circles.push(circle(ts, at, 11.0, rgb));
        a.texts.push(TextAnnotation {
            timestamp: Some(ts),
            position: Some(Point2 {
                x: f64::from(b.x) + 7.0,
                y: f64::from(b.y) - 4.0,
            }),
            text: if b.id >= 0 {
                b.id.to_string()
            } else {
                "?".into()
            },
            font_size: 12.0,
            text_color: color(rgb.0, rgb.1, rgb.2),
            background_color: Some(Color {
                r: 0.0,
                g: 0.0,
                b: 0.0,
                a: 0.6,
            }),
            metadata: Vec::new(),
        });
    }
    a
}

fn pt(p: Pixel) -> uvdar::Point {
    uvdar::Point { x: p.x, y: p.y }
}

/// `uvdar.Detections`.
pub fn detections(rec: &FrameRecord) -> uvdar::Detections {
    uvdar::Detections {
        timestamp: Some(timestamp(rec.log_time_ns)),
        frame: rec.frame,
        words: rec
            .words
            .iter()
            .map(|w| uvdar::DetectionWord {
                raw: w.raw,
                x: w.x(),
                y: w.y(),
                marker: w.marker(),
                sun: w.sun(),
            })
            .collect(),
        markers: rec.markers.iter().copied().map(pt).collect(),
        sun_points: rec.sun_points.iter().copied().map(pt).collect(),
    }
}

/// A signal as '0'/'1' characters, oldest first.
pub fn signal_string(bits: &[bool]) -> String {
    bits.iter().map(|&b| if b { '1' } else { '0' }).collect()
}

/// `uvdar.Blinkers`.
pub fn blinkers(frame: u64, log_time_ns: u64, list: &[BlinkerRecord]) -> uvdar::Blinkers {
    uvdar::Blinkers {
        timestamp: Some(timestamp(log_time_ns)),
        frame,
        blinkers: list
            .iter()
            .map(|b| uvdar::Blinker {
                x: b.x,
                y: b.y,
                id: b.id,
                signal: signal_string(&b.signal),
                yaw: b.yaw,
                pitch: b.pitch,
                source: b.source.as_str().into(),
            })
            .collect(),
    }
}

/// `uvdar.TwinTruth`.
pub fn truth(frame: u64, log_time_ns: u64, list: &[EmitterRecord]) -> uvdar::TwinTruth {
    uvdar::TwinTruth {
        timestamp: Some(timestamp(log_time_ns)),
        frame,
        emitters: list
            .iter()
            .map(|e| uvdar::Emitter {
                id: e.id,
                x: e.x,
                y: e.y,
                visible: e.visible,
            })
            .collect(),
    }
}

/// `uvdar.Status`; the recorder adds its own drop count and note.
pub fn status(log_time_ns: u64, s: &StatusRecord, dropped: u64, note: &str) -> uvdar::Status {
    uvdar::Status {
        timestamp: Some(timestamp(log_time_ns)),
        state: s.state.clone(),
        fps: s.fps,
        frames: s.frames,
        dropped_frames: s.dropped_frames,
        missed_interrupts: s.missed_interrupts,
        markers_per_frame: s.markers_per_frame,
        ids: s.ids.clone(),
        ht4d_p50_ms: s.ht4d_p50_ms,
        ht4d_p99_ms: s.ht4d_p99_ms,
        latency_p99_ms: s.latency_p99_ms,
        thresholds: Some(uvdar::Thresholds {
            marker: s.thresholds.marker.into(),
            diff: s.thresholds.diff.into(),
            sun: s.thresholds.sun.into(),
        }),
        fpga_design_id: s.fpga_design_id.clone(),
        recorder_dropped: dropped,
        recording_note: note.into(),
    }
}

/// `foxglove.Log`.
pub fn log(rec: &LogRecord) -> foxglove::Log {
    let level = match rec.level {
        LogLevel::Debug => foxglove::log::Level::Debug,
        LogLevel::Info => foxglove::log::Level::Info,
        LogLevel::Warning => foxglove::log::Level::Warning,
        LogLevel::Error => foxglove::log::Level::Error,
    };
    foxglove::Log {
        timestamp: Some(timestamp(rec.log_time_ns)),
        level: level as i32,
        message: rec.message.clone(),
        name: rec.name.clone(),
        file: String::new(),
        line: 0,
    }
}

/// Encodes every message of a frame except the image, in the order recordings hold them
/// (annotations, detections, then blinkers, truth and status when the frame has them), and hands
/// each to `emit` with its topic; stops at `emit`'s first error.
///
/// `recorder_dropped` and `note` go into the status message (see [`status`]). The image, when
/// wanted, comes from [`raw_image_in_place`] and goes before these messages.
///
/// A one-off [`FrameEncoder`]; a writer that encodes frame after frame keeps its own encoder.
pub fn frame_messages<E>(
    rec: &FrameRecord,
    recorder_dropped: u64,
    note: &str,
    emit: impl FnMut(Topic, &[u8]) -> Result<(), E>,
) -> Result<(), E> {
    FrameEncoder::default().frame_messages(rec, recorder_dropped, note, emit)
}

/// Resizes `v` to `n` elements, moving the surplus to `spare` and taking new elements from it,
/// so that once both have grown to the largest size seen, no element (nor any buffer inside
/// one) is allocated or freed. The caller overwrites every field of every element.
fn resize_pooled<T: Default>(v: &mut Vec<T>, spare: &mut Vec<T>, n: usize) {
    if v.len() > n {
        spare.extend(v.drain(n..));
    }
    while v.len() < n {
        v.push(spare.pop().unwrap_or_default());
    }
}

fn set_str(dst: &mut String, src: &str) {
    dst.clear();
    dst.push_str(src);
}

/// Encodes the messages of frame after frame with the same bytes as [`annotations`],
/// [`detections`], [`blinkers`], [`truth`] and [`status`] would give, but into messages and an
/// output buffer it keeps: once it has seen the largest frame (most markers, blinkers, sun
/// points), encoding a frame allocates nothing.
#[derive(Debug, Default)]
pub struct FrameEncoder {
    annotations: ImageAnnotations,
    spare_texts: Vec<TextAnnotation>,
    spare_points: Vec<PointsAnnotation>,
    detections: uvdar::Detections,
    blinkers: uvdar::Blinkers,
    spare_blinkers: Vec<uvdar::Blinker>,
    truth: uvdar::TwinTruth,
    status: uvdar::Status,
    buf: Vec<u8>,
}

impl FrameEncoder {
    /// Like [`frame_messages`], with this encoder's buffers.
    pub fn frame_messages<E>(
        &mut self,
        rec: &FrameRecord,
        recorder_dropped: u64,
        note: &str,
        mut emit: impl FnMut(Topic, &[u8]) -> Result<(), E>,
    ) -> Result<(), E> {
        let t = rec.log_time_ns;
        self.fill_annotations(rec);
        encode_into(&self.annotations, &mut self.buf);
        emit(Topic::Annotations, &self.buf)?;
        self.fill_detections(rec);
        encode_into(&self.detections, &mut self.buf);
        emit(Topic::Detections, &self.buf)?;
        if let Some(list) = &rec.blinkers {
            self.fill_blinkers(rec.frame, t, list);
            encode_into(&self.blinkers, &mut self.buf);
            emit(Topic::Blinkers, &self.buf)?;
        }
        if let Some(list) = &rec.truth {
            let m = &mut self.truth;
            m.timestamp = Some(timestamp(t));
            m.frame = rec.frame;
            m.emitters.clear();
            m.emitters.extend(list.iter().map(|e| uvdar::Emitter {
                id: e.id,
                x: e.x,
                y: e.y,
                visible: e.visible,
            }));
            encode_into(&self.truth, &mut self.buf);
            emit(Topic::Truth, &self.buf)?;
        }
        if let Some(s) = &rec.status {
            self.fill_status(t, s, recorder_dropped, note);
            encode_into(&self.status, &mut self.buf);
            emit(Topic::Status, &self.buf)?;
        }
        Ok(())
    }

    /// [`annotations`], in place.
    fn fill_annotations(&mut self, rec: &FrameRecord) {
        let ts = timestamp(rec.log_time_ns);
        let a = &mut self.annotations;
        a.timestamp = Some(ts);
        a.circles.clear();
        for &m in &rec.markers {
            a.circles.push(circle(ts, m, 7.0, (0.2, 1.0, 0.2)));
        }
        for &s in &rec.sun_points {
            a.circles.push(circle(ts, s, 14.0, (1.0, 0.9, 0.1)));
        }
        let suns = usize::from(!rec.sun_points.is_empty());
        resize_pooled(&mut a.points, &mut self.spare_points, suns);
        if let Some(p) = a.points.first_mut() {
            p.timestamp = Some(ts);
            p.r#type = points_annotation::Type::Points as i32;
            p.points.clear();
            p.points
                .extend(rec.sun_points.iter().filter_map(|&q| point2(q)));
            p.outline_color = color(1.0, 0.9, 0.1);
            p.outline_colors.clear();
            p.fill_color = None;
            p.thickness = 3.0;
            p.metadata.clear();
        }
        let list = rec.blinkers.as_deref().unwrap_or_default();
        resize_pooled(&mut a.texts, &mut self.spare_texts, list.len());
        for (b, text) in list.iter().zip(a.texts.iter_mut()) {
            let at = Pixel { x: b.x, y: b.y };
            let rgb = blinker_rgb(b.id);
            a.circles.push(circle(ts, at, 11.0, rgb));
            text.timestamp = Some(ts);
            text.position = Some(Point2 {
                x: f64::from(b.x) + 7.0,
                y: f64::from(b.y) - 4.0,
            });
            text.text.clear();
            if b.id >= 0 {
                use std::fmt::Write as _;
                // Writing to a String cannot fail.
                let _ = write!(text.text, "{}", b.id);
            } else {
                text.text.push('?');
            }
            text.font_size = 12.0;
            text.text_color = color(rgb.0, rgb.1, rgb.2);
            text.background_color = Some(Color {
                r: 0.0,
                g: 0.0,
                b: 0.0,
                a: 0.6,
            });
            text.metadata.clear();
        }
    }

    /// [`detections`], in place.
    fn fill_detections(&mut self, rec: &FrameRecord) {
        let d = &mut self.detections;
        d.timestamp = Some(timestamp(rec.log_time_ns));
        d.frame = rec.frame;
        d.words.clear();
        d.words
            .extend(rec.words.iter().map(|w| uvdar::DetectionWord {
                raw: w.raw,
                x: w.x(),
                y: w.y(),
                marker: w.marker(),
                sun: w.sun(),
            }));
        d.markers.clear();
        d.markers.extend(rec.markers.iter().copied().map(pt));
        d.sun_points.clear();
        d.sun_points.extend(rec.sun_points.iter().copied().map(pt));
    }

    /// [`blinkers`], in place.
    fn fill_blinkers(&mut self, frame: u64, log_time_ns: u64, list: &[BlinkerRecord]) {
        let m = &mut self.blinkers;
        m.timestamp = Some(timestamp(log_time_ns));
        m.frame = frame;
        resize_pooled(&mut m.blinkers, &mut self.spare_blinkers, list.len());
        for (b, out) in list.iter().zip(m.blinkers.iter_mut()) {
            out.x = b.x;
            out.y = b.y;
            out.id = b.id;
            out.signal.clear();
            out.signal
                .extend(b.signal.iter().map(|&s| if s { '1' } else { '0' }));
            out.yaw = b.yaw;
            out.pitch = b.pitch;
            set_str(&mut out.source, b.source.as_str());
        }
    }

    /// [`status`], in place.
    fn fill_status(&mut self, log_time_ns: u64, s: &StatusRecord, dropped: u64, note: &str) {
        let m = &mut self.status;
        m.timestamp = Some(timestamp(log_time_ns));
        set_str(&mut m.state, &s.state);
        m.fps = s.fps;
        m.frames = s.frames;
        m.dropped_frames = s.dropped_frames;
        m.missed_interrupts = s.missed_interrupts;
        m.markers_per_frame = s.markers_per_frame;
        m.ids.clear();
        m.ids.extend_from_slice(&s.ids);
        m.ht4d_p50_ms = s.ht4d_p50_ms;
        m.ht4d_p99_ms = s.ht4d_p99_ms;
        m.latency_p99_ms = s.latency_p99_ms;
        m.thresholds = Some(uvdar::Thresholds {
            marker: s.thresholds.marker.into(),
            diff: s.thresholds.diff.into(),
            sun: s.thresholds.sun.into(),
        });
        set_str(&mut m.fpga_design_id, &s.fpga_design_id);
        m.recorder_dropped = dropped;
        set_str(&mut m.recording_note, note);
    }
}

/// Encodes `m` into `buf`, replacing its contents (keeps its capacity).
fn encode_into(m: &impl prost::Message, buf: &mut Vec<u8>) {
    buf.clear();
    // A Vec grows as needed, so the only error `encode` has (no room left) cannot happen.
    let _ = m.encode(buf);
}

#[cfg(test)]
mod tests {
    use prost::Message as _;

    use super::*;
    use crate::record::{BlinkerSource, DetectionWord};

    #[test]
    fn in_place_raw_image_decodes_like_a_prost_message() {
        for t in [
            0u64,
            1,
            999_999_999,
            1_000_000_000,
            1_765_620_000_123_456_789,
        ] {
            let pixels: Vec<u8> = (0..752 * 480).map(|i| (i % 251) as u8).collect();
            let mut img = Image::from_pixels(752, 480, &pixels).expect("size");
            let bytes = raw_image_in_place(&mut img, t).to_vec();
            let m = foxglove::RawImage::decode(bytes.as_slice()).expect("decodes");
            assert_eq!((m.width, m.height, m.step), (752, 480, 752));
            assert_eq!(
                (m.encoding.as_str(), m.frame_id.as_str()),
                ("mono8", CAMERA_FRAME_ID)
            );
            assert_eq!(m.data, pixels);
            assert_eq!(timestamp_ns(&m.timestamp.unwrap_or_default()), t);
        }
    }

    #[test]
    fn annotations_label_blinkers_and_mark_everything() {
        let rec = FrameRecord {
            frame: 3,
            log_time_ns: 5,
            words: vec![DetectionWord::new(1, 2, true, false)],
            markers: vec![Pixel { x: 1, y: 2 }, Pixel { x: 10, y: 20 }],
            sun_points: vec![Pixel { x: 100, y: 100 }],
            blinkers: Some(vec![
                BlinkerRecord {
                    x: 1,
                    y: 2,
                    id: 4,
                    signal: vec![true, false],
                    yaw: Some(0.5),
                    pitch: None,
                    source: BlinkerSource::Visible,
                },
                BlinkerRecord {
                    x: 9,
                    y: 9,
                    id: -1,
                    signal: vec![],
                    yaw: None,
                    pitch: None,
                    source: BlinkerSource::Hough,
                },
            ]),
            ..Default::default()
        };
        let a = annotations(&rec);
        assert_eq!(a.circles.len(), 2 + 1 + 2);
        let labels: Vec<&str> = a.texts.iter().map(|t| t.text.as_str()).collect();
        assert_eq!(labels, ["4", "?"]);
        assert_eq!(a.points[0].points.len(), 1);
        let b = blinkers(3, 5, rec.blinkers.as_deref().unwrap_or_default());
        assert_eq!(b.blinkers[0].signal, "10");
        assert_eq!(b.blinkers[1].source, "hough");
        let d = detections(&rec);
        assert_eq!(
            (d.words[0].x, d.words[0].y, d.words[0].marker),
            (1, 2, true)
        );
    }

    /// Frames whose lists grow, shrink and vanish (sun points, blinkers with and without ids,
    /// truth, status), to exercise the encoder's reuse of its elements.
    fn varied_frame(n: u64) -> FrameRecord {
        let k = (n * 7 % 5) as i32;
        FrameRecord {
            frame: n,
            log_time_ns: 1_765_620_000_000_000_000 + n * 16_666_667,
            words: (0..k as u16)
                .map(|i| DetectionWord::new(i * 3, i + 1, i % 2 == 0, i % 3 == 0))
                .collect(),
            markers: (0..k).map(|i| Pixel { x: i * 11, y: 5 }).collect(),
            sun_points: (0..(n % 3) as i32)
                .map(|i| Pixel { x: i, y: 400 })
                .collect(),
            blinkers: (n % 4 != 3).then(|| {
                (0..(n * 3 % 4) as i32)
                    .map(|i| BlinkerRecord {
                        x: i * 20,
                        y: 7,
                        id: if i == 1 { -1 } else { i * 5 + n as i32 },
                        signal: (0..(i as usize * 5 % 15)).map(|b| b % 2 == 0).collect(),
                        yaw: (i % 2 == 0).then_some(0.25),
                        pitch: None,
                        source: if i % 2 == 0 {
                            BlinkerSource::Visible
                        } else {
                            BlinkerSource::Hough
                        },
                    })
                    .collect()
            }),
            truth: (n % 2 == 0).then(|| {
                vec![EmitterRecord {
                    id: 3,
                    x: 1.5,
                    y: n as f64,
                    visible: n % 4 == 0,
                }]
            }),
            status: (n % 5 == 0).then(|| StatusRecord {
                state: if n % 10 == 0 { "running" } else { "degraded" }.into(),
                ids: (0..(n % 7) as i32).collect(),
                fpga_design_id: "d".repeat((n % 3) as usize),
                ..Default::default()
            }),
            ..Default::default()
        }
    }

    #[test]
    fn a_reused_encoder_gives_the_bytes_of_fresh_messages() {
        let mut enc = FrameEncoder::default();
        for n in 0..40 {
            let rec = varied_frame(n);
            let note = if n % 2 == 0 { "" } else { "note" };
            let mut got = Vec::new();
            enc.frame_messages(&rec, n, note, |topic, bytes| {
                got.push((topic, bytes.to_vec()));
                Ok::<_, ()>(())
            })
            .expect("encodes");
            let t = rec.log_time_ns;
            let mut want = vec![
                (Topic::Annotations, annotations(&rec).encode_to_vec()),
                (Topic::Detections, detections(&rec).encode_to_vec()),
            ];
            if let Some(list) = &rec.blinkers {
                want.push((
                    Topic::Blinkers,
                    blinkers(rec.frame, t, list).encode_to_vec(),
                ));
            }
            if let Some(list) = &rec.truth {
                want.push((Topic::Truth, truth(rec.frame, t, list).encode_to_vec()));
            }
            if let Some(s) = &rec.status {
                want.push((Topic::Status, status(t, s, n, note).encode_to_vec()));
            }
            assert_eq!(got, want, "frame {n}");
        }
    }

    #[test]
    fn timestamps_round_trip() {
        for ns in [0, 1, 1_000_000_000, u64::from(u32::MAX) * 3_000_000_000] {
            assert_eq!(timestamp_ns(&timestamp(ns)), ns);
        }
    }
}
