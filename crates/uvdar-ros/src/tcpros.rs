// SPDX-License-Identifier: MIT OR Apache-2.0
//! TCPROS connection headers: a `uint32` total length, then fields, each a `uint32` length and
//! `key=value` bytes. Reading is bounded in size ([`MAX_HEADER`]) and time (the socket's read
//! timeout).

use std::collections::BTreeMap;
use std::io::{Read, Write};

/// Largest connection header accepted from a subscriber (theirs carry a few names and an md5sum;
/// the message definition travels only from publisher to subscriber).
pub const MAX_HEADER: usize = 16 << 10;

/// Why a connection header could not be read.
#[derive(Debug, thiserror::Error)]
pub enum HeaderError {
    /// The socket failed or timed out.
    #[error("reading the connection header")]
    Io(#[source] std::io::Error),
    /// The announced length is over [`MAX_HEADER`].
    #[error("connection header of {0} bytes is over the limit")]
    TooLong(usize),
    /// A field's length runs past the header, or a field has no `=`.
    #[error("malformed connection header")]
    Malformed,
}

/// Encodes a connection header from `(key, value)` pairs.
pub fn encode_header(fields: &[(&str, &str)]) -> Vec<u8> {
    let mut body = Vec::new();
    for (k, v) in fields {
        let len = u32::try_from(k.len() + 1 + v.len()).unwrap_or(u32::MAX);
        body.extend_from_slice(&len.to_le_bytes());
        body.extend_from_slice(k.as_bytes());
        body.push(b'=');
        body.extend_from_slice(v.as_bytes());
    }
    let mut out = Vec::with_capacity(body.len() + 4);
    out.extend_from_slice(&u32::try_from(body.len()).unwrap_or(u32::MAX).to_le_bytes());
    out.extend_from_slice(&body);
    out
}

/// Decodes a header body (without its length prefix).
pub fn decode_fields(mut body: &[u8]) -> Result<BTreeMap<String, String>, HeaderError> {
    let mut map = BTreeMap::new();
    while !body.is_empty() {
        if body.len() < 4 {
            return Err(HeaderError::Malformed);
        }
        let len = u32::from_le_bytes([body[0], body[1], body[2], body[3]]) as usize;
        body = &body[4..];
        if len > body.len() {
            return Err(HeaderError::Malformed);
        }
        let field = &body[..len];
        body = &body[len..];
        let eq = field
            .iter()
            .position(|&b| b == b'=')
            .ok_or(HeaderError::Malformed)?;
        let k = String::from_utf8_lossy(&field[..eq]).into_owned();
        let v = String::from_utf8_lossy(&field[eq + 1..]).into_owned();
        map.insert(k, v);
    }
    Ok(map)
}

/// Reads one connection header from `r`.
pub fn read_header(r: &mut impl Read) -> Result<BTreeMap<String, String>, HeaderError> {
    let mut len = [0u8; 4];
    r.read_exact(&mut len).map_err(HeaderError::Io)?;
    let len = u32::from_le_bytes(len) as usize;
    if len > MAX_HEADER {
        return Err(HeaderError::TooLong(len));
    }
    let mut body = vec![0u8; len];
    r.read_exact(&mut body).map_err(HeaderError::Io)?;
    decode_fields(&body)
}

/// Writes one connection header to `w`.
pub fn write_header(w: &mut impl Write, fields: &[(&str, &str)]) -> std::io::Result<()> {
    w.write_all(&encode_header(fields))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn header_round_trip() {
        let h = encode_header(&[("topic", "/a"), ("md5sum", "*"), ("x", "a=b")]);
        let m = read_header(&mut &h[..]).unwrap();
        assert_eq!(m["topic"], "/a");
        assert_eq!(m["md5sum"], "*");
        assert_eq!(m["x"], "a=b");
    }

    #[test]
    fn hostile_headers_are_rejected() {
        let huge = (MAX_HEADER as u32 + 1).to_le_bytes();
        assert!(matches!(
            read_header(&mut &huge[..]),
            Err(HeaderError::TooLong(_))
        ));
        // A field longer than the header.
        let mut h = 8u32.to_le_bytes().to_vec();
        h.extend_from_slice(&100u32.to_le_bytes());
        h.extend_from_slice(b"a=bc");
        assert!(matches!(
            read_header(&mut &h[..]),
            Err(HeaderError::Malformed)
        ));
        // A field without '='.
        let mut h = 7u32.to_le_bytes().to_vec();
        h.extend_from_slice(&3u32.to_le_bytes());
        h.extend_from_slice(b"abc");
        assert!(matches!(
            read_header(&mut &h[..]),
            Err(HeaderError::Malformed)
        ));
        // Truncated.
        assert!(matches!(
            read_header(&mut &[9u8, 0, 0, 0, 1][..]),
            Err(HeaderError::Io(_))
        ));
    }
}
