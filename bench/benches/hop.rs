//! One `PenSample` publish → receive hop between two processes over iceoryx2, woken by
//! events (no polling). Measured as a ping-pong round trip with a peer process; one hop
//! is half of it. The one-way times the peer stamps are summarised on stderr as well.

use criterion::{criterion_group, criterion_main, Criterion};
use drivers::monotonic_ns;
use pinpoint_ipc::{self as ipc, Inbox, Outbox};
use shm_types::PenSample;
use std::process::Command;
use std::time::{Duration, Instant};

fn hop(c: &mut Criterion) {
    let prefix = format!("pinpoint-bench-hop-{}", std::process::id());
    let node = ipc::node("hop-bench").unwrap();
    let ping = Outbox::<PenSample>::open(&node, &ipc::hop::ping_service(&prefix)).unwrap();
    let pong = Inbox::<PenSample>::open(&node, &ipc::hop::pong_service(&prefix)).unwrap();
    let mut peer = Command::new(env!("CARGO_BIN_EXE_hop-peer"))
        .arg(&prefix)
        .spawn()
        .unwrap();
    while ipc::subscriber_count::<PenSample>(&node, &ipc::hop::ping_service(&prefix)).unwrap() == 0
    {
        std::thread::sleep(Duration::from_millis(10));
    }
    std::thread::sleep(Duration::from_millis(200));
    let mut one_way_ns = Vec::with_capacity(1 << 20);
    let round_trip = |seq: u64| {
        let sample = PenSample {
            seq,
            t_publish_ns: monotonic_ns(),
            ..PenSample::default()
        };
        ping.send(&sample).unwrap();
        loop {
            if let Some(echo) = pong.receive().unwrap() {
                if echo.seq == seq {
                    return echo.t_receive_ns - echo.t_publish_ns;
                }
            }
            let _ = pong.listener.timed_wait(|_| {}, Duration::from_millis(100));
        }
    };
    let mut seq = 0u64;
    c.bench_function("pen_sample_round_trip_two_processes", |b| {
        b.iter_custom(|iters| {
            let start = Instant::now();
            for _ in 0..iters {
                one_way_ns.push(round_trip(seq));
                seq += 1;
            }
            start.elapsed()
        })
    });
    one_way_ns.sort_unstable();
    let pick = |p: f64| {
        one_way_ns[((one_way_ns.len() as f64 * p) as usize).min(one_way_ns.len() - 1)] as f64 / 1e3
    };
    eprintln!(
        "one-way publish → receive (µs), {} samples: p50 {:.1}, p99 {:.1}, max {:.1}",
        one_way_ns.len(),
        pick(0.5),
        pick(0.99),
        pick(1.0)
    );
    let _ = peer.kill();
    let _ = peer.wait();
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(50).measurement_time(Duration::from_secs(5));
    targets = hop
}
criterion_main!(benches);
