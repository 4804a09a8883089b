//! Who may do what on the view's server: the `Host` a request names must be the server's
//! own (a page of another site that rebinds its name to loopback is refused), a command
//! needs the run's token and no foreign `Origin`.

use super::http::Request;
use std::net::SocketAddr;

/// The token of one view run: 128 random bits as 32 hex digits. The page embeds it and the
/// CLI prints it; a command without it is refused.
#[derive(Clone, PartialEq, Eq)]
pub(crate) struct Token(String);

impl std::fmt::Debug for Token {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("Token(…)")
    }
}

impl Token {
    /// A fresh token from the kernel's random source.
    pub(crate) fn generate() -> std::io::Result<Self> {
        Ok(Self(random_hex(16)?))
    }

    /// The token's text.
    pub(crate) fn as_str(&self) -> &str {
        &self.0
    }

    /// Whether `given` is the token, comparing every byte (no early exit).
    pub(crate) fn matches(&self, given: &str) -> bool {
        let (a, b) = (self.0.as_bytes(), given.as_bytes());
        a.len() == b.len() && a.iter().zip(b).fold(0u8, |acc, (x, y)| acc | (x ^ y)) == 0
    }
}

/// `bytes` random bytes from `/dev/urandom` as lower-case hex.
pub(crate) fn random_hex(bytes: usize) -> std::io::Result<String> {
    use std::io::Read;
    let mut raw = vec![0u8; bytes];
    std::fs::File::open("/dev/urandom")?.read_exact(&mut raw)?;
    Ok(raw.iter().map(|b| format!("{b:02x}")).collect())
}

/// The `Host` values the server answers to.
#[derive(Debug, Clone)]
pub(crate) struct Hosts {
    /// Accepted `Host` header values; empty accepts any (a non-loopback listen, where the
    /// machine's names are not known).
    allowed: Vec<String>,
}

impl Hosts {
    /// The names of a server bound to `addr`: on loopback the address itself and
    /// `localhost` at its port; any host on another address.
    pub(crate) fn for_listen(addr: SocketAddr) -> Self {
        let port = addr.port();
        let allowed = if addr.ip().is_loopback() {
            let mut names = vec![addr.to_string(), format!("localhost:{port}")];
            if addr.is_ipv4() {
                names.push(format!("[::1]:{port}"));
            }
            names
        } else {
            Vec::new()
        };
        Self { allowed }
    }

    /// Whether a request naming `host` is for this server.
    pub(crate) fn accepts(&self, host: Option<&str>) -> bool {
        match host {
            None => false,
            Some(host) => {
                self.allowed.is_empty() || self.allowed.iter().any(|a| a.eq_ignore_ascii_case(host))
            }
        }
    }
}

/// Why a command request is refused (each answered 403).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Refusal {
    /// No `X-Pinpoint-Token` (or `Authorization: Bearer`) header, or a wrong one.
    Token,
    /// An `Origin` other than the server's own.
    Origin,
}

impl Refusal {
    /// What the refusal says.
    pub(crate) fn message(self) -> &'static str {
        match self {
            Self::Token => "the run's token is missing or wrong: send it in X-Pinpoint-Token (the page does; `pinpoint view` prints it)",
            Self::Origin => "commands are only taken from the view's own page (foreign Origin)",
        }
    }
}

/// Whether `request` may send a command: the token, and an `Origin` (when a browser sends
/// one) that is `http://` + its accepted `Host`.
pub(crate) fn authorize_command(request: &Request, token: &Token) -> Result<(), Refusal> {
    if let Some(origin) = request.header("origin") {
        let own = request.header("host").map(|host| format!("http://{host}"));
        if own.as_deref() != Some(origin) {
            return Err(Refusal::Origin);
        }
    }
    let given = request.header("x-pinpoint-token").or_else(|| {
        request
            .header("authorization")
            .and_then(|v| v.strip_prefix("Bearer "))
    });
    match given {
        Some(given) if token.matches(given.trim()) => Ok(()),
        _ => Err(Refusal::Token),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::view::http::Method;

    fn request(headers: &[(&str, &str)]) -> Request {
        Request {
            method: Method::Post,
            head_only: false,
            path: "/command".into(),
            headers: headers
                .iter()
                .map(|(n, v)| (n.to_string(), v.to_string()))
                .collect(),
            body: Vec::new(),
        }
    }

    #[test]
    fn a_command_needs_the_token_and_the_own_origin() {
        let token = Token("00112233445566778899aabbccddeeff".into());
        let host = ("host", "127.0.0.1:8080");
        let good = ("x-pinpoint-token", "00112233445566778899aabbccddeeff");
        assert_eq!(authorize_command(&request(&[host, good]), &token), Ok(()));
        let bearer = ("authorization", "Bearer 00112233445566778899aabbccddeeff");
        assert_eq!(authorize_command(&request(&[host, bearer]), &token), Ok(()));
        let own = ("origin", "http://127.0.0.1:8080");
        assert_eq!(
            authorize_command(&request(&[host, own, good]), &token),
            Ok(())
        );
        assert_eq!(
            authorize_command(&request(&[host]), &token),
            Err(Refusal::Token)
        );
        let wrong = ("x-pinpoint-token", "00112233445566778899aabbccddeefe");
        assert_eq!(
            authorize_command(&request(&[host, wrong]), &token),
            Err(Refusal::Token)
        );
        let short = ("x-pinpoint-token", "0011");
        assert_eq!(
            authorize_command(&request(&[host, short]), &token),
            Err(Refusal::Token)
        );
        let foreign = ("origin", "http://evil.example");
        assert_eq!(
            authorize_command(&request(&[host, foreign, good]), &token),
            Err(Refusal::Origin)
        );
        let other_port = ("origin", "http://127.0.0.1:9090");
        assert_eq!(
            authorize_command(&request(&[host, other_port, good]), &token),
            Err(Refusal::Origin)
        );
    }

    #[test]
    fn a_loopback_server_answers_only_to_its_own_names() {
        let hosts = Hosts::for_listen("127.0.0.1:8080".parse().unwrap());
        assert!(hosts.accepts(Some("127.0.0.1:8080")));
        assert!(hosts.accepts(Some("LOCALHOST:8080")));
        assert!(!hosts.accepts(Some("evil.example:8080")), "DNS rebinding");
        assert!(!hosts.accepts(Some("127.0.0.1:9090")));
        assert!(!hosts.accepts(None));
        let open = Hosts::for_listen("0.0.0.0:8080".parse().unwrap());
        assert!(open.accepts(Some("cell-pc:8080")));
    }

    #[test]
    fn tokens_are_fresh_and_hex() {
        let (a, b) = (Token::generate().unwrap(), Token::generate().unwrap());
        assert_eq!(a.as_str().len(), 32);
        assert!(a.as_str().bytes().all(|c| c.is_ascii_hexdigit()));
        assert_ne!(a, b);
    }
}
