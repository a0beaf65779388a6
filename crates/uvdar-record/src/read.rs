// SPDX-License-Identifier: MIT OR Apache-2.0
//! Reading recordings back: every record in file order, messages decoded per channel, and frames
//! (the messages sharing one log time) for the review tools.

use std::collections::BTreeMap;
use std::io::Read;
use std::path::{Path, PathBuf};

use mcap::read::parse_record;
use mcap::records::Record;
use mcap::sans_io::{LinearReadEvent, LinearReader, LinearReaderOptions};
use prost::Message as _;

use crate::proto::{foxglove, uvdar};
use crate::writer::Topic;

/// Largest record or decompressed chunk accepted: a corrupt size field must give an error, not
/// an allocation of petabytes (our chunks are at most 4 MiB plus one frame).
pub const RECORD_LIMIT: usize = 256 << 20;

/// Why a file could not be read.
#[derive(Debug, thiserror::Error)]
pub enum ReadError {
    /// The file could not be read at all.
    #[error("cannot read {path}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The OS error.
        source: std::io::Error,
    },
    /// The file does not start with the MCAP magic.
    #[error("{path} is not an mcap file")]
    NotMcap {
        /// The file.
        path: PathBuf,
    },
    /// The file is truncated or corrupt past some point.
    #[error(
        "{path} is damaged ({detail}); `uvdar-hps review recover` salvages its complete chunks"
    )]
    Damaged {
        /// The file.
        path: PathBuf,
        /// What the MCAP reader said.
        detail: String,
    },
    /// A message does not decode as its channel's protobuf type.
    #[error("{path}: message {sequence} on {topic} does not decode: {detail}")]
    Decode {
        /// The file.
        path: PathBuf,
        /// Channel topic.
        topic: &'static str,
        /// The message's sequence number.
        sequence: u32,
        /// What prost said.
        detail: String,
    },
    /// An MCAP file, but not a UVDAR recording (none of our channels).
    #[error("{path} is an mcap file but not a uvdar recording (no uvdar channels)")]
    Foreign {
        /// The file.
        path: PathBuf,
    },
}

/// One decoded message.
#[derive(Debug, Clone, PartialEq)]
pub enum Payload {
    /// `/camera/image`.
    Image(foxglove::RawImage),
    /// `/uvdar/annotations`.
    Annotations(foxglove::ImageAnnotations),
    /// `/uvdar/detections`.
    Detections(uvdar::Detections),
    /// `/uvdar/blinkers`.
    Blinkers(uvdar::Blinkers),
    /// `/uvdar/status`.
    Status(uvdar::Status),
    /// `/twin/truth`.
    Truth(uvdar::TwinTruth),
    /// `/log`.
    Log(foxglove::Log),
}

/// What a scan of the file sees, in file order.
#[derive(Debug)]
pub enum Event<'a> {
    /// A metadata record (`uvdar` at the start, `uvdar.recorder` at the end).
    Metadata {
        /// Record name.
        name: &'a str,
        /// Its keys and values.
        map: &'a BTreeMap<String, String>,
    },
    /// A message on one of our channels.
    Message {
        /// Its channel.
        topic: Topic,
        /// Log time (ns).
        log_time: u64,
        /// Channel sequence number.
        sequence: u32,
        /// The protobuf bytes.
        data: &'a [u8],
    },
    /// A message on a channel that is not ours (counted, not decoded).
    Other {
        /// The channel topic.
        topic: &'a str,
    },
}

/// A recording held in memory.
#[derive(Debug)]
pub struct Recording {
    path: PathBuf,
    bytes: Vec<u8>,
}

impl Recording {
    /// Reads a file and checks that it is an MCAP file.
    pub fn open(path: &Path) -> Result<Self, ReadError> {
        let bytes = std::fs::read(path).map_err(|source| ReadError::Io {
            path: path.into(),
            source,
        })?;
        Self::from_bytes(path, bytes)
    }

    /// A recording from bytes already read; `path` is for messages.
    pub fn from_bytes(path: &Path, bytes: Vec<u8>) -> Result<Self, ReadError> {
        if !bytes.starts_with(mcap::MAGIC) {
            return Err(ReadError::NotMcap { path: path.into() });
        }
        Ok(Self {
            path: path.into(),
            bytes,
        })
    }

    /// The file's path.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The raw bytes.
    pub fn bytes(&self) -> &[u8] {
        &self.bytes
    }

    /// Calls `f` for every metadata record and message, in file order, checking chunk CRCs.
    ///
    /// Fails with [`ReadError::Foreign`] when no message or channel is on a UVDAR topic and the
    /// file has no `uvdar` metadata record.
    pub fn scan(&self, f: impl FnMut(Event<'_>) -> Result<(), ReadError>) -> Result<(), ReadError> {
        scan_source(&self.path, &mut &self.bytes[..], RECORD_LIMIT, f)
    }

    /// Decodes one message of `topic`.
    pub fn decode(&self, topic: Topic, sequence: u32, data: &[u8]) -> Result<Payload, ReadError> {
        decode_message(&self.path, topic, sequence, data)
    }

    /// Calls `f` with every frame (the messages sharing one log time), in file order.
    pub fn frames(&self, f: impl FnMut(Frame) -> Result<(), ReadError>) -> Result<(), ReadError> {
        frames_source(&self.path, &mut &self.bytes[..], RECORD_LIMIT, f)
    }
}

/// Like [`Recording::frames`], but reading the recording from `src` as it goes (memory: one
/// record or chunk of at most `limit` bytes, and one frame), for files too large to hold
/// (`play`). `path` is for messages. A source that fails (for instance a file that changed
/// size) ends the read with [`ReadError::Io`].
pub fn stream_frames(
    path: &Path,
    src: &mut dyn Read,
    limit: usize,
    f: impl FnMut(Frame) -> Result<(), ReadError>,
) -> Result<(), ReadError> {
    frames_source(path, src, limit, f)
}

fn damaged(path: &Path, e: &mcap::McapError) -> ReadError {
    ReadError::Damaged {
        path: path.into(),
        detail: error_report::chain(&e),
    }
}

/// Bytes handed to the MCAP reader per read call (it asks for whole records or chunks).
const READ_STEP: usize = 1 << 20;

fn scan_source(
    path: &Path,
    src: &mut dyn Read,
    limit: usize,
    mut f: impl FnMut(Event<'_>) -> Result<(), ReadError>,
) -> Result<(), ReadError> {
    let io = |source| ReadError::Io {
        path: path.into(),
        source,
    };
    // The magic first, so a file that is not MCAP says so (and not "damaged").
    let mut magic = [0u8; 8];
    let mut got = 0;
    while got < magic.len() {
        match src.read(&mut magic[got..]) {
            Ok(0) => break,
            Ok(n) => got += n,
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
            Err(e) => return Err(io(e)),
        }
    }
    if magic[..got] != *mcap::MAGIC {
        return Err(ReadError::NotMcap { path: path.into() });
    }
    let mut reader = LinearReader::new_with_options(
        LinearReaderOptions::default()
            .with_skip_start_magic(true)
            .with_record_length_limit(limit)
            .with_validate_chunk_crcs(true),
    );
    let mut check = ChunkCheck::records();
    let mut topics: BTreeMap<u16, String> = BTreeMap::new();
    let mut ours = false;
    // The reader opens chunks itself, so their records arrive one by one.
    while let Some(event) = reader.next_event() {
        let (opcode, body) = match event.map_err(|e| damaged(path, &e))? {
            LinearReadEvent::ReadRequest(need) => {
                let buf = reader.insert(need.min(READ_STEP));
                let n = loop {
                    match src.read(buf) {
                        Ok(n) => break n,
                        Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
                        Err(e) => return Err(io(e)),
                    }
                };
                check.feed(&buf[..n]).map_err(|detail| ReadError::Damaged {
                    path: path.into(),
                    detail,
                })?;
                reader.notify_read(n);
                continue;
            }
            LinearReadEvent::Record { opcode, data } => (opcode, data),
        };
        match parse_record(opcode, body).map_err(|e| damaged(path, &e))? {
            Record::Channel(c) => {
                ours |= Topic::from_name(&c.topic).is_some();
                topics.insert(c.id, c.topic);
            }
            Record::Metadata(m) => {
                // Our start-of-file metadata marks a recording even before any channel
                // (one stopped before its first frame is valid and empty).
                ours |= m.name == "uvdar";
                f(Event::Metadata {
                    name: &m.name,
                    map: &m.metadata,
                })?
            }
            Record::Message { header, data } => {
                let Some(name) = topics.get(&header.channel_id) else {
                    let detail = format!("message on unknown channel {}", header.channel_id);
                    return Err(ReadError::Damaged {
                        path: path.into(),
                        detail,
                    });
                };
                match Topic::from_name(name) {
                    Some(topic) => f(Event::Message {
                        topic,
                        log_time: header.log_time,
                        sequence: header.sequence,
                        data: &data,
                    })?,
                    None => f(Event::Other { topic: name })?,
                }
            }
            _ => {}
        }
    }
    if !ours {
        return Err(ReadError::Foreign { path: path.into() });
    }
    Ok(())
}

fn decode_message(
    path: &Path,
    topic: Topic,
    sequence: u32,
    data: &[u8],
) -> Result<Payload, ReadError> {
    decode(topic, data).map_err(|e| ReadError::Decode {
        path: path.into(),
        topic: topic.name(),
        sequence,
        detail: error_report::chain(&e),
    })
}

fn frames_source(
    path: &Path,
    src: &mut dyn Read,
    limit: usize,
    mut f: impl FnMut(Frame) -> Result<(), ReadError>,
) -> Result<(), ReadError> {
    let mut current: Option<Frame> = None;
    scan_source(path, src, limit, |ev| {
        let Event::Message {
            topic,
            log_time,
            sequence,
            data,
        } = ev
        else {
            return Ok(());
        };
        if topic == Topic::Log || topic == Topic::Status {
            return Ok(());
        }
        if current.as_ref().is_some_and(|c| c.log_time_ns != log_time) {
            if let Some(done) = current.take() {
                f(done)?;
            }
        }
        let frame = current.get_or_insert_with(|| Frame::new(log_time));
        frame.add(decode_message(path, topic, sequence, data)?);
        Ok(())
    })?;
    match current {
        Some(last) => f(last),
        None => Ok(()),
    }
}

fn decode(topic: Topic, data: &[u8]) -> Result<Payload, prost::DecodeError> {
    Ok(match topic {
        Topic::Image => Payload::Image(foxglove::RawImage::decode(data)?),
        Topic::Annotations => Payload::Annotations(foxglove::ImageAnnotations::decode(data)?),
        Topic::Detections => Payload::Detections(uvdar::Detections::decode(data)?),
        Topic::Blinkers => Payload::Blinkers(uvdar::Blinkers::decode(data)?),
        Topic::Status => Payload::Status(uvdar::Status::decode(data)?),
        Topic::Truth => Payload::Truth(uvdar::TwinTruth::decode(data)?),
        Topic::Log => Payload::Log(foxglove::Log::decode(data)?),
    })
}

/// The messages of one frame.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Frame {
    /// Their shared log time.
    pub log_time_ns: u64,
    /// The image, if this frame's was kept.
    pub image: Option<foxglove::RawImage>,
    /// Detections.
    pub detections: Option<uvdar::Detections>,
    /// Tracker results.
    pub blinkers: Option<uvdar::Blinkers>,
    /// Twin ground truth.
    pub truth: Option<uvdar::TwinTruth>,
    /// The overlay.
    pub annotations: Option<foxglove::ImageAnnotations>,
}

impl Frame {
    fn new(log_time_ns: u64) -> Self {
        Self {
            log_time_ns,
            ..Default::default()
        }
    }

    fn add(&mut self, p: Payload) {
        match p {
            Payload::Image(m) => self.image = Some(m),
            Payload::Annotations(m) => self.annotations = Some(m),
            Payload::Detections(m) => self.detections = Some(m),
            Payload::Blinkers(m) => self.blinkers = Some(m),
            Payload::Truth(m) => self.truth = Some(m),
            Payload::Status(_) | Payload::Log(_) => {}
        }
    }

    /// The frame number, from whichever message carries it.
    pub fn number(&self) -> Option<u64> {
        self.detections
            .as_ref()
            .map(|d| d.frame)
            .or(self.blinkers.as_ref().map(|b| b.frame))
            .or(self.truth.as_ref().map(|t| t.frame))
    }
}

/// Checks, as the bytes go to `mcap`'s `LinearReader`, that every record inside an
/// uncompressed chunk lies within the chunk's records section. `mcap` 0.26 (the latest release)
/// subtracts such a record's length from what is left of the chunk unchecked
/// (`linear_reader.rs:745`): a panic with overflow checks, a wrapped count without. The check
/// walks only record headers (no copy) and rejects the file before the reader sees the record.
#[derive(Debug)]
pub(crate) struct ChunkCheck {
    state: CheckState,
    /// Header bytes collected so far (at most [`CHUNK_FIXED`]).
    buf: Vec<u8>,
}

/// Opcode of a chunk record.
const OP_CHUNK: u8 = 0x06;
/// Opcode of the footer (the end magic follows; nothing after it is walked).
const OP_FOOTER: u8 = 0x02;
/// Opcode and length in front of every record.
const RECORD_HEADER: usize = 9;
/// A chunk body's fields before its compression string: start and end time, uncompressed
/// size, uncompressed CRC, the string's length.
const CHUNK_FIXED: usize = 32;

#[derive(Debug, Clone, Copy)]
enum CheckState {
    /// Skipping `left` bytes, then a top-level record header.
    Skip { left: u64 },
    /// A top-level record header.
    Top,
    /// A chunk's fixed fields; `len` = the chunk body's length.
    ChunkFixed { len: u64 },
    /// The compression string (`left` bytes) of a chunk whose body has `rest` bytes after it.
    Compression { left: u64, rest: u64, empty: bool },
    /// The records length of a chunk whose body has `rest` bytes from here.
    RecordsLen { rest: u64, empty: bool },
    /// Inside an uncompressed chunk: `remaining` bytes of records, `after` bytes after them.
    Inner { remaining: u64, after: u64 },
    /// Skipping an inner record's body.
    InnerSkip {
        left: u64,
        remaining: u64,
        after: u64,
    },
    /// Past the footer (or not walked further).
    Done,
}

/// Drop up to `left` bytes from the front of `data`; the bytes still to skip, `None` once all
/// are gone.
fn skip(data: &mut &[u8], left: u64) -> Option<u64> {
    let n = usize::try_from(left).map_or(data.len(), |l| l.min(data.len()));
    *data = &data[n..];
    Some(left - n as u64).filter(|&l| l > 0)
}

impl ChunkCheck {
    /// A check of bytes that start at a record (no magic).
    pub(crate) fn records() -> Self {
        Self {
            state: CheckState::Top,
            buf: Vec::new(),
        }
    }

    /// Collect header bytes up to `need`; true when complete.
    fn collect(&mut self, data: &mut &[u8], need: usize) -> bool {
        let take = (need - self.buf.len()).min(data.len());
        self.buf.extend_from_slice(&data[..take]);
        *data = &data[take..];
        self.buf.len() == need
    }

    fn u64_at(&self, at: usize) -> u64 {
        let mut b = [0u8; 8];
        b.copy_from_slice(&self.buf[at..at + 8]);
        u64::from_le_bytes(b)
    }

    /// Walk the next `data` bytes of the stream; an error says what is wrong.
    pub(crate) fn feed(&mut self, mut data: &[u8]) -> Result<(), String> {
        use CheckState::*;
        while !data.is_empty() {
            self.state = match self.state {
                Done => return Ok(()),
                Skip { left } => match skip(&mut data, left) {
                    Some(left) => Skip { left },
                    None => Top,
                },
                InnerSkip {
                    left,
                    remaining,
                    after,
                } => match skip(&mut data, left) {
                    Some(left) => InnerSkip {
                        left,
                        remaining,
                        after,
                    },
                    None => Inner { remaining, after },
                },
                Top => {
                    if !self.collect(&mut data, RECORD_HEADER) {
                        return Ok(());
                    }
                    let (opcode, len) = (self.buf[0], self.u64_at(1));
                    self.buf.clear();
                    match opcode {
                        OP_CHUNK => ChunkFixed { len },
                        OP_FOOTER => Done,
                        _ => Skip { left: len },
                    }
                }
                ChunkFixed { len } => {
                    if !self.collect(&mut data, CHUNK_FIXED) {
                        return Ok(());
                    }
                    let clen = u64::from(u32::from_le_bytes([
                        self.buf[28],
                        self.buf[29],
                        self.buf[30],
                        self.buf[31],
                    ]));
                    self.buf.clear();
                    let rest = (len.checked_sub(CHUNK_FIXED as u64))
                        .and_then(|r| r.checked_sub(clen))
                        .ok_or_else(|| {
                            format!("a chunk of {len} bytes is shorter than its header")
                        })?;
                    Compression {
                        left: clen,
                        rest,
                        empty: clen == 0,
                    }
                }
                Compression { left, rest, empty } => match skip(&mut data, left) {
                    Some(left) => Compression { left, rest, empty },
                    None => RecordsLen { rest, empty },
                },
                RecordsLen { rest, empty } => {
                    if !self.collect(&mut data, 8) {
                        return Ok(());
                    }
                    let records = self.u64_at(0);
                    self.buf.clear();
                    let after = rest
                        .checked_sub(8)
                        .and_then(|r| r.checked_sub(records))
                        .ok_or_else(|| {
                            format!("a chunk's records ({records} bytes) overrun the chunk")
                        })?;
                    if empty {
                        Inner {
                            remaining: records,
                            after,
                        }
                    } else {
                        Skip {
                            left: records + after,
                        }
                    }
                }
                Inner { remaining, after } => {
                    if remaining == 0 {
                        Skip { left: after }
                    } else {
                        if !self.collect(&mut data, RECORD_HEADER) {
                            return Ok(());
                        }
                        let len = self.u64_at(1);
                        self.buf.clear();
                        let remaining = len
                            .checked_add(RECORD_HEADER as u64)
                            .and_then(|l| remaining.checked_sub(l))
                            .ok_or_else(|| {
                                format!("a record of {len} bytes overruns its uncompressed chunk")
                            })?;
                        InnerSkip {
                            left: len,
                            remaining,
                            after,
                        }
                    }
                }
            };
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Compression, FrameRecord, Image, RecordingMetadata, RecordingWriter};
    use crate::{WriterSettings, FRAME_HEIGHT, FRAME_WIDTH};

    /// The fuzzer's finding: an uncompressed chunk whose inner record claims more bytes than
    /// the chunk holds. `mcap` 0.26 panics on it ("attempt to subtract with overflow").
    const OVERFLOW: &[u8] =
        include_bytes!("../../../fuzz/findings/mcap_reader-linear-reader-overflow");

    #[test]
    fn an_inner_record_overrunning_its_chunk_is_damage_not_a_panic() {
        let path = Path::new("overflow.mcap");
        let rec = Recording::from_bytes(path, OVERFLOW.to_vec()).unwrap();
        let e = rec.scan(|_| Ok(())).unwrap_err();
        assert!(
            matches!(&e, ReadError::Damaged { detail, .. } if detail.contains("overruns")),
            "{e}",
            e = error_report::chain(&e)
        );
        assert!(crate::info::Info::of(&rec).is_err());
        let e = stream_frames(path, &mut &OVERFLOW[..], RECORD_LIMIT, |_| Ok(())).unwrap_err();
        assert!(
            matches!(e, ReadError::Damaged { .. }),
            "{e}",
            e = error_report::chain(&e)
        );
        let mut out = std::io::Cursor::new(Vec::new());
        // `review recover` keeps nothing of it, without panicking.
        let _ = crate::recover::recover(path, OVERFLOW, &mut out);
    }

    /// A valid recording with uncompressed chunks passes the check however its bytes are cut.
    #[test]
    fn the_chunk_check_accepts_real_uncompressed_recordings_in_any_cut() {
        let settings = WriterSettings {
            compression: Compression::None,
            image_every: 1,
            sync_on_flush: false,
            chunk_size: crate::config::MIN_CHUNK_SIZE,
            ..Default::default()
        };
        let meta = RecordingMetadata::default();
        let mut w =
            RecordingWriter::new(std::io::Cursor::new(Vec::new()), &settings, &meta).unwrap();
        for n in 0..8 {
            let mut rec = FrameRecord {
                frame: n,
                log_time_ns: 1_000 + n * 16_666_667,
                image: Some(Image::zeroed(FRAME_WIDTH, FRAME_HEIGHT)),
                ..Default::default()
            };
            w.write_frame(&mut rec, 0, "").unwrap();
        }
        let bytes = w.finish().unwrap().into_inner();
        for step in [1, 7, 9, 4096, bytes.len()] {
            let mut c = ChunkCheck::records();
            for part in bytes[mcap::MAGIC.len()..].chunks(step) {
                c.feed(part).unwrap();
            }
        }
        let rec = Recording::from_bytes(Path::new("ok.mcap"), bytes).unwrap();
        let mut images = 0;
        rec.frames(|f| {
            images += usize::from(f.image.is_some());
            Ok(())
        })
        .unwrap();
        assert_eq!(images, 8);
    }
}
