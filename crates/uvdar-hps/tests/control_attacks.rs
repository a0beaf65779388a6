// SPDX-License-Identifier: MIT OR Apache-2.0
//! Attacks on the control socket of a real `uvdar-hps run --twin` process (issue 17): floods
//! that never read, blank-line floods, slot hogs, a foreign file at the socket path. Each test
//! is bounded in time and asserts what the daemon must keep doing.
#![cfg(feature = "twin")]

mod common;

#[cfg(test)]
mod tests {
    use std::io::{BufRead, BufReader, Write};
    use std::os::unix::net::UnixStream;
    use std::path::{Path, PathBuf};
    use std::process::{Child, Command, Output, Stdio};
    use std::time::{Duration, Instant};

    use serde_json::Value;

    use crate::common::binary;

    fn cli(args: &[&str]) -> Output {
        Command::new(binary()).args(args).output().unwrap()
    }

    /// One daemon at a time: the tests measure lost frames, which parallel daemons on a small
    /// machine would cause themselves.
    static SERIAL: std::sync::Mutex<()> = std::sync::Mutex::new(());

    /// A daemon process over the real-time twin.
    struct Daemon {
        child: Child,
        socket: PathBuf,
        _serial: std::sync::MutexGuard<'static, ()>,
    }

    impl Daemon {
        fn start(dir: &Path, config: &str) -> Self {
            let cfg = dir.join("uvdar.toml");
            std::fs::write(&cfg, config).unwrap();
            let socket = dir.join("c.sock");
            let serial = SERIAL
                .lock()
                .unwrap_or_else(std::sync::PoisonError::into_inner);
            let child = Command::new(binary())
                .args(["run", "--twin", "--config"])
                .arg(&cfg)
                .arg("--control-socket")
                .arg(&socket)
                .arg("--recordings")
                .arg(dir.join("rec"))
                .stdout(Stdio::null())
                .stderr(Stdio::null())
                .spawn()
                .unwrap();
            let d = Self {
                child,
                socket,
                _serial: serial,
            };
            let deadline = Instant::now() + Duration::from_secs(20);
            while d.status().is_none_or(|s| s["state"] != "running") {
                assert!(Instant::now() < deadline, "daemon did not reach running");
                std::thread::sleep(Duration::from_millis(100));
            }
            d
        }

        fn sock(&self) -> &str {
            self.socket.to_str().unwrap()
        }

        /// `status --json`, None when the daemon does not answer.
        fn status(&self) -> Option<Value> {
            let o = cli(&["status", "--json", "--control-socket", self.sock()]);
            o.status
                .success()
                .then(|| serde_json::from_slice(&o.stdout).ok())
                .flatten()
        }

        /// Resident memory of the daemon, MiB.
        fn rss_mib(&self) -> u64 {
            let s = std::fs::read_to_string(format!("/proc/{}/status", self.child.id())).unwrap();
            let kb: u64 = s
                .lines()
                .find_map(|l| l.strip_prefix("VmRSS:"))
                .and_then(|v| v.trim().trim_end_matches("kB").trim().parse().ok())
                .unwrap();
            kb / 1024
        }

        fn alive(&mut self) -> bool {
            self.child.try_wait().unwrap().is_none()
        }
    }

    impl Drop for Daemon {
        fn drop(&mut self) {
            let _ = self.child.kill();
            let _ = self.child.wait();
        }
    }

    /// Write `chunk` repeatedly for `for_` (or until the daemon closes the connection); returns
    /// the bytes written.
    fn flood(socket: &Path, chunk: &[u8], for_: Duration) -> usize {
        let mut s = UnixStream::connect(socket).unwrap();
        s.set_write_timeout(Some(Duration::from_millis(200)))
            .unwrap();
        let end = Instant::now() + for_;
        let mut sent = 0;
        while Instant::now() < end {
            match s.write(chunk) {
                Ok(n) => sent += n,
                Err(e) if e.kind() == std::io::ErrorKind::WouldBlock => {}
                Err(e) if e.kind() == std::io::ErrorKind::TimedOut => {}
                Err(_) => break,
            }
        }
        sent
    }

    #[test]
    fn a_garbage_flood_that_never_reads_is_cut_off_and_memory_stays_bounded() {
        let dir = tempfile::tempdir().unwrap();
        let mut d = Daemon::start(dir.path(), "");
        let before = d.rss_mib();
        let sock = d.socket.clone();
        // `x\n` is a malformed request: each one earns an error reply the client never reads.
        let chunk = b"x\n".repeat(4096);
        let flooder = std::thread::spawn(move || flood(&sock, &chunk, Duration::from_secs(4)));
        let mut peak = before;
        let end = Instant::now() + Duration::from_secs(4);
        while Instant::now() < end {
            peak = peak.max(d.rss_mib());
            std::thread::sleep(Duration::from_millis(50));
        }
        let sent = flooder.join().unwrap();
        peak = peak.max(d.rss_mib());
        assert!(d.alive());
        // 1 MiB of unread replies at most, plus allocator slack.
        assert!(
            peak < before + 24,
            "daemon grew from {before} MiB to {peak} MiB for {sent} bytes sent"
        );
        d.status().expect("status answers after the flood");
        // The frame path goes on (a loaded machine may have stalled the twin for a moment).
        let deadline = Instant::now() + Duration::from_secs(10);
        while d.status().is_none_or(|s| s["state"] != "running") {
            assert!(
                Instant::now() < deadline,
                "daemon not running after the flood"
            );
            std::thread::sleep(Duration::from_millis(100));
        }
    }

    #[test]
    fn a_blank_line_flood_does_not_starve_the_frame_path_or_other_clients() {
        let dir = tempfile::tempdir().unwrap();
        let mut d = Daemon::start(dir.path(), "");
        // Losses of a quiet period as long as the flood: what the machine's load costs anyway.
        let lost = |a: &Value, b: &Value| {
            let delta = |k: &str| b[k].as_u64().unwrap() - a[k].as_u64().unwrap();
            // Frames the HT4D thread could not take are CPU contention (other jobs); a starved
            // event loop shows as missed interrupts and frames lost before the tracker.
            delta("missed_interrupts") + delta("dropped_frames") - delta("tracker_drops")
        };
        let quiet = d.status().unwrap();
        std::thread::sleep(Duration::from_millis(4000));
        let before = d.status().unwrap();
        let baseline = lost(&quiet, &before);
        let sock = d.socket.clone();
        let chunk = vec![b'\n'; 64 * 1024];
        let flooders: Vec<_> = (0..2)
            .map(|_| {
                let sock = sock.clone();
                let chunk = chunk.clone();
                std::thread::spawn(move || flood(&sock, &chunk, Duration::from_secs(4)))
            })
            .collect();
        std::thread::sleep(Duration::from_millis(500));
        // Other clients are served promptly during the flood.
        let mut slowest = Duration::ZERO;
        for _ in 0..5 {
            let t = Instant::now();
            d.status().expect("status answers during the flood");
            slowest = slowest.max(t.elapsed());
            std::thread::sleep(Duration::from_millis(300));
        }
        let sent: usize = flooders.into_iter().map(|f| f.join().unwrap()).sum();
        let after = d.status().unwrap();
        assert!(d.alive());
        let frames = after["frames"].as_u64().unwrap() - before["frames"].as_u64().unwrap();
        let flood_lost = lost(&before, &after);
        // A starved loop misses interrupts and loses frames by the hundred (issue 17: 419).
        assert!(
            frames >= 60 && flood_lost <= baseline + 30,
            "{frames} frames, {flood_lost} lost during a {sent}-byte blank-line flood \
             ({baseline} in as long without)"
        );
        assert!(slowest < Duration::from_secs(2), "status took {slowest:?}");
    }

    #[test]
    fn blank_line_keepalives_do_not_hold_slots_and_the_oldest_idle_makes_room() {
        let dir = tempfile::tempdir().unwrap();
        let d = Daemon::start(
            dir.path(),
            "[control]\nmax_clients = 4\nclient_timeout_ms = 1500\n",
        );
        // Four hogs take every slot and send a blank line every 100 ms.
        let mut hogs: Vec<UnixStream> = (0..4)
            .map(|_| UnixStream::connect(&d.socket).unwrap())
            .collect();
        for _ in 0..5 {
            for h in &mut hogs {
                let _ = h.write_all(b"\n");
            }
            std::thread::sleep(Duration::from_millis(100));
        }
        // A newcomer is still served: the longest-idle hog makes room.
        let o = cli(&["status", "--json", "--control-socket", d.sock()]);
        assert!(
            o.status.success(),
            "status refused while hogs hold the slots: {}",
            String::from_utf8_lossy(&o.stderr)
        );
        // Blank lines are not activity: the remaining hogs time out although they keep sending.
        let end = Instant::now() + Duration::from_millis(2500);
        while Instant::now() < end {
            for h in &mut hogs {
                let _ = h.write_all(b"\n");
            }
            std::thread::sleep(Duration::from_millis(100));
        }
        for h in hogs {
            h.set_read_timeout(Some(Duration::from_secs(2))).unwrap();
            let mut r = BufReader::new(h);
            let mut line = String::new();
            let _ = r.read_line(&mut line);
            assert!(
                line.contains("timed out") || line.contains("make room"),
                "hog still connected: {line:?}"
            );
        }
    }

    #[test]
    fn a_refused_client_gets_one_unavailable_reply_and_exit_code_1() {
        let dir = tempfile::tempdir().unwrap();
        let d = Daemon::start(dir.path(), "[control]\nmax_clients = 1\n");
        // One grab holds the only slot (it waits for its reply), so the next client is refused.
        let out = dir.path().join("rec").join("g.mcap");
        std::fs::create_dir_all(out.parent().unwrap()).unwrap();
        let mut holder = UnixStream::connect(&d.socket).unwrap();
        let req = serde_json::json!({"v":1,"id":1,"cmd":"grab","args":{"seconds":3.0,"out":out}});
        holder.write_all(format!("{req}\n").as_bytes()).unwrap();
        std::thread::sleep(Duration::from_millis(300));
        for _ in 0..10 {
            let o = cli(&["status", "--json", "--control-socket", d.sock()]);
            let err = String::from_utf8_lossy(&o.stderr);
            assert_eq!(o.status.code(), Some(1), "{err}");
            assert!(err.contains("too many control clients"), "{err}");
        }
    }

    #[test]
    fn a_regular_file_at_the_socket_path_is_a_start_up_error_and_is_kept() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("c.sock");
        std::fs::write(&path, "precious").unwrap();
        let mut child = Command::new(binary())
            .args(["run", "--twin", "--control-socket"])
            .arg(&path)
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        let deadline = Instant::now() + Duration::from_secs(20);
        let status = loop {
            if let Some(st) = child.try_wait().unwrap() {
                break st;
            }
            if Instant::now() > deadline {
                let _ = child.kill();
                let _ = child.wait();
                panic!("the daemon started over a regular file at the socket path");
            }
            std::thread::sleep(Duration::from_millis(50));
        };
        assert!(!status.success());
        let mut err = String::new();
        std::io::Read::read_to_string(&mut child.stderr.take().unwrap(), &mut err).unwrap();
        assert!(err.contains("not a socket"), "{err}");
        assert_eq!(std::fs::read_to_string(&path).unwrap(), "precious");
    }

    #[test]
    fn a_stale_socket_is_replaced() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("c.sock");
        drop(std::os::unix::net::UnixListener::bind(&path).unwrap());
        assert!(path.exists());
        let d = Daemon::start(dir.path(), "");
        assert!(d.status().is_some());
    }

    /// One request on a fresh connection, with a deadline; the reply line.
    fn request(socket: &Path, req: &Value, timeout: Duration) -> Value {
        let s = UnixStream::connect(socket).unwrap();
        s.set_read_timeout(Some(timeout)).unwrap();
        (&s).write_all(format!("{req}\n").as_bytes()).unwrap();
        let mut line = String::new();
        BufReader::new(&s).read_line(&mut line).unwrap();
        serde_json::from_str(&line).unwrap()
    }

    #[test]
    fn play_refuses_fifos_devices_and_huge_pngs_without_blocking_the_loop() {
        let dir = tempfile::tempdir().unwrap();
        let d = Daemon::start(dir.path(), "");
        let rec = dir.path().join("rec");
        std::fs::create_dir_all(&rec).unwrap();
        let fifo = rec.join("f.mcap");
        nix::unistd::mkfifo(&fifo, nix::sys::stat::Mode::S_IRWXU).unwrap();
        std::os::unix::fs::symlink("/dev/zero", rec.join("zero.mcap")).unwrap();
        let t = Instant::now();
        let r = request(
            &d.socket,
            &serde_json::json!({"v":1,"cmd":"play","args":{"path": fifo}}),
            Duration::from_secs(5),
        );
        assert_eq!(r["error"]["code"], "invalid_argument", "{r}");
        assert!(
            r["error"]["message"].as_str().unwrap().contains("fifo"),
            "{r}"
        );
        assert!(
            t.elapsed() < Duration::from_secs(2),
            "took {:?}",
            t.elapsed()
        );
        let r = request(
            &d.socket,
            &serde_json::json!({"v":1,"cmd":"play","args":{"path": rec.join("zero.mcap")}}),
            Duration::from_secs(5),
        );
        assert_eq!(r["error"]["code"], "permission_denied", "{r}");
        // A PNG folder whose frame claims 20000x20000 in its header.
        let png = rec.join("png");
        std::fs::create_dir(&png).unwrap();
        let mut bytes = Vec::new();
        image::GrayImage::new(752, 480)
            .write_to(
                &mut std::io::Cursor::new(&mut bytes),
                image::ImageFormat::Png,
            )
            .unwrap();
        bytes[16..20].copy_from_slice(&20_000u32.to_be_bytes());
        bytes[20..24].copy_from_slice(&20_000u32.to_be_bytes());
        let crc = crc32fast::hash(&bytes[12..29]);
        bytes[29..33].copy_from_slice(&crc.to_be_bytes());
        std::fs::write(png.join("a.png"), &bytes).unwrap();
        let before = d.rss_mib();
        let r = request(
            &d.socket,
            &serde_json::json!({"v":1,"cmd":"play","args":{"path": png}}),
            Duration::from_secs(5),
        );
        assert_eq!(r["ok"], false, "{r}");
        assert!(
            r["error"]["message"].as_str().unwrap().contains("header"),
            "{r}"
        );
        assert!(d.rss_mib() < before + 32, "the daemon decoded the huge PNG");
        assert!(d.status().is_some());
        // A damaged recording is bad data: exit 3, not a usage error.
        let damaged = rec.join("damaged.mcap");
        let mut bytes = b"\x89MCAP0\r\n".to_vec();
        bytes.extend_from_slice(&[0xff; 64]);
        std::fs::write(&damaged, bytes).unwrap();
        let o = cli(&[
            "play",
            damaged.to_str().unwrap(),
            "--control-socket",
            d.sock(),
        ]);
        assert_eq!(
            o.status.code(),
            Some(3),
            "{}",
            String::from_utf8_lossy(&o.stderr)
        );
    }

    /// A recording of `frames` 752x480 images, uncompressed (`frames` × 361 KB on disk).
    fn write_recording(path: &Path, frames: u64) {
        use uvdar_record::{
            Compression, FrameRecord, Image, RecordingMetadata, RecordingWriter, WriterSettings,
            FRAME_HEIGHT, FRAME_WIDTH,
        };
        let settings = WriterSettings {
            compression: Compression::None,
            image_every: 1,
            // Quick to write and read in a debug build (CRCs are the per-byte cost there).
            chunk_crcs: false,
            sync_on_flush: false,
            ..Default::default()
        };
        let file = std::io::BufWriter::new(std::fs::File::create(path).unwrap());
        let meta = RecordingMetadata::default();
        let mut w = RecordingWriter::new(file, &settings, &meta).unwrap();
        let mut img = Image::zeroed(FRAME_WIDTH, FRAME_HEIGHT);
        for n in 0..frames {
            img.pixels_mut().fill((n % 200) as u8);
            let mut rec = FrameRecord {
                frame: n,
                log_time_ns: 1_000_000_000 + n * 16_666_667,
                image: Some(img.clone()),
                ..Default::default()
            };
            w.write_frame(&mut rec, 0, "").unwrap();
        }
        w.finish().unwrap();
    }

    /// Status answers within a second while `for_` passes; the largest RSS seen (MiB) and the
    /// last status.
    fn watch(d: &Daemon, for_: Duration) -> (u64, Value) {
        let end = Instant::now() + for_;
        let mut max_rss = 0;
        let mut last = Value::Null;
        while Instant::now() < end {
            let t = Instant::now();
            last = d.status().expect("status answers during play");
            assert!(
                t.elapsed() < Duration::from_secs(1),
                "status took {:?}",
                t.elapsed()
            );
            max_rss = max_rss.max(d.rss_mib());
            std::thread::sleep(Duration::from_millis(100));
        }
        (max_rss, last)
    }

    /// Waits until the daemon is back on the camera (a replay ended).
    fn back_to_camera(d: &Daemon, within: Duration) -> bool {
        let end = Instant::now() + within;
        while Instant::now() < end {
            if d.status().is_some_and(|s| s["source"] == "camera") {
                return true;
            }
            std::thread::sleep(Duration::from_millis(100));
        }
        false
    }

    #[test]
    fn play_streams_a_huge_recording_in_bounded_memory_and_stops_cleanly_when_it_changes() {
        let dir = tempfile::tempdir().unwrap();
        let mut d = Daemon::start(dir.path(), "");
        let rec = dir.path().join("rec");
        std::fs::create_dir_all(&rec).unwrap();
        // 1100 frames: about 400 MB, more than the daemon could hold in its share of the
        // board's 1 GiB, and more than the old whole-file limit.
        let big = rec.join("big.mcap");
        write_recording(&big, 1100);
        let size_mb = std::fs::metadata(&big).unwrap().len() >> 20;
        let before = d.rss_mib();
        let t = Instant::now();
        let r = request(
            &d.socket,
            &serde_json::json!({"v":1,"cmd":"play","args":{"path": big, "loop": true}}),
            Duration::from_secs(60),
        );
        assert_eq!(r["ok"], true, "{r}");
        assert_eq!(r["result"]["frames"], 1100, "{r}");
        assert_eq!(r["result"]["loop"], true, "{r}");
        let reply_after = t.elapsed();
        let f0 = d.status().unwrap()["frames"].as_u64().unwrap();
        let (max_rss, s) = watch(&d, Duration::from_secs(4));
        assert_eq!(s["source"], "replay", "{s}");
        let replayed = s["frames"].as_u64().unwrap() - f0;
        eprintln!(
            "play {size_mb} MB: reply after {reply_after:?}, daemon RSS {before} MiB before, \
             at most {max_rss} MiB during play; {replayed} frames in 4 s"
        );
        assert!(replayed > 20, "only {replayed} frames replayed in 4 s");
        assert!(
            max_rss < before + 48,
            "RSS grew from {before} to {max_rss} MiB while playing a {size_mb} MB file"
        );
        // Truncated while it plays: the replay ends with an error, the daemon goes on.
        std::fs::OpenOptions::new()
            .write(true)
            .open(&big)
            .unwrap()
            .set_len(1 << 20)
            .unwrap();
        assert!(
            back_to_camera(&d, Duration::from_secs(5)),
            "the replay of a truncated file did not end"
        );
        assert!(d.alive());
        // A file that grows while it plays (a recording still being written) ends the same way.
        let small = rec.join("small.mcap");
        write_recording(&small, 30);
        let r = request(
            &d.socket,
            &serde_json::json!({"v":1,"cmd":"play","args":{"path": small, "loop": true}}),
            Duration::from_secs(10),
        );
        assert_eq!(r["ok"], true, "{r}");
        assert_eq!(d.status().unwrap()["source"], "replay");
        std::fs::OpenOptions::new()
            .append(true)
            .open(&small)
            .unwrap()
            .write_all(&[0u8; 4096])
            .unwrap();
        assert!(
            back_to_camera(&d, Duration::from_secs(5)),
            "the replay of a growing file did not end"
        );
        assert!(d.alive());
        let s = d.status().unwrap();
        assert_eq!(s["state"], "running", "{s}");
    }
}
