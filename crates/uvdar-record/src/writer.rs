// SPDX-License-Identifier: MIT OR Apache-2.0
//! The synchronous MCAP writer under the recorder thread: one file, one frame at a time.

use std::collections::BTreeMap;
use std::io::{Seek, Write};
use std::time::{Duration, Instant};

use mcap::records::{MessageHeader, Metadata};
use mcap::{McapResult, WriteOptions};
use prost::Message as _;

use crate::config::{Compression, WriterSettings};
use crate::encode;
use crate::record::{FrameRecord, LogRecord, RecordingMetadata};

/// The channels of a recording, in the order of [`Topic::ALL`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Topic {
    /// `/camera/image`, `foxglove.RawImage` (mono8).
    Image,
    /// `/uvdar/annotations`, `foxglove.ImageAnnotations`.
    Annotations,
    /// `/uvdar/detections`, `uvdar.Detections`.
    Detections,
    /// `/uvdar/blinkers`, `uvdar.Blinkers`.
    Blinkers,
    /// `/uvdar/status`, `uvdar.Status`.
    Status,
    /// `/twin/truth`, `uvdar.TwinTruth`.
    Truth,
    /// `/log`, `foxglove.Log`.
    Log,
}

impl Topic {
    /// Every topic.
    pub const ALL: [Topic; 7] = [
        Topic::Image,
        Topic::Annotations,
        Topic::Detections,
        Topic::Blinkers,
        Topic::Status,
        Topic::Truth,
        Topic::Log,
    ];

    /// The channel's topic name.
    pub fn name(self) -> &'static str {
        match self {
            Topic::Image => "/camera/image",
            Topic::Annotations => "/uvdar/annotations",
            Topic::Detections => "/uvdar/detections",
            Topic::Blinkers => "/uvdar/blinkers",
            Topic::Status => "/uvdar/status",
            Topic::Truth => "/twin/truth",
            Topic::Log => "/log",
        }
    }

    /// The fully-qualified protobuf message name (the MCAP schema name).
    pub fn schema(self) -> &'static str {
        match self {
            Topic::Image => "foxglove.RawImage",
            Topic::Annotations => "foxglove.ImageAnnotations",
            Topic::Detections => "uvdar.Detections",
            Topic::Blinkers => "uvdar.Blinkers",
            Topic::Status => "uvdar.Status",
            Topic::Truth => "uvdar.TwinTruth",
            Topic::Log => "foxglove.Log",
        }
    }

    /// The topic of a channel name.
    pub fn from_name(name: &str) -> Option<Topic> {
        Topic::ALL.into_iter().find(|t| t.name() == name)
    }

    fn index(self) -> usize {
        self as usize
    }
}

/// Counters of one file.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct WriterStats {
    /// Frames written.
    pub frames: u64,
    /// Images written (after decimation).
    pub images: u64,
    /// Messages written, all channels.
    pub messages: u64,
    /// Flushes (each closes a chunk).
    pub flushes: u64,
    /// Log time of the first and last message.
    pub first_log_ns: Option<u64>,
    /// Log time of the last message.
    pub last_log_ns: Option<u64>,
}

/// Writes the frames of one recording into an MCAP file.
///
/// Compression runs on the calling thread (no zstd worker threads), chunks close between frames
/// once they hold the configured size, and [`RecordingWriter::write_frame`] flushes (closing the chunk) at least
/// once per flush interval of wall time or of log time, so a crash loses at most that much.
pub struct RecordingWriter<W: Write + Seek> {
    mcap: mcap::Writer<W>,
    settings: WriterSettings,
    channels: [Option<u16>; 7],
    sequence: [u32; 7],
    images_offered: u64,
    last_flush_wall: Instant,
    last_flush_log: Option<u64>,
    dirty: bool,
    chunk_bytes: u64,
    stats: WriterStats,
    encoder: encode::FrameEncoder,
}

impl<W: Write + Seek> std::fmt::Debug for RecordingWriter<W> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("RecordingWriter")
            .field("stats", &self.stats)
            .finish_non_exhaustive()
    }
}

/// The `compression_level` that selects LZ4 fast mode with `acceleration` (≥ 1).
///
/// liblz4's frame API (`LZ4F_preferences_t.compressionLevel`, a C `int`; lz4frame.h) takes 0 for
/// the default fast mode, 3..=12 for LZ4-HC and negative values for fast mode with acceleration
/// `-level`. The mcap and lz4 crates pass the level as a `u32` and the lz4-sys binding types the
/// field as `c_uint`: the same 32 bits, so the two's complement of the acceleration reaches
/// liblz4 as the negative level it documents (`acceleration_changes_the_lz4_output` checks it).
fn lz4_level(acceleration: u32) -> u32 {
    if acceleration <= 1 {
        0
    } else {
        // acceleration ≤ MAX_LZ4_ACCELERATION (validated), so the negation cannot overflow.
        (-(acceleration.min(i32::MAX as u32) as i32)) as u32
    }
}

impl<W: Write + Seek> RecordingWriter<W> {
    /// Starts a recording on `sink` and writes the `uvdar` metadata record.
    ///
    /// `settings` must have been validated ([`WriterSettings::validate`]).
    pub fn new(sink: W, settings: &WriterSettings, meta: &RecordingMetadata) -> McapResult<Self> {
        let level = match settings.compression {
            Compression::Zstd => 1,
            Compression::Lz4 => lz4_level(settings.lz4_acceleration),
            Compression::None => 0,
        };
        let options = WriteOptions::new()
            .compression(settings.compression.to_mcap())
            .compression_level(level)
            .compression_threads(0)
            // Chunks are closed here, between frames (see `write_frame`), so a chunk never holds
            // half a frame and a recovered file has only whole frames.
            .chunk_size(None)
            .calculate_chunk_crcs(settings.chunk_crcs)
            // Chunk CRCs already cover the content; a second CRC over the compressed bytes would
            // double the crc32 work on an A9 that has no CRC instructions.
            .calculate_data_section_crc(false)
            .library(concat!("uvdar-record ", env!("CARGO_PKG_VERSION")));
        let mut mcap = options.create(sink)?;
        mcap.write_metadata(&Metadata {
            name: "uvdar".into(),
            metadata: meta.to_map(),
        })?;
        Ok(Self {
            mcap,
            settings: settings.clone(),
            channels: [None; 7],
            sequence: [0; 7],
            images_offered: 0,
            last_flush_wall: Instant::now(),
            last_flush_log: None,
            dirty: false,
            chunk_bytes: 0,
            stats: WriterStats::default(),
            encoder: encode::FrameEncoder::default(),
        })
    }

    /// Counters so far.
    pub fn stats(&self) -> WriterStats {
        self.stats
    }

    fn channel(&mut self, topic: Topic) -> McapResult<u16> {
        if let Some(id) = self.channels[topic.index()] {
            return Ok(id);
        }
        let data = topic.schema_data();
        let schema = self
            .mcap
            .add_schema(topic.schema(), topic.schema_encoding(), &data)?;
        let id = self
            .mcap
            .add_channel(schema, topic.name(), topic.encoding(), &BTreeMap::new())?;
        self.channels[topic.index()] = Some(id);
        Ok(id)
    }

    fn put(&mut self, topic: Topic, log_time: u64, data: &[u8]) -> McapResult<()> {
        let channel_id = self.channel(topic)?;
        let seq = &mut self.sequence[topic.index()];
        *seq = seq.wrapping_add(1);
        let header = MessageHeader {
            channel_id,
            sequence: *seq,
            log_time,
            publish_time: log_time,
        };
        self.mcap.write_to_known_channel(&header, data)?;
        self.dirty = true;
        self.chunk_bytes += data.len() as u64;
        self.stats.messages += 1;
        self.stats.first_log_ns.get_or_insert(log_time);
        self.stats.last_log_ns = Some(self.stats.last_log_ns.map_or(log_time, |l| l.max(log_time)));
        Ok(())
    }

    /// Writes every message of one frame (all with the frame's log time), then flushes if due.
    ///
    /// `recorder_dropped` and `note` go into the frame's status message, if it has one.
    pub fn write_frame(
        &mut self,
        rec: &mut FrameRecord,
        recorder_dropped: u64,
        note: &str,
    ) -> McapResult<()> {
        let t = rec.log_time_ns;
        if let Some(img) = rec.image.as_mut() {
            let keep = self.images_offered % u64::from(self.settings.image_every) == 0;
            self.images_offered += 1;
            if keep {
                let bytes = encode::raw_image_in_place(img, t);
                let channel_id = self.channel(Topic::Image)?;
                let seq = &mut self.sequence[Topic::Image.index()];
                *seq = seq.wrapping_add(1);
                let header = MessageHeader {
                    channel_id,
                    sequence: *seq,
                    log_time: t,
                    publish_time: t,
                };
                self.chunk_bytes += bytes.len() as u64;
                self.mcap.write_to_known_channel(&header, bytes)?;
                self.dirty = true;
                self.stats.messages += 1;
                self.stats.images += 1;
            }
        }
        // The encoder's buffers are reused frame after frame (no allocation once warm); it is
        // taken out for the call because `put` borrows the whole writer.
        let mut encoder = std::mem::take(&mut self.encoder);
        let written = encoder.frame_messages(rec, recorder_dropped, note, |topic, bytes| {
            self.put(topic, t, bytes)
        });
        self.encoder = encoder;
        written?;
        self.stats.frames += 1;
        self.flush_if_due(t)
    }

    /// Writes an already-encoded message (for tools that copy or regenerate channels, such as
    /// `review rerun`); call [`RecordingWriter::end_frame`] after each frame's messages.
    pub fn write_raw(&mut self, topic: Topic, log_time: u64, data: &[u8]) -> McapResult<()> {
        self.put(topic, log_time, data)
    }

    /// Ends a frame written with [`RecordingWriter::write_raw`]: counts it and flushes if due.
    pub fn end_frame(&mut self, log_time: u64) -> McapResult<()> {
        self.stats.frames += 1;
        self.flush_if_due(log_time)
    }

    /// Writes one `/log` line.
    pub fn write_log(&mut self, rec: &LogRecord) -> McapResult<()> {
        self.put(
            Topic::Log,
            rec.log_time_ns,
            &encode::log(rec).encode_to_vec(),
        )
    }

    /// Writes a metadata record (closes the current chunk).
    pub fn write_metadata(&mut self, name: &str, map: BTreeMap<String, String>) -> McapResult<()> {
        self.mcap.write_metadata(&Metadata {
            name: name.into(),
            metadata: map,
        })
    }

    fn flush_if_due(&mut self, log_time: u64) -> McapResult<()> {
        let interval = self.settings.flush_interval;
        let log_due = match self.last_flush_log {
            Some(last) => Duration::from_nanos(log_time.saturating_sub(last)) >= interval,
            None => {
                self.last_flush_log = Some(log_time);
                false
            }
        };
        let full = self.chunk_bytes >= self.settings.chunk_size;
        if full || log_due || self.last_flush_wall.elapsed() >= interval {
            self.flush()?;
            self.last_flush_log = Some(log_time);
        }
        Ok(())
    }

    /// Flushes when messages are waiting and the last flush is a flush interval (wall time) old:
    /// call this when no frame has arrived for a while, so a stalled camera still gets its last
    /// frames onto the card.
    pub fn flush_if_stale(&mut self) -> McapResult<bool> {
        if self.dirty && self.last_flush_wall.elapsed() >= self.settings.flush_interval {
            self.flush()?;
            return Ok(true);
        }
        Ok(false)
    }

    /// Closes the current chunk and flushes the sink (which syncs, for files that ask for it).
    pub fn flush(&mut self) -> McapResult<()> {
        self.mcap.flush()?;
        self.dirty = false;
        self.chunk_bytes = 0;
        self.last_flush_wall = Instant::now();
        self.stats.flushes += 1;
        Ok(())
    }

    /// Writes the summary and footer and returns the sink (flushed).
    pub fn finish(mut self) -> McapResult<W> {
        self.mcap.finish()?;
        let mut sink = self.mcap.into_inner();
        sink.flush()?;
        Ok(sink)
    }
}

#[cfg(test)]
mod tests {
    use std::io::Cursor;

    use mcap::read::Summary;

    use super::*;
    use crate::record::{Image, Pixel};

    fn frame(n: u64) -> FrameRecord {
        let mut img = Image::zeroed(752, 480);
        for (i, p) in img.pixels_mut().iter_mut().enumerate() {
            *p = ((i as u64 * 7 + n * 13) % 29) as u8;
        }
        FrameRecord {
            frame: n,
            log_time_ns: 5_000_000_000 + n * 16_666_667,
            image: Some(img),
            markers: vec![Pixel { x: 1, y: 2 }],
            blinkers: Some(Vec::new()),
            ..Default::default()
        }
    }

    fn write(settings: &WriterSettings, frames: u64) -> (WriterStats, Vec<u8>) {
        let meta = RecordingMetadata::default();
        let mut w = RecordingWriter::new(Cursor::new(Vec::new()), settings, &meta).expect("new");
        for n in 0..frames {
            w.write_frame(&mut frame(n), 0, "").expect("frame");
        }
        let stats = w.stats();
        (stats, w.finish().expect("finish").into_inner())
    }

    #[test]
    fn acceleration_changes_the_lz4_output() {
        let mut sizes = Vec::new();
        for acceleration in [1, 8, 64] {
            let s = WriterSettings {
                lz4_acceleration: acceleration,
                ..WriterSettings::default()
            };
            let meta = RecordingMetadata::default();
            let mut w = RecordingWriter::new(Cursor::new(Vec::new()), &s, &meta).expect("new");
            // Sensor-noise images (12 ± 2 grey levels, xorshift): the case acceleration is for.
            let mut x = 0x9e37_79b9_u32;
            for n in 0..6 {
                let mut f = frame(n);
                if let Some(img) = f.image.as_mut() {
                    for p in img.pixels_mut() {
                        x ^= x << 13;
                        x ^= x >> 17;
                        x ^= x << 5;
                        *p = 10 + (x % 5) as u8;
                    }
                }
                w.write_frame(&mut f, 0, "").expect("frame");
            }
            let stats = w.stats();
            let bytes = w.finish().expect("finish").into_inner();
            let summary = Summary::read(&bytes).expect("summary").expect("present");
            sizes.push(
                summary
                    .chunk_indexes
                    .iter()
                    .map(|c| c.compressed_size)
                    .sum::<u64>(),
            );
            // Every message reads back (the mcap reader decompresses and checks the CRCs).
            let mut read = 0u64;
            for m in mcap::MessageStream::new(&bytes).expect("stream") {
                m.expect("message");
                read += 1;
            }
            assert_eq!(read, stats.messages);
        }
        // Faster modes give bigger chunks: a level that did not reach liblz4 would not.
        assert!(sizes[0] < sizes[1] && sizes[1] < sizes[2], "{sizes:?}");
    }

    #[test]
    fn images_are_decimated_and_everything_else_kept() {
        let s = WriterSettings {
            image_every: 3,
            ..WriterSettings::default()
        };
        let (stats, _) = write(&s, 10);
        assert_eq!((stats.frames, stats.images), (10, 4));
        // 4 images + 10 × (annotations, detections, blinkers).
        assert_eq!(stats.messages, 4 + 30);
    }

    #[test]
    fn flushes_once_per_interval_of_log_time_and_never_split_a_frame() {
        let s = WriterSettings {
            image_every: 1,
            chunk_size: 4 << 20,
            flush_interval: Duration::from_millis(500),
            ..WriterSettings::default()
        };
        // 120 images of 361 KB: the 4 MiB size closes a chunk about every 12 frames (wall-time
        // flushes on a slow machine can only add chunks, so only bounds are checked).
        let (stats, bytes) = write(&s, 120);
        let summary = Summary::read(&bytes).expect("summary").expect("present");
        let chunks = &summary.chunk_indexes;
        let one_frame = 400_000;
        assert!(stats.flushes >= 120 * 360_960 / ((4 << 20) + one_frame));
        for pair in chunks.windows(2) {
            assert!(
                pair[0].message_end_time < pair[1].message_start_time,
                "a frame's messages span two chunks"
            );
        }
        for c in chunks {
            assert!(
                c.uncompressed_size < (4 << 20) + one_frame,
                "chunk overfull: {c:?}"
            );
        }
    }

    #[test]
    fn small_frames_flush_by_log_time() {
        let s = WriterSettings {
            flush_interval: Duration::from_millis(500),
            ..WriterSettings::default()
        };
        let meta = RecordingMetadata::default();
        let mut w = RecordingWriter::new(Cursor::new(Vec::new()), &s, &meta).expect("new");
        for n in 0..120 {
            let mut f = FrameRecord {
                frame: n,
                log_time_ns: 5_000_000_000 + n * 16_666_667,
                markers: vec![Pixel { x: 3, y: 4 }],
                ..Default::default()
            };
            w.write_frame(&mut f, 0, "").expect("frame");
        }
        // 120 frames at 60 FPS = 2 s of log time: at least one flush per 500 ms of it (a slow
        // machine may add wall-time flushes), and no chunk spans more than the interval plus the
        // frame that triggered its flush.
        assert!(w.stats().flushes >= 3, "{} flushes", w.stats().flushes);
        let bytes = w.finish().expect("finish").into_inner();
        let summary = Summary::read(&bytes).expect("summary").expect("present");
        for c in &summary.chunk_indexes {
            assert!(
                c.message_end_time - c.message_start_time <= 500_000_000 + 16_666_667,
                "{c:?}"
            );
        }
    }
}
