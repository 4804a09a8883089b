//! The HTTP/1.1 of the view's server, as small as the page needs: one request per
//! connection (`Connection: close`), a head of at most [`MAX_HEAD_BYTES`] and a body of at
//! most [`MAX_BODY_BYTES`], parsed by `httparse`; anything else is refused with the status
//! that says why.

use std::io::{Read, Write};

/// Largest request head (request line and headers) accepted (bytes); a longer one gets 431.
pub(crate) const MAX_HEAD_BYTES: usize = 8 * 1024;
/// Largest request body accepted (bytes); a longer one gets 413. A command is ~30 bytes.
pub(crate) const MAX_BODY_BYTES: usize = 1024;
/// Most headers a request may carry; more get 431.
const MAX_HEADERS: usize = 32;

/// The request methods the server answers; any other gets 405.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Method {
    /// `GET` (and `HEAD`, answered like `GET` without a body).
    Get,
    /// `POST`.
    Post,
}

/// One parsed request.
#[derive(Debug, Clone)]
pub(crate) struct Request {
    /// Its method.
    pub(crate) method: Method,
    /// `HEAD` instead of `GET`: the answer carries no body.
    pub(crate) head_only: bool,
    /// The path without the query (`/events`).
    pub(crate) path: String,
    /// Headers, names in lower case, in the order received.
    pub(crate) headers: Vec<(String, String)>,
    /// The body (at most [`MAX_BODY_BYTES`]).
    pub(crate) body: Vec<u8>,
}

impl Request {
    /// The first header named `name` (lower case).
    pub(crate) fn header(&self, name: &str) -> Option<&str> {
        self.headers
            .iter()
            .find(|(n, _)| n == name)
            .map(|(_, v)| v.as_str())
    }
}

/// Why a request was refused before routing; each maps to a status.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub(crate) enum RequestError {
    /// Not HTTP/1.x, a malformed line or header.
    #[error("malformed request: {0}")]
    Malformed(String),
    /// The head is longer than [`MAX_HEAD_BYTES`] or has too many headers.
    #[error("request head over {MAX_HEAD_BYTES} bytes or {MAX_HEADERS} headers")]
    HeadTooLarge,
    /// The body is longer than [`MAX_BODY_BYTES`].
    #[error("request body of {0} bytes, over {MAX_BODY_BYTES}")]
    BodyTooLarge(u64),
    /// A method the server does not answer.
    #[error("method {0} is not allowed")]
    Method(String),
    /// The peer closed or stalled before the request was complete.
    #[error("the request ended early")]
    Truncated,
}

impl RequestError {
    /// The HTTP status of the refusal.
    pub(crate) fn status(&self) -> u16 {
        match self {
            Self::Malformed(_) | Self::Truncated => 400,
            Self::HeadTooLarge => 431,
            Self::BodyTooLarge(_) => 413,
            Self::Method(_) => 405,
        }
    }
}

/// Parses a complete request head at the start of `bytes`: the request and the head's
/// length, `None` while more bytes are needed.
pub(crate) fn parse_head(bytes: &[u8]) -> Result<Option<(Request, usize, u64)>, RequestError> {
    let mut headers = [httparse::EMPTY_HEADER; MAX_HEADERS];
    let mut parsed = httparse::Request::new(&mut headers);
    let head_len = match parsed.parse(bytes) {
        Ok(httparse::Status::Complete(n)) => n,
        Ok(httparse::Status::Partial) => {
            return if bytes.len() >= MAX_HEAD_BYTES {
                Err(RequestError::HeadTooLarge)
            } else {
                Ok(None)
            }
        }
        Err(httparse::Error::TooManyHeaders) => return Err(RequestError::HeadTooLarge),
        Err(e) => return Err(RequestError::Malformed(e.to_string())),
    };
    if head_len > MAX_HEAD_BYTES {
        return Err(RequestError::HeadTooLarge);
    }
    let (method, head_only) = match parsed.method.unwrap_or("") {
        "GET" => (Method::Get, false),
        "HEAD" => (Method::Get, true),
        "POST" => (Method::Post, false),
        other => return Err(RequestError::Method(other.escape_default().to_string())),
    };
    let target = parsed.path.unwrap_or("");
    let path = target.split(['?', '#']).next().unwrap_or("").to_string();
    let headers: Vec<(String, String)> = parsed
        .headers
        .iter()
        .map(|h| {
            (
                h.name.to_ascii_lowercase(),
                String::from_utf8_lossy(h.value).trim().to_string(),
            )
        })
        .collect();
    if headers.iter().any(|(n, _)| n == "transfer-encoding") {
        return Err(RequestError::Malformed(
            "chunked bodies are not accepted; send Content-Length".into(),
        ));
    }
    if headers
        .iter()
        .filter(|(n, _)| n == "content-length")
        .count()
        > 1
    {
        // Two lengths let a proxy and this server read different bodies (smuggling).
        return Err(RequestError::Malformed(
            "more than one Content-Length header".into(),
        ));
    }
    let content_length = match headers.iter().find(|(n, _)| n == "content-length") {
        None => 0,
        Some((_, v)) => v
            .parse::<u64>()
            .map_err(|_| RequestError::Malformed(format!("Content-Length `{v}`")))?,
    };
    if content_length > MAX_BODY_BYTES as u64 {
        return Err(RequestError::BodyTooLarge(content_length));
    }
    let request = Request {
        method,
        head_only,
        path,
        headers,
        body: Vec::new(),
    };
    Ok(Some((request, head_len, content_length)))
}

/// Reads one request from `stream` (whose read timeout bounds a stalled peer).
pub(crate) fn read_request(stream: &mut impl Read) -> Result<Request, RequestError> {
    let mut buf = Vec::with_capacity(1024);
    let mut chunk = [0u8; 1024];
    loop {
        let n = stream
            .read(&mut chunk)
            .map_err(|_| RequestError::Truncated)?;
        if n == 0 {
            return Err(RequestError::Truncated);
        }
        buf.extend_from_slice(&chunk[..n]);
        if let Some((mut request, head_len, content_length)) = parse_head(&buf)? {
            let body_len = content_length as usize;
            let mut body = buf[head_len..].to_vec();
            if body.len() > body_len {
                body.truncate(body_len);
            }
            while body.len() < body_len {
                let n = stream
                    .read(&mut chunk)
                    .map_err(|_| RequestError::Truncated)?;
                if n == 0 {
                    return Err(RequestError::Truncated);
                }
                let take = n.min(body_len - body.len());
                body.extend_from_slice(&chunk[..take]);
            }
            request.body = body;
            return Ok(request);
        }
    }
}

/// Every status the server sends (a test checks each has its own reason phrase).
#[cfg(test)]
const SENT_STATUSES: [u16; 12] = [200, 204, 400, 403, 404, 405, 413, 421, 431, 500, 503, 504];

/// The reason phrase of the statuses the server sends.
fn reason(status: u16) -> &'static str {
    match status {
        200 => "OK",
        204 => "No Content",
        400 => "Bad Request",
        403 => "Forbidden",
        404 => "Not Found",
        405 => "Method Not Allowed",
        413 => "Content Too Large",
        421 => "Misdirected Request",
        431 => "Request Header Fields Too Large",
        500 => "Internal Server Error",
        503 => "Service Unavailable",
        504 => "Gateway Timeout",
        _ => "Error",
    }
}

/// A response: status, content type, extra headers and body.
#[derive(Debug, Clone)]
pub(crate) struct Response {
    /// HTTP status.
    pub(crate) status: u16,
    /// `Content-Type`.
    pub(crate) content_type: &'static str,
    /// Headers besides the standard ones.
    pub(crate) headers: Vec<(&'static str, String)>,
    /// The body.
    pub(crate) body: std::borrow::Cow<'static, [u8]>,
}

impl Response {
    /// A response of `status` with `body` of `content_type`.
    pub(crate) fn new(
        status: u16,
        content_type: &'static str,
        body: impl Into<std::borrow::Cow<'static, [u8]>>,
    ) -> Self {
        Self {
            status,
            content_type,
            headers: Vec::new(),
            body: body.into(),
        }
    }

    /// A JSON response.
    pub(crate) fn json(status: u16, value: &serde_json::Value) -> Self {
        Self::new(status, "application/json", value.to_string().into_bytes())
    }

    /// A JSON error `{"error": message}`.
    pub(crate) fn error(status: u16, message: &str) -> Self {
        Self::json(status, &serde_json::json!({ "error": message }))
    }

    /// Adds a header.
    pub(crate) fn with_header(mut self, name: &'static str, value: String) -> Self {
        self.headers.push((name, value));
        self
    }

    /// Writes the response (without the body when `head_only`).
    pub(crate) fn write_to(&self, out: &mut impl Write, head_only: bool) -> std::io::Result<()> {
        let mut head = format!(
            "HTTP/1.1 {} {}\r\nContent-Type: {}\r\nContent-Length: {}\r\nConnection: close\r\nCache-Control: no-store\r\nX-Content-Type-Options: nosniff\r\nReferrer-Policy: no-referrer\r\n",
            self.status,
            reason(self.status),
            self.content_type,
            self.body.len()
        );
        for (name, value) in &self.headers {
            head.push_str(&format!("{name}: {value}\r\n"));
        }
        head.push_str("\r\n");
        out.write_all(head.as_bytes())?;
        if !head_only {
            out.write_all(&self.body)?;
        }
        out.flush()
    }
}

/// The head of a Server-Sent Events stream (`text/event-stream`, no length).
pub(crate) fn event_stream_head() -> &'static [u8] {
    b"HTTP/1.1 200 OK\r\nContent-Type: text/event-stream\r\nCache-Control: no-store\r\nConnection: close\r\nX-Content-Type-Options: nosniff\r\nX-Accel-Buffering: no\r\n\r\n"
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn two_content_lengths_are_refused_and_every_status_has_its_reason() {
        let twice =
            parse("POST /command HTTP/1.1\r\nContent-Length: 2\r\nContent-Length: 20\r\n\r\n{}")
                .unwrap_err();
        assert_eq!(twice.status(), 400);
        assert!(
            twice.to_string().contains("more than one Content-Length"),
            "{twice}"
        );
        // The same length twice is refused too: no header may be read two ways.
        let same =
            parse("POST /command HTTP/1.1\r\nContent-Length: 2\r\ncontent-length: 2\r\n\r\n{}");
        assert_eq!(same.unwrap_err().status(), 400);
        for status in SENT_STATUSES {
            assert_ne!(reason(status), "Error", "{status}");
        }
        assert_eq!(reason(500), "Internal Server Error");
    }

    fn parse(text: &str) -> Result<Request, RequestError> {
        read_request(&mut text.as_bytes())
    }

    #[test]
    fn a_request_with_a_body_is_read_to_its_length() {
        let r = parse("POST /command?x=1 HTTP/1.1\r\nHost: 127.0.0.1:8080\r\nContent-Length: 20\r\nX-Pinpoint-Token: ab\r\n\r\n{\"command\":\"commit\"}trailing").unwrap();
        assert_eq!(r.method, Method::Post);
        assert_eq!(r.path, "/command");
        assert_eq!(r.header("host"), Some("127.0.0.1:8080"));
        assert_eq!(r.header("x-pinpoint-token"), Some("ab"));
        assert_eq!(r.body, b"{\"command\":\"commit\"}");
    }

    #[test]
    fn oversized_and_malformed_requests_get_their_status() {
        let long_header = format!(
            "GET / HTTP/1.1\r\nX: {}\r\n\r\n",
            "a".repeat(MAX_HEAD_BYTES)
        );
        assert_eq!(parse(&long_header).unwrap_err().status(), 431);
        let many = format!(
            "GET / HTTP/1.1\r\n{}\r\n",
            "A: b\r\n".repeat(MAX_HEADERS + 1)
        );
        assert_eq!(parse(&many).unwrap_err().status(), 431);
        let big_body = "POST /command HTTP/1.1\r\nContent-Length: 1025\r\n\r\n";
        assert_eq!(
            parse(big_body).unwrap_err(),
            RequestError::BodyTooLarge(1025)
        );
        assert_eq!(
            parse("DELETE / HTTP/1.1\r\n\r\n").unwrap_err().status(),
            405
        );
        assert_eq!(
            parse("GET / HTTP/1.1\r\nHost\r\n\r\n")
                .unwrap_err()
                .status(),
            400
        );
        assert_eq!(
            parse("POST / HTTP/1.1\r\nTransfer-Encoding: chunked\r\n\r\n")
                .unwrap_err()
                .status(),
            400
        );
        assert_eq!(
            parse("GET / HTTP/1.1\r\nHost: x\r\n").unwrap_err(),
            RequestError::Truncated
        );
        assert_eq!(
            parse("POST / HTTP/1.1\r\nContent-Length: 10\r\n\r\nabc").unwrap_err(),
            RequestError::Truncated
        );
    }

    #[test]
    fn a_response_states_its_length_and_closes() {
        let mut out = Vec::new();
        Response::new(404, "text/plain", b"gone".as_slice())
            .write_to(&mut out, false)
            .unwrap();
        let text = String::from_utf8(out).unwrap();
        assert!(text.starts_with("HTTP/1.1 404 Not Found\r\n"), "{text}");
        assert!(text.contains("Content-Length: 4\r\n") && text.contains("Connection: close\r\n"));
        assert!(text.ends_with("\r\n\r\ngone"));
    }
}
