// SPDX-License-Identifier: MIT OR Apache-2.0
//! The MT9V034 camera's two-wire interface: a register model of the sensor and
//! `DEVROOT/i2c-1.sock`, the stand-in for the board's `/dev/i2c-1`.
//!
//! Register facts (chip version 0x00 = 0x1324, total shutter width 0x0B with reset value 480,
//! read mode 0x0D with row flip bit 4, column flip bit 5 and reserved bits 0x0300, AEC/AGC
//! enable 0xAF with AEC bit 0 and AGC bit 1) are from the onsemi MT9V034 data sheet (Rev. G,
//! register table) and agree with Linux's `drivers/media/i2c/mt9v032.c`, which drives the
//! MT9V034 too. Registers are 16 bits, sent most significant byte first; the register address
//! auto-increments after each 16-bit word, so a 4-byte read returns two registers.
//!
//! Wire protocol of the socket (a Unix stream; one request is one combined I²C transfer, like
//! one `I2C_RDWR` ioctl, and gets exactly one reply):
//!
//! ```text
//! request: count:u8, then count × message: addr:u8 (7-bit), flags:u8 (bit 0 = read), len:u8,
//!          and for a write message len data bytes
//! reply:   status:u8 (0 ok, 1 no device acknowledged the address, 2 malformed request),
//!          then, when ok, the bytes of every read message in order
//! ```
//!
//! A malformed request is answered with status 2 and the connection is closed (a stream cannot
//! be resynchronised).

use std::io::{ErrorKind, Read, Write};
use std::os::unix::net::{UnixListener, UnixStream};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex, MutexGuard};
use std::thread::JoinHandle;
use std::time::Duration;

/// Name of the I²C endpoint in the device root.
pub const I2C_SOCKET: &str = "i2c-1.sock";
/// The sensor's 7-bit bus address (S_CTRL_ADR pins low: 0x90 as an 8-bit write address).
pub const SENSOR_ADDRESS: u8 = 0x48;
/// Chip version register and its value.
pub const CHIP_VERSION: (u8, u16) = (0x00, 0x1324);

/// Reply status: transfer done.
pub const STATUS_OK: u8 = 0;
/// Reply status: no device acknowledged the address.
pub const STATUS_NACK: u8 = 1;
/// Reply status: the request could not be parsed.
pub const STATUS_MALFORMED: u8 = 2;

/// Most messages in one request.
const MAX_MESSAGES: usize = 16;

/// Register file of the MT9V034 (256 16-bit registers).
#[derive(Debug, Clone)]
pub struct Mt9v034Model {
    regs: [u16; 256],
    pointer: u8,
    writes: u64,
}

impl Default for Mt9v034Model {
    fn default() -> Self {
        Self::reset()
    }
}

impl Mt9v034Model {
    /// The power-on state: the registers the daemon uses at their data-sheet reset values.
    pub fn reset() -> Self {
        let mut regs = [0u16; 256];
        regs[usize::from(CHIP_VERSION.0)] = CHIP_VERSION.1;
        regs[0x0B] = 480; // total shutter width, context A
        regs[0x0D] = 0x0300; // read mode, context A: reserved bits set, no flip
        regs[0xAF] = 0x0003; // AEC and AGC enabled, context A
        Self {
            regs,
            pointer: 0,
            writes: 0,
        }
    }

    /// A register's value.
    pub fn reg(&self, reg: u8) -> u16 {
        self.regs[usize::from(reg)]
    }

    /// Register writes accepted so far (tests check that refused requests write nothing).
    pub fn writes(&self) -> u64 {
        self.writes
    }

    /// A write message: the register address, then 16-bit words (auto-increment). The chip
    /// version register is read-only; a write to it is ignored as the sensor ignores it.
    fn write(&mut self, data: &[u8]) {
        let Some((&reg, words)) = data.split_first() else {
            return;
        };
        self.pointer = reg;
        for w in words.chunks_exact(2) {
            if self.pointer != CHIP_VERSION.0 {
                self.regs[usize::from(self.pointer)] = u16::from_be_bytes([w[0], w[1]]);
                self.writes += 1;
            }
            self.pointer = self.pointer.wrapping_add(1);
        }
    }

    /// A read message: words from the register pointer on (auto-increment).
    fn read(&mut self, out: &mut Vec<u8>, len: usize) {
        for i in 0..len {
            let v = self.regs[usize::from(self.pointer)].to_be_bytes();
            out.push(v[i % 2]);
            if i % 2 == 1 {
                self.pointer = self.pointer.wrapping_add(1);
            }
        }
    }
}

/// Parse and execute one request; `None` when the stream ended before a request started.
fn serve_one(
    stream: &mut UnixStream,
    sensor: &Mutex<Mt9v034Model>,
) -> std::io::Result<Option<Vec<u8>>> {
    let mut count = [0u8; 1];
    match stream.read(&mut count)? {
        0 => return Ok(None),
        _ if usize::from(count[0]) > MAX_MESSAGES || count[0] == 0 => {
            return Ok(Some(vec![STATUS_MALFORMED]))
        }
        _ => {}
    }
    // Read the whole request first: the sensor sees a transfer only once it is complete. A
    // timeout inside a request ends the connection (the stream would be out of step), unlike
    // the idle timeout before a request, which only lets `serve` look at the stop flag.
    let truncated = |e: std::io::Error| match e.kind() {
        ErrorKind::WouldBlock | ErrorKind::TimedOut => ErrorKind::UnexpectedEof.into(),
        _ => e,
    };
    let mut msgs = Vec::with_capacity(usize::from(count[0]));
    for _ in 0..count[0] {
        let mut head = [0u8; 3];
        stream.read_exact(&mut head).map_err(truncated)?;
        let [addr, flags, len] = head;
        if addr > 0x7F || flags & !1 != 0 {
            return Ok(Some(vec![STATUS_MALFORMED]));
        }
        let mut data = Vec::new();
        if flags & 1 == 0 {
            data.resize(usize::from(len), 0);
            stream.read_exact(&mut data).map_err(truncated)?;
        }
        msgs.push((addr, flags & 1 == 1, len, data));
    }
    if msgs.iter().any(|m| m.0 != SENSOR_ADDRESS) {
        return Ok(Some(vec![STATUS_NACK]));
    }
    let mut s = sensor
        .lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner);
    let mut reply = vec![STATUS_OK];
    for (_, read, len, data) in msgs {
        if read {
            s.read(&mut reply, usize::from(len));
        } else {
            s.write(&data);
        }
    }
    Ok(Some(reply))
}

fn serve(mut stream: UnixStream, sensor: Arc<Mutex<Mt9v034Model>>, stop: Arc<AtomicBool>) {
    // The timeout only bounds how long a stop takes to be noticed.
    let _ = stream.set_read_timeout(Some(Duration::from_millis(100)));
    while !stop.load(Ordering::Relaxed) {
        match serve_one(&mut stream, &sensor) {
            Ok(Some(reply)) => {
                let malformed = reply[0] == STATUS_MALFORMED;
                if stream.write_all(&reply).is_err() || malformed {
                    return;
                }
            }
            Ok(None) => return,
            Err(e) if matches!(e.kind(), ErrorKind::WouldBlock | ErrorKind::TimedOut) => {}
            Err(_) => return,
        }
    }
}

/// The running I²C endpoint. Dropping it stops its threads and removes the socket.
#[derive(Debug)]
pub struct SensorServer {
    path: PathBuf,
    sensor: Arc<Mutex<Mt9v034Model>>,
    stop: Arc<AtomicBool>,
    thread: Option<JoinHandle<()>>,
}

impl SensorServer {
    /// Bind `path` (a stale socket is replaced) and serve a sensor in its reset state.
    pub fn start(path: &Path) -> std::io::Result<Self> {
        match std::fs::remove_file(path) {
            Err(e) if e.kind() != ErrorKind::NotFound => return Err(e),
            _ => {}
        }
        let listener = UnixListener::bind(path)?;
        listener.set_nonblocking(true)?;
        let sensor = Arc::new(Mutex::new(Mt9v034Model::reset()));
        let stop = Arc::new(AtomicBool::new(false));
        let (s, st) = (sensor.clone(), stop.clone());
        let thread = std::thread::Builder::new()
            .name("twin-i2c".into())
            .spawn(move || accept_loop(&listener, &s, &st))?;
        Ok(Self {
            path: path.to_owned(),
            sensor,
            stop,
            thread: Some(thread),
        })
    }

    /// The sensor's registers (tests, and faults such as a different chip version).
    pub fn sensor(&self) -> MutexGuard<'_, Mt9v034Model> {
        self.sensor
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner)
    }

    /// Overwrite a register as the sensor itself would (e.g. a wrong chip version).
    pub fn poke(&self, reg: u8, value: u16) {
        self.sensor().regs[usize::from(reg)] = value;
    }
}

fn accept_loop(listener: &UnixListener, sensor: &Arc<Mutex<Mt9v034Model>>, stop: &Arc<AtomicBool>) {
    let mut conns = Vec::new();
    while !stop.load(Ordering::Relaxed) {
        match listener.accept() {
            Ok((stream, _)) => {
                let _ = stream.set_nonblocking(false);
                let (s, st) = (sensor.clone(), stop.clone());
                if let Ok(t) = std::thread::Builder::new()
                    .name("twin-i2c-conn".into())
                    .spawn(move || serve(stream, s, st))
                {
                    conns.push(t);
                }
            }
            Err(_) => std::thread::sleep(Duration::from_millis(10)),
        }
        conns.retain(|t| !t.is_finished());
    }
    for t in conns {
        let _ = t.join();
    }
}

impl Drop for SensorServer {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
        let _ = std::fs::remove_file(&self.path);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn transfer(s: &mut UnixStream, req: &[u8], reply_len: usize) -> Vec<u8> {
        s.write_all(req).unwrap();
        let mut r = vec![0u8; reply_len];
        s.read_exact(&mut r).unwrap();
        r
    }

    #[test]
    fn register_model_reads_writes_and_protects_the_chip_version() {
        let mut m = Mt9v034Model::reset();
        m.write(&[0x0B, 0x01, 0x00, 0x00, 0x07]); // 0x0B = 256, 0x0C = 7 (auto-increment)
        assert_eq!((m.reg(0x0B), m.reg(0x0C), m.writes()), (256, 7, 2));
        m.write(&[0x00, 0xAB, 0xCD]);
        assert_eq!(m.reg(0x00), 0x1324);
        m.write(&[0x00]);
        let mut out = Vec::new();
        m.read(&mut out, 2);
        assert_eq!(out, [0x13, 0x24]);
    }

    #[test]
    fn socket_protocol_round_trip_nack_and_malformed() {
        let dir = std::env::temp_dir().join(format!("twin-i2c-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join(I2C_SOCKET);
        let server = SensorServer::start(&path).unwrap();
        let mut s = UnixStream::connect(&path).unwrap();
        // Write register 0x0D = 0x0330, then read it back with a combined write+read.
        assert_eq!(transfer(&mut s, &[1, 0x48, 0, 3, 0x0D, 0x03, 0x30], 1), [0]);
        let r = transfer(&mut s, &[2, 0x48, 0, 1, 0x0D, 0x48, 1, 2], 3);
        assert_eq!(r, [0, 0x03, 0x30]);
        assert_eq!(server.sensor().reg(0x0D), 0x0330);
        // Another address: not acknowledged, nothing written.
        assert_eq!(transfer(&mut s, &[1, 0x49, 0, 3, 0x0B, 0, 1], 1), [1]);
        assert_eq!(server.sensor().reg(0x0B), 480);
        // Garbage: status 2 and the connection is closed.
        assert_eq!(transfer(&mut s, &[1, 0x48, 0x80, 0], 1), [2]);
        let mut rest = Vec::new();
        s.read_to_end(&mut rest).unwrap();
        assert!(rest.is_empty());
        // A request cut short: the twin gives up on the connection instead of waiting forever
        // out of step, and writes nothing.
        let mut s = UnixStream::connect(&path).unwrap();
        s.set_read_timeout(Some(Duration::from_secs(10))).unwrap();
        s.write_all(&[1, 0x48, 0, 3, 0x0B]).unwrap();
        let mut rest = Vec::new();
        s.read_to_end(&mut rest).unwrap();
        assert!(rest.is_empty());
        assert_eq!(server.sensor().reg(0x0B), 480);
        drop(server);
        assert!(!path.exists());
        let _ = std::fs::remove_dir_all(&dir);
    }
}
