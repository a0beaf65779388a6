// SPDX-License-Identifier: MIT OR Apache-2.0
//! The server's threads: one accepts connections, one encodes frames and fans their messages
//! out to the clients' queues, and one per connection does the handshake and then moves that
//! client's queue onto its socket (non-blocking) and reads its requests.
//!
//! The caller's thread only decides whether a frame's image is due, copies the frame and hands
//! it over with a `try_send`: it never waits on a client, the encoder or a lock a client holds.

use std::cell::Cell;
use std::collections::{BTreeMap, VecDeque};
use std::io::ErrorKind;
use std::net::{SocketAddr, TcpListener, TcpStream};
use std::os::fd::AsFd as _;
use std::sync::atomic::{AtomicBool, AtomicU64, AtomicUsize, Ordering};
use std::sync::mpsc::{self, Receiver, RecvTimeoutError, SyncSender, TrySendError};
use std::sync::{Arc, Condvar, Mutex, MutexGuard};
use std::thread::{self, JoinHandle};
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

use nix::poll::{poll, PollFd, PollFlags, PollTimeout};
use serde::Serialize;
use tungstenite::handshake::server::{ErrorResponse, Request, Response};
use tungstenite::handshake::HandshakeError;
use tungstenite::http::{HeaderValue, StatusCode};
use tungstenite::protocol::frame::coding::CloseCode;
use tungstenite::protocol::{CloseFrame, WebSocketConfig};
use tungstenite::{Error as WsError, Message, WebSocket};
use uvdar_record::{encode, ChannelDef, FrameRecord, Topic};

use crate::config::LiveConfig;
use crate::error::LiveError;
use crate::protocol::{self, ClientOp, Level};
use crate::queue::{Class, SendQueue};

/// Name in `serverInfo`.
pub const SERVER_NAME: &str = concat!("uvdar-hps ", env!("CARGO_PKG_VERSION"), " live view");
/// Connections in their handshake at once; more are closed at once (and counted as refused).
pub const MAX_PENDING_HANDSHAKES: usize = 8;
/// Largest message or frame a client may send (bytes); a larger one closes that connection.
pub const MAX_INCOMING: usize = 64 * 1024;
/// Frames waiting for the encoder; when it is behind, [`LiveServer::offer`] drops the frame.
pub const FRAME_QUEUE: usize = 8;
/// How long [`LiveServer::shutdown`] waits for the connection threads.
pub const SHUTDOWN_WAIT: Duration = Duration::from_secs(2);

/// Image reservations ([`LiveServer::wants_image`]) waiting for their frame's offer at most.
const RESERVED_IMAGES: usize = 16;
/// Idle wake-up of a connection thread (reads are served within this).
const POLL: Duration = Duration::from_millis(10);
const ACCEPT_POLL: Duration = Duration::from_millis(20);
/// Messages moved to the socket before the thread looks at the client's requests again.
const WRITE_BATCH: usize = 64;
/// tungstenite's write buffer target (it writes to the socket past this).
const WRITE_BUFFER: usize = 128 * 1024;

fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|p| p.into_inner())
}

fn count(a: &AtomicU64) {
    a.fetch_add(1, Ordering::Relaxed);
}

/// A channel as served: its advertised id and drop class.
#[derive(Debug)]
struct Channel {
    id: u32,
    topic: Topic,
    class: Class,
}

#[derive(Debug)]
struct ClientState {
    queue: SendQueue,
    /// Channel id → subscription id.
    subs: BTreeMap<u32, u32>,
    sent: u64,
    bytes_sent: u64,
}

#[derive(Debug)]
struct Client {
    id: u64,
    peer: SocketAddr,
    subprotocol: &'static str,
    since: Instant,
    state: Mutex<ClientState>,
    wake: Condvar,
}

impl Client {
    fn reply(&self, level: Level, text: &str) {
        let msg = protocol::status(level, text);
        lock(&self.state)
            .queue
            .push(Class::Data, msg.len(), Message::text(msg));
    }
}

#[derive(Debug, Default)]
struct Counters {
    refused: AtomicU64,
    bad_handshakes: AtomicU64,
    disconnected: AtomicU64,
    timed_out: AtomicU64,
    frames_offered: AtomicU64,
    frames_dropped: AtomicU64,
    frames_encoded: AtomicU64,
    encode_ns: AtomicU64,
}

#[derive(Debug)]
struct Shared {
    config: LiveConfig,
    channels: Vec<Channel>,
    advertise: String,
    session_id: String,
    stop: AtomicBool,
    clients: Mutex<Vec<Arc<Client>>>,
    /// WebSocket clients admitted (reserved during their handshake).
    slots: AtomicUsize,
    /// Connections in their handshake.
    pending: AtomicUsize,
    next_id: AtomicU64,
    counters: Counters,
    connections: Mutex<Vec<JoinHandle<()>>>,
}

impl Shared {
    fn channel(&self, topic: Topic) -> Option<&Channel> {
        self.channels.iter().find(|c| c.topic == topic)
    }

    fn stopping(&self) -> bool {
        self.stop.load(Ordering::Relaxed)
    }

    fn ws_config(&self) -> WebSocketConfig {
        WebSocketConfig::default()
            .read_buffer_size(16 * 1024)
            .write_buffer_size(WRITE_BUFFER)
            .max_write_buffer_size(WRITE_BUFFER + self.config.queue_bytes())
            .max_message_size(Some(MAX_INCOMING))
            .max_frame_size(Some(MAX_INCOMING))
    }
}

/// One connected client in [`LiveStatus`].
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ClientStatus {
    /// Server-assigned number (1, 2, … in connection order).
    pub id: u64,
    /// Remote address.
    pub peer: String,
    /// The negotiated subprotocol name.
    pub subprotocol: &'static str,
    /// Channels subscribed.
    pub subscriptions: usize,
    /// Messages handed to the socket.
    pub sent: u64,
    /// Messages dropped because this client's queue was full.
    pub dropped: u64,
    /// Of those, camera images.
    pub dropped_images: u64,
    /// Message bytes handed to the socket.
    pub bytes_sent: u64,
    /// Bytes waiting in the queue.
    pub queued_bytes: usize,
    /// Seconds since the handshake.
    pub connected_s: f64,
}

/// The server's counters (the daemon's `status --json` `live` object).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LiveStatus {
    /// The listening address.
    pub listening: String,
    /// Most clients served at once.
    pub max_clients: usize,
    /// Connected clients.
    pub clients: Vec<ClientStatus>,
    /// Connections refused because `max_clients` were connected (HTTP 503) or too many were in
    /// their handshake.
    pub refused: u64,
    /// Handshakes that failed (no supported subprotocol: HTTP 400; not WebSocket; timeout).
    pub bad_handshakes: u64,
    /// Clients gone since start (closed, errors, timeouts).
    pub disconnected: u64,
    /// Of those, disconnected for not reading within `client_timeout_ms`.
    pub timed_out: u64,
    /// Frames offered by the pipeline.
    pub frames_offered: u64,
    /// Frames not taken because the encoder was behind.
    pub frames_dropped: u64,
    /// Frames encoded and fanned out.
    pub frames_encoded: u64,
    /// Mean wall time of encoding and fanning out one frame (µs).
    pub encode_us_mean: f64,
}

/// The live Foxglove WebSocket server.
///
/// Dropping it shuts it down like [`LiveServer::shutdown`].
#[derive(Debug)]
pub struct LiveServer {
    shared: Arc<Shared>,
    tx: Option<SyncSender<Box<FrameRecord>>>,
    threads: Vec<JoinHandle<()>>,
    local_addr: SocketAddr,
    image_period_ns: Option<u64>,
    last_image_ns: AtomicU64,
    /// Log times whose image [`LiveServer::wants_image`] reserved and no offer took yet.
    reserved: Mutex<VecDeque<u64>>,
}

impl LiveServer {
    /// Validates `config`, binds `config.bind` and starts serving `channels` (advertised with
    /// ids 1, 2, … in this order; use [`uvdar_record::channel_defs`]).
    pub fn spawn(config: LiveConfig, channels: Vec<ChannelDef>) -> Result<Self, LiveError> {
        config.validate()?;
        if channels.is_empty() {
            return Err(LiveError::NoChannels);
        }
        let listener = TcpListener::bind(config.bind).map_err(|source| LiveError::Bind {
            addr: config.bind,
            source,
        })?;
        let start = |what| move |source| LiveError::Start { what, source };
        listener
            .set_nonblocking(true)
            .map_err(start("non-blocking listener"))?;
        let local_addr = listener.local_addr().map_err(start("local address"))?;
        let session_id = SystemTime::now()
            .duration_since(UNIX_EPOCH)
            .map(|d| d.as_millis().to_string())
            .unwrap_or_default();
        let image_period_ns = config
            .image_period()
            .map(|p| u64::try_from(p.as_nanos()).unwrap_or(u64::MAX));
        let shared = Arc::new(Shared {
            advertise: protocol::advertise(&channels),
            channels: protocol::numbered(&channels)
                .map(|(c, id)| Channel {
                    id,
                    topic: c.topic,
                    class: match c.topic {
                        Topic::Image => Class::Image,
                        Topic::Status => Class::Keep,
                        _ => Class::Data,
                    },
                })
                .collect(),
            config,
            session_id,
            stop: AtomicBool::new(false),
            clients: Mutex::new(Vec::new()),
            slots: AtomicUsize::new(0),
            pending: AtomicUsize::new(0),
            next_id: AtomicU64::new(1),
            counters: Counters::default(),
            connections: Mutex::new(Vec::new()),
        });
        let (tx, rx) = mpsc::sync_channel(FRAME_QUEUE);
        let mut server = Self {
            shared: Arc::clone(&shared),
            tx: Some(tx),
            threads: Vec::new(),
            local_addr,
            image_period_ns,
            last_image_ns: AtomicU64::new(u64::MAX),
            reserved: Mutex::new(VecDeque::new()),
        };
        let s = Arc::clone(&shared);
        let encoder = thread::Builder::new()
            .name("live-encode".into())
            .spawn(move || encoder(&s, &rx))
            .map_err(start("encoder thread"))?;
        server.threads.push(encoder);
        let s = Arc::clone(&shared);
        let acceptor = thread::Builder::new()
            .name("live-accept".into())
            .spawn(move || acceptor(&s, &listener))
            .map_err(start("acceptor thread"))?;
        server.threads.push(acceptor);
        Ok(server)
    }

    /// The address the server listens on (with the real port when `bind` asked for port 0).
    pub fn local_addr(&self) -> SocketAddr {
        self.local_addr
    }

    /// Offers one frame; never blocks. Returns `false` when the frame was dropped because the
    /// encoder is behind (counted in [`LiveStatus::frames_dropped`]) or the server is stopping.
    ///
    /// The image is copied only when a client subscribes to `/camera/image` and one is due
    /// (`image_hz`, by log time); everything else of the frame is copied (small). Nothing is
    /// copied while no client subscribes to anything.
    pub fn offer(&self, rec: &FrameRecord) -> bool {
        let Some(with_image) = self.admit() else {
            return !self.shared.stopping();
        };
        let keep = with_image && self.image_kept(rec.log_time_ns, rec.image.is_some());
        let image = if keep { rec.image.clone() } else { None };
        self.send(FrameRecord {
            frame: rec.frame,
            log_time_ns: rec.log_time_ns,
            image,
            words: rec.words.clone(),
            markers: rec.markers.clone(),
            sun_points: rec.sun_points.clone(),
            blinkers: rec.blinkers.clone(),
            truth: rec.truth.clone(),
            status: rec.status.clone(),
        })
    }

    /// [`LiveServer::offer`] for a record built for the live view: moved, not copied (its image
    /// is dropped unless one is due and subscribed).
    pub fn offer_owned(&self, mut rec: FrameRecord) -> bool {
        let Some(with_image) = self.admit() else {
            return !self.shared.stopping();
        };
        if !(with_image && self.image_kept(rec.log_time_ns, rec.image.is_some())) {
            rec.image = None;
        }
        self.send(rec)
    }

    /// Whether the frame with this log time should carry its image (a client subscribes to
    /// `/camera/image` and one is due); a `true` reserves the image slot for this log time, so
    /// [`LiveServer::offer_owned`] / [`LiveServer::offer`] keep that frame's image. Lets the
    /// caller copy pixels only for the frames it will send (ask once per frame, in order).
    pub fn wants_image(&self, log_time_ns: u64) -> bool {
        let want = self.subscribers().1 && self.image_due(log_time_ns);
        if want {
            let mut r = lock(&self.reserved);
            if r.len() >= RESERVED_IMAGES {
                r.pop_front();
            }
            r.push_back(log_time_ns);
        }
        want
    }

    /// Whether [`LiveServer::wants_image`] reserved the image of this log time (and no offer
    /// took it yet): the caller should pass that frame's image.
    pub fn takes_image(&self, log_time_ns: u64) -> bool {
        lock(&self.reserved).contains(&log_time_ns)
    }

    /// Whether any client subscribes to any channel (when not, offers cost nothing).
    pub fn has_subscribers(&self) -> bool {
        self.subscribers().0
    }

    /// Counts the offer; `None` when there is nothing to do (stopping, or no subscriber),
    /// else whether a client wants images.
    fn admit(&self) -> Option<bool> {
        count(&self.shared.counters.frames_offered);
        if self.shared.stopping() {
            return None;
        }
        let (any, image) = self.subscribers();
        any.then_some(image)
    }

    fn send(&self, rec: FrameRecord) -> bool {
        let Some(tx) = &self.tx else { return false };
        match tx.try_send(Box::new(rec)) {
            Ok(()) => true,
            Err(TrySendError::Full(_)) => {
                count(&self.shared.counters.frames_dropped);
                false
            }
            Err(TrySendError::Disconnected(_)) => false,
        }
    }

    /// Whether any client subscribes to anything, and whether one subscribes to the image.
    fn subscribers(&self) -> (bool, bool) {
        let image = self.shared.channel(Topic::Image).map(|c| c.id);
        let clients = lock(&self.shared.clients);
        let mut any = false;
        for c in clients.iter() {
            let st = lock(&c.state);
            any |= !st.subs.is_empty();
            if image.is_some_and(|id| st.subs.contains_key(&id)) {
                return (true, true);
            }
        }
        (any, false)
    }

    /// Whether the offered frame at `t` keeps its image: reserved by `wants_image` (the
    /// reservation is used up), or due now. A reserved frame that comes without its image (the
    /// pipeline could not store it) gives the slot back, so the next frame's image is due.
    fn image_kept(&self, t: u64, has_image: bool) -> bool {
        let reserved = {
            let mut r = lock(&self.reserved);
            match r.iter().position(|&x| x == t) {
                Some(i) => {
                    r.remove(i);
                    true
                }
                None => false,
            }
        };
        if reserved && !has_image {
            let _ = self.last_image_ns.compare_exchange(
                t,
                u64::MAX,
                Ordering::Relaxed,
                Ordering::Relaxed,
            );
        }
        has_image && (reserved || self.image_due(t))
    }

    /// Whether an image is due at log time `t`; if so, records it as sent.
    fn image_due(&self, t: u64) -> bool {
        let Some(period) = self.image_period_ns else {
            return false;
        };
        let last = self.last_image_ns.load(Ordering::Relaxed);
        // 5 % slack so 10 Hz out of 60 FPS is every 6th frame despite timestamp jitter. An older
        // frame (offered after a newer one was reserved) is not due, unless the clock went back
        // by more than a second.
        let due = match t.checked_sub(last) {
            _ if last == u64::MAX => true,
            Some(ahead) => ahead >= period - period / 20,
            None => last - t > 1_000_000_000,
        };
        if due {
            self.last_image_ns.store(t, Ordering::Relaxed);
        }
        due
    }

    /// The counters and the connected clients.
    pub fn status(&self) -> LiveStatus {
        let shared = &*self.shared;
        let c = &shared.counters;
        let clients = lock(&shared.clients)
            .iter()
            .map(|cl| {
                let st = lock(&cl.state);
                ClientStatus {
                    id: cl.id,
                    peer: cl.peer.to_string(),
                    subprotocol: cl.subprotocol,
                    subscriptions: st.subs.len(),
                    sent: st.sent,
                    dropped: st.queue.dropped,
                    dropped_images: st.queue.dropped_images,
                    bytes_sent: st.bytes_sent,
                    queued_bytes: st.queue.bytes(),
                    connected_s: cl.since.elapsed().as_secs_f64(),
                }
            })
            .collect();
        let encoded = c.frames_encoded.load(Ordering::Relaxed);
        let ns = c.encode_ns.load(Ordering::Relaxed);
        LiveStatus {
            listening: self.local_addr.to_string(),
            max_clients: shared.config.max_clients,
            clients,
            refused: c.refused.load(Ordering::Relaxed),
            bad_handshakes: c.bad_handshakes.load(Ordering::Relaxed),
            disconnected: c.disconnected.load(Ordering::Relaxed),
            timed_out: c.timed_out.load(Ordering::Relaxed),
            frames_offered: c.frames_offered.load(Ordering::Relaxed),
            frames_dropped: c.frames_dropped.load(Ordering::Relaxed),
            frames_encoded: encoded,
            encode_us_mean: if encoded == 0 {
                0.0
            } else {
                ns as f64 / encoded as f64 / 1000.0
            },
        }
    }

    /// Stops accepting, closes every connection (WebSocket close 1001) and joins the threads;
    /// returns within about [`SHUTDOWN_WAIT`] (a connection thread still running then is left
    /// to finish on its own).
    pub fn shutdown(mut self) {
        self.stop();
    }

    fn stop(&mut self) {
        self.shared.stop.store(true, Ordering::Relaxed);
        self.tx = None;
        for t in self.threads.drain(..) {
            let _ = t.join();
        }
        let deadline = Instant::now() + SHUTDOWN_WAIT;
        let mut conns = std::mem::take(&mut *lock(&self.shared.connections));
        while !conns.is_empty() && Instant::now() < deadline {
            for c in lock(&self.shared.clients).iter() {
                c.wake.notify_all();
            }
            let (done, running): (Vec<_>, Vec<_>) =
                conns.into_iter().partition(|h| h.is_finished());
            for h in done {
                let _ = h.join();
            }
            conns = running;
            if !conns.is_empty() {
                thread::sleep(Duration::from_millis(5));
            }
        }
    }
}

impl Drop for LiveServer {
    fn drop(&mut self) {
        if !self.shared.stopping() {
            self.stop();
        }
    }
}

fn encoder(shared: &Shared, rx: &Receiver<Box<FrameRecord>>) {
    loop {
        match rx.recv_timeout(Duration::from_millis(50)) {
            Ok(rec) => publish(shared, rec),
            Err(RecvTimeoutError::Timeout) if !shared.stopping() => {}
            Err(_) => return,
        }
    }
}

/// Encodes one frame's messages once and queues a Message Data per subscribed client.
fn publish(shared: &Shared, mut rec: Box<FrameRecord>) {
    let clients = lock(&shared.clients).clone();
    if clients.is_empty() {
        return;
    }
    let started = Instant::now();
    let t = rec.log_time_ns;
    if let Some(img) = rec.image.as_mut() {
        let bytes = encode::raw_image_in_place(img, t);
        fan_out(shared, &clients, Topic::Image, t, bytes);
    }
    let _ = encode::frame_messages::<()>(&rec, 0, "", |topic, bytes| {
        fan_out(shared, &clients, topic, t, bytes);
        Ok(())
    });
    for c in &clients {
        c.wake.notify_one();
    }
    let c = &shared.counters;
    count(&c.frames_encoded);
    let ns = u64::try_from(started.elapsed().as_nanos()).unwrap_or(u64::MAX);
    c.encode_ns.fetch_add(ns, Ordering::Relaxed);
}

fn fan_out(shared: &Shared, clients: &[Arc<Client>], topic: Topic, t: u64, payload: &[u8]) {
    let Some(ch) = shared.channel(topic) else {
        return;
    };
    for c in clients {
        let mut st = lock(&c.state);
        if let Some(&sub) = st.subs.get(&ch.id) {
            let data = protocol::message_data(sub, t, payload);
            let len = data.len();
            st.queue.push(ch.class, len, Message::binary(data));
        }
    }
}

fn acceptor(shared: &Arc<Shared>, listener: &TcpListener) {
    while !shared.stopping() {
        match listener.accept() {
            Ok((stream, peer)) => {
                if shared.pending.fetch_add(1, Ordering::SeqCst) >= MAX_PENDING_HANDSHAKES {
                    shared.pending.fetch_sub(1, Ordering::SeqCst);
                    count(&shared.counters.refused);
                    continue;
                }
                let s = Arc::clone(shared);
                let spawned = thread::Builder::new()
                    .name("live-client".into())
                    .spawn(move || connection(&s, stream, peer));
                let mut conns = lock(&shared.connections);
                conns.retain(|h| !h.is_finished());
                match spawned {
                    Ok(h) => conns.push(h),
                    Err(_) => {
                        shared.pending.fetch_sub(1, Ordering::SeqCst);
                    }
                }
            }
            // WouldBlock, or a transient error such as EMFILE: try again shortly.
            Err(_) => thread::sleep(ACCEPT_POLL),
        }
    }
}

/// Gives back a client slot when the connection ends.
struct Slot<'a>(&'a AtomicUsize);

impl Drop for Slot<'_> {
    fn drop(&mut self) {
        self.0.fetch_sub(1, Ordering::SeqCst);
    }
}

fn error_response(status: StatusCode, text: String) -> ErrorResponse {
    let mut r = ErrorResponse::new(Some(text));
    *r.status_mut() = status;
    r
}

/// The WebSocket handshake with a subprotocol check and the client limit, bounded in time.
fn handshake(shared: &Shared, stream: TcpStream) -> Option<(WebSocket<TcpStream>, &'static str)> {
    let timeout = shared.config.client_timeout();
    let setup = stream
        .set_nonblocking(false)
        .and_then(|()| stream.set_read_timeout(Some(Duration::from_millis(50))))
        .and_then(|()| stream.set_write_timeout(Some(timeout)))
        .and_then(|()| stream.set_nodelay(true));
    if setup.is_err() {
        count(&shared.counters.bad_handshakes);
        return None;
    }
    let chosen: Cell<Option<&'static str>> = Cell::new(None);
    let refused = Cell::new(false);
    let callback = |req: &Request, mut resp: Response| {
        let offered = req
            .headers()
            .get_all("Sec-WebSocket-Protocol")
            .iter()
            .filter_map(|v| v.to_str().ok());
        let Some(name) = protocol::choose_subprotocol(offered) else {
            return Err(error_response(
                StatusCode::BAD_REQUEST,
                format!(
                    "no supported subprotocol: offer {} or {}\n",
                    protocol::SUBPROTOCOL_V1,
                    protocol::SUBPROTOCOL_SDK
                ),
            ));
        };
        let max = shared.config.max_clients;
        let admitted = shared
            .slots
            .fetch_update(Ordering::SeqCst, Ordering::SeqCst, |n| {
                (n < max).then_some(n + 1)
            })
            .is_ok();
        if !admitted {
            refused.set(true);
            count(&shared.counters.refused);
            return Err(error_response(
                StatusCode::SERVICE_UNAVAILABLE,
                format!("the live view serves {max} clients at most and has {max}; try later\n"),
            ));
        }
        chosen.set(Some(name));
        resp.headers_mut()
            .insert("Sec-WebSocket-Protocol", HeaderValue::from_static(name));
        Ok(resp)
    };
    let deadline = Instant::now() + timeout;
    let mut result =
        tungstenite::accept_hdr_with_config(stream, callback, Some(shared.ws_config()));
    let ws = loop {
        match result {
            Ok(ws) => break Some(ws),
            Err(HandshakeError::Interrupted(mid)) => {
                if shared.stopping() || Instant::now() >= deadline {
                    break None;
                }
                result = mid.handshake();
            }
            Err(HandshakeError::Failure(_)) => break None,
        }
    };
    match (ws, chosen.get()) {
        (Some(ws), Some(name)) => Some((ws, name)),
        (_, name) => {
            if name.is_some() {
                // Admitted, but the handshake did not complete.
                shared.slots.fetch_sub(1, Ordering::SeqCst);
            }
            if !refused.get() {
                count(&shared.counters.bad_handshakes);
            }
            None
        }
    }
}

/// Why a connection ended.
#[derive(Debug, PartialEq, Eq)]
enum End {
    Closed,
    Shutdown,
    Timeout,
    Error,
}

fn connection(shared: &Arc<Shared>, stream: TcpStream, peer: SocketAddr) {
    let hs = handshake(shared, stream);
    shared.pending.fetch_sub(1, Ordering::SeqCst);
    let Some((mut ws, subprotocol)) = hs else {
        return;
    };
    let _slot = Slot(&shared.slots);
    if ws.get_mut().set_nonblocking(true).is_err() {
        count(&shared.counters.disconnected);
        return;
    }
    let mut queue = SendQueue::new(shared.config.queue_bytes());
    let info = protocol::server_info(SERVER_NAME, &shared.session_id, subprotocol);
    queue.push(Class::Keep, info.len(), Message::text(info));
    queue.push(
        Class::Keep,
        shared.advertise.len(),
        Message::text(shared.advertise.clone()),
    );
    let client = Arc::new(Client {
        id: shared.next_id.fetch_add(1, Ordering::Relaxed),
        peer,
        subprotocol,
        since: Instant::now(),
        state: Mutex::new(ClientState {
            queue,
            subs: BTreeMap::new(),
            sent: 0,
            bytes_sent: 0,
        }),
        wake: Condvar::new(),
    });
    lock(&shared.clients).push(Arc::clone(&client));
    let end = serve(shared, &client, &mut ws);
    lock(&shared.clients).retain(|c| c.id != client.id);
    count(&shared.counters.disconnected);
    if end == End::Timeout {
        count(&shared.counters.timed_out);
    }
}

fn would_block(e: &WsError) -> bool {
    matches!(e, WsError::Io(io) if io.kind() == ErrorKind::WouldBlock)
}

/// The connection's loop: requests in, queue out, until the client goes, stalls or we stop.
fn serve(shared: &Shared, client: &Client, ws: &mut WebSocket<TcpStream>) -> End {
    let timeout = shared.config.client_timeout();
    let mut pending = false;
    let mut stalled_since: Option<Instant> = None;
    loop {
        if shared.stopping() {
            let _ = ws.close(Some(CloseFrame {
                code: CloseCode::Away,
                reason: "server shutting down".into(),
            }));
            let _ = ws.flush();
            return End::Shutdown;
        }
        // Requests.
        loop {
            match ws.read() {
                Ok(Message::Text(text)) => handle_request(shared, client, text.as_str()),
                Ok(Message::Binary(_)) => client.reply(
                    Level::Error,
                    "binary client messages are not supported: this server is read-only",
                ),
                // Pings are answered and close frames replied to by tungstenite.
                Ok(_) => {}
                Err(e) if would_block(&e) => break,
                Err(WsError::ConnectionClosed | WsError::AlreadyClosed) => return End::Closed,
                Err(_) => return End::Error,
            }
        }
        // Queue to socket, one message at a time, until the socket is full.
        let mut moved = 0;
        while !pending && moved < WRITE_BATCH {
            let Some(msg) = lock(&client.state).queue.pop() else {
                break;
            };
            let len = msg.len();
            let accepted = match ws.write(msg) {
                Ok(()) => true,
                Err(e) if would_block(&e) => {
                    pending = true;
                    true
                }
                Err(WsError::WriteBufferFull(_)) => {
                    pending = true;
                    false
                }
                Err(WsError::ConnectionClosed | WsError::AlreadyClosed) => return End::Closed,
                Err(_) => return End::Error,
            };
            let mut st = lock(&client.state);
            if accepted {
                st.sent += 1;
                st.bytes_sent += len as u64;
            } else {
                st.queue.dropped += 1;
            }
            moved += 1;
        }
        match ws.flush() {
            Ok(()) => {
                pending = false;
                stalled_since = None;
            }
            Err(e) if would_block(&e) => {
                pending = true;
                stalled_since.get_or_insert_with(Instant::now);
            }
            Err(WsError::ConnectionClosed | WsError::AlreadyClosed) => return End::Closed,
            Err(_) => return End::Error,
        }
        if stalled_since.is_some_and(|s| s.elapsed() >= timeout) {
            return End::Timeout;
        }
        if pending {
            // Wait until the socket takes more (or the client sends something).
            let fd = ws.get_ref().as_fd();
            let mut fds = [PollFd::new(fd, PollFlags::POLLOUT | PollFlags::POLLIN)];
            let _ = poll(&mut fds, PollTimeout::from(10u8));
        } else if moved < WRITE_BATCH {
            let st = lock(&client.state);
            if st.queue.is_empty() {
                let _ = client.wake.wait_timeout(st, POLL);
            }
        }
    }
}

fn handle_request(shared: &Shared, client: &Client, text: &str) {
    let op = match protocol::parse_client_text(text) {
        Ok(op) => op,
        Err(e) => return client.reply(Level::Error, &e.to_string()),
    };
    let mut problems = Vec::new();
    {
        let mut st = lock(&client.state);
        match op {
            ClientOp::Subscribe(subs) => {
                for s in subs {
                    if !shared.channels.iter().any(|c| c.id == s.channel_id) {
                        problems.push(format!("no channel {}", s.channel_id));
                    } else if st.subs.contains_key(&s.channel_id) {
                        problems.push(format!("channel {} is already subscribed", s.channel_id));
                    } else if st.subs.values().any(|&id| id == s.id) {
                        problems.push(format!("subscription id {} is in use", s.id));
                    } else {
                        st.subs.insert(s.channel_id, s.id);
                    }
                }
            }
            ClientOp::Unsubscribe(ids) => {
                for id in ids {
                    let before = st.subs.len();
                    st.subs.retain(|_, &mut sub| sub != id);
                    if st.subs.len() == before {
                        problems.push(format!("no subscription {id}"));
                    }
                }
            }
        }
    }
    if !problems.is_empty() {
        client.reply(Level::Warning, &problems.join("; "));
    }
}
