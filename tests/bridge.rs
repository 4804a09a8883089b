//! `pinpoint bridge` with real processes: a selector, a driver on a pty, a watcher and the
//! bridge, and as the ROS 2 side the Python zenoh client with an independent CDR decoder
//! (`tools/ros2_zenoh_peer.py`: eclipse-zenoh and pycdr2 from tools/requirements.txt).

mod common;

use common::{bundled_store, library_count, temp_dir, unique_prefix, Player, Proc};
use drivers::{monotonic_ns, Pty};
use pinpoint::children::wait_until_connected;
use serde_json::Value;
use std::io::{BufRead, BufReader};
use std::process::{Command, Stdio};
use std::sync::{Arc, Mutex};

const PEER: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../tools/ros2_zenoh_peer.py");

/// One pipeline at a time: each test runs five or six processes and measures latency, and
/// on two cores a neighbour's start-up (the demo computes its store) would be measured too.
static ONE_PIPELINE_AT_A_TIME: Mutex<()> = Mutex::new(());

/// Whether Python has the peer's modules; records the skip when not.
fn peer_available(test: &str) -> bool {
    let ok = Command::new("python3")
        .args(["-c", "import zenoh, pycdr2"])
        .stderr(Stdio::null())
        .status()
        .is_ok_and(|s| s.success());
    if !ok {
        common::skip::record(
            test,
            "python3 lacks eclipse-zenoh or pycdr2 (pip install -r tools/requirements.txt; .ci/run does)",
        );
    }
    ok
}

/// A free loopback TCP port.
fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port()
}

/// Runs the peer (optionally inside network namespace `netns`) and returns its messages.
fn peer(netns: Option<&str>, args: &[&str]) -> Vec<Value> {
    let mut command = match netns {
        Some(ns) => {
            let mut c = Command::new("ip");
            c.args(["netns", "exec", ns, "python3", PEER]);
            c
        }
        None => {
            let mut c = Command::new("python3");
            c.arg(PEER);
            c
        }
    };
    let out = command.args(args).output().unwrap();
    assert!(
        out.status.success(),
        "peer failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout)
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect()
}

fn of_key<'a>(messages: &'a [Value], key: &'a str) -> impl Iterator<Item = &'a Value> + 'a {
    messages.iter().filter(move |m| m["key"] == key)
}

/// Unix time minus monotonic time now (ns), to compare the bridge's stamps.
fn unix_minus_monotonic_ns() -> i128 {
    let unix = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .unwrap()
        .as_nanos() as i128;
    unix - i128::from(monotonic_ns())
}

fn stamp_ns(msg: &Value) -> i128 {
    let stamp = &msg["header"]["stamp"];
    i128::from(stamp["sec"].as_i64().unwrap()) * 1_000_000_000
        + i128::from(stamp["nanosec"].as_i64().unwrap())
}

fn xyz(v: &Value) -> [f64; 3] {
    [
        v["x"].as_f64().unwrap(),
        v["y"].as_f64().unwrap(),
        v["z"].as_f64().unwrap(),
    ]
}

fn xyzw(v: &Value) -> [f64; 4] {
    [
        v["x"].as_f64().unwrap(),
        v["y"].as_f64().unwrap(),
        v["z"].as_f64().unwrap(),
        v["w"].as_f64().unwrap(),
    ]
}

fn f64s<const N: usize>(v: &Value) -> [f64; N] {
    std::array::from_fn(|i| v[i].as_f64().unwrap())
}

/// The JSON lines of a child's standard output, collected on a thread.
fn collect_json(out: std::process::ChildStdout) -> Arc<Mutex<Vec<Value>>> {
    let lines = Arc::new(Mutex::new(Vec::new()));
    let sink = lines.clone();
    std::thread::spawn(move || {
        for line in BufReader::new(out).lines().map_while(Result::ok) {
            if let Ok(v) = serde_json::from_str::<Value>(&line) {
                sink.lock().unwrap().push(v);
            }
        }
    });
    lines
}

/// The watcher's previews, read on a thread.
fn watch(prefix: &str) -> (Proc, Arc<Mutex<Vec<Value>>>) {
    let mut watcher = Proc::start(prefix, &["watch", "--json"]);
    let previews = collect_json(watcher.child.stdout.take().unwrap());
    (watcher, previews)
}

/// The peer's grasps once the watcher has printed past them (it prints a little after the
/// peer receives), with the clocks' offset then.
fn wait_for_watcher(previews: &Mutex<Vec<Value>>) -> i128 {
    let offset = unix_minus_monotonic_ns();
    let printed = previews.lock().unwrap().len();
    common::wait_for("the watcher prints on", || {
        previews.lock().unwrap().len() > printed + 60
    });
    offset
}

/// Checks that every grasp message is a preview the watcher got (same pose in the robot
/// frame, bit for bit, stamped with its light time on the wall clock within 2 ms) and
/// returns the latency from light to the peer's receipt of each (ms).
fn matched_latencies_ms(grasps: &[&Value], watched: &[Value], offset: i128) -> Vec<f64> {
    let mut latencies_ms = Vec::with_capacity(grasps.len());
    for g in grasps {
        let msg = &g["msg"];
        assert_eq!(msg["header"]["frame_id"], "robot");
        let position = xyz(&msg["pose"]["position"]);
        let orientation = xyzw(&msg["pose"]["orientation"]);
        let stamp = stamp_ns(msg);
        let twin = watched.iter().find(|p| {
            !p["best"].is_null()
                && f64s::<3>(&p["best"]["position_in_robot"]) == position
                && (i128::from(p["t_sample_ns"].as_u64().unwrap()) + offset - stamp).abs()
                    < 2_000_000
        });
        let twin = twin.unwrap_or_else(|| {
            panic!("no preview the watcher got is the grasp at {position:?}, stamp {stamp}")
        });
        assert_eq!(
            f64s::<4>(&twin["best"]["quaternion_robot_from_grasp"]),
            orientation
        );
        latencies_ms
            .push((i128::from(g["t_receive_unix_ns"].as_i64().unwrap()) - stamp) as f64 / 1e6);
    }
    latencies_ms
}

/// The p50 of `values` (sorted here).
fn median(values: &mut [f64]) -> f64 {
    values.sort_by(f64::total_cmp);
    values[values.len() / 2]
}

#[test]
fn a_demo_with_the_bridge_publishes_what_its_watcher_prints() {
    let _alone = ONE_PIPELINE_AT_A_TIME.lock();
    if !peer_available("bridge::a_demo_with_the_bridge_publishes_what_its_watcher_prints") {
        return;
    }
    let prefix = unique_prefix("bridgedemo");
    let endpoint = format!("tcp/127.0.0.1:{}", free_port());
    let mut demo = Proc::start(
        &prefix,
        &["demo", "--bridge", &endpoint, "--json", "--seconds", "600"],
    );
    let previews = collect_json(demo.child.stdout.take().unwrap());
    common::wait_for_long("the demo's watcher prints previews", || {
        previews.lock().unwrap().len() > 10
    });
    let got = peer(
        None,
        &[
            "--connect",
            &endpoint,
            "--key",
            "pinpoint/grasp",
            "--count",
            "200",
            "--seconds",
            "30",
        ],
    );
    let offset = wait_for_watcher(&previews);
    let grasps: Vec<&Value> = of_key(&got, "pinpoint/grasp").collect();
    assert_eq!(grasps.len(), 200);
    let mut peer_ms = matched_latencies_ms(&grasps, &previews.lock().unwrap(), offset);
    let mut shm_ms: Vec<f64> = previews
        .lock()
        .unwrap()
        .iter()
        .map(|p| p["latency_us"].as_f64().unwrap() / 1e3)
        .collect();
    eprintln!(
        "demo: light → Python zenoh peer p50 {:.2} ms; light → watcher (shared memory) p50 {:.2} ms",
        median(&mut peer_ms),
        median(&mut shm_ms)
    );
    assert!(demo.terminate(), "the demo and its bridge stop cleanly");
}

#[test]
fn the_bridge_speaks_ros2_messages_to_a_python_zenoh_peer() {
    let _alone = ONE_PIPELINE_AT_A_TIME.lock();
    if !peer_available("bridge::the_bridge_speaks_ros2_messages_to_a_python_zenoh_peer") {
        return;
    }
    let prefix = unique_prefix("bridge");
    let dir = temp_dir("bridge");
    let store = bundled_store(&dir);
    let store_arg = store.to_str().unwrap().to_string();
    let library = dir.join("taught.grasps.json");
    let stations = dir.join("stations.yaml");
    std::fs::write(&stations, drivers::StationSet::demo().to_yaml()).unwrap();
    let stations_arg = stations.to_str().unwrap().to_string();
    let pty = Arc::new(Pty::open().unwrap());
    let serial = pty.slave_path().to_string_lossy().into_owned();
    let _selector = Proc::start(
        &prefix,
        &[
            "select",
            "--candidates",
            &store_arg,
            "--library",
            library.to_str().unwrap(),
        ],
    );
    let _driver = Proc::start(
        &prefix,
        &["driver", "--serial", &serial, "--stations", &stations_arg],
    );
    let (_watcher, previews) = watch(&prefix);
    let port = free_port();
    let endpoint = format!("tcp/127.0.0.1:{port}");
    let bridge_args = ["bridge", "--listen", &endpoint, "--stations", &stations_arg];
    let mut allowing: Vec<&str> = bridge_args.to_vec();
    allowing.push("--allow-commands");
    let mut bridge = Proc::start(&prefix, &allowing);
    wait_until_connected(&prefix, 3, 2).unwrap();
    let _player = Player::start(pty.clone());

    // Grasps and the static frames, compared with what the watcher got from shared memory.
    let got = peer(
        None,
        &[
            "--connect",
            &endpoint,
            "--key",
            "pinpoint/grasp",
            "--key",
            "pinpoint/tf_static",
            "--seconds",
            "5",
        ],
    );
    let offset = wait_for_watcher(&previews);
    let grasps: Vec<&Value> = of_key(&got, "pinpoint/grasp").collect();
    assert!(grasps.len() >= 100, "{} grasps in 5 s", grasps.len());
    let watched = previews.lock().unwrap().clone();
    let mut latencies_ms = matched_latencies_ms(&grasps, &watched, offset);
    latencies_ms.sort_by(f64::total_cmp);
    assert!(!latencies_ms.is_empty());
    eprintln!(
        "light → Python peer: p50 {:.2} ms, p99 {:.2} ms over {} grasps",
        latencies_ms[latencies_ms.len() / 2],
        latencies_ms[latencies_ms.len() * 99 / 100],
        latencies_ms.len()
    );
    assert!(
        latencies_ms.iter().all(|&l| (0.0..1000.0).contains(&l)),
        "{latencies_ms:?}"
    );

    let statics = of_key(&got, "pinpoint/tf_static")
        .next()
        .expect("tf_static arrives");
    let transforms = statics["msg"]["transforms"].as_array().unwrap();
    // The stations of the file the bridge was given, read by the project's own reader.
    let station_set = pinpoint::pen_input::load_stations(&stations_arg).unwrap();
    for station in &station_set.stations {
        let t = transforms
            .iter()
            .find(|t| t["child_frame_id"] == format!("station_{}", station.id))
            .unwrap_or_else(|| panic!("station_{} missing from {statics}", station.id));
        assert_eq!(t["header"]["frame_id"], "tracker");
        let v = station.tracker_from_station.translation.vector;
        let q = station.tracker_from_station.rotation.coords;
        let close = |a: &[f64], b: &[f64]| a.iter().zip(b).all(|(x, y)| (x - y).abs() < 1e-12);
        assert!(
            close(&xyz(&t["transform"]["translation"]), &[v.x, v.y, v.z]),
            "{t}"
        );
        assert!(
            close(
                &xyzw(&t["transform"]["rotation"]),
                &[q[0], q[1], q[2], q[3]]
            ),
            "{t}"
        );
    }
    let robot = transforms
        .iter()
        .find(|t| t["child_frame_id"] == "tracker")
        .unwrap();
    let v = pinpoint::cell::Cell::demo()
        .robot_from_tracker
        .translation
        .vector;
    assert_eq!(xyz(&robot["transform"]["translation"]), [v.x, v.y, v.z]);

    // A commit from the peer lands once and comes back as taught + taught_info.
    let got = peer(
        None,
        &[
            "--connect",
            &endpoint,
            "--key",
            "pinpoint/taught",
            "--key",
            "pinpoint/taught_info",
            "--command",
            "commit",
            "--count",
            "2",
            "--seconds",
            "20",
        ],
    );
    let taught = of_key(&got, "pinpoint/taught")
        .next()
        .expect("the commit comes back");
    let info: Value = serde_json::from_str(
        of_key(&got, "pinpoint/taught_info").next().unwrap()["msg"]["data"]
            .as_str()
            .unwrap(),
    )
    .unwrap();
    assert_eq!(info["library_index"], 0);
    assert_eq!(library_count(&library), 1);
    let entry = &serde_json::from_str::<Value>(&std::fs::read_to_string(&library).unwrap())
        .unwrap()["grasps"][0];
    assert_eq!(
        xyz(&taught["msg"]["pose"]["position"]),
        f64s::<3>(&entry["position_in_robot"])
    );
    assert_eq!(info["ugm"], entry["ugm"]);

    // Killing the bridge never stalls the selector: previews flow throughout.
    let before = previews.lock().unwrap().len();
    bridge.kill_hard();
    let killed = std::time::Instant::now();
    common::wait_for("previews flow while the bridge is dead", || {
        previews.lock().unwrap().len() >= before + 120
    });
    let gap = killed.elapsed();
    let latency_p99 = |window: &[Value]| {
        let mut l: Vec<f64> = window
            .iter()
            .map(|p| p["latency_us"].as_f64().unwrap())
            .collect();
        l.sort_by(f64::total_cmp);
        l[l.len() * 99 / 100]
    };
    let (with_bridge, without) = {
        let all = previews.lock().unwrap();
        (
            latency_p99(&all[before - 120..before]),
            latency_p99(&all[before..before + 120]),
        )
    };
    eprintln!(
        "120 previews without the bridge in {gap:?}; p99 {with_bridge:.0} µs with it, {without:.0} µs after its SIGKILL"
    );
    assert!(
        without <= 3.0 * with_bridge + 2000.0,
        "the selector stalled: p99 {without:.0} µs"
    );

    // Restarted without --allow-commands: it resumes, and refuses and counts commands.
    let _bridge = Proc::start(&prefix, &bridge_args);
    wait_until_connected(&prefix, 3, 2).unwrap();
    let got = peer(
        None,
        &[
            "--connect",
            &endpoint,
            "--key",
            "pinpoint/grasp",
            "--key",
            "pinpoint/health",
            "--command",
            "commit",
            "--command-times",
            "3",
            "--seconds",
            "4",
        ],
    );
    assert!(
        of_key(&got, "pinpoint/grasp").count() >= 50,
        "the restarted bridge publishes"
    );
    let refused = of_key(&got, "pinpoint/health")
        .filter_map(|h| serde_json::from_str::<Value>(h["msg"]["data"].as_str()?).ok())
        .map(|h| h["commands_refused"].as_u64().unwrap())
        .max()
        .expect("health arrives once a second");
    assert_eq!(refused, 3, "three commits refused and counted");
    assert_eq!(
        library_count(&library),
        1,
        "nothing committed without --allow-commands"
    );
}

/// Two network namespaces joined by a veth pair, removed when dropped.
struct Namespaces {
    names: [String; 2],
}

impl Namespaces {
    /// `a` (10.231.7.1/24) and `b` (10.231.7.2/24); `None` where the machine refuses.
    fn create(tag: &str) -> Option<Self> {
        let id = std::process::id() % 100_000;
        let names = [format!("pp{tag}a{id}"), format!("pp{tag}b{id}")];
        let made = Self { names };
        let (a, b) = (&made.names[0], &made.names[1]);
        let (veth_a, veth_b) = (format!("ppa{id}"), format!("ppb{id}"));
        let run = |args: &[&str]| {
            Command::new("ip")
                .args(args)
                .stderr(Stdio::null())
                .status()
                .is_ok_and(|s| s.success())
        };
        let ok = run(&["netns", "add", a])
            && run(&["netns", "add", b])
            && run(&[
                "link", "add", &veth_a, "type", "veth", "peer", "name", &veth_b,
            ])
            && run(&["link", "set", &veth_a, "netns", a])
            && run(&["link", "set", &veth_b, "netns", b])
            && [(a, &veth_a, "10.231.7.1/24"), (b, &veth_b, "10.231.7.2/24")]
                .iter()
                .all(|(ns, dev, addr)| {
                    run(&["-n", ns, "addr", "add", addr, "dev", dev])
                        && run(&["-n", ns, "link", "set", dev, "up"])
                        && run(&["-n", ns, "link", "set", "lo", "up"])
                });
        ok.then_some(made)
    }
}

impl Drop for Namespaces {
    fn drop(&mut self) {
        for name in &self.names {
            let _ = Command::new("ip").args(["netns", "del", name]).status();
        }
    }
}

#[test]
fn previews_cross_to_another_network_namespace() {
    let _alone = ONE_PIPELINE_AT_A_TIME.lock();
    let test = "bridge::previews_cross_to_another_network_namespace";
    if !peer_available(test) {
        return;
    }
    let Some(namespaces) = Namespaces::create("z") else {
        common::skip::record(test, "network namespaces cannot be made here (`ip netns add` and veth need root and iproute2)");
        return;
    };
    let prefix = unique_prefix("bridgens");
    let dir = temp_dir("bridgens");
    let store = bundled_store(&dir);
    let pty = Arc::new(Pty::open().unwrap());
    let serial = pty.slave_path().to_string_lossy().into_owned();
    let _selector = Proc::start(
        &prefix,
        &["select", "--candidates", store.to_str().unwrap()],
    );
    let _driver = Proc::start(&prefix, &["driver", "--serial", &serial]);
    // The bridge in namespace a, listening only on its end of the veth pair.
    let _bridge = Proc {
        child: Command::new("ip")
            .args(["netns", "exec", &namespaces.names[0]])
            .arg(common::exe())
            .args([
                "--prefix",
                &prefix,
                "bridge",
                "--listen",
                "tcp/10.231.7.1:7447",
            ])
            .env("RUST_LOG", "warn")
            .stdout(Stdio::null())
            .spawn()
            .unwrap(),
    };
    wait_until_connected(&prefix, 2, 1).unwrap();
    let _player = Player::start(pty.clone());
    // The peer in namespace b: its only route to the bridge is the veth pair.
    let got = peer(
        Some(&namespaces.names[1]),
        &[
            "--connect",
            "tcp/10.231.7.1:7447",
            "--key",
            "pinpoint/grasp",
            "--count",
            "60",
            "--seconds",
            "20",
        ],
    );
    let grasps: Vec<&Value> = of_key(&got, "pinpoint/grasp").collect();
    assert_eq!(grasps.len(), 60, "previews reach the other namespace");
    assert!(grasps
        .iter()
        .all(|g| g["msg"]["header"]["frame_id"] == "robot"));
}
