// SPDX-License-Identifier: MIT OR Apache-2.0
//! Harness of the daemon integration tests: an in-process twin on the stepped clock, the daemon
//! on a thread, a control client, and the frames the daemon processed.
#![allow(dead_code, clippy::tests_outside_test_module)]

use std::path::PathBuf;
use std::sync::mpsc::{self, Receiver};
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::Duration;

use serde_json::Value;
use uvdar_hps::config::Config;
use uvdar_hps::control::Client;
use uvdar_hps::daemon::frame::ProcessedFrame;
use uvdar_hps::daemon::{DaemonError, RunSummary, StopHandle};
use uvdar_hps::runner::{self, Setup, Target};
use uvdar_hps::twin_env::TwinEnv;

/// A running daemon over an in-process twin.
pub struct Harness {
    pub dir: tempfile::TempDir,
    pub socket: PathBuf,
    pub twin: TwinEnv,
    pub stop: StopHandle,
    pub frames: Receiver<Arc<ProcessedFrame>>,
    pub thread: Option<JoinHandle<Result<RunSummary, DaemonError>>>,
}

impl Harness {
    /// Start with `config` (recording directory and socket are put in a temp dir).
    pub fn start(mut config: Config) -> Self {
        let dir = tempfile::tempdir().unwrap();
        let socket = dir.path().join("control.sock");
        if config.recording.directory == Config::default().recording.directory {
            config.recording.directory = dir.path().join("rec");
        }
        let (tx, frames) = mpsc::channel();
        let setup = Setup {
            config,
            config_path: None,
            socket: socket.clone(),
            signals: false,
            observer: Some(tx),
        };
        let prepared = runner::prepare(
            setup,
            Target::Twin {
                seed: 7,
                fast: true,
            },
        )
        .unwrap();
        let twin = prepared.twin.unwrap();
        let stop = prepared.daemon.stop_handle();
        let thread = std::thread::spawn(move || prepared.daemon.run());
        Self {
            dir,
            socket,
            twin,
            stop,
            frames,
            thread: Some(thread),
        }
    }

    /// Step the twin one frame at a time and wait for the daemon to process each.
    pub fn run_frames(&self, n: u32) -> Vec<Arc<ProcessedFrame>> {
        let mut out = Vec::new();
        for _ in 0..n {
            self.twin.handle.step(1).unwrap();
            out.push(
                self.frames
                    .recv_timeout(Duration::from_secs(10))
                    .expect("frame processed"),
            );
        }
        out
    }

    /// Step without waiting for results (faults that suppress frames).
    pub fn step(&self, n: u64) {
        self.twin.handle.step(n).unwrap();
    }

    /// A connected client.
    pub fn client(&self) -> Client {
        Client::connect(&self.socket, Duration::from_secs(10)).unwrap()
    }

    /// One request.
    pub fn call(&self, cmd: &str, args: Value) -> Result<Value, uvdar_hps::control::ClientError> {
        self.client().call(cmd, args)
    }

    /// The status report.
    pub fn status(&self) -> Value {
        self.call("status", Value::Null).unwrap()
    }

    /// Stop the daemon and return its summary.
    pub fn finish(mut self) -> RunSummary {
        self.stop.stop();
        self.thread.take().unwrap().join().unwrap().unwrap()
    }
}

impl Drop for Harness {
    fn drop(&mut self) {
        if let Some(t) = self.thread.take() {
            self.stop.stop();
            let _ = t.join();
        }
    }
}

/// The error code of a daemon's error reply (panics on any other client error).
pub fn code(e: uvdar_hps::control::ClientError) -> uvdar_hps::control::ErrorCode {
    match e {
        uvdar_hps::control::ClientError::Daemon(d) => d.code,
        other => panic!("not a daemon error: {other}"),
    }
}

/// The built binary.
pub fn binary() -> PathBuf {
    PathBuf::from(env!("CARGO_BIN_EXE_uvdar-hps"))
}

/// A child process killed (after a SIGCONT, in case a test stopped it) when dropped, so a
/// failing assertion leaves no process behind.
pub struct Reap(pub std::process::Child);

impl Drop for Reap {
    fn drop(&mut self) {
        use nix::sys::signal::{kill, Signal};
        if let Ok(pid) = i32::try_from(self.0.id()) {
            let _ = kill(nix::unistd::Pid::from_raw(pid), Signal::SIGCONT);
        }
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

/// `uvdar-hps twin --devroot DEVROOT` as its own process, once its interrupt socket is there.
pub fn twin_process(devroot: &std::path::Path) -> Reap {
    let twin = Reap(
        std::process::Command::new(binary())
            .args(["twin", "--devroot"])
            .arg(devroot)
            .stdout(std::process::Stdio::null())
            .stderr(std::process::Stdio::null())
            .spawn()
            .unwrap(),
    );
    let deadline = std::time::Instant::now() + Duration::from_secs(20);
    while !devroot.join("uvdar-irq.sock").exists() {
        assert!(
            std::time::Instant::now() < deadline,
            "the twin made no devroot"
        );
        std::thread::sleep(Duration::from_millis(50));
    }
    twin
}

/// `status --json` of the daemon on `socket` (null when it does not answer).
pub fn status_of(socket: &std::path::Path) -> Value {
    let o = std::process::Command::new(binary())
        .args(["status", "--json", "--control-socket"])
        .arg(socket)
        .output()
        .unwrap();
    serde_json::from_slice(&o.stdout).unwrap_or_default()
}

/// Wait until the daemon on `socket` reports `state == want`; returns that status.
///
/// # Panics
/// If it does not within `within`, with the last status in the message.
pub fn wait_for_state(socket: &std::path::Path, want: &str, within: Duration) -> Value {
    let deadline = std::time::Instant::now() + within;
    loop {
        let s = status_of(socket);
        if s["state"] == want {
            return s;
        }
        assert!(
            std::time::Instant::now() < deadline,
            "state {}, wanted {want:?}: {s}",
            s["state"]
        );
        std::thread::sleep(Duration::from_millis(100));
    }
}

/// `uvdar-hps run --devroot DEVROOT` as its own process, recording into `dir/rec`, on
/// `socket` (a socket left by a killed daemon is removed first).
pub fn devroot_daemon(
    devroot: &std::path::Path,
    dir: &std::path::Path,
    socket: &std::path::Path,
) -> Reap {
    let _ = std::fs::remove_file(socket);
    Reap(
        std::process::Command::new(binary())
            .args(["run", "--devroot"])
            .arg(devroot)
            .arg("--control-socket")
            .arg(socket)
            .arg("--recordings")
            .arg(dir.join("rec"))
            .stdout(std::process::Stdio::null())
            .stderr(std::process::Stdio::null())
            .spawn()
            .unwrap(),
    )
}
