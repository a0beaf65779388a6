// SPDX-License-Identifier: MIT OR Apache-2.0
//! `review rerun`: HT4D again, offline, over a recording's detections, with other parameters.
//!
//! Every message is copied except `/uvdar/blinkers` and `/uvdar/annotations`, which are
//! regenerated from the new tracker results (same log times, so overlays still line up).

use std::collections::BTreeMap;
use std::io::{Seek, Write};
use std::path::{Path, PathBuf};

use ht4d::{Config, Engine as _, Params, SequenceFormat, TimingFeeder, Tracker};
use prost::Message as _;
use serde::Deserialize;

use crate::config::WriterSettings;
use crate::encode;
use crate::proto::uvdar;
use crate::read::{Event, ReadError, Recording};
use crate::record::{BlinkerRecord, BlinkerSource, FrameRecord, Pixel, RecordingMetadata};
use crate::writer::{RecordingWriter, Topic};

/// Why a rerun could not be done.
#[derive(Debug, thiserror::Error)]
pub enum RerunError {
    /// The configuration file could not be read.
    #[error("cannot read {path}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The OS error.
        source: std::io::Error,
    },
    /// The configuration is not valid TOML of the expected shape.
    #[error("{path}: {detail}")]
    Syntax {
        /// The file.
        path: PathBuf,
        /// What toml/serde said (includes line and column).
        detail: String,
    },
    /// The sequence file is malformed.
    #[error("{path}")]
    Sequences {
        /// The sequence file.
        path: PathBuf,
        /// The parser's error.
        source: ht4d::SequenceError,
    },
    /// The tracker parameters are invalid.
    #[error("tracker parameters")]
    Params {
        /// The tracker's error.
        source: ht4d::ConfigError,
    },
    /// The input recording could not be read.
    #[error(transparent)]
    Read(#[from] ReadError),
    /// Writing the output failed.
    #[error("writing the output failed")]
    Write {
        /// The MCAP/IO error.
        source: mcap::McapError,
    },
}

/// `[tracker]` of a rerun configuration — the daemon's own keys (so its `uvdar.toml` can be
/// passed as is; other tables are ignored) plus `emulate_timing`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
struct TrackerTable {
    accumulator_length: Option<usize>,
    pitch_steps: Option<usize>,
    yaw_steps: Option<usize>,
    max_pixel_shift: Option<u32>,
    nullify_radius: Option<u32>,
    reasonable_radius: Option<u32>,
    allowed_ber_per_seq: Option<u32>,
    manchester_code: Option<bool>,
    sequence_file: PathBuf,
    results_every: Option<u32>,
    /// Apply blink_processor's frame-gap logic to log times (default); `false` inserts exactly
    /// one tracker frame per recorded frame.
    emulate_timing: Option<bool>,
}

#[derive(Debug, Deserialize)]
struct File {
    tracker: TrackerTable,
}

/// A validated rerun configuration.
#[derive(Debug, Clone)]
pub struct RerunConfig {
    /// The tracker configuration.
    pub tracker: Config,
    /// Compute results every N frames.
    pub results_every: u32,
    /// Gap logic on (see the `emulate_timing` key).
    pub emulate_timing: bool,
    /// The settings as key/value text, for the output's metadata.
    pub described: BTreeMap<String, String>,
}

impl RerunConfig {
    /// Reads a TOML file with a `[tracker]` table; `sequence_file` is relative to the file.
    pub fn load(path: &Path) -> Result<Self, RerunError> {
        let text = std::fs::read_to_string(path).map_err(|source| RerunError::Io {
            path: path.into(),
            source,
        })?;
        let syntax = |detail: String| RerunError::Syntax {
            path: path.into(),
            detail,
        };
        let table: toml::Table = text
            .parse()
            .map_err(|e: toml::de::Error| syntax(error_report::chain(&e)))?;
        let Some(tracker) = table.get("tracker").cloned() else {
            return Err(syntax("missing [tracker] table".into()));
        };
        let file = File {
            tracker: tracker
                .try_into()
                .map_err(|e: toml::de::Error| syntax(error_report::chain(&e)))?,
        };
        let t = file.tracker;
        let d = Params::default();
        let params = Params {
            accumulator_length: t.accumulator_length.unwrap_or(d.accumulator_length),
            pitch_steps: t.pitch_steps.unwrap_or(d.pitch_steps),
            yaw_steps: t.yaw_steps.unwrap_or(d.yaw_steps),
            max_pixel_shift: t.max_pixel_shift.unwrap_or(d.max_pixel_shift),
            nullify_radius: t.nullify_radius.unwrap_or(d.nullify_radius),
            reasonable_radius: t.reasonable_radius.unwrap_or(d.reasonable_radius),
            allowed_ber_per_seq: t.allowed_ber_per_seq.unwrap_or(d.allowed_ber_per_seq),
            ..d
        };
        let seq_path = path
            .parent()
            .unwrap_or(Path::new("."))
            .join(&t.sequence_file);
        let seq_text = std::fs::read_to_string(&seq_path).map_err(|source| RerunError::Io {
            path: seq_path.clone(),
            source,
        })?;
        let format = SequenceFormat {
            manchester: t.manchester_code.unwrap_or(false),
            strict: false,
        };
        let sequences =
            ht4d::parse_sequences(&seq_text, format).map_err(|source| RerunError::Sequences {
                path: seq_path.clone(),
                source,
            })?;
        let results_every = t.results_every.unwrap_or(1);
        if results_every == 0 {
            return Err(syntax("results_every must be at least 1".into()));
        }
        let described = BTreeMap::from([
            ("params".to_owned(), format!("{params:?}")),
            ("sequence_file".to_owned(), seq_path.display().to_string()),
            ("sequences".to_owned(), sequences.len().to_string()),
            ("results_every".to_owned(), results_every.to_string()),
        ]);
        let tracker =
            Config::new(params, sequences).map_err(|source| RerunError::Params { source })?;
        Ok(Self {
            tracker,
            results_every,
            emulate_timing: t.emulate_timing.unwrap_or(true),
            described,
        })
    }
}

/// What a rerun did.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct RerunReport {
    /// Frames (detections messages) fed to the tracker.
    pub frames: u64,
    /// Result computations.
    pub computations: u64,
    /// Markers outside the image that were left out of a frame.
    pub points_outside: u64,
}

fn blinkers_of(results: &ht4d::Results) -> Vec<BlinkerRecord> {
    results
        .tracks
        .iter()
        .map(|t| BlinkerRecord {
            x: t.x,
            y: t.y,
            id: t.id.and_then(|i| i32::try_from(i).ok()).unwrap_or(-1),
            signal: (0..t.signal.len()).map(|j| t.signal.bit(j)).collect(),
            yaw: t.yaw,
            pitch: t.pitch,
            source: match t.source {
                ht4d::Source::Visible => BlinkerSource::Visible,
                ht4d::Source::Hough => BlinkerSource::Hough,
            },
        })
        .collect()
}

fn output_failed(slot: &mut Option<mcap::McapError>, e: mcap::McapError) -> ReadError {
    let detail = error_report::chain(&e);
    *slot = Some(e);
    ReadError::Damaged {
        path: "output".into(),
        detail,
    }
}

/// Runs the tracker over `input`'s detections and writes the result to `output`.
pub fn rerun<W: Write + Seek>(
    input: &Recording,
    config: &RerunConfig,
    output: W,
) -> Result<RerunReport, RerunError> {
    let mut tracker = Tracker::new(config.tracker.clone());
    let mut feeder = TimingFeeder::new();
    let (w, h) = (
        config.tracker.params().image_width,
        config.tracker.params().image_height,
    );
    let mut report = RerunReport::default();
    let settings = WriterSettings {
        image_every: 1,
        sync_on_flush: false,
        ..WriterSettings::default()
    };
    let mut meta = RecordingMetadata::default();
    let mut writer: Option<RecordingWriter<W>> = None;
    let mut output = Some(output);
    // Output errors surface through the scan's error type; they are told apart afterwards.
    let mut write_error: Option<mcap::McapError> = None;
    let result = input.scan(|ev| {
        let out = match writer.as_mut() {
            Some(out) => out,
            None => {
                let Some(sink) = output.take() else {
                    return Ok(());
                };
                // The original's start-of-file metadata (our recordings begin with it), plus
                // what this rerun changed.
                if let Event::Metadata { name: "uvdar", map } = &ev {
                    meta = RecordingMetadata::from_map(map);
                }
                let rerun_keys = config
                    .described
                    .iter()
                    .map(|(k, v)| (format!("rerun.{k}"), v.clone()));
                meta.extra.extend(rerun_keys);
                match RecordingWriter::new(sink, &settings, &meta) {
                    Ok(new) => writer.insert(new),
                    Err(e) => return Err(output_failed(&mut write_error, e)),
                }
            }
        };
        let mut fail = |e: mcap::McapError| output_failed(&mut write_error, e);
        match ev {
            Event::Metadata { name: "uvdar", .. } => {}
            Event::Metadata { name, map } => {
                out.write_metadata(name, map.clone()).map_err(&mut fail)?
            }
            Event::Other { .. } => {}
            Event::Message {
                topic: Topic::Blinkers | Topic::Annotations,
                ..
            } => {}
            Event::Message {
                topic: Topic::Detections,
                log_time,
                sequence,
                data,
            } => {
                let d = uvdar::Detections::decode(data).map_err(|e| ReadError::Decode {
                    path: input.path().into(),
                    topic: Topic::Detections.name(),
                    sequence,
                    detail: error_report::chain(&e),
                })?;
                out.write_raw(Topic::Detections, log_time, data)
                    .map_err(&mut fail)?;
                let inside = |p: &&uvdar::Point| {
                    u32::try_from(p.x).is_ok_and(|x| x < w)
                        && u32::try_from(p.y).is_ok_and(|y| y < h)
                };
                let points: Vec<ht4d::Point> = d
                    .markers
                    .iter()
                    .filter(inside)
                    .map(|p| ht4d::Point::new(p.x, p.y))
                    .collect();
                report.points_outside += (d.markers.len() - points.len()) as u64;
                if config.emulate_timing {
                    let stamp = i64::try_from(log_time).unwrap_or(i64::MAX);
                    tracker.insert_empty_frames(feeder.on_message(stamp));
                }
                // Points were filtered to the image above, so this cannot fail.
                let _ = tracker.insert_frame(&points);
                let mut rec = FrameRecord {
                    frame: d.frame,
                    log_time_ns: log_time,
                    markers: d.markers.iter().map(|p| Pixel { x: p.x, y: p.y }).collect(),
                    sun_points: d
                        .sun_points
                        .iter()
                        .map(|p| Pixel { x: p.x, y: p.y })
                        .collect(),
                    ..Default::default()
                };
                if report.frames % u64::from(config.results_every) == 0 {
                    let list = blinkers_of(tracker.compute());
                    report.computations += 1;
                    let msg = encode::blinkers(d.frame, log_time, &list);
                    out.write_raw(Topic::Blinkers, log_time, &msg.encode_to_vec())
                        .map_err(&mut fail)?;
                    rec.blinkers = Some(list);
                }
                let ann = encode::annotations(&rec);
                out.write_raw(Topic::Annotations, log_time, &ann.encode_to_vec())
                    .map_err(&mut fail)?;
                out.end_frame(log_time).map_err(&mut fail)?;
                report.frames += 1;
            }
            Event::Message {
                topic,
                log_time,
                data,
                ..
            } => out.write_raw(topic, log_time, data).map_err(&mut fail)?,
        }
        Ok(())
    });
    if let Some(source) = write_error {
        return Err(RerunError::Write { source });
    }
    result?;
    let Some(out) = writer else {
        return Err(RerunError::Read(ReadError::Foreign {
            path: input.path().into(),
        }));
    };
    out.finish()
        .map_err(|source| RerunError::Write { source })?;
    Ok(report)
}
