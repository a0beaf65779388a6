// SPDX-License-Identifier: MIT OR Apache-2.0
//! XML-RPC over HTTP/1.0, as ROS 1 uses it (master API client, slave API server).
//!
//! The XML bodies are encoded and decoded by `serde_xmlrpc`; this module frames them in HTTP with
//! hard limits: a body is at most [`MAX_BODY`] bytes, nesting of arrays and structs at most
//! [`MAX_DEPTH`], and a whole exchange is bounded by a deadline, so a hostile or stuck peer costs
//! one bounded thread for a bounded time.

use serde_xmlrpc::Value;
use std::io::{Read, Write};
use std::net::{SocketAddr, TcpStream, ToSocketAddrs};
use std::time::{Duration, Instant};

/// Largest request or response body accepted (a registerPublisher answer lists subscriber URIs;
/// 1 MiB is thousands of them).
pub const MAX_BODY: usize = 1 << 20;
/// Largest HTTP head accepted.
const MAX_HEAD: usize = 16 << 10;
/// Deepest nesting of `<array>`/`<struct>` accepted (ROS uses at most 3).
pub const MAX_DEPTH: usize = 16;

/// Why an XML-RPC exchange failed.
#[derive(Debug, thiserror::Error)]
pub enum XmlRpcError {
    /// The URI is not `http://host:port[/path]`.
    #[error("not an http://host:port URI: {0:?}")]
    BadUri(String),
    /// The host name did not resolve.
    #[error("cannot resolve {0:?}")]
    Resolve(String, #[source] std::io::Error),
    /// Connecting, sending or receiving failed.
    #[error("I/O with {0}")]
    Io(String, #[source] std::io::Error),
    /// The peer took longer than the deadline.
    #[error("timed out")]
    Timeout,
    /// The HTTP framing is invalid or over the limits.
    #[error("bad HTTP: {0}")]
    Http(&'static str),
    /// The XML body is invalid, too deep, or not the expected shape.
    #[error("bad XML-RPC body")]
    Xml(#[source] serde_xmlrpc::Error),
    /// The XML body nests deeper than [`MAX_DEPTH`].
    #[error("XML-RPC body nests deeper than {MAX_DEPTH}")]
    TooDeep,
}

/// Splits `http://host:port[/path]` into (host, port).
pub fn parse_http_uri(uri: &str) -> Result<(String, u16), XmlRpcError> {
    let bad = || XmlRpcError::BadUri(uri.to_string());
    let rest = uri.strip_prefix("http://").ok_or_else(bad)?;
    let hostport = rest.split('/').next().unwrap_or("");
    let (host, port) = if let Some(v6) = hostport.strip_prefix('[') {
        let (h, p) = v6.split_once("]:").ok_or_else(bad)?;
        (h, p)
    } else {
        hostport.rsplit_once(':').ok_or_else(bad)?
    };
    let port: u16 = port.parse().map_err(|_| bad())?;
    let host_ok = !host.is_empty()
        && host.len() <= 253
        && host
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || matches!(c, '.' | '-' | '_' | ':'));
    if !host_ok || port == 0 {
        return Err(bad());
    }
    Ok((host.to_string(), port))
}

/// Rejects bodies that nest `<array>`/`<struct>` deeper than [`MAX_DEPTH`] (the decoder recurses).
fn check_depth(body: &str) -> Result<(), XmlRpcError> {
    let mut depth = 0usize;
    let mut rest = body;
    while let Some(i) = rest.find('<') {
        rest = &rest[i + 1..];
        if rest.starts_with("array") || rest.starts_with("struct") {
            depth += 1;
            if depth > MAX_DEPTH {
                return Err(XmlRpcError::TooDeep);
            }
        } else if rest.starts_with("/array") || rest.starts_with("/struct") {
            depth = depth.saturating_sub(1);
        }
    }
    Ok(())
}

/// Parses an HTTP head: `Ok(None)` while incomplete, else (head length, Content-Length).
type HeadParser<'a> = &'a dyn Fn(&[u8]) -> Result<Option<(usize, Option<usize>)>, XmlRpcError>;

/// Reads an HTTP message (head + Content-Length body) within the deadline and the limits.
/// Returns the head bytes' length and the whole buffer.
fn read_message(
    stream: &mut TcpStream,
    deadline: Instant,
    parse_head: HeadParser<'_>,
) -> Result<(usize, Vec<u8>), XmlRpcError> {
    let mut buf = Vec::with_capacity(4096);
    let mut chunk = [0u8; 4096];
    let mut head: Option<(usize, Option<usize>)> = None;
    loop {
        if let Some((head_len, Some(body_len))) = head {
            if buf.len() >= head_len + body_len {
                buf.truncate(head_len + body_len);
                return Ok((head_len, buf));
            }
        }
        let now = Instant::now();
        if now >= deadline {
            return Err(XmlRpcError::Timeout);
        }
        let left = deadline - now;
        stream
            .set_read_timeout(Some(left.max(Duration::from_millis(1))))
            .map_err(|e| XmlRpcError::Io("socket".into(), e))?;
        let n = match stream.read(&mut chunk) {
            Ok(n) => n,
            Err(e)
                if matches!(
                    e.kind(),
                    std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut
                ) =>
            {
                return Err(XmlRpcError::Timeout)
            }
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => continue,
            Err(e) => return Err(XmlRpcError::Io("peer".into(), e)),
        };
        if n == 0 {
            // EOF: a body without Content-Length ends here.
            return match head {
                Some((head_len, None)) => Ok((head_len, buf)),
                _ => Err(XmlRpcError::Http("connection closed early")),
            };
        }
        buf.extend_from_slice(&chunk[..n]);
        if head.is_none() {
            head = parse_head(&buf)?;
            if head.is_none() && buf.len() > MAX_HEAD {
                return Err(XmlRpcError::Http("head too long"));
            }
        }
        if let Some((head_len, len)) = head {
            if len.unwrap_or(0) > MAX_BODY || buf.len() - head_len > MAX_BODY {
                return Err(XmlRpcError::Http("body too long"));
            }
        }
    }
}

fn content_length(headers: &[httparse::Header<'_>]) -> Result<Option<usize>, XmlRpcError> {
    for h in headers {
        if h.name.eq_ignore_ascii_case("content-length") {
            let s = std::str::from_utf8(h.value)
                .map_err(|_| XmlRpcError::Http("bad Content-Length"))?;
            return s
                .trim()
                .parse()
                .map(Some)
                .map_err(|_| XmlRpcError::Http("bad Content-Length"));
        }
    }
    Ok(None)
}

/// Calls `method` on the XML-RPC server at `uri`; the whole exchange ends by `timeout`.
pub fn call(
    uri: &str,
    method: &str,
    args: Vec<Value>,
    timeout: Duration,
) -> Result<Value, XmlRpcError> {
    let deadline = Instant::now() + timeout;
    let (host, port) = parse_http_uri(uri)?;
    let addrs: Vec<SocketAddr> = (host.as_str(), port)
        .to_socket_addrs()
        .map_err(|e| XmlRpcError::Resolve(host.clone(), e))?
        .collect();
    let addr = addrs.first().ok_or_else(|| {
        XmlRpcError::Resolve(
            host.clone(),
            std::io::Error::new(std::io::ErrorKind::NotFound, "no address"),
        )
    })?;
    let mut stream = TcpStream::connect_timeout(addr, timeout)
        .map_err(|e| XmlRpcError::Io(addr.to_string(), e))?;
    let body = serde_xmlrpc::request_to_string(method, args).map_err(XmlRpcError::Xml)?;
    let req = format!(
        "POST /RPC2 HTTP/1.0\r\nHost: {host}:{port}\r\nUser-Agent: uvdar-ros\r\nContent-Type: text/xml\r\nContent-Length: {}\r\n\r\n{body}",
        body.len()
    );
    stream
        .set_write_timeout(Some(timeout))
        .map_err(|e| XmlRpcError::Io(addr.to_string(), e))?;
    stream
        .write_all(req.as_bytes())
        .map_err(|e| XmlRpcError::Io(addr.to_string(), e))?;
    let (head_len, buf) = read_message(&mut stream, deadline, &|b| {
        let mut headers = [httparse::EMPTY_HEADER; 32];
        let mut resp = httparse::Response::new(&mut headers);
        match resp.parse(b) {
            Ok(httparse::Status::Complete(n)) => {
                if resp.code != Some(200) {
                    return Err(XmlRpcError::Http("status is not 200"));
                }
                Ok(Some((n, content_length(resp.headers)?)))
            }
            Ok(httparse::Status::Partial) => Ok(None),
            Err(_) => Err(XmlRpcError::Http("malformed response head")),
        }
    })?;
    let text = std::str::from_utf8(&buf[head_len..])
        .map_err(|_| XmlRpcError::Http("body is not UTF-8"))?;
    check_depth(text)?;
    serde_xmlrpc::response_from_str::<Value>(text).map_err(XmlRpcError::Xml)
}

/// Serves one XML-RPC request on `stream`: reads it (bounded by `timeout`), asks `handler` for
/// the result of `method(args)`, writes the response and closes.
pub fn serve(
    mut stream: TcpStream,
    timeout: Duration,
    handler: &dyn Fn(&str, Vec<Value>) -> Value,
) -> Result<(), XmlRpcError> {
    let deadline = Instant::now() + timeout;
    let msg = read_message(&mut stream, deadline, &|b| {
        let mut headers = [httparse::EMPTY_HEADER; 32];
        let mut req = httparse::Request::new(&mut headers);
        match req.parse(b) {
            Ok(httparse::Status::Complete(n)) => {
                if req.method != Some("POST") {
                    return Err(XmlRpcError::Http("method is not POST"));
                }
                match content_length(req.headers)? {
                    Some(len) => Ok(Some((n, Some(len)))),
                    None => Err(XmlRpcError::Http("no Content-Length")),
                }
            }
            Ok(httparse::Status::Partial) => Ok(None),
            Err(_) => Err(XmlRpcError::Http("malformed request head")),
        }
    });
    let reply = match (|| {
        let (head_len, buf) = msg?;
        let text = std::str::from_utf8(&buf[head_len..])
            .map_err(|_| XmlRpcError::Http("body is not UTF-8"))?;
        check_depth(text)?;
        let (method, args) = serde_xmlrpc::request_from_str(text).map_err(XmlRpcError::Xml)?;
        Ok::<_, XmlRpcError>(handler(&method, args))
    })() {
        Ok(v) => serde_xmlrpc::response_to_string(std::iter::once(v)).map_err(XmlRpcError::Xml)?,
        Err(XmlRpcError::Timeout) | Err(XmlRpcError::Io(..)) => return Err(XmlRpcError::Timeout),
        Err(e) => {
            let body = format!("<?xml version=\"1.0\"?><methodResponse><fault><value><struct><member><name>faultCode</name><value><int>-1</int></value></member><member><name>faultString</name><value><string>{}</string></value></member></struct></value></fault></methodResponse>",
                xml_escape(&e.to_string()));
            let _ = write_response(&mut stream, timeout, &body);
            return Err(e);
        }
    };
    write_response(&mut stream, timeout, &reply)
}

fn write_response(
    stream: &mut TcpStream,
    timeout: Duration,
    body: &str,
) -> Result<(), XmlRpcError> {
    let resp = format!(
        "HTTP/1.0 200 OK\r\nServer: uvdar-ros\r\nContent-Type: text/xml\r\nContent-Length: {}\r\nConnection: close\r\n\r\n{body}",
        body.len()
    );
    stream
        .set_write_timeout(Some(timeout))
        .map_err(|e| XmlRpcError::Io("peer".into(), e))?;
    stream
        .write_all(resp.as_bytes())
        .map_err(|e| XmlRpcError::Io("peer".into(), e))?;
    let _ = stream.shutdown(std::net::Shutdown::Write);
    Ok(())
}

fn xml_escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

/// A ROS API answer `[code, statusMessage, value]`.
pub fn ros_reply(code: i32, msg: &str, value: Value) -> Value {
    Value::Array(vec![
        Value::Int(code),
        Value::String(msg.to_string()),
        value,
    ])
}

/// Splits a ROS API answer into (code, message, value).
pub fn parse_ros_reply(v: Value) -> Option<(i32, String, Value)> {
    let Value::Array(mut a) = v else { return None };
    if a.len() != 3 {
        return None;
    }
    let value = a.pop()?;
    let msg = match a.pop()? {
        Value::String(s) => s,
        _ => String::new(),
    };
    let code = match a.pop()? {
        Value::Int(c) => c,
        Value::Int64(c) => i32::try_from(c).ok()?,
        _ => return None,
    };
    Some((code, msg, value))
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::net::TcpListener;

    #[test]
    fn uris_parse() {
        assert_eq!(
            parse_http_uri("http://127.0.0.1:11311/").unwrap(),
            ("127.0.0.1".into(), 11311)
        );
        assert_eq!(
            parse_http_uri("http://fc:11311").unwrap(),
            ("fc".into(), 11311)
        );
        assert_eq!(
            parse_http_uri("http://[::1]:5/").unwrap(),
            ("::1".into(), 5)
        );
        for bad in [
            "",
            "https://a:1",
            "http://a",
            "http://a:0",
            "http://:1",
            "http://a b:1",
            "http://a:99999",
        ] {
            assert!(parse_http_uri(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn deep_nesting_is_rejected() {
        let deep = "<array><data><value>".repeat(MAX_DEPTH + 1);
        assert!(matches!(check_depth(&deep), Err(XmlRpcError::TooDeep)));
        let ok = "<array><data><value><array></array></value></data></array>".repeat(100);
        assert!(check_depth(&ok).is_ok());
    }

    fn server(
        handler: fn(&str, Vec<Value>) -> Value,
    ) -> (String, std::thread::JoinHandle<Vec<bool>>) {
        let l = TcpListener::bind("127.0.0.1:0").unwrap();
        let uri = format!("http://{}/", l.local_addr().unwrap());
        let h = std::thread::spawn(move || {
            let mut oks = Vec::new();
            for _ in 0..3 {
                let (s, _) = l.accept().unwrap();
                oks.push(serve(s, Duration::from_millis(500), &handler).is_ok());
            }
            oks
        });
        (uri, h)
    }

    #[test]
    fn call_and_serve_round_trip_and_hostile_requests_fail_bounded() {
        let (uri, h) = server(|m, a| ros_reply(1, m, Value::Int(i32::try_from(a.len()).unwrap())));
        let v = call(
            &uri,
            "getPid",
            vec![Value::String("/x".into())],
            Duration::from_secs(2),
        )
        .unwrap();
        let (code, msg, val) = parse_ros_reply(v).unwrap();
        assert_eq!((code, msg.as_str(), val), (1, "getPid", Value::Int(1)));
        // A request announcing a huge body is refused without reading it.
        let addr = uri
            .trim_start_matches("http://")
            .trim_end_matches('/')
            .to_string();
        let mut s = TcpStream::connect(&addr).unwrap();
        s.write_all(b"POST / HTTP/1.0\r\nContent-Length: 999999999\r\n\r\n<x>")
            .unwrap();
        let mut out = String::new();
        let _ = s.read_to_string(&mut out);
        assert!(out.contains("fault"), "{out}");
        // A client that sends nothing is cut at the deadline.
        let t = Instant::now();
        let _idle = TcpStream::connect(&addr).unwrap();
        let oks = h.join().unwrap();
        assert_eq!(oks, vec![true, false, false]);
        assert!(t.elapsed() < Duration::from_secs(2));
    }
}
