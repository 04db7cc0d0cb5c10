//! JSON-RPC framing on a byte stream (`Content-Length: N\r\n\r\n` then N bytes of JSON).
//!
//! Read here rather than by `lsp_server::Connection::stdio`, whose reader thread ends on the
//! first malformed message: a bad header or a body that is not a JSON-RPC message is reported
//! to the caller, which answers it, and reading goes on with the next message.

use std::io::{self, BufRead, Write};

use lsp_server::{ErrorCode, Message};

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
        /// `ParseError` for a frame or body that is not JSON, `InvalidRequest` for JSON that
        /// is no message (JSON-RPC 2.0, §5.1).
        code: ErrorCode,
    },
}

/// The next message, `Ok(None)` at the end of the stream. `Err` only for a failing stream
/// (or one that ends inside a message): the session cannot go on.
pub fn read(r: &mut impl BufRead) -> io::Result<Option<Incoming>> {
    let mut length: Option<Result<usize, String>> = None;
    let mut line = String::new();
    let mut bad_header = None;
    // Whether any header line was read (a block of headers without `Content-Length` is
    // reported, not skipped).
    let mut headers = false;
    loop {
        line.clear();
        if r.read_line(&mut line)? == 0 {
            return Ok(None);
        }
        let mut header = line.trim_end_matches(['\r', '\n']);
        // Resynchronize after a message without a usable header: its body (read as a header
        // line, for it ends with no newline) runs into the next message's `Content-Length`.
        if let Some(at) = header
            .to_ascii_lowercase()
            .find("content-length:")
            .filter(|at| *at > 0)
        {
            header = &header[at..];
            bad_header = None;
        }
        if header.is_empty() {
            if !headers {
                // Blank lines between messages.
                continue;
            }
            break;
        }
        headers = true;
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
    Incoming::Malformed {
        reason,
        id: None,
        code: ErrorCode::ParseError,
    }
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
            code: ErrorCode::InvalidRequest,
        };
    }
    match serde_json::from_value::<Message>(value) {
        Ok(m) => Incoming::Message(m),
        Err(e) => Incoming::Malformed {
            reason: format!("not a JSON-RPC message: {e}"),
            id,
            code: ErrorCode::InvalidRequest,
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
            matches!(&got[0], Incoming::Malformed { id: None, reason, code: ErrorCode::ParseError } if reason.starts_with("not JSON"))
        );
        assert!(
            matches!(&got[1], Incoming::Malformed { id: Some(id), code: ErrorCode::InvalidRequest, .. } if id == &serde_json::json!(7))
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

    #[test]
    fn a_message_without_content_length_loses_only_itself() {
        let good = r#"{"jsonrpc":"2.0","method":"initialized","params":{}}"#;
        let text = format!("X-Other: 1\r\n\r\n{good}{}{}", frame(good), frame(good));
        let mut r = io::Cursor::new(text.into_bytes());
        let mut got = Vec::new();
        while let Some(m) = read(&mut r).unwrap() {
            got.push(m);
        }
        assert!(
            matches!(&got[0], Incoming::Malformed { reason, .. } if reason.contains("no Content-Length")),
            "{got:?}"
        );
        assert!(
            got[1..]
                .iter()
                .all(|m| matches!(m, Incoming::Message(Message::Notification(_)))),
            "{got:?}"
        );
        assert_eq!(got.len(), 3, "{got:?}");
    }
}
