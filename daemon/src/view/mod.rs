//! `pinpoint view`: the operator's live 3-D view in a browser. One more subscriber on the
//! services ([`reader`]); an HTTP server on loopback ([`server`]) serves the embedded page,
//! the part once (`/part`), Server-Sent Events (`/events`) and the commands
//! (`POST /command`, with the run's token).

mod access;
mod assets;
mod board;
mod commands;
mod health;
mod http;
mod part_payload;
mod reader;
mod server;

use anyhow::{Context, Result};
use board::Board;
use grasp::{CandidateStore, Mesh};
use serde_json::json;
use std::net::{SocketAddr, TcpListener};
use std::sync::Arc;

/// What the view shows.
pub(crate) struct ViewSetup<'a> {
    /// The part's candidates.
    pub(crate) store: &'a CandidateStore,
    /// The part's mesh, when known.
    pub(crate) mesh: Option<&'a Mesh>,
    /// The taught grasps the library holds at the start (object frame).
    pub(crate) library: &'a [crate::library::TaughtEntry],
    /// Where to listen.
    pub(crate) listen: SocketAddr,
}

/// Serves the view of the services of `prefix` until SIGINT/SIGTERM. Prints one JSON line
/// on standard output when listening: `{"view": URL, "token": TOKEN, "listen": ADDR}`.
pub(crate) fn serve(prefix: &str, setup: &ViewSetup<'_>) -> Result<()> {
    let listener = TcpListener::bind(setup.listen)
        .with_context(|| format!("cannot listen on {} (--listen)", setup.listen))?;
    let addr = listener.local_addr()?;
    let token = access::Token::generate().context("cannot read /dev/urandom for the token")?;
    let nonce = access::random_hex(16).context("cannot read /dev/urandom")?;
    let board = Arc::new(Board::default());
    for (index, entry) in setup.library.iter().enumerate() {
        board.post_taught(&reader::taught_event(index, entry).to_string());
    }
    let part = part_payload::part_payload(setup.store, setup.mesh, part_payload::MAX_POINTS);
    let commands = commands::start(prefix)?;
    let site = Arc::new(server::Site::new(
        board.clone(),
        token.clone(),
        nonce,
        part.to_string().into_bytes(),
        addr,
        commands,
    ));
    let url = format!("http://{addr}/");
    std::thread::Builder::new()
        .name("view-accept".into())
        .spawn(move || server::accept_forever(listener, site))?;
    println!(
        "{}",
        json!({"view": url, "token": token.as_str(), "listen": addr.to_string()})
    );
    eprintln!(
        "view: open {url} in a browser (commands from elsewhere need the header X-Pinpoint-Token: {})",
        token.as_str()
    );
    let result = reader::read_services(prefix, &board);
    board.close();
    result
}
