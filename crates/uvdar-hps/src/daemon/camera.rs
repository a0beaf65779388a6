// SPDX-License-Identifier: MIT OR Apache-2.0
//! `camera.*` control requests: the MT9V034's exposure, AEC and flip over I²C.
//!
//! The sensor is opened and its chip version checked at start-up ([`CameraLink::open`]); when
//! that fails the daemon still runs (unless `camera.required`) and every `camera.*` request
//! tries again, so a sensor powered up late or a bus error heals without a restart. Values are
//! validated before the bus is touched: a refused request changes nothing. Transfers are a few
//! bytes at 100–400 kHz (well under a millisecond on the board; the twin's socket times out
//! after 1 s), so they run on the event loop.
//!
//! `status` reports the camera ([`CameraLink::status`]): chip id, exposure, AEC and flip as
//! last read, and the last I²C error. The registers are read again at most once per second
//! ([`STATUS_REFRESH`]), so a client polling `status` cannot keep the bus (or the event loop)
//! busy.

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use serde_json::{json, Value};

use super::backend::Backend;
use super::Daemon;
use crate::camera::mt9v034::{check_exposure, CameraError, CHIP_VERSION};
use crate::camera::{open_bus, Flip, Mt9v034};
use crate::control::protocol::{AecArgs, Command, ControlError, ExposureArgs, FlipArgs};
use crate::status::CameraStatus;

/// How often `status` reads the sensor's registers again.
pub const STATUS_REFRESH: Duration = Duration::from_secs(1);

/// The camera as the daemon holds it: the sensor when it answered, else why not.
#[derive(Debug)]
pub struct CameraLink {
    path: PathBuf,
    addr: u8,
    sensor: Option<Mt9v034>,
    why: String,
    /// The chip version read when the sensor was last connected.
    chip: Option<u16>,
    /// What `status` reports, and when it was read.
    shown: CameraStatus,
    read_at: Option<Instant>,
}

impl CameraLink {
    /// No camera configured (tests, and daemons built without one).
    pub fn absent(why: impl Into<String>) -> Self {
        Self {
            path: PathBuf::new(),
            addr: 0,
            sensor: None,
            why: why.into(),
            chip: None,
            shown: CameraStatus::default(),
            read_at: None,
        }
    }

    /// Open the bus and check the chip version; the error says what is wrong.
    pub fn open(path: &Path, addr: u8) -> (Self, Result<(), CameraError>) {
        let mut link = Self {
            path: path.to_owned(),
            addr,
            sensor: None,
            why: String::new(),
            chip: None,
            shown: CameraStatus::default(),
            read_at: None,
        };
        let r = link.connect();
        (link, r)
    }

    fn connect(&mut self) -> Result<(), CameraError> {
        let r = open_bus(&self.path)
            .map_err(CameraError::from)
            .and_then(|bus| {
                let mut s = Mt9v034::new(bus, self.addr);
                s.check_chip().map(|chip| (s, chip))
            });
        match r {
            Ok((s, chip)) => {
                self.sensor = Some(s);
                self.chip = Some(chip);
                Ok(())
            }
            Err(e) => {
                self.why = crate::error::chain(&e);
                self.shown.last_i2c_error = Some(self.why.clone());
                Err(e)
            }
        }
    }

    /// The sensor, reconnecting if needed.
    fn sensor(&mut self) -> Result<&mut Mt9v034, ControlError> {
        if self.sensor.is_none() && !self.path.as_os_str().is_empty() {
            let _ = self.connect();
        }
        let why = &self.why;
        self.sensor
            .as_mut()
            .ok_or_else(|| ControlError::unavailable(format!("camera unavailable: {why}")))
    }

    /// Run `f` on the sensor; a bus failure drops the connection (the next request reopens).
    fn with<T>(
        &mut self,
        f: impl FnOnce(&mut Mt9v034) -> Result<T, CameraError>,
    ) -> Result<T, ControlError> {
        let r = f(self.sensor()?);
        r.map_err(|e| {
            if matches!(e, CameraError::Bus(_)) {
                self.why = crate::error::chain(&e);
                self.shown.last_i2c_error = Some(self.why.clone());
                self.sensor = None;
            }
            match e {
                CameraError::ExposureRange { .. } | CameraError::BadFlip { .. } => {
                    ControlError::invalid(crate::error::chain(&e))
                }
                _ => ControlError::failed(crate::error::chain(&e)),
            }
        })
    }

    /// The camera part of `status`, read again if the last read is older than
    /// [`STATUS_REFRESH`] (reconnecting like a `camera.*` request would).
    pub fn status(&mut self, now: Instant) -> CameraStatus {
        let due = self
            .read_at
            .is_none_or(|t| now.duration_since(t) >= STATUS_REFRESH);
        if due && !(self.sensor.is_none() && self.path.as_os_str().is_empty()) {
            self.read_at = Some(now);
            let read = self.with(|s| Ok((s.exposure()?, s.aec()?, s.flip()?.name())));
            match read {
                Ok((exposure, aec, flip)) => {
                    self.shown.exposure_rows = Some(exposure);
                    self.shown.aec = Some(aec);
                    self.shown.flip = Some(flip.to_owned());
                }
                Err(e) => {
                    // `with` recorded bus errors; a refused reconnection says why here.
                    self.shown.last_i2c_error = Some(crate::error::chain(&e));
                }
            }
        }
        let connected = self.sensor.is_some();
        CameraStatus {
            connected,
            chip_id: self.chip.filter(|_| connected).map(|c| format!("{c:#06x}")),
            ..self.shown.clone()
        }
    }

    /// The settings the commands report.
    fn state(&mut self) -> Result<Value, ControlError> {
        self.with(|s| {
            Ok(json!({
                "chip_version": format!("{CHIP_VERSION:#06x}"),
                "exposure_rows": s.exposure()?,
                "aec": s.aec()?,
                "flip": s.flip()?.name(),
            }))
        })
    }
}

impl<B: Backend> Daemon<B> {
    /// `camera.exposure`, `camera.aec`, `camera.flip` (without a value: report) and `camera.get`.
    pub(super) fn cmd_camera(&mut self, cmd: Command) -> Result<Value, ControlError> {
        let cam = &mut self.camera;
        match cmd {
            Command::CameraExposure(ExposureArgs { rows: Some(rows) }) => {
                check_exposure(rows).map_err(|e| ControlError::invalid(crate::error::chain(&e)))?;
                cam.with(|s| s.set_exposure(rows))?;
            }
            Command::CameraAec(AecArgs { on: Some(on) }) => {
                cam.with(|s| s.set_aec(on))?;
            }
            Command::CameraFlip(FlipArgs { mode: Some(mode) }) => {
                let f = Flip::parse(&mode)
                    .map_err(|e| ControlError::invalid(crate::error::chain(&e)))?;
                cam.with(|s| s.set_flip(f))?;
            }
            // camera.get, the setters without a value, and anything else routed here only read.
            _ => {}
        }
        cam.state()
    }
}
