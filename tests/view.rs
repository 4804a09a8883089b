//! `pinpoint view` with real processes: a selector and a driver on a pseudo-terminal fed by
//! the simulated pen, the view on loopback, and a plain HTTP client (this test) or
//! headless Chromium as its viewers.

mod common;
#[path = "view_common.rs"]
mod view_common;

use common::{bundled_store, library_count, temp_dir, unique_prefix, Player, Proc};
use drivers::Pty;
use pinpoint::children::wait_until_connected;
use std::io::BufReader;
use std::net::SocketAddr;
use std::sync::Arc;
use std::time::Instant;
use view_common::{get, post_command, send_raw, start_line, EventStream};

/// Starts `pinpoint view` with `args`; its process, address and token.
fn start_view(prefix: &str, args: &[&str]) -> (Proc, SocketAddr, String) {
    let mut all = vec!["view", "--listen", "127.0.0.1:0"];
    all.extend_from_slice(args);
    let mut view = Proc::start(prefix, &all);
    let mut out = BufReader::new(view.child.stdout.take().unwrap());
    let (addr, token) = start_line(&mut out);
    (view, addr, token)
}

/// The next `n` previews of `stream` and the rate they came at (per second).
fn previews_and_rate(stream: &mut EventStream, n: usize) -> (Vec<serde_json::Value>, f64) {
    let mut previews = Vec::with_capacity(n);
    let mut first = None;
    while previews.len() < n {
        let p = stream.next_of("preview").expect("the stream goes on");
        first.get_or_insert_with(Instant::now);
        previews.push(p);
    }
    let seconds = first.unwrap().elapsed().as_secs_f64();
    (previews, (n - 1) as f64 / seconds)
}

fn assert_ugm_is_the_metric(preview: &serde_json::Value) {
    let best = &preview["best"];
    if best.is_null() {
        return;
    }
    let (q, d, eps) = (
        best["quality"].as_f64().unwrap(),
        best["distance_m"].as_f64().unwrap(),
        0.05,
    );
    let ugm = (q * (1.0 - d / eps)).sqrt();
    assert!(
        (best["ugm"].as_f64().unwrap() - ugm).abs() < 1e-9,
        "UGM of {best}"
    );
}

#[test]
fn the_view_serves_the_part_live_previews_and_token_guarded_commands() {
    let prefix = unique_prefix("view");
    let dir = temp_dir("view");
    let store = bundled_store(&dir);
    let store_arg = store.to_str().unwrap().to_string();
    let obj = dir.join("test_block.obj");
    std::fs::write(&obj, pinpoint::parts::test_block_obj()).unwrap();
    let library = dir.join("taught.grasps.json");
    let library_arg = library.to_str().unwrap().to_string();
    let pty = Arc::new(Pty::open().unwrap());
    let serial = pty.slave_path().to_string_lossy().into_owned();
    let select_args = [
        "select",
        "--candidates",
        &store_arg,
        "--library",
        &library_arg,
    ];
    let mut selector = Proc::start(&prefix, &select_args);
    let _driver = Proc::start(&prefix, &["driver", "--serial", &serial]);
    let (_view, addr, token) = start_view(
        &prefix,
        &[
            "--candidates",
            &store_arg,
            "--mesh",
            obj.to_str().unwrap(),
            "--library",
            &library_arg,
        ],
    );
    wait_until_connected(&prefix, 2, 1).unwrap();
    let _player = Player::start(pty.clone());

    // The page embeds the token; the assets are the embedded files, byte for byte.
    let page = get(addr, "/");
    assert_eq!(page.status, 200);
    assert!(page.text().contains(&format!("content=\"{token}\"")));
    assert!(page
        .header("content-security-policy")
        .unwrap()
        .contains("default-src 'self'"));
    for (path, bytes) in [
        (
            "/assets/app.js",
            include_bytes!("../assets/view/app.js").as_slice(),
        ),
        (
            "/assets/style.css",
            include_bytes!("../assets/view/style.css"),
        ),
        (
            "/assets/three.module.min.js",
            include_bytes!("../assets/view/vendor/three/three.module.min.js"),
        ),
        (
            "/assets/OrbitControls.js",
            include_bytes!("../assets/view/vendor/three/OrbitControls.js"),
        ),
        (
            "/assets/three-LICENSE.txt",
            include_bytes!("../assets/view/vendor/three/LICENSE"),
        ),
    ] {
        let reply = get(addr, path);
        assert_eq!(
            (reply.status, reply.body.as_slice()),
            (200, bytes),
            "{path}"
        );
    }

    // The part: the mesh's triangles and the store's candidates, decoded independently.
    let part = get(addr, "/part").json();
    let mesh = grasp::Mesh::parse_obj(&pinpoint::parts::test_block_obj(), "block", 1.0).unwrap();
    let candidates = grasp::CandidateStore::read(&store).unwrap().candidates;
    assert_eq!(part["mesh"]["triangles"], mesh.triangles.len());
    let vertices = view_common::f32s(part["mesh"]["positions_f32"].as_str().unwrap());
    assert_eq!(vertices.len(), 3 * mesh.vertices.len());
    assert!((f64::from(vertices[4]) - mesh.vertices[1][1]).abs() < 1e-7);
    assert_eq!(part["candidates"]["total"], candidates.len());
    assert_eq!(part["candidates"]["shown"], candidates.len());
    let positions = view_common::f32s(part["candidates"]["positions_f32"].as_str().unwrap());
    let quality = view_common::f32s(part["candidates"]["quality_f32"].as_str().unwrap());
    let last = candidates.len() - 1;
    assert_eq!(positions[3 * last..], candidates.position[last]);
    assert_eq!(quality[last], candidates.quality[last]);

    // Live previews at the display rate, each with the UGM of its Q and d.
    let mut stream = EventStream::open(addr);
    assert_eq!(stream.status, 200);
    assert_eq!(stream.next().unwrap()["type"], "hello");
    let (previews, rate) = previews_and_rate(&mut stream, 100);
    assert!(rate >= 30.0, "{rate:.1} previews/s");
    previews.iter().for_each(assert_ugm_is_the_metric);
    let pen_seqs: Vec<u64> = previews
        .iter()
        .map(|p| p["pen_seq"].as_u64().unwrap())
        .collect();
    assert!(
        pen_seqs.windows(2).all(|w| w[1] > w[0]),
        "newest first, never twice"
    );
    // The pen's status is its last sample's, and the simulated deck, like the real one,
    // gives the odd degenerate or occluded sample: over three health reports (one a
    // second) every status is a tracked one and at least one is `ok`.
    let reports: Vec<serde_json::Value> =
        (0..3).map(|_| stream.next_of("health").unwrap()).collect();
    let tracked = [
        "ok",
        "degenerate",
        "occluded",
        "too few sensors",
        "diverged",
    ];
    assert!(
        reports
            .iter()
            .all(|h| tracked.iter().any(|t| h["pen"] == *t)),
        "{reports:?}"
    );
    assert!(reports.iter().any(|h| h["pen"] == "ok"), "{reports:?}");
    let health = &reports[2];
    assert!(
        health["stations"].as_array().unwrap().len() >= 2,
        "{health}"
    );
    assert!(
        health["pen_samples_per_s"].as_f64().unwrap() > 60.0,
        "{health}"
    );

    // A selector crash and restart: the same stream keeps delivering.
    selector.kill_hard();
    let _selector = Proc::start(&prefix, &select_args);
    let after = loop {
        let p = stream.next_of("preview").unwrap();
        if p["seq"].as_u64().unwrap() < previews.last().unwrap()["seq"].as_u64().unwrap() {
            break p;
        }
    };
    assert!(after["pen_seq"].as_u64().unwrap() > *pen_seqs.last().unwrap());
    let (_, rate) = previews_and_rate(&mut stream, 60);
    assert!(rate >= 30.0, "after the restart: {rate:.1} previews/s");
    loop {
        let p = stream.next_of("preview").unwrap();
        if !p["best"].is_null() {
            break;
        }
    }

    // Refused commands change nothing: no token, a wrong one, a foreign Origin.
    let good = ("X-Pinpoint-Token", token.as_str());
    for headers in [
        vec![],
        vec![("X-Pinpoint-Token", "0123456789abcdef0123456789abcdef")],
        vec![good, ("Origin", "http://evil.example")],
    ] {
        let reply = post_command(addr, "commit", &headers);
        assert_eq!(reply.status, 403, "{headers:?}: {}", reply.text());
    }
    assert_eq!(library_count(&library), 0);

    // A commit with the token lands in the library once, and on the stream.
    let own_origin = format!("http://{addr}");
    let reply = post_command(addr, "commit", &[good, ("Origin", &own_origin)]);
    assert_eq!(reply.status, 200, "{}", reply.text());
    let answer = reply.json();
    assert_eq!(
        (answer["status"].as_str(), answer["library_index"].as_u64()),
        (Some("stored"), Some(0))
    );
    assert_eq!(library_count(&library), 1);
    let taught = stream.next_of("taught").unwrap();
    assert_eq!(taught["library_index"], 0);
    assert_eq!(
        taught["position_in_object"],
        answer["grasp"]["position_in_object"]
    );
    let _ = previews_and_rate(&mut stream, 20);
    assert_eq!(library_count(&library), 1, "exactly once");

    // Next alternative: the previews say which grasp a commit would store.
    assert_eq!(post_command(addr, "next", &[good]).status, 200);
    let chosen = loop {
        let p = stream.next_of("preview").unwrap();
        if p["selected_alternative"] != 0 || p["alternatives"].as_array().unwrap().is_empty() {
            break p;
        }
    };
    if !chosen["alternatives"].as_array().unwrap().is_empty() {
        assert_eq!(chosen["selected_alternative"], 1);
    }
    assert_eq!(post_command(addr, "clear", &[good]).status, 200);
    assert_eq!(post_command(addr, "jump", &[good]).status, 400);

    // Nothing outside the embedded assets; no other host; no oversized request.
    for path in [
        "/assets/../Cargo.toml",
        "/../../../../etc/passwd",
        "/assets/%2e%2e/%2e%2e/Cargo.toml",
        "/assets//app.js",
        "/daemon/src/main.rs",
    ] {
        let reply = get(addr, path);
        assert_eq!(reply.status, 404, "{path}");
        assert!(!reply.text().contains("[workspace]") && !reply.text().contains("root:"));
    }
    let rebinding = send_raw(addr, b"GET / HTTP/1.1\r\nHost: evil.example:8080\r\n\r\n");
    assert_eq!(rebinding.status, 403);
    assert!(
        !rebinding.text().contains(&token),
        "a foreign Host never gets the token"
    );
    let long_head = format!(
        "GET / HTTP/1.1\r\nHost: {addr}\r\nX-Pad: {}\r\n\r\n",
        "a".repeat(9000)
    );
    assert_eq!(send_raw(addr, long_head.as_bytes()).status, 431);
    let big_body = format!("POST /command HTTP/1.1\r\nHost: {addr}\r\nX-Pinpoint-Token: {token}\r\nContent-Length: 100000\r\n\r\n{}", "x".repeat(2000));
    assert_eq!(send_raw(addr, big_body.as_bytes()).status, 413);
    assert_eq!(get(addr, "/command").status, 405);
    // HEAD of the event stream gets its head and the connection closes: no stream.
    let head = send_raw(
        addr,
        format!("HEAD /events HTTP/1.1\r\nHost: {addr}\r\n\r\n").as_bytes(),
    );
    assert_eq!(head.status, 200);
    assert_eq!(head.header("content-type"), Some("text/event-stream"));
    assert!(head.body.is_empty(), "{}", head.text());
    assert_eq!(
        send_raw(
            addr,
            format!("DELETE / HTTP/1.1\r\nHost: {addr}\r\n\r\n").as_bytes()
        )
        .status,
        405
    );
    assert_eq!(library_count(&library), 1);

    // Eight viewers at most: this one and seven more; the ninth gets 503 until one leaves.
    let mut others: Vec<EventStream> = (0..7).map(|_| EventStream::open(addr)).collect();
    assert!(others.iter().all(|s| s.status == 200));
    assert_eq!(EventStream::open(addr).status, 503);
    for other in &mut others {
        assert_eq!(other.next().unwrap()["type"], "hello");
        assert!(
            other.next_of("preview").is_some(),
            "every viewer gets previews"
        );
    }
    drop(others.pop());
    let again = (0..100)
        .map(|_| {
            std::thread::sleep(std::time::Duration::from_millis(20));
            EventStream::open(addr)
        })
        .find(|s| s.status == 200);
    assert!(again.is_some(), "a seat frees when a viewer leaves");
}

/// Chromium, where installed (`PINPOINT_CHROMIUM` names another binary).
fn chromium() -> Option<std::path::PathBuf> {
    if let Some(path) = std::env::var_os("PINPOINT_CHROMIUM") {
        return Some(path.into());
    }
    ["/usr/bin/chromium", "/usr/bin/chromium-browser"]
        .iter()
        .map(std::path::PathBuf::from)
        .find(|p| p.exists())
}

/// Runs headless Chromium on `url` with `action` (`--dump-dom` or `--screenshot=…`), with
/// every connection but loopback cut: no background networking, updates, sync or
/// extensions, and every host name but localhost resolved to nothing.
fn headless(
    chromium: &std::path::Path,
    profile: &std::path::Path,
    action: &str,
    url: &str,
) -> std::process::Output {
    std::process::Command::new(chromium)
        .args([
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--use-angle=swiftshader",
            "--enable-unsafe-swiftshader",
            "--disable-quic",
            "--no-first-run",
            "--no-default-browser-check",
            "--disable-background-networking",
            "--disable-component-update",
            "--disable-sync",
            "--disable-default-apps",
            "--disable-extensions",
            "--disable-breakpad",
            "--no-proxy-server",
            "--host-resolver-rules=MAP * ~NOTFOUND, EXCLUDE localhost, EXCLUDE 127.0.0.1",
            "--window-size=1400,850",
            "--virtual-time-budget=30000",
        ])
        .arg(format!("--user-data-dir={}", profile.display()))
        .arg(action)
        .arg(url)
        .output()
        .unwrap()
}

/// A demo that gets SIGTERM when the test ends early, so it stops its children (SIGKILL
/// would leave them running).
struct StoppedBySigterm(Proc);

impl Drop for StoppedBySigterm {
    fn drop(&mut self) {
        if self.0.is_running() {
            self.0.terminate();
        }
    }
}

/// The text of the element with `id` in a dumped DOM.
fn dom_text(dom: &str, id: &str) -> String {
    let key = format!("id=\"{id}\">");
    let start = dom
        .find(&key)
        .unwrap_or_else(|| panic!("#{id} missing from the page:\n{dom}"))
        + key.len();
    dom[start..].split('<').next().unwrap().to_string()
}

#[test]
fn headless_chromium_runs_the_page_of_a_running_demo() {
    use std::io::BufRead;
    let Some(chromium) = chromium() else {
        common::skip::record(
            "view::headless_chromium_runs_the_page_of_a_running_demo",
            "no Chromium (Debian package chromium; .ci/run installs it)",
        );
        return;
    };
    let prefix = unique_prefix("viewdemo");
    let dir = temp_dir("viewdemo");
    let mut demo = StoppedBySigterm(Proc::start(
        &prefix,
        &["demo", "--view", "127.0.0.1:0", "--seconds", "600"],
    ));
    let out = BufReader::new(demo.0.child.stdout.take().unwrap());
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        let mut lines = out.lines();
        let mut sent = false;
        for line in lines.by_ref().map_while(Result::ok) {
            let v: Option<serde_json::Value> = serde_json::from_str(&line).ok();
            if let Some(listen) = v.as_ref().and_then(|v| v["listen"].as_str()) {
                if !sent {
                    let _ = tx.send(listen.to_string());
                    sent = true;
                }
            }
        }
    });
    let addr: SocketAddr = rx
        .recv_timeout(5 * common::EVENT_TIMEOUT)
        .expect("the demo starts its view")
        .parse()
        .unwrap();
    let url = format!("http://{addr}/?stop_after=60");
    let profile = dir.join("profile");
    let run = headless(&chromium, &profile, "--dump-dom", &url);
    let dom = String::from_utf8_lossy(&run.stdout);
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    assert_eq!(dom_text(&dom, "script-state"), "running", "the module ran");
    assert_eq!(
        dom_text(&dom, "script-errors"),
        "0",
        "{}",
        dom_text(&dom, "errors")
    );
    let shown: u32 = dom_text(&dom, "previews-shown").parse().unwrap();
    assert_eq!(shown, 60, "previews received through /events");
    assert!(dom_text(&dom, "part-state").contains("24 triangles"));
    let number = |id: &str| -> f64 {
        dom_text(&dom, id)
            .parse()
            .unwrap_or_else(|_| panic!("#{id}: {}", dom_text(&dom, id)))
    };
    // The health shows a live pen: the status of its last sample (the simulated deck, like
    // the real one, gives the odd degenerate or occluded sample, so any tracked status) and
    // its rate (120 Hz, at least a quarter of it on a loaded machine).
    let pen = dom_text(&dom, "pen-status");
    assert!(
        [
            "ok",
            "degenerate",
            "occluded",
            "too few sensors",
            "diverged"
        ]
        .contains(&pen.as_str()),
        "pen status {pen}"
    );
    let rate = number("pen-rate");
    assert!(rate > 30.0, "{rate} pen samples/s");
    let (q, d_mm, ugm) = (
        number("best-quality"),
        number("best-distance"),
        number("best-ugm"),
    );
    assert!(
        (0.0..=1.0).contains(&q) && (0.0..50.0).contains(&d_mm),
        "Q {q}, d {d_mm} mm"
    );
    let expected = (q * (1.0 - d_mm / 50.0)).sqrt();
    assert!(
        (ugm - expected).abs() < 0.005,
        "UGM {ugm} against {expected:.4} from Q and d"
    );

    let shot = std::path::PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("view.png");
    let _ = std::fs::remove_file(&shot);
    let run = headless(
        &chromium,
        &profile,
        &format!("--screenshot={}", shot.display()),
        &url,
    );
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let png = std::fs::read(&shot).unwrap();
    assert!(
        png.starts_with(b"\x89PNG\r\n\x1a\n") && png.len() > 20_000,
        "{} bytes",
        png.len()
    );
    eprintln!("screenshot: {}", shot.display());
    assert!(demo.0.terminate(), "the demo stops cleanly");
}
