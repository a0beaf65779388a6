// SPDX-License-Identifier: MIT OR Apache-2.0
//! `review info`: what a recording holds — duration, channels, counts, drops, ids and tracks.

use std::collections::BTreeMap;
use std::fmt::Write as _;

use prost::Message as _;
use serde::Serialize;

use crate::proto::uvdar;
use crate::read::{Event, ReadError, Recording};
use crate::writer::Topic;

/// How long one id was tracked.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub struct Track {
    /// Frames (blinker messages) in which the id appeared.
    pub frames: u64,
    /// First frame number.
    pub first_frame: u64,
    /// Last frame number.
    pub last_frame: u64,
    /// Longest run of consecutive frame numbers with the id.
    pub longest_run: u64,
    #[serde(skip)]
    run: u64,
}

impl Track {
    fn new(frame: u64) -> Self {
        Self {
            frames: 1,
            first_frame: frame,
            last_frame: frame,
            longest_run: 1,
            run: 1,
        }
    }

    fn see(&mut self, frame: u64) {
        if frame == self.last_frame {
            return; // the same id twice in one frame
        }
        self.run = if frame == self.last_frame + 1 {
            self.run + 1
        } else {
            1
        };
        self.longest_run = self.longest_run.max(self.run);
        self.frames += 1;
        self.last_frame = frame;
    }
}

/// The summary `review info` prints.
#[derive(Debug, Clone, PartialEq, Default, Serialize)]
pub struct Info {
    /// File size.
    pub bytes: u64,
    /// First and last log time (ns).
    pub start_ns: Option<u64>,
    /// Last log time (ns).
    pub end_ns: Option<u64>,
    /// `end - start` in seconds.
    pub duration_s: f64,
    /// Messages per topic (foreign topics included).
    pub channels: BTreeMap<String, u64>,
    /// Frames (detections messages).
    pub frames: u64,
    /// Frames dropped at the recorder's queue (largest count recorded).
    pub dropped: u64,
    /// How the recording ended (`uvdar.recorder` metadata), if it says.
    pub ended: Option<String>,
    /// The start-of-file `uvdar` metadata.
    pub metadata: BTreeMap<String, String>,
    /// Blinker results without an id.
    pub unmatched: u64,
    /// Track per id seen.
    pub tracks: BTreeMap<i32, Track>,
}

impl Info {
    /// Reads the whole recording (decoding blinkers and status).
    pub fn of(rec: &Recording) -> Result<Self, ReadError> {
        let mut info = Info {
            bytes: rec.bytes().len() as u64,
            ..Default::default()
        };
        rec.scan(|ev| {
            match ev {
                Event::Metadata { name, map } => {
                    if name == "uvdar" && info.metadata.is_empty() {
                        info.metadata = map.clone();
                    } else if name == "uvdar.recorder" {
                        info.ended = map.get("end").cloned();
                        let d = map.get("dropped").and_then(|d| d.parse().ok()).unwrap_or(0);
                        info.dropped = info.dropped.max(d);
                    }
                }
                Event::Other { topic } => *info.channels.entry(topic.to_owned()).or_default() += 1,
                Event::Message {
                    topic,
                    log_time,
                    sequence,
                    data,
                } => {
                    *info.channels.entry(topic.name().to_owned()).or_default() += 1;
                    info.start_ns = Some(info.start_ns.map_or(log_time, |s| s.min(log_time)));
                    info.end_ns = Some(info.end_ns.map_or(log_time, |e| e.max(log_time)));
                    let bad = |e: prost::DecodeError| ReadError::Decode {
                        path: rec.path().into(),
                        topic: topic.name(),
                        sequence,
                        detail: error_report::chain(&e),
                    };
                    match topic {
                        Topic::Detections => info.frames += 1,
                        Topic::Blinkers => {
                            info.blinkers(&uvdar::Blinkers::decode(data).map_err(bad)?)
                        }
                        Topic::Status => {
                            let s = uvdar::Status::decode(data).map_err(bad)?;
                            info.dropped = info.dropped.max(s.recorder_dropped);
                        }
                        _ => {}
                    }
                }
            }
            Ok(())
        })?;
        if let (Some(s), Some(e)) = (info.start_ns, info.end_ns) {
            info.duration_s = (e - s) as f64 * 1e-9;
        }
        Ok(info)
    }

    fn blinkers(&mut self, b: &uvdar::Blinkers) {
        for bl in &b.blinkers {
            if bl.id < 0 {
                self.unmatched += 1;
                continue;
            }
            self.tracks
                .entry(bl.id)
                .and_modify(|t| t.see(b.frame))
                .or_insert(Track::new(b.frame));
        }
    }

    /// The human-readable report.
    pub fn to_text(&self, name: &str) -> String {
        let mut s = String::new();
        let _ = writeln!(s, "file       {name} ({} bytes)", self.bytes);
        let _ = writeln!(s, "duration   {:.3} s", self.duration_s);
        if let Some(start) = self.start_ns {
            let _ = writeln!(s, "start      {start} ns");
        }
        let _ = writeln!(s, "frames     {}", self.frames);
        let _ = writeln!(s, "dropped    {}", self.dropped);
        let _ = writeln!(
            s,
            "ended      {}",
            self.ended.as_deref().unwrap_or("(no end record)")
        );
        for key in [
            "daemon_version",
            "fpga_design_id",
            "thresholds",
            "scene_seed",
        ] {
            if let Some(v) = self.metadata.get(key) {
                let _ = writeln!(s, "{key:<10} {v}");
            }
        }
        let _ = writeln!(s, "channels");
        for (topic, n) in &self.channels {
            let schema = Topic::from_name(topic).map_or("(foreign)", Topic::schema);
            let _ = writeln!(s, "  {topic:<20} {schema:<26} {n:>8}");
        }
        let ids: Vec<String> = self.tracks.keys().map(i32::to_string).collect();
        let _ = writeln!(
            s,
            "ids seen   {}",
            if ids.is_empty() {
                "none".into()
            } else {
                ids.join(" ")
            }
        );
        let _ = writeln!(s, "unmatched  {}", self.unmatched);
        if !self.tracks.is_empty() {
            let _ = writeln!(s, "tracks     id   frames  first   last  longest_run");
            for (id, t) in &self.tracks {
                let _ = writeln!(
                    s,
                    "         {id:>4} {:>8} {:>6} {:>6} {:>12}",
                    t.frames, t.first_frame, t.last_frame, t.longest_run
                );
            }
        }
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tracks_count_frames_and_runs() {
        let mut t = Track::new(10);
        for f in [11, 12, 12, 20, 21] {
            t.see(f);
        }
        assert_eq!(
            (t.frames, t.first_frame, t.last_frame, t.longest_run),
            (5, 10, 21, 3)
        );
    }
}
