// SPDX-License-Identifier: MIT OR Apache-2.0
//! Salvages a recording cut short (crash, SIGKILL, power cut, full disk).
//!
//! Walks the top-level records from the start; every record that lies wholly inside the file
//! and parses is kept — for chunks, only when every record inside decodes and the CRC matches.
//! The walk stops at the first record that does not (the torn chunk whose header the writer had
//! not patched yet). Schemas, channels, messages and metadata found so far are written to a new,
//! complete file with fresh indexes and summary.

use std::collections::BTreeMap;
use std::io::{Seek, Write};
use std::path::Path;

use mcap::read::parse_record;
use mcap::records::{op, MessageHeader, Metadata, Record};
use mcap::sans_io::{LinearReadEvent, LinearReader, LinearReaderOptions};
use mcap::WriteOptions;

use crate::read::ReadError;

/// What [`recover`] found.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct RecoverReport {
    /// Complete chunks salvaged.
    pub chunks: u64,
    /// Messages salvaged.
    pub messages: u64,
    /// Metadata records salvaged.
    pub metadata: u64,
    /// Bytes of the input that were usable (from the start).
    pub good_bytes: u64,
    /// Size of the input.
    pub total_bytes: u64,
    /// Whether the input ended properly (data-end record reached).
    pub clean: bool,
    /// Why the walk stopped early, when it did.
    pub stopped_because: Option<String>,
    /// Log time of the last salvaged message.
    pub last_log_ns: Option<u64>,
}

struct Out<W: Write + Seek> {
    writer: mcap::Writer<W>,
    schemas: BTreeMap<u16, u16>,
    channels: BTreeMap<u16, u16>,
    pending_schemas: BTreeMap<u16, (String, String, Vec<u8>)>,
}

impl<W: Write + Seek> Out<W> {
    fn take(&mut self, rec: Record<'_>, report: &mut RecoverReport) -> mcap::McapResult<()> {
        match rec {
            Record::Schema { header, data } => {
                // Written when a channel first uses it, so unused schemas cost nothing.
                self.pending_schemas
                    .insert(header.id, (header.name, header.encoding, data.into_owned()));
            }
            Record::Channel(c) => {
                let schema = match c.schema_id {
                    0 => 0,
                    id => match self.schemas.get(&id) {
                        Some(&new) => new,
                        None => {
                            let Some((name, enc, data)) = self.pending_schemas.get(&id) else {
                                return Err(mcap::McapError::UnknownSchema(c.topic, id));
                            };
                            let new = self.writer.add_schema(name, enc, data)?;
                            self.schemas.insert(id, new);
                            new
                        }
                    },
                };
                let new =
                    self.writer
                        .add_channel(schema, &c.topic, &c.message_encoding, &c.metadata)?;
                self.channels.insert(c.id, new);
            }
            Record::Message { header, data } => {
                let Some(&channel_id) = self.channels.get(&header.channel_id) else {
                    return Err(mcap::McapError::UnknownChannel(
                        header.sequence,
                        header.channel_id,
                    ));
                };
                self.writer.write_to_known_channel(
                    &MessageHeader {
                        channel_id,
                        ..header
                    },
                    &data,
                )?;
                report.messages += 1;
                report.last_log_ns = Some(header.log_time);
            }
            Record::Metadata(m) => {
                self.writer.write_metadata(&Metadata {
                    name: m.name,
                    metadata: m.metadata,
                })?;
                report.metadata += 1;
            }
            Record::Attachment { header, data, .. } => {
                self.writer.attach(&mcap::Attachment {
                    log_time: header.log_time,
                    create_time: header.create_time,
                    name: header.name,
                    media_type: header.media_type,
                    data: data.clone(),
                })?;
            }
            // Indexes, statistics and the summary are rebuilt by the writer.
            _ => {}
        }
        Ok(())
    }
}

/// Copies every complete record of `input` (an MCAP file, possibly cut at any byte) into a new
/// MCAP file on `output`. `path` is only used in error messages.
pub fn recover<W: Write + Seek>(
    path: &Path,
    input: &[u8],
    output: W,
) -> Result<RecoverReport, ReadError> {
    if !input.starts_with(mcap::MAGIC) {
        return Err(ReadError::NotMcap { path: path.into() });
    }
    let mut report = RecoverReport {
        total_bytes: input.len() as u64,
        ..Default::default()
    };
    let compression = first_chunk_compression(input);
    let options = WriteOptions::new()
        .compression(compression)
        .compression_threads(0)
        .library(concat!("uvdar-record recover ", env!("CARGO_PKG_VERSION")));
    let fail = |e: mcap::McapError| ReadError::Damaged {
        path: path.into(),
        detail: e.to_string(),
    };
    let mut out = Out {
        writer: options.create(output).map_err(fail)?,
        schemas: BTreeMap::new(),
        channels: BTreeMap::new(),
        pending_schemas: BTreeMap::new(),
    };
    let mut pos = mcap::MAGIC.len();
    report.good_bytes = pos as u64;
    let stop = |why: String, report: &mut RecoverReport| report.stopped_because = Some(why);
    loop {
        let Some((opcode, body, next)) = next_record(input, pos) else {
            if pos < input.len() {
                stop(
                    format!("record at byte {pos} runs past the end of the file"),
                    &mut report,
                );
            } else {
                stop("file ends without a data-end record".into(), &mut report);
            }
            break;
        };
        if opcode == op::DATA_END {
            report.clean = true;
            report.good_bytes = next as u64;
            break;
        }
        let record = match parse_record(opcode, body) {
            Ok(r) => r,
            Err(e) => {
                stop(
                    format!("record at byte {pos} does not parse: {e}"),
                    &mut report,
                );
                break;
            }
        };
        let records = match record {
            Record::Chunk { .. } => match chunk_records(&input[pos..next]) {
                Ok(inner) => {
                    report.chunks += 1;
                    inner
                }
                Err(e) => {
                    stop(
                        format!("chunk at byte {pos} is incomplete: {e}"),
                        &mut report,
                    );
                    break;
                }
            },
            other => vec![other.into_owned()],
        };
        for r in records {
            out.take(r, &mut report).map_err(fail)?;
        }
        report.good_bytes = next as u64;
        pos = next;
    }
    out.writer.finish().map_err(fail)?;
    out.writer
        .into_inner()
        .flush()
        .map_err(|e| fail(e.into()))?;
    Ok(report)
}

/// The record at `pos`: opcode, body and the offset after it, if it lies wholly in `buf`.
fn next_record(buf: &[u8], pos: usize) -> Option<(u8, &[u8], usize)> {
    let opcode = *buf.get(pos)?;
    let len_bytes: [u8; 8] = buf.get(pos + 1..pos + 9)?.try_into().ok()?;
    let len = usize::try_from(u64::from_le_bytes(len_bytes)).ok()?;
    let end = (pos + 9).checked_add(len)?;
    Some((opcode, buf.get(pos + 9..end)?, end))
}

/// The records inside one complete chunk record (`bytes` = opcode, length and body), read with
/// the size limit and CRC check of [`crate::read::RECORD_LIMIT`]: a corrupt length inside the
/// chunk gives an error instead of a huge allocation.
fn chunk_records(bytes: &[u8]) -> mcap::McapResult<Vec<Record<'static>>> {
    // Inner records that overrun an uncompressed chunk would overflow `mcap`'s reader.
    crate::read::ChunkCheck::records()
        .feed(bytes)
        .map_err(|_| mcap::McapError::UnexpectedEoc)?;
    let mut reader = LinearReader::new_with_options(
        LinearReaderOptions::default()
            .with_skip_start_magic(true)
            .with_skip_end_magic(true)
            .with_record_length_limit(crate::read::RECORD_LIMIT)
            .with_validate_chunk_crcs(true),
    );
    let mut rest = bytes;
    let mut out = Vec::new();
    while let Some(event) = reader.next_event() {
        match event? {
            LinearReadEvent::ReadRequest(need) => {
                let n = need.min(rest.len());
                reader.insert(n).copy_from_slice(&rest[..n]);
                reader.notify_read(n);
                rest = &rest[n..];
            }
            LinearReadEvent::Record { opcode, data } => {
                out.push(parse_record(opcode, data)?.into_owned());
            }
        }
    }
    Ok(out)
}

fn first_chunk_compression(buf: &[u8]) -> Option<mcap::Compression> {
    let mut pos = mcap::MAGIC.len();
    while let Some((opcode, body, next)) = next_record(buf, pos) {
        if opcode == op::CHUNK {
            return match parse_record(opcode, body) {
                Ok(Record::Chunk { header, .. }) if header.compression == "zstd" => {
                    Some(mcap::Compression::Zstd)
                }
                Ok(Record::Chunk { header, .. }) if header.compression.is_empty() => None,
                _ => Some(mcap::Compression::Lz4),
            };
        }
        pos = next;
    }
    Some(mcap::Compression::Lz4)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn next_record_refuses_records_past_the_end() {
        let mut buf = mcap::MAGIC.to_vec();
        buf.push(op::METADATA);
        buf.extend_from_slice(&5u64.to_le_bytes());
        buf.extend_from_slice(&[1, 2, 3]);
        assert!(next_record(&buf, 8).is_none());
        buf.extend_from_slice(&[4, 5]);
        assert_eq!(
            next_record(&buf, 8),
            Some((op::METADATA, &[1u8, 2, 3, 4, 5][..], buf.len()))
        );
        // The all-ones placeholder length of a chunk the writer has not patched yet.
        let mut torn = mcap::MAGIC.to_vec();
        torn.push(op::CHUNK);
        torn.extend_from_slice(&u64::MAX.to_le_bytes());
        assert!(next_record(&torn, 8).is_none());
    }

    #[test]
    fn foreign_bytes_are_not_mcap() {
        let out = std::io::Cursor::new(Vec::new());
        let err = recover(Path::new("x.png"), b"\x89PNG\r\n\x1a\n....", out);
        assert!(matches!(err, Err(ReadError::NotMcap { .. })));
    }
}
