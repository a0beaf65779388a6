// SPDX-License-Identifier: MIT OR Apache-2.0
//! The daemon side of the control socket: accepting clients, framing lines, limits.
//!
//! The server only moves bytes and enforces limits; it hands complete, decoded requests to the
//! event loop and takes replies back, possibly later (a `grab` is answered when its frames are
//! saved). Nothing a client sends can make it panic or grow without bound: a line longer than the
//! limit gets a `too_large` reply and the connection is closed, a client that does not read its
//! replies is dropped once a bounded output buffer is full, and idle clients time out.

use std::collections::HashMap;
use std::io::{self, Read, Write};
use std::os::unix::fs::PermissionsExt;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use mio::net::{UnixListener, UnixStream};
use mio::{Interest, Registry, Token};
use serde_json::Value;

use super::protocol::{decode_request, ControlError, ErrorCode, ReplyLine};

/// Output a client may leave unread before it is disconnected.
const MAX_PENDING_OUTPUT: usize = 1 << 20;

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
    /// Command name.
    pub cmd: String,
    /// Command arguments.
    pub args: Value,
}

/// Limits applied to every client.
#[derive(Debug, Clone, Copy)]
pub struct Limits {
    /// Longest request line in bytes.
    pub max_request_bytes: usize,
    /// Idle clients without an outstanding reply are disconnected after this.
    pub client_timeout: Duration,
    /// Connections beyond this are closed at once.
    pub max_clients: usize,
}

#[derive(Debug)]
struct Client {
    stream: UnixStream,
    input: Vec<u8>,
    output: Vec<u8>,
    last_activity: Instant,
    /// Replies owed (deferred commands); a client waiting for one does not time out.
    owed: usize,
    /// Close once the output is flushed.
    closing: bool,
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
}

impl ControlServer {
    /// Bind `path` (mode 0660), replacing a stale socket file but never a live daemon's socket.
    pub fn bind(
        path: &Path,
        limits: Limits,
        registry: &Registry,
        listener_token: Token,
    ) -> io::Result<Self> {
        if path.exists() {
            if std::os::unix::net::UnixStream::connect(path).is_ok() {
                return Err(io::Error::new(
                    io::ErrorKind::AddrInUse,
                    format!("another daemon is listening on {}", path.display()),
                ));
            }
            std::fs::remove_file(path)?;
        }
        let mut listener = UnixListener::bind(path)?;
        std::fs::set_permissions(path, std::fs::Permissions::from_mode(0o660))?;
        registry.register(&mut listener, listener_token, Interest::READABLE)?;
        Ok(Self {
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

    /// Handle readiness of `token`; returns the complete requests received.
    pub fn ready(&mut self, registry: &Registry, token: Token, now: Instant) -> Vec<Incoming> {
        let mut out = Vec::new();
        if token == self.listener_token {
            self.accept(registry, now);
        } else {
            self.service(registry, token, now, &mut out);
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
            log_peer(&stream);
            if self.clients.len() >= self.limits.max_clients {
                tracing::warn!(
                    max = self.limits.max_clients,
                    "too many control clients, refusing"
                );
                let line = ReplyLine::encode(
                    None,
                    Err(ControlError::unavailable("too many control clients")),
                );
                let _ = stream.write(&line);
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
                input: Vec::new(),
                output: Vec::new(),
                last_activity: now,
                owed: 0,
                closing: false,
            };
            self.clients.insert(token, client);
        }
    }

    fn service(
        &mut self,
        registry: &Registry,
        token: Token,
        now: Instant,
        out: &mut Vec<Incoming>,
    ) {
        let max = self.limits.max_request_bytes;
        let Some(c) = self.clients.get_mut(&token) else {
            return;
        };
        let mut eof = false;
        let mut buf = [0u8; 4096];
        while !c.closing {
            match c.stream.read(&mut buf) {
                Ok(0) => {
                    eof = true;
                    break;
                }
                Ok(n) => c.input.extend_from_slice(&buf[..n]),
                Err(e) if e.kind() == io::ErrorKind::WouldBlock => break,
                Err(e) if e.kind() == io::ErrorKind::Interrupted => continue,
                Err(_) => {
                    eof = true;
                    break;
                }
            }
            // Frame as we go so that a flood is cut at the limit instead of buffered.
            extract_lines(c, token, max, now, out);
        }
        extract_lines(c, token, max, now, out);
        if eof && c.owed == 0 {
            c.closing = true;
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

    /// When [`ControlServer::expire`] next has work, if ever.
    pub fn next_deadline(&self) -> Option<Instant> {
        let timeout = self.limits.client_timeout;
        self.clients
            .values()
            .filter(|c| c.owed == 0)
            .map(|c| c.last_activity + timeout)
            .min()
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

/// Split complete lines off `c.input`; enforce the size limit.
fn extract_lines(c: &mut Client, token: Token, max: usize, now: Instant, out: &mut Vec<Incoming>) {
    while let Some(pos) = c.input.iter().position(|&b| b == b'\n') {
        let line: Vec<u8> = c.input.drain(..=pos).collect();
        c.last_activity = now;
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
            Ok(r) => out.push(Incoming {
                client: ClientId(token),
                id: r.id,
                cmd: r.cmd,
                args: r.args,
            }),
            Err((id, e)) => c.output.extend_from_slice(&ReplyLine::encode(id, Err(e))),
        }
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

fn log_peer(stream: &UnixStream) {
    use nix::sys::socket::{getsockopt, sockopt::PeerCredentials};
    match getsockopt(stream, PeerCredentials) {
        Ok(cred) => tracing::info!(
            pid = cred.pid(),
            uid = cred.uid(),
            gid = cred.gid(),
            "control client connected"
        ),
        Err(e) => tracing::info!(error = %e, "control client connected (credentials unavailable)"),
    }
}
