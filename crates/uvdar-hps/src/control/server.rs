// SPDX-License-Identifier: MIT OR Apache-2.0
//! The daemon side of the control socket: accepting clients, framing lines, limits.
//!
//! The server only moves bytes and enforces limits; it hands complete, decoded requests to the
//! event loop and takes replies back, possibly later (a `grab` is answered when its frames are
//! saved). Nothing a client sends can make it panic, grow without bound or starve the frame path:
//!
//! - a line longer than the limit gets a `too_large` reply and the connection is closed;
//! - every reply (error replies included) counts against a bounded output buffer, and a client
//!   that does not read its replies is dropped once it is full;
//! - each client is read for at most [`READ_BUDGET`] bytes and [`LINE_BUDGET`] lines (blank lines
//!   included) per loop turn; the rest waits for the next turn ([`ControlServer::resume`]), so the
//!   loop gets back to the interrupts after a bounded amount of work whatever clients send;
//! - a client is idle while it sends no complete valid request (blank lines and malformed
//!   requests do not count); idle clients time out, and when every slot is taken the longest-idle
//!   client makes room for a new one. A connection that cannot be given a slot gets one
//!   `unavailable` reply.

use std::collections::HashMap;
use std::io::{self, Read, Write};
use std::os::unix::fs::PermissionsExt;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use mio::net::{UnixListener, UnixStream};
use mio::{Interest, Registry, Token};
use serde_json::Value;

use super::auth::{Peer, Policy};
use super::protocol::{decode_request, Command, ControlError, ErrorCode, ReplyLine};

/// Output a client may leave unread before it is disconnected.
pub const MAX_PENDING_OUTPUT: usize = 1 << 20;
/// Bytes read from one client per loop turn.
pub const READ_BUDGET: usize = 16 * 1024;
/// Lines (blank and malformed ones included) handled for one client per loop turn.
pub const LINE_BUDGET: usize = 32;
/// Lines per second one client may send (blank and malformed ones included); more wait in the
/// socket's buffer, which blocks the sender.
pub const LINE_RATE: f64 = 500.0;
/// Lines a client may send at once before [`LINE_RATE`] applies.
pub const LINE_BURST: f64 = 64.0;

/// Identifies a connected client (stable while it is connected).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct ClientId(pub Token);

/// A decoded request from a client.
#[derive(Debug)]
pub struct Incoming {
    /// Who sent it (to route the reply).
    pub client: ClientId,
    /// The request id, echoed in the reply.
    pub id: Option<u64>,
    /// The command (parsed and authorised at the socket).
    pub command: Command,
}

/// Limits applied to every client.
#[derive(Debug, Clone, Copy)]
pub struct Limits {
    /// Longest request line in bytes.
    pub max_request_bytes: usize,
    /// Idle clients without an outstanding reply are disconnected after this.
    pub client_timeout: Duration,
    /// Connections beyond this are closed at once (after the longest-idle client made room).
    pub max_clients: usize,
    /// Members of this group may change state (besides root and the daemon's user).
    pub admin_gid: Option<u32>,
}

#[derive(Debug)]
struct Client {
    stream: UnixStream,
    /// Credentials (None: unknown, only root-equivalent checks fail closed).
    peer: Option<Peer>,
    input: Vec<u8>,
    output: Vec<u8>,
    last_activity: Instant,
    /// Replies owed (deferred commands); a client waiting for one does not time out.
    owed: usize,
    /// Close once the output is flushed.
    closing: bool,
    /// The last turn stopped at a budget: there may be unread input or unhandled lines.
    backlog: bool,
    /// Lines the client may still send now (token bucket of [`LINE_RATE`], [`LINE_BURST`]).
    tokens: f64,
    /// When `tokens` was last refilled.
    refilled: Instant,
}

impl Client {
    fn refill(&mut self, now: Instant) {
        let dt = now.saturating_duration_since(self.refilled).as_secs_f64();
        self.tokens = (self.tokens + dt * LINE_RATE).min(LINE_BURST);
        self.refilled = now;
    }

    /// When the client's backlog may be served again.
    fn resume_at(&self) -> Option<Instant> {
        if !self.backlog {
            return None;
        }
        let missing = (1.0 - self.tokens).max(0.0);
        Some(self.refilled + Duration::from_secs_f64(missing / LINE_RATE))
    }
}

/// The listening socket and its clients.
#[derive(Debug)]
pub struct ControlServer {
    listener: UnixListener,
    listener_token: Token,
    path: PathBuf,
    clients: HashMap<Token, Client>,
    next_token: usize,
    limits: Limits,
    policy: Policy,
}

impl ControlServer {
    /// Bind `path` (mode 0660). A stale socket (a socket file nobody answers on) is replaced;
    /// a live daemon's socket or anything that is not a socket is a start-up error.
    pub fn bind(
        path: &Path,
        limits: Limits,
        registry: &Registry,
        listener_token: Token,
    ) -> io::Result<Self> {
        remove_stale_socket(path)?;
        let mut listener = UnixListener::bind(path)?;
        std::fs::set_permissions(path, std::fs::Permissions::from_mode(0o660))?;
        registry.register(&mut listener, listener_token, Interest::READABLE)?;
        let policy = Policy {
            daemon_uid: nix::unistd::geteuid().as_raw(),
            socket_gid: std::os::unix::fs::MetadataExt::gid(&std::fs::metadata(path)?),
            admin_gid: limits.admin_gid,
        };
        Ok(Self {
            policy,
            listener,
            listener_token,
            path: path.to_owned(),
            clients: HashMap::new(),
            next_token: listener_token.0 + 1,
            limits,
        })
    }

    /// Whether `token` belongs to this server (the listener or a client).
    pub fn owns(&self, token: Token) -> bool {
        token == self.listener_token || self.clients.contains_key(&token)
    }

    /// Number of connected clients.
    pub fn client_count(&self) -> usize {
        self.clients.len()
    }

    /// Handle readiness of `token`; returns the complete requests received (within the
    /// per-turn budgets).
    pub fn ready(&mut self, registry: &Registry, token: Token, now: Instant) -> Vec<Incoming> {
        let mut out = Vec::new();
        if token == self.listener_token {
            self.accept(registry, now);
        } else {
            self.service(registry, token, now, &mut out);
        }
        out
    }

    /// Go on with the clients whose last turn stopped at a budget and whose rate allows more
    /// (one more budget each); [`ControlServer::next_deadline`] says when that is due.
    pub fn resume(&mut self, registry: &Registry, now: Instant) -> Vec<Incoming> {
        let mut out = Vec::new();
        let tokens: Vec<Token> = self
            .clients
            .iter()
            .filter(|(_, c)| c.resume_at().is_some_and(|at| at <= now))
            .map(|(t, _)| *t)
            .collect();
        for t in tokens {
            self.service(registry, t, now, &mut out);
        }
        out
    }

    fn accept(&mut self, registry: &Registry, now: Instant) {
        loop {
            let (mut stream, _) = match self.listener.accept() {
                Ok(s) => s,
                Err(e) if e.kind() == io::ErrorKind::WouldBlock => return,
                Err(e) => {
                    tracing::warn!(error = %e, "control socket accept failed");
                    return;
                }
            };
            let peer = Peer::of(&stream);
            log_peer(peer.as_ref());
            if self.clients.len() >= self.limits.max_clients && !self.evict_idle(registry) {
                tracing::warn!(
                    max = self.limits.max_clients,
                    "too many control clients, refusing"
                );
                refuse(&mut stream, "too many control clients");
                continue;
            }
            let token = Token(self.next_token);
            self.next_token += 1;
            if let Err(e) =
                registry.register(&mut stream, token, Interest::READABLE | Interest::WRITABLE)
            {
                tracing::warn!(error = %e, "cannot register control client");
                continue;
            }
            let client = Client {
                stream,
                peer,
                input: Vec::new(),
                output: Vec::new(),
                last_activity: now,
                owed: 0,
                closing: false,
                backlog: false,
                tokens: LINE_BURST,
                refilled: now,
            };
            self.clients.insert(token, client);
        }
    }

    /// Disconnect the longest-idle client that owes no reply, to make room; false if every
    /// client waits for a deferred reply.
    fn evict_idle(&mut self, registry: &Registry) -> bool {
        let Some(token) = self
            .clients
            .iter()
            .filter(|(_, c)| c.owed == 0)
            .min_by_key(|(_, c)| c.last_activity)
            .map(|(t, _)| *t)
        else {
            return false;
        };
        tracing::info!("control slots full, disconnecting the longest-idle client");
        if let Some(c) = self.clients.get_mut(&token) {
            let e = ControlError::unavailable("disconnected to make room for another client");
            c.output.extend_from_slice(&ReplyLine::encode(None, Err(e)));
            c.closing = true;
        }
        self.flush(registry, token);
        self.drop_client(registry, token);
        true
    }

    fn service(
        &mut self,
        registry: &Registry,
        token: Token,
        now: Instant,
        out: &mut Vec<Incoming>,
    ) {
        let max = self.limits.max_request_bytes;
        let policy = &self.policy;
        let Some(c) = self.clients.get_mut(&token) else {
            return;
        };
        c.refill(now);
        // Whole lines only: the bucket's fraction stays for the next turn.
        // The bucket holds 0..=LINE_BURST tokens (refill caps it, spending never goes below 0).
        #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
        let allowed = (c.tokens.floor() as usize).min(LINE_BUDGET);
        let mut budget = Budget { lines: allowed };
        // Lines left over from the last turn first.
        extract_lines(c, token, max, now, policy, &mut budget, out);
        let mut eof = false;
        let mut read = 0;
        let mut buf = [0u8; 4096];
        let mut drained = false;
        while !c.closing && budget.lines > 0 && read < READ_BUDGET {
            match c.stream.read(&mut buf) {
                Ok(0) => {
                    eof = true;
                    drained = true;
                    break;
                }
                Ok(n) => {
                    read += n;
                    c.input.extend_from_slice(&buf[..n]);
                }
                Err(e) if e.kind() == io::ErrorKind::WouldBlock => {
                    drained = true;
                    break;
                }
                Err(e) if e.kind() == io::ErrorKind::Interrupted => continue,
                Err(_) => {
                    eof = true;
                    drained = true;
                    break;
                }
            }
            // Frame as we go so that a flood is cut at the limit instead of buffered.
            extract_lines(c, token, max, now, policy, &mut budget, out);
        }
        c.tokens -= (allowed - budget.lines) as f64;
        let lines_left = c.input.contains(&b'\n');
        c.backlog = !c.closing && (!drained || lines_left);
        if eof && c.owed == 0 && !lines_left {
            c.closing = true;
        }
        if c.output.len() > MAX_PENDING_OUTPUT {
            tracing::warn!("control client does not read its replies, disconnecting");
            self.drop_client(registry, token);
            return;
        }
        self.flush(registry, token);
    }

    /// Queue the reply to a request (or a deferred one) and try to send it.
    pub fn reply(
        &mut self,
        registry: &Registry,
        client: ClientId,
        id: Option<u64>,
        outcome: Result<Value, ControlError>,
    ) {
        let Some(c) = self.clients.get_mut(&client.0) else {
            return;
        };
        c.output.extend_from_slice(&ReplyLine::encode(id, outcome));
        if c.output.len() > MAX_PENDING_OUTPUT {
            tracing::warn!("control client does not read its replies, disconnecting");
            self.drop_client(registry, client.0);
            return;
        }
        self.flush(registry, client.0);
    }

    /// Note that a request of `client` will be answered later (it does not time out meanwhile).
    pub fn defer(&mut self, client: ClientId) {
        if let Some(c) = self.clients.get_mut(&client.0) {
            c.owed += 1;
        }
    }

    /// Answer a deferred request.
    pub fn complete(
        &mut self,
        registry: &Registry,
        client: ClientId,
        id: Option<u64>,
        outcome: Result<Value, ControlError>,
    ) {
        if let Some(c) = self.clients.get_mut(&client.0) {
            c.owed = c.owed.saturating_sub(1);
            c.last_activity = Instant::now();
        }
        self.reply(registry, client, id, outcome);
    }

    fn flush(&mut self, registry: &Registry, token: Token) {
        let Some(c) = self.clients.get_mut(&token) else {
            return;
        };
        while !c.output.is_empty() {
            match c.stream.write(&c.output) {
                Ok(0) => break,
                Ok(n) => {
                    c.output.drain(..n);
                }
                Err(e) if e.kind() == io::ErrorKind::WouldBlock => return,
                Err(e) if e.kind() == io::ErrorKind::Interrupted => continue,
                Err(_) => {
                    c.output.clear();
                    c.closing = true;
                    break;
                }
            }
        }
        if c.closing {
            self.drop_client(registry, token);
        }
    }

    /// Disconnect idle clients; call from the loop's timer.
    pub fn expire(&mut self, registry: &Registry, now: Instant) {
        let timeout = self.limits.client_timeout;
        let idle: Vec<Token> = self
            .clients
            .iter()
            .filter(|(_, c)| c.owed == 0 && now.duration_since(c.last_activity) >= timeout)
            .map(|(t, _)| *t)
            .collect();
        for t in idle {
            tracing::debug!("control client timed out");
            if let Some(c) = self.clients.get_mut(&t) {
                let e = ControlError::new(ErrorCode::BadRequest, "timed out waiting for a request");
                c.output.extend_from_slice(&ReplyLine::encode(None, Err(e)));
                c.closing = true;
            }
            self.flush(registry, t);
            self.drop_client(registry, t);
        }
    }

    /// When [`ControlServer::expire`] or [`ControlServer::resume`] next has work, if ever.
    pub fn next_deadline(&self) -> Option<Instant> {
        let timeout = self.limits.client_timeout;
        let idle = self
            .clients
            .values()
            .filter(|c| c.owed == 0)
            .map(|c| c.last_activity + timeout);
        let backlog = self.clients.values().filter_map(Client::resume_at);
        idle.chain(backlog).min()
    }

    fn drop_client(&mut self, registry: &Registry, token: Token) {
        if let Some(mut c) = self.clients.remove(&token) {
            let _ = registry.deregister(&mut c.stream);
        }
    }

    /// The socket path.
    pub fn path(&self) -> &Path {
        &self.path
    }
}

impl Drop for ControlServer {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.path);
    }
}

/// What one client may still do in this loop turn.
#[derive(Debug)]
struct Budget {
    /// Lines left (blank and malformed lines count).
    lines: usize,
}

/// Split complete lines off `c.input` while the budget lasts; enforce the size limit.
fn extract_lines(
    c: &mut Client,
    token: Token,
    max: usize,
    now: Instant,
    policy: &Policy,
    budget: &mut Budget,
    out: &mut Vec<Incoming>,
) {
    while budget.lines > 0 && !c.closing {
        let Some(pos) = c.input.iter().position(|&b| b == b'\n') else {
            break;
        };
        budget.lines -= 1;
        let line: Vec<u8> = c.input.drain(..=pos).collect();
        let line = line.strip_suffix(b"\n").unwrap_or(&line);
        let line = line.strip_suffix(b"\r").unwrap_or(line);
        if line.len() > max {
            too_large(c, max);
            return;
        }
        if line.iter().all(u8::is_ascii_whitespace) {
            continue;
        }
        match decode_request(line) {
            Ok(r) => {
                // Only a complete valid request makes a client active.
                c.last_activity = now;
                let allowed = c
                    .peer
                    .as_ref()
                    .is_some_and(|p| policy.allows(p, r.command.class()));
                if allowed {
                    out.push(Incoming {
                        client: ClientId(token),
                        id: r.id,
                        command: r.command,
                    });
                } else {
                    let peer = c.peer.clone().unwrap_or_default();
                    let e = Policy::denied(&peer, r.command.name());
                    tracing::warn!(
                        uid = peer.uid,
                        cmd = r.command.name(),
                        "control command refused"
                    );
                    c.output.extend_from_slice(&ReplyLine::encode(r.id, Err(e)));
                }
            }
            Err((id, e)) => c.output.extend_from_slice(&ReplyLine::encode(id, Err(e))),
        }
    }
    if c.closing {
        return;
    }
    // A partial line longer than the limit can never become a valid request.
    let partial = c
        .input
        .iter()
        .rposition(|&b| b == b'\n')
        .map_or(c.input.len(), |p| c.input.len() - p - 1);
    if partial > max {
        too_large(c, max);
    }
    if c.input.len() > max {
        too_large(c, max);
    }
}

fn too_large(c: &mut Client, max: usize) {
    tracing::warn!(
        limit = max,
        "control request too large, disconnecting client"
    );
    let e = ControlError::new(ErrorCode::TooLarge, format!("request exceeds {max} bytes"));
    c.output.extend_from_slice(&ReplyLine::encode(None, Err(e)));
    c.input.clear();
    c.closing = true;
}

/// Answer a connection that gets no slot with one `unavailable` reply and close it.
fn refuse(stream: &mut UnixStream, why: &str) {
    let line = ReplyLine::encode(None, Err(ControlError::unavailable(why)));
    // A fresh socket's send buffer takes one short line; nothing to retry if it does not.
    let _ = stream.write(&line);
    let _ = stream.shutdown(std::net::Shutdown::Write);
}

/// Make `path` free for the listener: nothing there, or a stale socket (removed). A socket a
/// daemon answers on, or a file of any other type, is an error and is left alone.
fn remove_stale_socket(path: &Path) -> io::Result<()> {
    use std::os::unix::fs::FileTypeExt;
    let meta = match std::fs::symlink_metadata(path) {
        Ok(m) => m,
        Err(e) if e.kind() == io::ErrorKind::NotFound => return Ok(()),
        Err(e) => return Err(e),
    };
    if !meta.file_type().is_socket() {
        return Err(io::Error::new(
            io::ErrorKind::AlreadyExists,
            format!(
                "{} exists and is not a socket; refusing to replace it",
                path.display()
            ),
        ));
    }
    match std::os::unix::net::UnixStream::connect(path) {
        Ok(_) => Err(io::Error::new(
            io::ErrorKind::AddrInUse,
            format!("another daemon is listening on {}", path.display()),
        )),
        Err(e) if e.kind() == io::ErrorKind::ConnectionRefused => {
            tracing::info!(path = %path.display(), "removing a stale control socket");
            std::fs::remove_file(path)
        }
        Err(e) => Err(e),
    }
}

fn log_peer(peer: Option<&Peer>) {
    match peer {
        Some(p) => tracing::info!(
            pid = p.pid,
            uid = p.uid,
            gid = p.gid,
            "control client connected"
        ),
        None => tracing::info!("control client connected (credentials unavailable)"),
    }
}
