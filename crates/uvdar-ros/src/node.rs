// SPDX-License-Identifier: MIT OR Apache-2.0
//! The ROS 1 node: master registration, the slave API (XML-RPC) and the TCPROS publishers.
//!
//! Threads (all std, all named `ros-…`):
//! - `ros-master`: registers the publications with the master, checks every second with
//!   `lookupNode` that the master still knows this node (a restarted master does not) and
//!   registers again; retries every second while the master is unreachable.
//! - `ros-xmlrpc`: accepts slave-API calls; each is served on its own short-lived thread (at most
//!   [`MAX_XMLRPC_CALLS`] at once, each bounded by [`XMLRPC_TIMEOUT`]).
//! - `ros-tcpros`: accepts subscriber connections (at most [`MAX_CONNECTIONS`]); each gets a
//!   thread that checks its header and then writes its queue.
//!
//! Offering a message never waits on the network: it is serialised once (only if the topic has
//! a subscriber) and pushed to each connection's queue, which holds at most [`QUEUE_MESSAGES`]
//! messages and [`QUEUE_BYTES`] bytes and drops its oldest message when full (counted).

use crate::config::{ConfigError, RosConfig};
use crate::msg::{sensor_msgs, std_msgs, uvdar_core, RosMessage, RosTime};
use crate::tcpros;
use crate::xmlrpc::{self, parse_ros_reply, ros_reply, XmlRpcError};
use serde::Serialize;
use serde_xmlrpc::Value;
use std::collections::VecDeque;
use std::io::Write;
use std::net::{SocketAddr, TcpListener, TcpStream};
use std::sync::atomic::{AtomicBool, AtomicU64, AtomicUsize, Ordering};
use std::sync::{Arc, Condvar, Mutex, MutexGuard};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// Most subscriber connections at once (all topics; a flight computer has a handful).
pub const MAX_CONNECTIONS: usize = 16;
/// Most slave-API calls served at once.
pub const MAX_XMLRPC_CALLS: usize = 8;
/// Time limit of one slave-API call (reading, answering).
pub const XMLRPC_TIMEOUT: Duration = Duration::from_secs(2);
/// Time limit of one master call.
pub const MASTER_TIMEOUT: Duration = Duration::from_millis(1000);
/// Interval of the master check and of registration retries.
pub const MASTER_PERIOD: Duration = Duration::from_millis(1000);
/// Most messages queued per subscriber connection.
pub const QUEUE_MESSAGES: usize = 64;
/// Most bytes queued per subscriber connection (five images); with [`MAX_CONNECTIONS`] the
/// queues hold at most 32 MiB however the subscribers behave.
pub const QUEUE_BYTES: usize = 2 << 20;
/// Time limit of a subscriber's connection header.
const HANDSHAKE_TIMEOUT: Duration = Duration::from_secs(2);
/// A blocked write is retried after this long (the thread checks for shutdown in between).
const WRITE_SLICE: Duration = Duration::from_millis(100);
/// Upper bound of [`RosPublisher::shutdown`].
pub const SHUTDOWN_BUDGET: Duration = Duration::from_millis(1500);

/// Why the node could not start.
#[derive(Debug, thiserror::Error)]
pub enum RosError {
    /// A setting is invalid.
    #[error("invalid ROS settings")]
    Config(#[from] ConfigError),
    /// A server socket could not be opened.
    #[error("cannot listen on {0}")]
    Listen(SocketAddr, #[source] std::io::Error),
    /// A thread could not be started.
    #[error("cannot start a thread")]
    Thread(#[source] std::io::Error),
}

/// Registration state with the master.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum RosState {
    /// The sink is not configured.
    Disabled,
    /// Not (or no longer) registered; retrying every second.
    Connecting,
    /// Every publication is registered with the master.
    Registered,
    /// Given up: the master shut the node down or another node took its name.
    Error,
}

/// One topic's figures.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct TopicStatus {
    /// Topic name.
    pub name: String,
    /// Message type.
    #[serde(rename = "type")]
    pub msg_type: String,
    /// Subscriber connections now.
    pub subscribers: usize,
    /// Messages handed to at least one subscriber's queue.
    pub published: u64,
    /// Messages dropped from subscribers' queues (a subscriber that does not keep up).
    pub dropped: u64,
}

/// What `status --json` shows as `ros`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RosStatus {
    /// Registration state.
    pub state: RosState,
    /// Why the state is `connecting` or `error` (the last failure), if known.
    pub reason: Option<String>,
    /// The master.
    pub master_uri: Option<String>,
    /// This node's name.
    pub node_name: Option<String>,
    /// This node's slave-API URI.
    pub node_uri: Option<String>,
    /// Successful registrations (more than 1: the master was restarted or lost meanwhile).
    pub registrations: u64,
    /// Per topic.
    pub topics: Vec<TopicStatus>,
    /// Subscriber connections refused (limit, bad header, wrong md5sum or topic).
    pub connections_refused: u64,
    /// Calls of the offer functions.
    pub offers: u64,
    /// Time spent in the offer functions, total (ns): serialisation and queueing.
    pub offer_ns: u64,
}

impl RosStatus {
    /// The status of a sink that is not configured.
    pub fn disabled() -> Self {
        Self {
            state: RosState::Disabled,
            reason: None,
            master_uri: None,
            node_name: None,
            node_uri: None,
            registrations: 0,
            topics: Vec::new(),
            connections_refused: 0,
            offers: 0,
            offer_ns: 0,
        }
    }
}

/// One subscriber connection's queue.
#[derive(Debug)]
struct Conn {
    id: u64,
    caller_id: String,
    queue: Mutex<ConnQueue>,
    wake: Condvar,
    closed: AtomicBool,
}

#[derive(Debug, Default)]
struct ConnQueue {
    frames: VecDeque<Arc<[u8]>>,
    bytes: usize,
}

#[derive(Debug)]
struct Topic {
    name: String,
    msg_type: &'static str,
    md5sum: &'static str,
    definition: &'static str,
    conns: Mutex<Vec<Arc<Conn>>>,
    published: AtomicU64,
    dropped: AtomicU64,
}

impl Topic {
    fn new<M: RosMessage>(name: &str) -> Self {
        Self {
            name: name.to_string(),
            msg_type: M::TYPE,
            md5sum: M::MD5SUM,
            definition: M::DEFINITION,
            conns: Mutex::new(Vec::new()),
            published: AtomicU64::new(0),
            dropped: AtomicU64::new(0),
        }
    }

    fn has_subscribers(&self) -> bool {
        !lock(&self.conns).is_empty()
    }

    /// Queues one frame on every connection (drop-oldest when a queue is full).
    fn push(&self, frame: Vec<u8>) {
        let conns = lock(&self.conns);
        if conns.is_empty() {
            return;
        }
        let frame: Arc<[u8]> = frame.into();
        for c in conns.iter() {
            let mut q = lock(&c.queue);
            while !q.frames.is_empty()
                && (q.frames.len() >= QUEUE_MESSAGES || q.bytes + frame.len() > QUEUE_BYTES)
            {
                if let Some(old) = q.frames.pop_front() {
                    q.bytes -= old.len();
                }
                self.dropped.fetch_add(1, Ordering::Relaxed);
            }
            q.bytes += frame.len();
            q.frames.push_back(frame.clone());
            drop(q);
            c.wake.notify_one();
        }
        self.published.fetch_add(1, Ordering::Relaxed);
    }
}

/// Locks a mutex; a poisoned one (a panicked thread) still holds consistent counters and queues.
fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    m.lock().unwrap_or_else(std::sync::PoisonError::into_inner)
}

#[derive(Debug)]
struct StateInfo {
    state: RosState,
    reason: Option<String>,
    registrations: u64,
}

#[derive(Debug)]
struct Shared {
    cfg: RosConfig,
    node_uri: String,
    tcpros_port: u16,
    topics: Vec<Topic>,
    state: Mutex<StateInfo>,
    stop: AtomicBool,
    stop_lock: Mutex<()>,
    stop_wake: Condvar,
    connections: AtomicUsize,
    xmlrpc_calls: AtomicUsize,
    next_conn: AtomicU64,
    refused: AtomicU64,
    offers: AtomicU64,
    offer_ns: AtomicU64,
    last_image: Mutex<Option<Instant>>,
    threads: Mutex<Vec<JoinHandle<()>>>,
}

const T_BLINKERS: usize = 0;
const T_FRAMERATE: usize = 1;
const T_MARKERS: usize = 2;
const T_SUN: usize = 3;
const T_IMAGE: usize = 4;

impl Shared {
    fn stopping(&self) -> bool {
        self.stop.load(Ordering::Relaxed)
    }

    /// Sleeps up to `d`, waking early on shutdown.
    fn sleep(&self, d: Duration) {
        let g = lock(&self.stop_lock);
        if self.stopping() {
            return;
        }
        let _ = self.stop_wake.wait_timeout(g, d);
    }

    fn set_state(&self, state: RosState, reason: Option<String>) {
        let mut s = lock(&self.state);
        if s.state != state || s.reason != reason {
            match state {
                RosState::Registered => {
                    tracing::info!(master = %self.cfg.master_uri, "ros: registered")
                }
                _ => tracing::warn!(
                    ?state,
                    reason = reason.as_deref().unwrap_or(""),
                    "ros: not registered"
                ),
            }
        }
        if state == RosState::Registered && s.state != RosState::Registered {
            s.registrations += 1;
        }
        s.state = state;
        s.reason = reason;
    }

    fn advertised(&self) -> impl Iterator<Item = &Topic> {
        let images = self.cfg.image_hz > 0.0;
        self.topics
            .iter()
            .enumerate()
            .filter(move |(i, _)| *i != T_IMAGE || images)
            .map(|(_, t)| t)
    }

    fn topic(&self, name: &str) -> Option<&Topic> {
        self.advertised().find(|t| t.name == name)
    }

    fn spawn(
        self: &Arc<Self>,
        name: &str,
        f: impl FnOnce(Arc<Self>) + Send + 'static,
    ) -> Result<(), RosError> {
        let me = Arc::clone(self);
        let h = std::thread::Builder::new()
            .name(name.into())
            .spawn(move || f(me))
            .map_err(RosError::Thread)?;
        let mut threads = lock(&self.threads);
        threads.retain(|t| !t.is_finished());
        threads.push(h);
        Ok(())
    }
}

/// The ROS 1 publisher node. Dropping it shuts it down ([`RosPublisher::shutdown`]).
#[derive(Debug)]
pub struct RosPublisher {
    shared: Arc<Shared>,
    xmlrpc_addr: SocketAddr,
    tcpros_addr: SocketAddr,
}

impl RosPublisher {
    /// Validates `cfg`, opens the XML-RPC and TCPROS servers on the bind address only and starts
    /// the node's threads. Returns at once: registration with the master happens in the
    /// background (state `connecting` until it succeeds).
    pub fn spawn(cfg: RosConfig) -> Result<Self, RosError> {
        let bind = cfg.validate()?;
        let xmlrpc_addr = SocketAddr::new(bind, cfg.xmlrpc_port);
        let xl = TcpListener::bind(xmlrpc_addr).map_err(|e| RosError::Listen(xmlrpc_addr, e))?;
        let tcpros_addr = SocketAddr::new(bind, cfg.tcpros_port);
        let tl = TcpListener::bind(tcpros_addr).map_err(|e| RosError::Listen(tcpros_addr, e))?;
        let xmlrpc_addr = xl
            .local_addr()
            .map_err(|e| RosError::Listen(xmlrpc_addr, e))?;
        let tcpros_addr = tl
            .local_addr()
            .map_err(|e| RosError::Listen(tcpros_addr, e))?;
        let node_uri = format!("http://{}:{}/", cfg.uri_host(), xmlrpc_addr.port());
        let t = &cfg.topics;
        let topics = vec![
            Topic::new::<uvdar_core::ImagePointsWithFloatStamped>(&t.blinkers),
            Topic::new::<std_msgs::Float32>(&t.framerate),
            Topic::new::<uvdar_core::ImagePointsWithFloatStamped>(&t.markers),
            Topic::new::<uvdar_core::ImagePointsWithFloatStamped>(&t.sun_pts),
            Topic::new::<sensor_msgs::Image>(&t.image),
        ];
        let shared = Arc::new(Shared {
            node_uri,
            tcpros_port: tcpros_addr.port(),
            topics,
            state: Mutex::new(StateInfo {
                state: RosState::Connecting,
                reason: None,
                registrations: 0,
            }),
            stop: AtomicBool::new(false),
            stop_lock: Mutex::new(()),
            stop_wake: Condvar::new(),
            connections: AtomicUsize::new(0),
            xmlrpc_calls: AtomicUsize::new(0),
            next_conn: AtomicU64::new(1),
            refused: AtomicU64::new(0),
            offers: AtomicU64::new(0),
            offer_ns: AtomicU64::new(0),
            last_image: Mutex::new(None),
            threads: Mutex::new(Vec::new()),
            cfg,
        });
        let node = Self {
            shared: Arc::clone(&shared),
            xmlrpc_addr,
            tcpros_addr,
        };
        shared.spawn("ros-xmlrpc", move |s| accept_xmlrpc(&s, &xl))?;
        shared.spawn("ros-tcpros", move |s| accept_tcpros(&s, &tl))?;
        shared.spawn("ros-master", |s| master_loop(&s))?;
        Ok(node)
    }

    /// The slave-API address the node listens on.
    pub fn xmlrpc_addr(&self) -> SocketAddr {
        self.xmlrpc_addr
    }

    /// The TCPROS address the node listens on.
    pub fn tcpros_addr(&self) -> SocketAddr {
        self.tcpros_addr
    }

    fn account(&self, t0: Instant) {
        self.shared.offers.fetch_add(1, Ordering::Relaxed);
        let ns = u64::try_from(t0.elapsed().as_nanos()).unwrap_or(u64::MAX);
        self.shared.offer_ns.fetch_add(ns, Ordering::Relaxed);
    }

    fn points_frame(
        &self,
        stamp: RosTime,
        points: impl Iterator<Item = (f64, f64, f64)>,
    ) -> Vec<u8> {
        uvdar_core::ImagePointsWithFloatStamped {
            stamp,
            image_height: self.shared.cfg.image_height,
            image_width: self.shared.cfg.image_width,
            points: points
                .map(|(x, y, value)| uvdar_core::Point2DWithFloat { x, y, value })
                .collect(),
        }
        .to_frame()
    }

    /// One frame's merged markers and sun points (pixel coordinates), published with value 1.0
    /// on the markers and sun_pts topics. `stamp_wall_ns`: the frame's wall-clock time (UNIX ns).
    /// Never blocks on the network.
    pub fn offer_markers(&self, stamp_wall_ns: u64, markers: &[(f64, f64)], sun: &[(f64, f64)]) {
        let t0 = Instant::now();
        let stamp = RosTime::from_unix_ns(stamp_wall_ns);
        for (idx, pts) in [(T_MARKERS, markers), (T_SUN, sun)] {
            let topic = &self.shared.topics[idx];
            if topic.has_subscribers() {
                topic.push(self.points_frame(stamp, pts.iter().map(|&(x, y)| (x, y, 1.0))));
            }
        }
        self.account(t0);
    }

    /// One HT4D result: every retrieved blinker's newest position and value (see
    /// [`crate::blinker_value`]) on the blinkers topic, and the frame-rate estimate on the
    /// framerate topic. `stamp_wall_ns`: wall-clock time of the newest frame in the computation.
    pub fn offer_blinkers(&self, stamp_wall_ns: u64, blinkers: &[(f64, f64, f64)], framerate: f32) {
        let t0 = Instant::now();
        let topic = &self.shared.topics[T_BLINKERS];
        if topic.has_subscribers() {
            topic.push(self.points_frame(
                RosTime::from_unix_ns(stamp_wall_ns),
                blinkers.iter().copied(),
            ));
        }
        let topic = &self.shared.topics[T_FRAMERATE];
        if topic.has_subscribers() {
            topic.push(std_msgs::Float32 { data: framerate }.to_frame());
        }
        self.account(t0);
    }

    /// Whether [`RosPublisher::offer_image`] would take an image now: the image topic is on, has
    /// a subscriber and the `image_hz` period has passed. Lets the caller skip copying images.
    pub fn image_due(&self) -> bool {
        let hz = self.shared.cfg.image_hz;
        if hz <= 0.0 || !self.shared.topics[T_IMAGE].has_subscribers() {
            return false;
        }
        let period = Duration::from_secs_f64(0.95 / hz);
        lock(&self.shared.last_image).is_none_or(|l| l.elapsed() >= period)
    }

    /// The sensor size the point messages carry (`image_width`, `image_height`).
    pub fn image_size(&self) -> (u32, u32) {
        (self.shared.cfg.image_width, self.shared.cfg.image_height)
    }

    /// A mono8 camera image (`width`×`height` bytes, row-major), published at most `image_hz`
    /// times per second; other calls return at once without copying. Returns whether it was
    /// queued.
    pub fn offer_image(&self, stamp_wall_ns: u64, pixels: &[u8], width: u32, height: u32) -> bool {
        let hz = self.shared.cfg.image_hz;
        let topic = &self.shared.topics[T_IMAGE];
        if hz <= 0.0
            || !topic.has_subscribers()
            || pixels.len() as u64 != u64::from(width) * u64::from(height)
        {
            return false;
        }
        let t0 = Instant::now();
        {
            let mut last = lock(&self.shared.last_image);
            // A small tolerance so that 60 Hz frames are not beaten by jitter at image_hz = 30.
            let period = Duration::from_secs_f64(0.95 / hz);
            if last.is_some_and(|l| t0.duration_since(l) < period) {
                return false;
            }
            *last = Some(t0);
        }
        let stamp = RosTime::from_unix_ns(stamp_wall_ns);
        let msg = sensor_msgs::Image {
            header: std_msgs::Header {
                seq: 0,
                stamp,
                frame_id: "uvdar_camera".into(),
            },
            height,
            width,
            encoding: "mono8".into(),
            is_bigendian: 0,
            step: width,
            data: pixels.to_vec(),
        };
        topic.push(msg.to_frame());
        self.account(t0);
        true
    }

    /// The node's state and figures.
    pub fn status(&self) -> RosStatus {
        let s = &self.shared;
        let st = lock(&s.state);
        RosStatus {
            state: st.state,
            reason: st.reason.clone(),
            master_uri: Some(s.cfg.master_uri.clone()),
            node_name: Some(s.cfg.node_name.clone()),
            node_uri: Some(s.node_uri.clone()),
            registrations: st.registrations,
            topics: s
                .advertised()
                .map(|t| TopicStatus {
                    name: t.name.clone(),
                    msg_type: t.msg_type.to_string(),
                    subscribers: lock(&t.conns).len(),
                    published: t.published.load(Ordering::Relaxed),
                    dropped: t.dropped.load(Ordering::Relaxed),
                })
                .collect(),
            connections_refused: s.refused.load(Ordering::Relaxed),
            offers: s.offers.load(Ordering::Relaxed),
            offer_ns: s.offer_ns.load(Ordering::Relaxed),
        }
    }

    /// Unregisters from the master (best effort, bounded), closes every connection and joins the
    /// threads; returns within [`SHUTDOWN_BUDGET`] (threads still stuck then are left detached).
    pub fn shutdown(self) {
        // Drop does the work.
    }

    fn stop(&self) {
        let s = &self.shared;
        if s.stop.swap(true, Ordering::SeqCst) {
            return;
        }
        let deadline = Instant::now() + SHUTDOWN_BUDGET;
        {
            let _g = lock(&s.stop_lock);
            s.stop_wake.notify_all();
        }
        for t in &s.topics {
            for c in lock(&t.conns).iter() {
                c.closed.store(true, Ordering::SeqCst);
                c.wake.notify_all();
            }
        }
        // Wake the accept loops (they check the flag after each connection).
        let _ = TcpStream::connect_timeout(&self.xmlrpc_addr, Duration::from_millis(100));
        let _ = TcpStream::connect_timeout(&self.tcpros_addr, Duration::from_millis(100));
        let threads = std::mem::take(&mut *lock(&s.threads));
        for h in threads {
            while !h.is_finished() && Instant::now() < deadline {
                std::thread::sleep(Duration::from_millis(5));
            }
            if h.is_finished() {
                let _ = h.join();
            }
        }
    }
}

impl Drop for RosPublisher {
    fn drop(&mut self) {
        self.stop();
    }
}

fn xml_str(v: &Value) -> Option<&str> {
    match v {
        Value::String(s) => Some(s),
        _ => None,
    }
}

fn call_master(
    s: &Shared,
    method: &str,
    args: Vec<Value>,
    timeout: Duration,
) -> Result<(i32, String, Value), String> {
    match xmlrpc::call(&s.cfg.master_uri, method, args, timeout) {
        Ok(v) => parse_ros_reply(v)
            .ok_or_else(|| format!("{method}: the master's answer is not [code, message, value]")),
        Err(e) => Err(error_chain(&e)),
    }
}

fn error_chain(e: &XmlRpcError) -> String {
    let mut s = e.to_string();
    let mut src = std::error::Error::source(e);
    while let Some(inner) = src {
        s.push_str(": ");
        s.push_str(&inner.to_string());
        src = inner.source();
    }
    s
}

fn register_all(s: &Shared) -> Result<(), String> {
    for t in s.advertised() {
        let args = vec![
            Value::String(s.cfg.node_name.clone()),
            Value::String(t.name.clone()),
            Value::String(t.msg_type.to_string()),
            Value::String(s.node_uri.clone()),
        ];
        let (code, msg, _) = call_master(s, "registerPublisher", args, MASTER_TIMEOUT)?;
        if code != 1 {
            return Err(format!("registerPublisher {}: {msg}", t.name));
        }
    }
    Ok(())
}

enum Lookup {
    Ours,
    Unknown,
    Taken(String),
}

fn lookup_self(s: &Shared) -> Result<Lookup, String> {
    let args = vec![
        Value::String(s.cfg.node_name.clone()),
        Value::String(s.cfg.node_name.clone()),
    ];
    let (code, _, v) = call_master(s, "lookupNode", args, MASTER_TIMEOUT)?;
    Ok(match (code, xml_str(&v)) {
        (1, Some(uri)) if uri == s.node_uri => Lookup::Ours,
        (1, Some(uri)) => Lookup::Taken(uri.to_string()),
        _ => Lookup::Unknown,
    })
}

fn master_loop(s: &Shared) {
    let mut registered = false;
    while !s.stopping() {
        if lock(&s.state).state == RosState::Error {
            s.sleep(MASTER_PERIOD);
            continue;
        }
        if registered {
            match lookup_self(s) {
                Ok(Lookup::Ours) => {}
                Ok(Lookup::Unknown) => {
                    registered = false;
                    s.set_state(
                        RosState::Connecting,
                        Some("the master no longer knows this node (restarted?)".into()),
                    );
                    continue;
                }
                Ok(Lookup::Taken(uri)) => {
                    s.set_state(
                        RosState::Error,
                        Some(format!(
                            "another node took the name {} ({uri})",
                            s.cfg.node_name
                        )),
                    );
                    registered = false;
                }
                Err(e) => {
                    registered = false;
                    s.set_state(
                        RosState::Connecting,
                        Some(format!("master unreachable: {e}")),
                    );
                }
            }
        } else {
            match register_all(s) {
                Ok(()) => {
                    registered = true;
                    s.set_state(RosState::Registered, None);
                }
                Err(e) => s.set_state(RosState::Connecting, Some(e)),
            }
        }
        s.sleep(MASTER_PERIOD);
    }
    if registered {
        for t in s.advertised() {
            let args = vec![
                Value::String(s.cfg.node_name.clone()),
                Value::String(t.name.clone()),
                Value::String(s.node_uri.clone()),
            ];
            if call_master(s, "unregisterPublisher", args, Duration::from_millis(200)).is_err() {
                break;
            }
        }
    }
}

fn accept_xmlrpc(s: &Arc<Shared>, l: &TcpListener) {
    for conn in l.incoming() {
        if s.stopping() {
            return;
        }
        let Ok(stream) = conn else { continue };
        if s.xmlrpc_calls.fetch_add(1, Ordering::SeqCst) >= MAX_XMLRPC_CALLS {
            s.xmlrpc_calls.fetch_sub(1, Ordering::SeqCst);
            continue; // dropping the stream closes it
        }
        let spawned = s.spawn("ros-xmlrpc-call", move |s| {
            if let Err(e) = xmlrpc::serve(stream, XMLRPC_TIMEOUT, &|m, a| slave_api(&s, m, &a)) {
                tracing::debug!(error = %error_chain(&e), "ros: slave API call failed");
            }
            s.xmlrpc_calls.fetch_sub(1, Ordering::SeqCst);
        });
        if spawned.is_err() {
            s.xmlrpc_calls.fetch_sub(1, Ordering::SeqCst);
        }
    }
}

/// The ROS slave API (a publisher's part of it).
fn slave_api(s: &Shared, method: &str, args: &[Value]) -> Value {
    let ok = |v: Value| ros_reply(1, "", v);
    match method {
        "getPid" => ok(Value::Int(i32::try_from(std::process::id()).unwrap_or(0))),
        "getMasterUri" => ok(Value::String(s.cfg.master_uri.clone())),
        "getSubscriptions" => ok(Value::Array(Vec::new())),
        "getPublications" => ok(Value::Array(
            s.advertised()
                .map(|t| {
                    Value::Array(vec![
                        Value::String(t.name.clone()),
                        Value::String(t.msg_type.into()),
                    ])
                })
                .collect(),
        )),
        "getBusStats" => {
            let pubs = s
                .advertised()
                .map(|t| {
                    let n = i32::try_from(t.published.load(Ordering::Relaxed)).unwrap_or(i32::MAX);
                    Value::Array(vec![
                        Value::String(t.name.clone()),
                        Value::Int(n),
                        Value::Array(Vec::new()),
                    ])
                })
                .collect();
            ok(Value::Array(vec![
                Value::Array(pubs),
                Value::Array(Vec::new()),
                Value::Array(Vec::new()),
            ]))
        }
        "getBusInfo" => {
            let mut rows = Vec::new();
            for t in s.advertised() {
                for c in lock(&t.conns).iter() {
                    rows.push(Value::Array(vec![
                        Value::Int(i32::try_from(c.id).unwrap_or(i32::MAX)),
                        Value::String(c.caller_id.clone()),
                        Value::String("o".into()),
                        Value::String("TCPROS".into()),
                        Value::String(t.name.clone()),
                        Value::Bool(true),
                    ]));
                }
            }
            ok(Value::Array(rows))
        }
        "paramUpdate" | "publisherUpdate" => ok(Value::Int(0)),
        "shutdown" => {
            let why = args
                .get(1)
                .and_then(xml_str)
                .unwrap_or("")
                .chars()
                .take(200)
                .collect::<String>();
            let by = args
                .first()
                .and_then(xml_str)
                .unwrap_or("?")
                .chars()
                .take(100)
                .collect::<String>();
            s.set_state(RosState::Error, Some(format!("shut down by {by}: {why}")));
            ok(Value::Int(0))
        }
        "requestTopic" => {
            let topic = args.get(1).and_then(xml_str).unwrap_or("");
            if s.topic(topic).is_none() {
                return ros_reply(-1, "not a publication of this node", Value::Int(0));
            }
            let tcpros = match args.get(2) {
                Some(Value::Array(protos)) => protos.iter().any(|p| match p {
                    Value::Array(p) => p.first().and_then(xml_str) == Some("TCPROS"),
                    _ => false,
                }),
                _ => false,
            };
            if !tcpros {
                return ros_reply(0, "only TCPROS is supported", Value::Array(Vec::new()));
            }
            ok(Value::Array(vec![
                Value::String("TCPROS".into()),
                Value::String(s.cfg.advertise.clone()),
                Value::Int(i32::from(s.tcpros_port)),
            ]))
        }
        _ => ros_reply(-1, "unknown method", Value::Int(0)),
    }
}

fn accept_tcpros(s: &Arc<Shared>, l: &TcpListener) {
    for conn in l.incoming() {
        if s.stopping() {
            return;
        }
        let Ok(stream) = conn else { continue };
        if s.connections.fetch_add(1, Ordering::SeqCst) >= MAX_CONNECTIONS {
            s.connections.fetch_sub(1, Ordering::SeqCst);
            s.refused.fetch_add(1, Ordering::Relaxed);
            continue;
        }
        let spawned = s.spawn("ros-sub", move |s| {
            serve_subscriber(&s, stream);
            s.connections.fetch_sub(1, Ordering::SeqCst);
        });
        if spawned.is_err() {
            s.connections.fetch_sub(1, Ordering::SeqCst);
        }
    }
}

fn refuse(s: &Shared, stream: &mut TcpStream, why: &str) {
    s.refused.fetch_add(1, Ordering::Relaxed);
    tracing::debug!(why, "ros: subscriber refused");
    let _ = tcpros::write_header(stream, &[("error", why)]);
}

fn serve_subscriber(s: &Shared, mut stream: TcpStream) {
    let _ = stream.set_read_timeout(Some(HANDSHAKE_TIMEOUT));
    let _ = stream.set_write_timeout(Some(HANDSHAKE_TIMEOUT));
    let header = match tcpros::read_header(&mut stream) {
        Ok(h) => h,
        Err(e) => {
            s.refused.fetch_add(1, Ordering::Relaxed);
            tracing::debug!(error = %e, "ros: bad connection header");
            return;
        }
    };
    let get = |k: &str| header.get(k).map(String::as_str);
    let Some(topic) = get("topic").and_then(|t| s.topic(t)) else {
        return refuse(s, &mut stream, "unknown topic");
    };
    if let Some(md5) = get("md5sum") {
        if md5 != "*" && md5 != topic.md5sum {
            let why = format!("md5sum mismatch: {} is {}", topic.msg_type, topic.md5sum);
            return refuse(s, &mut stream, &why);
        }
    } else {
        return refuse(s, &mut stream, "no md5sum");
    }
    if let Some(ty) = get("type") {
        if ty != "*" && ty != topic.msg_type {
            let why = format!("type mismatch: topic is {}", topic.msg_type);
            return refuse(s, &mut stream, &why);
        }
    }
    let reply = [
        ("callerid", s.cfg.node_name.as_str()),
        ("topic", topic.name.as_str()),
        ("type", topic.msg_type),
        ("md5sum", topic.md5sum),
        ("message_definition", topic.definition),
        ("latching", "0"),
    ];
    if tcpros::write_header(&mut stream, &reply).is_err() || get("probe") == Some("1") {
        return;
    }
    let _ = stream.set_nodelay(true);
    let _ = stream.set_write_timeout(Some(WRITE_SLICE));
    let caller_id: String = get("callerid").unwrap_or("").chars().take(256).collect();
    let conn = Arc::new(Conn {
        id: s.next_conn.fetch_add(1, Ordering::Relaxed),
        caller_id,
        queue: Mutex::new(ConnQueue::default()),
        wake: Condvar::new(),
        closed: AtomicBool::new(false),
    });
    lock(&topic.conns).push(Arc::clone(&conn));
    tracing::info!(topic = %topic.name, subscriber = %conn.caller_id, "ros: subscriber connected");
    write_loop(s, &conn, &mut stream);
    lock(&topic.conns).retain(|c| !Arc::ptr_eq(c, &conn));
    tracing::info!(topic = %topic.name, subscriber = %conn.caller_id, "ros: subscriber gone");
}

/// Writes queued frames until the peer fails or the node stops.
fn write_loop(s: &Shared, conn: &Conn, stream: &mut TcpStream) {
    loop {
        let frame = {
            let mut q = lock(&conn.queue);
            loop {
                if conn.closed.load(Ordering::SeqCst) || s.stopping() {
                    return;
                }
                if let Some(f) = q.frames.pop_front() {
                    q.bytes -= f.len();
                    break f;
                }
                q = conn
                    .wake
                    .wait_timeout(q, Duration::from_millis(500))
                    .map(|(g, _)| g)
                    .unwrap_or_else(|e| e.into_inner().0);
            }
        };
        let mut off = 0;
        while off < frame.len() {
            if s.stopping() {
                return;
            }
            match stream.write(&frame[off..]) {
                Ok(0) => return,
                Ok(n) => off += n,
                Err(e)
                    if matches!(
                        e.kind(),
                        std::io::ErrorKind::WouldBlock
                            | std::io::ErrorKind::TimedOut
                            | std::io::ErrorKind::Interrupted
                    ) => {}
                Err(_) => return,
            }
        }
    }
}
