// SPDX-License-Identifier: MIT OR Apache-2.0
//! The server against tungstenite's own client (a real WebSocket client over loopback TCP).
//! The node and Python clients of tests/live (scripts/test.d/70-live.sh) add the ecosystem's.
#![allow(clippy::tests_outside_test_module)] // an integration-test crate is all test code

use std::net::{SocketAddr, TcpStream};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::thread;
use std::time::{Duration, Instant};

use prost::Message as _;
use tungstenite::client::IntoClientRequest as _;
use tungstenite::http::HeaderValue;
use tungstenite::stream::MaybeTlsStream;
use tungstenite::{Message, WebSocket};
use uvdar_live::{LiveConfig, LiveServer};
use uvdar_record::proto::uvdar;
use uvdar_record::{channel_defs, FRAME_TOPICS};

mod common;
use common::synth;

fn server(config: LiveConfig) -> Arc<LiveServer> {
    let config = LiveConfig {
        enabled: true,
        bind: "127.0.0.1:0".parse().expect("addr"),
        ..config
    };
    Arc::new(LiveServer::spawn(config, channel_defs(&FRAME_TOPICS)).expect("spawn"))
}

/// Offers synthetic frames at 60 FPS until the flag drops; returns the worst offer time.
fn feed(server: &Arc<LiveServer>, run: &Arc<AtomicBool>) -> thread::JoinHandle<Duration> {
    let (server, run) = (Arc::clone(server), Arc::clone(run));
    thread::spawn(move || {
        let template = synth::template();
        let mut worst = Duration::ZERO;
        let start = Instant::now();
        let mut n = 0;
        while run.load(Ordering::Relaxed) {
            let rec = synth::frame(n, &template);
            let t = Instant::now();
            server.offer(&rec);
            worst = worst.max(t.elapsed());
            n += 1;
            if let Some(w) = (start + Duration::from_nanos(n * synth::FRAME_NS))
                .checked_duration_since(Instant::now())
            {
                thread::sleep(w);
            }
        }
        worst
    })
}

type Ws = WebSocket<MaybeTlsStream<TcpStream>>;

fn connect(addr: SocketAddr, protocols: &str) -> Result<(Ws, Option<String>), tungstenite::Error> {
    let mut req = format!("ws://{addr}/").into_client_request()?;
    if !protocols.is_empty() {
        req.headers_mut().insert(
            "Sec-WebSocket-Protocol",
            HeaderValue::from_str(protocols).expect("header"),
        );
    }
    let (ws, resp) = tungstenite::connect(req)?;
    let chosen = resp
        .headers()
        .get("Sec-WebSocket-Protocol")
        .and_then(|v| v.to_str().ok())
        .map(str::to_owned);
    Ok((ws, chosen))
}

fn http_status(r: Result<(Ws, Option<String>), tungstenite::Error>) -> u16 {
    match r {
        Err(tungstenite::Error::Http(resp)) => resp.status().as_u16(),
        Err(e) => panic!("unexpected error {e}"),
        Ok(_) => 101,
    }
}

fn text(ws: &mut Ws) -> serde_json::Value {
    loop {
        if let Message::Text(t) = ws.read().expect("read") {
            return serde_json::from_str(t.as_str()).expect("json");
        }
    }
}

/// Reads serverInfo and advertise, subscribes to every channel; returns the channel count.
fn subscribe_all(ws: &mut Ws) -> usize {
    assert_eq!(text(ws)["op"], "serverInfo");
    let adv = text(ws);
    let channels = adv["channels"].as_array().expect("channels");
    let subs: Vec<_> = channels
        .iter()
        .map(|c| serde_json::json!({"id": c["id"], "channelId": c["id"]}))
        .collect();
    let req = serde_json::json!({"op": "subscribe", "subscriptions": subs});
    ws.send(Message::text(req.to_string())).expect("send");
    channels.len()
}

#[test]
fn both_names_connect_and_blinkers_decode() {
    let s = server(LiveConfig::default());
    let run = Arc::new(AtomicBool::new(true));
    let feeder = feed(&s, &run);
    for (offer, want) in [
        ("foxglove.websocket.v1", "foxglove.websocket.v1"),
        ("foxglove.sdk.v1", "foxglove.sdk.v1"),
        ("foxglove.sdk.v1, foxglove.websocket.v1", "foxglove.sdk.v1"),
    ] {
        let (mut ws, chosen) = connect(s.local_addr(), offer).expect("connect");
        assert_eq!(chosen.as_deref(), Some(want));
        assert_eq!(subscribe_all(&mut ws), 6);
        // Channel 4 is /uvdar/blinkers (FRAME_TOPICS order); subscription id = channel id.
        let mut seen = 0;
        while seen < 10 {
            if let Message::Binary(b) = ws.read().expect("read") {
                assert_eq!(b[0], 1);
                let sub = u32::from_le_bytes(b[1..5].try_into().expect("4"));
                let ts = u64::from_le_bytes(b[5..13].try_into().expect("8"));
                if sub == 4 {
                    let m = uvdar::Blinkers::decode(&b[13..]).expect("decodes");
                    let n = (ts - synth::BASE_NS) / synth::FRAME_NS;
                    assert_eq!(m.frame, n);
                    assert_eq!(m.blinkers[0].x, (n % 700) as i32);
                    seen += 1;
                }
            }
        }
    }
    run.store(false, Ordering::Relaxed);
    feeder.join().expect("feeder");
}

#[test]
fn bad_subprotocols_get_400_and_the_fifth_client_503() {
    let s = server(LiveConfig::default());
    let addr = s.local_addr();
    assert_eq!(http_status(connect(addr, "foxglove.websocket.v2")), 400);
    assert_eq!(http_status(connect(addr, "")), 400);
    let mut four: Vec<Ws> = (0..4)
        .map(|_| connect(addr, "foxglove.sdk.v1").expect("connect").0)
        .collect();
    assert_eq!(http_status(connect(addr, "foxglove.sdk.v1")), 503);
    let st = s.status();
    assert_eq!((st.clients.len(), st.refused, st.bad_handshakes), (4, 1, 2));
    // A slot frees when a client leaves.
    let mut gone = four.pop().expect("one");
    gone.close(None).expect("close");
    while gone.read().is_ok() {}
    let deadline = Instant::now() + Duration::from_secs(5);
    while s.status().clients.len() == 4 && Instant::now() < deadline {
        thread::sleep(Duration::from_millis(10));
    }
    four.push(
        connect(addr, "foxglove.websocket.v1")
            .expect("slot free again")
            .0,
    );
}

#[test]
fn a_client_that_stops_reading_loses_only_its_own_messages_and_is_dropped() {
    let s = server(LiveConfig {
        image_hz: 60.0,
        client_timeout_ms: 1000,
        queue_kib: 1024,
        ..LiveConfig::default()
    });
    let run = Arc::new(AtomicBool::new(true));
    let feeder = feed(&s, &run);
    let (mut good, _) = connect(s.local_addr(), "foxglove.sdk.v1").expect("connect");
    let (mut stalled, _) = connect(s.local_addr(), "foxglove.sdk.v1").expect("connect");
    subscribe_all(&mut good);
    subscribe_all(&mut stalled);
    let reader = thread::spawn(move || {
        let mut frames = Vec::new();
        let end = Instant::now() + Duration::from_secs(4);
        while Instant::now() < end {
            if let Ok(Message::Binary(b)) = good.read() {
                if u32::from_le_bytes(b[1..5].try_into().expect("4")) == 4 {
                    frames.push(u64::from_le_bytes(b[5..13].try_into().expect("8")));
                }
            }
        }
        frames
    });
    let deadline = Instant::now() + Duration::from_secs(8);
    while s.status().timed_out == 0 && Instant::now() < deadline {
        thread::sleep(Duration::from_millis(50));
    }
    let mid = s.status();
    let frames = reader.join().expect("reader");
    run.store(false, Ordering::Relaxed);
    let worst_offer = feeder.join().expect("feeder");
    assert_eq!(mid.timed_out, 1, "{mid:?}");
    assert_eq!(mid.clients.len(), 1, "the stalled client is gone: {mid:?}");
    assert_eq!(mid.clients[0].dropped, 0, "{mid:?}");
    assert_eq!(mid.frames_dropped, 0);
    assert!(
        frames.windows(2).all(|w| w[1] - w[0] == synth::FRAME_NS),
        "a gap"
    );
    assert!(frames.len() > 150, "{} blinkers in 4 s", frames.len());
    // offer never waited on a client (generous bound for a loaded machine).
    assert!(worst_offer < Duration::from_millis(50), "{worst_offer:?}");
    drop(stalled);
}

#[test]
fn shutdown_with_clients_is_bounded() {
    let s = server(LiveConfig::default());
    let clients: Vec<Ws> = (0..3)
        .map(|_| {
            connect(s.local_addr(), "foxglove.sdk.v1")
                .expect("connect")
                .0
        })
        .collect();
    let s = Arc::into_inner(s).expect("only owner");
    let t = Instant::now();
    s.shutdown();
    assert!(t.elapsed() < Duration::from_secs(3), "{:?}", t.elapsed());
    for mut c in clients {
        // serverInfo and advertise, then the close frame (1001).
        let mut closed = false;
        for _ in 0..4 {
            match c.read() {
                Ok(Message::Close(f)) => {
                    closed = f.is_some_and(|f| u16::from(f.code) == 1001);
                    break;
                }
                Ok(_) => {}
                Err(_) => break,
            }
        }
        assert!(closed, "no close frame 1001");
    }
}

#[test]
fn image_reservations_follow_image_hz_and_a_missing_image_frees_the_slot() {
    let s = server(LiveConfig::default());
    let (mut ws, _) = connect(s.local_addr(), "foxglove.sdk.v1").expect("connect");
    assert!(!s.wants_image(0), "no subscriber, no image");
    subscribe_all(&mut ws);
    let deadline = Instant::now() + Duration::from_secs(5);
    while s.status().clients.first().map_or(0, |c| c.subscriptions) < 6 {
        assert!(Instant::now() < deadline, "subscription not seen");
        thread::sleep(Duration::from_millis(5));
    }
    let template = synth::template();
    let t = |n: u64| synth::BASE_NS + n * synth::FRAME_NS;
    // 60 frames at 60 FPS, 10 Hz: frames 0, 6, …, 54 carry images.
    let mut wanted = Vec::new();
    for n in 0..60 {
        if s.wants_image(t(n)) {
            wanted.push(n);
        }
        let mut rec = synth::frame(n, &template);
        if !s.takes_image(t(n)) {
            rec.image = None;
        }
        s.offer_owned(rec);
        thread::sleep(Duration::from_millis(2));
    }
    assert_eq!(wanted, (0..60).step_by(6).collect::<Vec<u64>>());
    // A reserved frame offered without its image (the pipeline could not store it): the next
    // frame's image is due at once.
    assert!(s.wants_image(t(60)));
    let mut rec = synth::frame(60, &template);
    rec.image = None;
    s.offer_owned(rec);
    assert!(s.wants_image(t(61)));
    assert!(!s.wants_image(t(62)));
    drop(ws);
}
