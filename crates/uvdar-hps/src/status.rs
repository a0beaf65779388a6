// SPDX-License-Identifier: MIT OR Apache-2.0
//! The daemon's status report: what `status` prints and `status --json` emits.
//!
//! The JSON keys are a contract (`docs/control-protocol.md`); add keys, never rename them.

use std::collections::BTreeMap;
use std::fmt::Write as _;

use serde::{Deserialize, Serialize};

use crate::daemon::sink::SinkReport;
use fpga_regs::Thresholds;

/// Life-cycle state of the pipeline.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum State {
    /// Devices opened, waiting for the first frame.
    Starting,
    /// Frames flow and are processed.
    Running,
    /// Frames stopped arriving (or the pipeline reports faults); see `reason`.
    Degraded,
    /// Shutting down.
    Stopping,
}

impl State {
    /// The name used in JSON and text output.
    pub fn name(self) -> &'static str {
        match self {
            State::Starting => "starting",
            State::Running => "running",
            State::Degraded => "degraded",
            State::Stopping => "stopping",
        }
    }
}

/// Recording part of the status.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct RecordingStatus {
    /// `off`, `recording` or `stopped` (stopped by the daemon, see `reason`).
    pub state: String,
    /// The current (or last) file.
    pub file: Option<String>,
    /// Why recording stopped by itself (e.g. the free-space floor).
    pub reason: Option<String>,
    /// Messages handed to the recorder.
    pub messages: u64,
    /// Messages dropped because the recorder's queue was full.
    pub dropped: u64,
}

/// The camera part of the status: the MT9V034 as last read over I²C.
#[derive(Debug, Clone, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct CameraStatus {
    /// The sensor answered on its bus (chip version checked).
    pub connected: bool,
    /// The chip version register as read at connection, hex (`0x1324` for the MT9V034).
    pub chip_id: Option<String>,
    /// Coarse shutter width in rows (register 0x0B).
    pub exposure_rows: Option<u16>,
    /// Automatic exposure control on.
    pub aec: Option<bool>,
    /// Read-out flip: `none`, `rows`, `columns` or `both`.
    pub flip: Option<String>,
    /// The last I²C or sensor error since start (`null` if none).
    pub last_i2c_error: Option<String>,
}

/// The full status report.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Status {
    /// Pipeline state.
    pub state: State,
    /// Why the state is not `running`, if there is a reason.
    pub reason: Option<String>,
    /// `twin` or `hw`.
    pub backend: String,
    /// `camera` or `replay`.
    pub source: String,
    /// Frames per second over the last second.
    pub fps: f64,
    /// Frames whose detections were processed.
    pub frames: u64,
    /// The FPGA frame number of the newest processed frame.
    #[serde(default)]
    pub last_frame: Option<u32>,
    /// Frames lost: dropped by the FPGA, missed interrupts, or the tracker queue full.
    pub dropped_frames: u64,
    /// Of `dropped_frames`: dropped because HT4D was busy.
    pub tracker_drops: u64,
    /// Interrupts received per line name.
    pub interrupts: BTreeMap<String, u64>,
    /// Interrupts lost (sequence-number gaps), all lines.
    pub missed_interrupts: u64,
    /// Frames whose detection list the FPGA had to truncate.
    pub detection_overflows: u64,
    /// DMA faults seen (and recovered from).
    pub dma_faults: u64,
    /// Mean markers per frame (after merging and the sun filter), recent frames.
    pub markers_per_frame: f64,
    /// Mean sun points per frame, recent frames.
    pub sun_points_per_frame: f64,
    /// Blinkers in the latest result.
    pub blinkers: usize,
    /// Sequence ids identified in the latest result, ascending.
    pub identified_ids: Vec<i32>,
    /// HT4D time per result, median (ms).
    pub ht4d_p50_ms: Option<f64>,
    /// HT4D time per result, 99th percentile (ms).
    pub ht4d_p99_ms: Option<f64>,
    /// Interrupt to blinkers, median (ms).
    pub latency_p50_ms: Option<f64>,
    /// Interrupt to blinkers, 99th percentile (ms).
    pub latency_p99_ms: Option<f64>,
    /// Recording.
    pub recording: RecordingStatus,
    /// Frames whose image reached a ring slot.
    #[serde(default)]
    pub images_stored: u64,
    /// Frames whose image was not stored, by cause (`dma_busy`, `dma_fault`, `late`,
    /// `replay`); each such frame is counted once.
    #[serde(default)]
    pub images_missed: BTreeMap<String, u64>,
    /// Detection records of a frame already processed (each record reads the newest slot):
    /// neither frames nor losses.
    #[serde(default)]
    pub stale_records: u64,
    /// Every output of the pipeline by name: frames offered and dropped (its queue was full).
    #[serde(default)]
    pub sinks: BTreeMap<String, SinkReport>,
    /// The ROS 1 publisher's own report, when it runs.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ros: Option<serde_json::Value>,
    /// The live view server's own report, when it runs.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub live: Option<serde_json::Value>,
    /// Thresholds in effect.
    pub thresholds: Thresholds,
    /// The FPGA design id register, hex.
    pub design_id: String,
    /// Watchdog pings sent to systemd (0 when not under a watchdog).
    pub watchdog_pings: u64,
    /// Seconds since the daemon started.
    pub uptime_s: f64,
    /// Of `dma_faults`: frame copies not complete within `device.dma_timeout_ms` (the
    /// channel was killed and restarted).
    #[serde(default)]
    pub dma_timeouts: u64,
    /// What is mapped through `/dev/mem`: empty by default; `windows` (registers, frame BRAM,
    /// DMA-330) with `device.access = "devmem"`, `udmabuf` with `device.udmabuf_access = "mem"`.
    #[serde(default)]
    pub dev_mem: Vec<String>,
    /// The camera.
    #[serde(default)]
    pub camera: CameraStatus,
}

impl Status {
    /// Human-readable multi-line rendering for `uvdar-hps status`.
    pub fn render(&self) -> String {
        let ms = |v: Option<f64>| v.map_or_else(|| "-".to_owned(), |v| format!("{v:.2} ms"));
        let mut s = String::new();
        let _ = write!(s, "state:              {}", self.state.name());
        if let Some(r) = &self.reason {
            let _ = write!(s, " ({r})");
        }
        s.push('\n');
        let _ = writeln!(s, "backend:            {} ({})", self.backend, self.source);
        let _ = writeln!(s, "fpga design id:     {}", self.design_id);
        let _ = writeln!(s, "fps:                {:.1}", self.fps);
        let _ = writeln!(s, "frames:             {}", self.frames);
        let _ = writeln!(
            s,
            "dropped frames:     {} (tracker busy: {})",
            self.dropped_frames, self.tracker_drops
        );
        let lines: Vec<String> = self
            .interrupts
            .iter()
            .map(|(k, v)| format!("{k}={v}"))
            .collect();
        let _ = writeln!(s, "interrupts:         {}", lines.join(" "));
        let _ = writeln!(s, "missed interrupts:  {}", self.missed_interrupts);
        let _ = writeln!(s, "detection overflow: {}", self.detection_overflows);
        let _ = writeln!(s, "dma faults:         {}", self.dma_faults);
        let _ = writeln!(s, "dma timeouts:       {}", self.dma_timeouts);
        if self.dev_mem.is_empty() {
            let _ = writeln!(s, "/dev/mem:           not used");
        } else {
            let _ = writeln!(
                s,
                "/dev/mem:           {} (bring-up fallback)",
                self.dev_mem.join(", ")
            );
        }
        let c = &self.camera;
        let opt = |v: Option<String>| v.unwrap_or_else(|| "-".to_owned());
        let _ = writeln!(
            s,
            "camera:             {} chip {} exposure {} aec {} flip {}",
            if c.connected {
                "connected"
            } else {
                "not connected"
            },
            opt(c.chip_id.clone()),
            opt(c.exposure_rows.map(|v| format!("{v} rows"))),
            opt(c.aec.map(|v| if v { "on" } else { "off" }.to_owned())),
            opt(c.flip.clone()),
        );
        if let Some(e) = &c.last_i2c_error {
            let _ = writeln!(s, "camera i2c error:   {e}");
        }
        let missed: Vec<String> = self
            .images_missed
            .iter()
            .map(|(cause, n)| format!("{cause}={n}"))
            .collect();
        let _ = writeln!(
            s,
            "images:             {} stored, not stored: {}",
            self.images_stored,
            missed.join(" ")
        );
        let sinks: Vec<String> = self
            .sinks
            .iter()
            .map(|(name, r)| format!("{name}={}/{}", r.offered - r.dropped, r.offered))
            .collect();
        let _ = writeln!(s, "sinks (taken/offered): {}", sinks.join(" "));
        let _ = writeln!(
            s,
            "markers per frame:  {:.1} (sun points {:.1})",
            self.markers_per_frame, self.sun_points_per_frame
        );
        let ids: Vec<String> = self.identified_ids.iter().map(i32::to_string).collect();
        let _ = writeln!(
            s,
            "blinkers:           {} (ids: {})",
            self.blinkers,
            ids.join(",")
        );
        let _ = writeln!(
            s,
            "ht4d:               p50 {} p99 {}",
            ms(self.ht4d_p50_ms),
            ms(self.ht4d_p99_ms)
        );
        let _ = writeln!(
            s,
            "latency irq->blink: p50 {} p99 {}",
            ms(self.latency_p50_ms),
            ms(self.latency_p99_ms)
        );
        let r = &self.recording;
        let _ = write!(s, "recording:          {}", r.state);
        if let Some(f) = &r.file {
            let _ = write!(s, " {f}");
        }
        if let Some(why) = &r.reason {
            let _ = write!(s, " ({why})");
        }
        s.push('\n');
        let t = self.thresholds;
        let _ = writeln!(
            s,
            "thresholds:         marker {} diff {} sun {}",
            t.marker, t.diff, t.sun
        );
        let _ = writeln!(s, "uptime:             {:.0} s", self.uptime_s);
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample() -> Status {
        Status {
            state: State::Degraded,
            reason: Some("no frame for 600 ms".into()),
            backend: "twin".into(),
            source: "camera".into(),
            fps: 59.96,
            frames: 1200,
            last_frame: Some(1201),
            dropped_frames: 2,
            tracker_drops: 1,
            interrupts: [("frame".to_owned(), 1201), ("detections".to_owned(), 1200)].into(),
            missed_interrupts: 1,
            detection_overflows: 0,
            dma_faults: 0,
            markers_per_frame: 5.5,
            sun_points_per_frame: 0.0,
            blinkers: 3,
            identified_ids: vec![0, 4, 7],
            ht4d_p50_ms: Some(1.25),
            ht4d_p99_ms: None,
            latency_p50_ms: None,
            latency_p99_ms: Some(3.5),
            recording: RecordingStatus {
                state: "off".into(),
                ..Default::default()
            },
            images_stored: 1190,
            images_missed: [("dma_busy".to_owned(), 10)].into(),
            stale_records: 0,
            sinks: [(
                "recording".to_owned(),
                SinkReport {
                    offered: 1200,
                    dropped: 3,
                },
            )]
            .into(),
            ros: None,
            live: None,
            thresholds: Thresholds::default(),
            design_id: "0x55564452".into(),
            watchdog_pings: 0,
            uptime_s: 20.0,
            dma_timeouts: 1,
            dev_mem: Vec::new(),
            camera: CameraStatus {
                connected: true,
                chip_id: Some("0x1324".into()),
                exposure_rows: Some(480),
                aec: Some(false),
                flip: Some("none".into()),
                last_i2c_error: None,
            },
        }
    }

    #[test]
    fn json_has_the_contract_keys() {
        let v = serde_json::to_value(sample()).unwrap();
        for key in [
            "state",
            "fps",
            "frames",
            "dropped_frames",
            "interrupts",
            "missed_interrupts",
        ] {
            assert!(v.get(key).is_some(), "{key}");
        }
        assert_eq!(v["state"], "degraded");
        assert_eq!(v["thresholds"]["sun"], 240);
        let back: Status = serde_json::from_value(v).unwrap();
        assert_eq!(back, sample());
    }

    #[test]
    fn render_shows_state_reason_and_figures() {
        let text = sample().render();
        assert!(
            text.starts_with("state:              degraded (no frame for 600 ms)\n"),
            "{text}"
        );
        assert!(text.contains("fps:                60.0\n"), "{text}");
        assert!(
            text.contains("interrupts:         detections=1200 frame=1201\n"),
            "{text}"
        );
        assert!(text.contains("ids: 0,4,7"), "{text}");
        assert!(text.contains("p50 1.25 ms p99 -"), "{text}");
        assert!(text.contains("dma timeouts:       1\n"), "{text}");
        assert!(text.contains("/dev/mem:           not used\n"), "{text}");
        assert!(
            text.contains(
                "camera:             connected chip 0x1324 exposure 480 rows aec off flip none\n"
            ),
            "{text}"
        );
        let v = serde_json::to_value(sample()).unwrap();
        assert_eq!(v["camera"]["chip_id"], "0x1324");
        assert_eq!(v["camera"]["last_i2c_error"], serde_json::Value::Null);
    }
}
