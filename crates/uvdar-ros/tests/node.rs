// SPDX-License-Identifier: MIT OR Apache-2.0
//! The node's servers against raw TCPROS and XML-RPC clients (no master needed: registration
//! runs in the background; scripts/test.d/70-ros.sh tests against a real rosmaster and rospy).
#![allow(clippy::tests_outside_test_module)] // an integration-test crate is all test code

use serde_xmlrpc::Value;
use std::io::{Read, Write};
use std::net::TcpStream;
use std::time::{Duration, Instant};
use uvdar_ros::msg::{uvdar_core, RosMessage};
use uvdar_ros::tcpros::{read_header, write_header};
use uvdar_ros::xmlrpc::{call, parse_ros_reply};
use uvdar_ros::{RosConfig, RosPublisher, RosState, QUEUE_MESSAGES};

/// A master URI where nothing listens (a port just closed).
fn dead_master() -> String {
    let l = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
    let port = l.local_addr().unwrap().port();
    drop(l);
    format!("http://127.0.0.1:{port}/")
}

fn node(image_hz: f64) -> RosPublisher {
    let mut cfg = RosConfig::new(&dead_master(), "uav7", 752, 480);
    cfg.image_hz = image_hz;
    RosPublisher::spawn(cfg).unwrap()
}

fn subscribe(
    p: &RosPublisher,
    topic: &str,
    md5: &str,
) -> (TcpStream, std::collections::BTreeMap<String, String>) {
    let mut s = TcpStream::connect(p.tcpros_addr()).unwrap();
    s.set_read_timeout(Some(Duration::from_secs(5))).unwrap();
    write_header(
        &mut s,
        &[
            ("callerid", "/test"),
            ("topic", topic),
            ("md5sum", md5),
            ("type", "*"),
        ],
    )
    .unwrap();
    let h = read_header(&mut s).unwrap();
    (s, h)
}

fn wait_for(what: &str, mut f: impl FnMut() -> bool) {
    let t = Instant::now();
    while !f() {
        assert!(
            t.elapsed() < Duration::from_secs(5),
            "timed out waiting for {what}"
        );
        std::thread::sleep(Duration::from_millis(10));
    }
}

fn subscribers(p: &RosPublisher, topic: &str) -> usize {
    p.status()
        .topics
        .iter()
        .find(|t| t.name == topic)
        .map_or(0, |t| t.subscribers)
}

#[test]
fn without_a_master_the_node_is_connecting_and_still_serves() {
    let p = node(0.0);
    wait_for("a failed registration", || p.status().reason.is_some());
    let st = p.status();
    assert_eq!(st.state, RosState::Connecting);
    assert!(
        st.reason.unwrap().contains("I/O"),
        "the reason names the failure"
    );
    assert_eq!(st.registrations, 0);
    // Only the four point/frame-rate topics are advertised while images are off.
    assert_eq!(st.topics.len(), 4);
    // The servers listen on the configured address only.
    assert!(p.xmlrpc_addr().ip().is_loopback() && p.tcpros_addr().ip().is_loopback());
}

#[test]
fn a_subscriber_gets_the_definition_and_the_messages() {
    let p = node(0.0);
    let topic = "/uvdar_fpga/detector_node/markers";
    let (mut s, h) = subscribe(&p, topic, uvdar_core::ImagePointsWithFloatStamped::MD5SUM);
    assert_eq!(h["md5sum"], "2f80394ba17236fe2f5a874f644ea3a5");
    assert_eq!(h["type"], "uvdar_core/ImagePointsWithFloatStamped");
    assert_eq!(
        h["message_definition"],
        uvdar_core::ImagePointsWithFloatStamped::DEFINITION
    );
    wait_for("the subscriber", || subscribers(&p, topic) == 1);
    p.offer_markers(
        1_700_000_000_500_000_000,
        &[(1.0, 2.0), (3.0, 4.0)],
        &[(9.0, 9.0)],
    );
    let mut len = [0u8; 4];
    s.read_exact(&mut len).unwrap();
    let mut body = vec![0u8; u32::from_le_bytes(len) as usize];
    s.read_exact(&mut body).unwrap();
    let want = uvdar_core::ImagePointsWithFloatStamped {
        stamp: uvdar_ros::msg::RosTime {
            secs: 1_700_000_000,
            nsecs: 500_000_000,
        },
        image_height: 480,
        image_width: 752,
        points: vec![
            uvdar_core::Point2DWithFloat {
                x: 1.0,
                y: 2.0,
                value: 1.0,
            },
            uvdar_core::Point2DWithFloat {
                x: 3.0,
                y: 4.0,
                value: 1.0,
            },
        ],
    };
    assert_eq!(body, want.to_frame()[4..]);
    let st = p.status();
    let t = st.topics.iter().find(|t| t.name == topic).unwrap();
    assert_eq!((t.published, t.dropped), (1, 0));
    // The sun points had no subscriber: nothing published there.
    assert_eq!(
        st.topics
            .iter()
            .find(|t| t.name.ends_with("sun_pts"))
            .unwrap()
            .published,
        0
    );
    drop(s);
    // A closed subscriber is noticed at the next write.
    wait_for("the subscriber to go", || {
        p.offer_markers(1, &[(1.0, 2.0)], &[]);
        subscribers(&p, topic) == 0
    });
}

#[test]
fn hostile_subscribers_are_refused() {
    let p = node(0.0);
    let topic = "/uav7/uvdar/blinkers_seen";
    let (_s, h) = subscribe(&p, topic, "0123456789abcdef0123456789abcdef");
    assert!(h["error"].contains("md5sum mismatch"), "{h:?}");
    let (_s, h) = subscribe(&p, "/not/ours", "*");
    assert!(h["error"].contains("unknown topic"));
    // An oversized header announcement and a truncated one are cut without an answer.
    let mut s = TcpStream::connect(p.tcpros_addr()).unwrap();
    s.write_all(&u32::MAX.to_le_bytes()).unwrap();
    s.set_read_timeout(Some(Duration::from_secs(5))).unwrap();
    let mut buf = Vec::new();
    assert_eq!(s.read_to_end(&mut buf).unwrap_or(0), 0);
    let t = Instant::now();
    let mut s = TcpStream::connect(p.tcpros_addr()).unwrap();
    s.write_all(&100u32.to_le_bytes()).unwrap();
    s.set_read_timeout(Some(Duration::from_secs(5))).unwrap();
    assert_eq!(s.read_to_end(&mut buf).unwrap_or(0), 0);
    assert!(
        t.elapsed() < Duration::from_secs(4),
        "the handshake is bounded in time"
    );
    wait_for("the refusals to be counted", || {
        p.status().connections_refused == 4
    });
    assert_eq!(subscribers(&p, topic), 0);
}

#[test]
fn slave_api_answers_request_topic() {
    let p = node(0.0);
    let uri = format!("http://{}/", p.xmlrpc_addr());
    let tcpros = Value::Array(vec![Value::Array(vec![Value::String("TCPROS".into())])]);
    let args = vec![
        Value::String("/t".into()),
        Value::String("/uav7/uvdar/estimated_framerate".into()),
        tcpros.clone(),
    ];
    let (code, _, v) =
        parse_ros_reply(call(&uri, "requestTopic", args, Duration::from_secs(2)).unwrap()).unwrap();
    assert_eq!(code, 1);
    let port = i32::from(p.tcpros_addr().port());
    assert_eq!(
        v,
        Value::Array(vec![
            Value::String("TCPROS".into()),
            Value::String("127.0.0.1".into()),
            Value::Int(port)
        ])
    );
    let args = vec![
        Value::String("/t".into()),
        Value::String("/nope".into()),
        tcpros,
    ];
    let (code, _, _) =
        parse_ros_reply(call(&uri, "requestTopic", args, Duration::from_secs(2)).unwrap()).unwrap();
    assert_eq!(code, -1);
    let (code, _, v) = parse_ros_reply(
        call(
            &uri,
            "getPid",
            vec![Value::String("/t".into())],
            Duration::from_secs(2),
        )
        .unwrap(),
    )
    .unwrap();
    assert_eq!(
        (code, v),
        (1, Value::Int(i32::try_from(std::process::id()).unwrap()))
    );
    // `rosnode kill`: the node stops trying to register and says why.
    let args = vec![
        Value::String("/rosnode".into()),
        Value::String("user request".into()),
    ];
    parse_ros_reply(call(&uri, "shutdown", args, Duration::from_secs(2)).unwrap()).unwrap();
    let st = p.status();
    assert_eq!(st.state, RosState::Error);
    assert!(st.reason.unwrap().contains("user request"));
}

#[test]
fn a_stalled_subscriber_is_bounded_and_does_not_slow_the_others_or_the_shutdown() {
    let p = node(60.0);
    let topic = "/uvdar_fpga/camera_node/frames";
    let md5 = uvdar_ros::msg::sensor_msgs::Image::MD5SUM;
    // One subscriber never reads; one reads everything.
    let (stalled, _) = subscribe(&p, topic, md5);
    let (mut reader, h) = subscribe(&p, topic, md5);
    assert!(h["message_definition"].contains("MSG: std_msgs/Header"));
    wait_for("both subscribers", || subscribers(&p, topic) == 2);
    let reading = std::thread::spawn(move || {
        let mut n = 0;
        let mut len = [0u8; 4];
        let mut body = Vec::new();
        while reader.read_exact(&mut len).is_ok() {
            body.resize(u32::from_le_bytes(len) as usize, 0);
            if reader.read_exact(&mut body).is_err() {
                break;
            }
            n += 1;
        }
        n
    });
    let image = vec![3u8; 752 * 480];
    let frames = 120;
    let t = Instant::now();
    let mut worst = Duration::ZERO;
    let mut sent = 0;
    for f in 0..frames {
        let t0 = Instant::now();
        if p.offer_image(f, &image, 752, 480) {
            sent += 1;
        }
        worst = worst.max(t0.elapsed());
        std::thread::sleep(Duration::from_millis(17));
    }
    let _ = t;
    assert!(
        sent >= 100,
        "images offered at 60 Hz pass the 60 Hz throttle: {sent}"
    );
    assert!(
        worst < Duration::from_millis(50),
        "offering never waits for the network: worst {worst:?}"
    );
    let st = p.status();
    let ts = st.topics.iter().find(|t| t.name == topic).unwrap();
    assert!(
        ts.dropped > 0,
        "the stalled subscriber's queue dropped: {ts:?}"
    );
    // Shutdown is not delayed by the stalled writer.
    let t0 = Instant::now();
    p.shutdown();
    assert!(
        t0.elapsed() < Duration::from_millis(1600),
        "shutdown took {:?}",
        t0.elapsed()
    );
    let got = reading.join().unwrap();
    // The reading subscriber got (nearly) everything: at most the messages in flight at shutdown
    // are missing.
    assert!(
        got + QUEUE_MESSAGES as u64 >= sent && got > sent / 2,
        "reader got {got} of {sent}"
    );
    drop(stalled);
}

#[test]
fn connections_beyond_the_limit_are_refused() {
    let p = node(0.0);
    let topic = "/uav7/uvdar/estimated_framerate";
    let md5 = uvdar_ros::msg::std_msgs::Float32::MD5SUM;
    let held: Vec<_> = (0..uvdar_ros::MAX_CONNECTIONS)
        .map(|_| subscribe(&p, topic, md5).0)
        .collect();
    wait_for("every subscriber", || {
        subscribers(&p, topic) == uvdar_ros::MAX_CONNECTIONS
    });
    let mut extra = TcpStream::connect(p.tcpros_addr()).unwrap();
    extra
        .set_read_timeout(Some(Duration::from_secs(5)))
        .unwrap();
    let mut buf = Vec::new();
    assert_eq!(
        extra.read_to_end(&mut buf).unwrap_or(0),
        0,
        "closed at once"
    );
    assert_eq!(p.status().connections_refused, 1);
    drop(held);
    // The slots come back once the subscribers are gone.
    wait_for("the slots", || {
        p.offer_blinkers(1, &[], 60.0);
        subscribers(&p, topic) == 0
    });
    let (_s, h) = subscribe(&p, topic, md5);
    assert_eq!(h["md5sum"], md5);
}
