//! The view's HTTP server: one thread accepts, one short-lived thread per connection
//! answers (at most [`MAX_CONNECTIONS`] at once), the event streams wait on the
//! [`Board`]. Routes: `/` the page, `/assets/*` its scripts, `/part` the part, `/events`
//! the live events, `POST /command` the operator's commands.

use super::access::{authorize_command, Hosts, Token};
use super::assets;
use super::board::{Board, Sent};
use super::commands::CommandRequests;
use super::http::{event_stream_head, read_request, Method, Request, Response};
use std::io::Write;
use std::net::{SocketAddr, TcpListener, TcpStream};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Arc;
use std::time::Duration;

/// Connections served at once (viewers' event streams included); the next gets 503.
pub(crate) const MAX_CONNECTIONS: usize = 32;
/// How long a peer may take to send its request, or to take a write, before it is dropped.
const PEER_TIMEOUT: Duration = Duration::from_secs(5);
/// A comment line keeps an idle event stream open through proxies this often.
const KEEPALIVE: Duration = Duration::from_secs(10);

/// Everything a connection needs, shared by all of them.
pub(crate) struct Site {
    /// The live events.
    pub(crate) board: Arc<Board>,
    /// This run's token.
    pub(crate) token: Token,
    /// The page with the token and nonce filled in.
    pub(crate) page: String,
    /// The nonce of the page's inline import map (its Content-Security-Policy allows it).
    pub(crate) nonce: String,
    /// The `/part` document.
    pub(crate) part_json: Vec<u8>,
    /// The `Host` names the server answers to.
    pub(crate) hosts: Hosts,
    /// The command thread's queue.
    pub(crate) commands: CommandRequests,
    active: AtomicUsize,
}

impl Site {
    /// A site bound to `addr`.
    pub(crate) fn new(
        board: Arc<Board>,
        token: Token,
        nonce: String,
        part_json: Vec<u8>,
        addr: SocketAddr,
        commands: CommandRequests,
    ) -> Self {
        let page = assets::page(token.as_str(), &nonce);
        Self {
            board,
            token,
            page,
            nonce,
            part_json,
            hosts: Hosts::for_listen(addr),
            commands,
            active: AtomicUsize::new(0),
        }
    }
}

/// Accepts connections on `listener` forever, each answered on its own thread.
pub(crate) fn accept_forever(listener: TcpListener, site: Arc<Site>) {
    for stream in listener.incoming() {
        let Ok(mut stream) = stream else { continue };
        let _ = stream.set_read_timeout(Some(PEER_TIMEOUT));
        let _ = stream.set_write_timeout(Some(PEER_TIMEOUT));
        if site.active.fetch_add(1, Ordering::SeqCst) >= MAX_CONNECTIONS {
            site.active.fetch_sub(1, Ordering::SeqCst);
            let _ = Response::error(503, "too many connections").write_to(&mut stream, false);
            continue;
        }
        let site_of_thread = site.clone();
        let spawned = std::thread::Builder::new()
            .name("view-connection".into())
            .spawn(move || {
                serve_connection(&mut stream, &site_of_thread);
                site_of_thread.active.fetch_sub(1, Ordering::SeqCst);
            });
        if spawned.is_err() {
            site.active.fetch_sub(1, Ordering::SeqCst);
        }
    }
}

fn serve_connection(stream: &mut TcpStream, site: &Site) {
    let request = match read_request(stream) {
        Ok(request) => request,
        Err(e) => {
            let _ = Response::error(e.status(), &e.to_string()).write_to(stream, false);
            return;
        }
    };
    if !site.hosts.accepts(request.header("host")) {
        let _ = Response::error(403, "this server answers only to its own address (Host)")
            .write_to(stream, request.head_only);
        return;
    }
    if request.method == Method::Get && request.path == "/events" {
        if request.head_only {
            // HEAD: the stream's head, and no stream.
            let _ = stream.write_all(event_stream_head());
        } else {
            stream_events(stream, site);
        }
        return;
    }
    let response = route(&request, site);
    let _ = response.write_to(stream, request.head_only);
}

/// The answer to every request but the event stream.
fn route(request: &Request, site: &Site) -> Response {
    match (request.method, request.path.as_str()) {
        (Method::Get, "/") => Response::new(200, "text/html; charset=utf-8", site.page.clone().into_bytes())
            .with_header(
                "Content-Security-Policy",
                format!("default-src 'self'; script-src 'self' 'nonce-{}'; style-src 'self'; img-src 'self' data:; connect-src 'self'; frame-ancestors 'none'; base-uri 'none'; form-action 'none'", site.nonce),
            ),
        (Method::Get, "/part") => Response::new(200, "application/json", site.part_json.clone()),
        (Method::Get, "/favicon.ico") => Response::new(204, "text/plain", Vec::new()),
        (Method::Post, "/command") => command(request, site),
        (Method::Get, "/command") => Response::error(405, "commands are sent with POST"),
        (Method::Get, path) => match assets::asset(path) {
            Some(asset) => Response::new(200, asset.content_type, asset.bytes),
            None => Response::error(404, "no such page"),
        },
        (Method::Post, _) => Response::error(405, "only /command takes POST"),
    }
}

/// `POST /command` with `{"command": "commit" | "clear" | "next"}`.
fn command(request: &Request, site: &Site) -> Response {
    if let Err(refusal) = authorize_command(request, &site.token) {
        return Response::error(403, refusal.message());
    }
    let body: serde_json::Value = match serde_json::from_slice(&request.body) {
        Ok(body) => body,
        Err(e) => return Response::error(400, &format!("the body is not JSON: {e}")),
    };
    let Some(kind) = body
        .get("command")
        .and_then(|c| c.as_str())
        .and_then(shm_types::CommandKind::from_word)
    else {
        return Response::error(400, "`command` must be \"commit\", \"clear\" or \"next\"");
    };
    let (status, answer) = site.commands.run(kind);
    Response::json(status, &answer)
}

/// `GET /events`: Server-Sent Events, one JSON object per message, until the viewer goes.
fn stream_events(stream: &mut TcpStream, site: &Site) {
    let Some(_seat) = site.board.take_seat() else {
        let _ = Response::error(
            503,
            &format!(
                "{} viewers are connected already",
                super::board::MAX_VIEWERS
            ),
        )
        .write_to(stream, false);
        return;
    };
    let hello = serde_json::json!({
        "type": "hello",
        "display_hz": 1.0 / super::reader::DISPLAY_PERIOD.as_secs_f64(),
        "max_viewers": super::board::MAX_VIEWERS,
    });
    let opening = format!("retry: 1000\n\ndata: {hello}\n\n");
    if stream.write_all(event_stream_head()).is_err()
        || stream.write_all(opening.as_bytes()).is_err()
    {
        return;
    }
    let _ = stream.set_nodelay(true);
    let mut sent = Sent::default();
    let mut lines = Vec::with_capacity(16);
    let mut out = String::with_capacity(8 * 1024);
    loop {
        lines.clear();
        if !site.board.wait_newer(&mut sent, KEEPALIVE, &mut lines) {
            return;
        }
        out.clear();
        if lines.is_empty() {
            out.push_str(": keepalive\n\n");
        }
        lines.iter().for_each(|line| out.push_str(line));
        if stream.write_all(out.as_bytes()).is_err() {
            return;
        }
    }
}
