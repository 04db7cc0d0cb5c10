//! JSON-RPC framing on a byte stream (`Content-Length: N\r\n\r\n` then N bytes of JSON).
//!
//! Read here rather than by `lsp_server::Connection::stdio`, whose reader thread ends on the
//! first malformed message: a bad header or a body that is not a JSON-RPC message is reported
//! to the caller, which answers it, and reading goes on with the next message.

use std::io::{self, BufRead, Write};

use lsp_server::Message;

/// Largest message body read (64 MiB): a bigger `Content-Length` is refused, not allocated.
const MAX_BODY: usize = 64 << 20;

/// One thing read from the client.
#[derive(Debug)]
pub enum Incoming {
    Message(Message),
    /// Not a JSON-RPC message; `id` is the request's id when the body was JSON with one.
    Malformed {
        reason: String,
        id: Option<serde_json::Value>,
    },
}

/// The next message, `Ok(None)` at the end of the stream. `Err` only for a failing stream
/// (or one that ends inside a message): the session cannot go on.
pub fn read(r: &mut impl BufRead) -> io::Result<Option<Incoming>> {
    let mut length: Option<Result<usize, String>> = None;
    let mut line = String::new();
    let mut bad_header = None;
    loop {
        line.clear();
        if r.read_line(&mut line)? == 0 {
            return Ok(None);
        }
        let header = line.trim_end_matches(['\r', '\n']);
        if header.is_empty() {
            if length.is_none() && bad_header.is_none() {
                // Blank lines between messages.
                continue;
            }
            break;
        }
        match header.split_once(':') {
            Some((name, value)) if name.trim().eq_ignore_ascii_case("content-length") => {
                length = Some(
                    value
                        .trim()
                        .parse::<usize>()
                        .map_err(|e| format!("bad Content-Length `{}`: {e}", value.trim())),
                );
            }
            Some(_) => {} // Content-Type and any other header
            None => bad_header = Some(format!("malformed header line {header:?}")),
        }
    }
    let length = match length {
        Some(Ok(n)) if n <= MAX_BODY => n,
        Some(Ok(n)) => {
            return Ok(Some(malformed(format!(
                "Content-Length {n} exceeds {MAX_BODY} bytes"
            ))))
        }
        Some(Err(reason)) => return Ok(Some(malformed(reason))),
        None => {
            let reason = bad_header.unwrap_or_else(|| "no Content-Length header".to_string());
            return Ok(Some(malformed(reason)));
        }
    };
    let mut body = vec![0u8; length];
    r.read_exact(&mut body)?;
    Ok(Some(parse(&body)))
}

fn malformed(reason: String) -> Incoming {
    Incoming::Malformed { reason, id: None }
}

/// A body as a message, or why it is not one.
fn parse(body: &[u8]) -> Incoming {
    let value: serde_json::Value = match serde_json::from_slice(body) {
        Ok(v) => v,
        Err(e) => return malformed(format!("not JSON: {e}")),
    };
    let id = value.get("id").cloned();
    // A message is a request or notification (`method`) or a response (`result`/`error`);
    // anything else would otherwise read as a response without either.
    let has = |k: &str| value.get(k).is_some();
    if !has("method") && !has("result") && !has("error") {
        return Incoming::Malformed {
            reason: "not a JSON-RPC message: no `method`, `result` or `error`".to_string(),
            id,
        };
    }
    match serde_json::from_value::<Message>(value) {
        Ok(m) => Incoming::Message(m),
        Err(e) => Incoming::Malformed {
            reason: format!("not a JSON-RPC message: {e}"),
            id,
        },
    }
}

/// Writes one message with its header.
pub fn write(w: &mut impl Write, message: &serde_json::Value) -> io::Result<()> {
    let text = message.to_string();
    write!(w, "Content-Length: {}\r\n\r\n", text.len())?;
    w.write_all(text.as_bytes())?;
    w.flush()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn frame(body: &str) -> String {
        format!("Content-Length: {}\r\n\r\n{body}", body.len())
    }

    #[test]
    fn a_malformed_message_is_reported_and_reading_goes_on() {
        let good = r#"{"jsonrpc":"2.0","method":"initialized","params":{}}"#;
        let text = format!(
            "{}{}{}Content-Length: x\r\n\r\n{}",
            frame("{not json"),
            frame(r#"{"jsonrpc":"2.0","id":7,"params":3}"#),
            frame(good),
            frame(good),
        );
        let mut r = io::Cursor::new(text.into_bytes());
        let mut got = Vec::new();
        while let Some(m) = read(&mut r).unwrap() {
            got.push(m);
        }
        assert!(
            matches!(&got[0], Incoming::Malformed { id: None, reason } if reason.starts_with("not JSON"))
        );
        assert!(
            matches!(&got[1], Incoming::Malformed { id: Some(id), .. } if id == &serde_json::json!(7))
        );
        assert!(
            matches!(&got[2], Incoming::Message(Message::Notification(n)) if n.method == "initialized")
        );
        // A bad length is reported; the next frame reads as usual.
        assert!(
            matches!(&got[3], Incoming::Malformed { reason, .. } if reason.contains("Content-Length"))
        );
        assert!(matches!(
            &got[4],
            Incoming::Message(Message::Notification(_))
        ));
        assert_eq!(got.len(), 5);
    }
}
