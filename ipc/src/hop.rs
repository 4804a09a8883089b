//! The floor of every process hop: one `PenSample` published by one process and received by
//! another, woken by an event. [`echo`] answers pings on `<prefix>/ping` with pongs on
//! `<prefix>/pong`, stamping its receive time; [`measure`] sends pings one at a time and
//! returns the one-way times. The clock is passed in (CLOCK_MONOTONIC, ns, the same in both
//! processes), so the one-way time is the echo's receive stamp minus the publish stamp.

use crate::{termination_requested, Inbox, Ipc, IpcError, Outbox};
use iceoryx2::prelude::*;
use shm_types::PenSample;
use std::time::Duration;

/// The ping service under `prefix`.
pub fn ping_service(prefix: &str) -> String {
    format!("{prefix}/ping")
}

/// The pong service under `prefix`.
pub fn pong_service(prefix: &str) -> String {
    format!("{prefix}/pong")
}

/// Echoes every ping to the pong service, with `t_receive_ns` set by `now_ns`, until the
/// node is asked to terminate (SIGINT/SIGTERM).
pub fn echo(node: &Node<Ipc>, prefix: &str, now_ns: fn() -> u64) -> Result<(), IpcError> {
    let ping = Inbox::<PenSample>::open(node, &ping_service(prefix))?;
    let pong = Outbox::<PenSample>::open(node, &pong_service(prefix))?;
    while !termination_requested(node) {
        let _ = ping.listener.timed_wait(|_| {}, Duration::from_millis(100));
        while let Some(mut sample) = ping.receive()? {
            sample.t_receive_ns = now_ns();
            pong.send(&sample)?;
        }
    }
    Ok(())
}

/// One-way hop times of a ping-pong run.
#[derive(Debug, Clone, PartialEq)]
pub struct HopTimes {
    /// One-way publish → receive time of each answered ping (ns), in order.
    pub one_way_ns: Vec<u64>,
    /// Pings that got no answer within the timeout.
    pub unanswered: u64,
}

/// Sends `count` pings to an [`echo`] peer under `prefix`, each after the previous one's
/// answer (or `timeout`), after waiting up to `timeout` for the peer to subscribe.
pub fn measure(
    node: &Node<Ipc>,
    prefix: &str,
    count: usize,
    timeout: Duration,
    now_ns: fn() -> u64,
) -> Result<HopTimes, IpcError> {
    let ping_name = ping_service(prefix);
    let ping = Outbox::<PenSample>::open(node, &ping_name)?;
    let pong = Inbox::<PenSample>::open(node, &pong_service(prefix))?;
    let deadline = now_ns() + timeout.as_nanos() as u64;
    while crate::subscriber_count::<PenSample>(node, &ping_name)? == 0 && now_ns() < deadline {
        std::thread::sleep(Duration::from_millis(5));
    }
    let mut times = HopTimes {
        one_way_ns: Vec::with_capacity(count),
        unanswered: 0,
    };
    for seq in 0..count as u64 {
        let sent_ns = now_ns();
        ping.send(&PenSample {
            seq,
            t_publish_ns: sent_ns,
            ..PenSample::default()
        })?;
        let answered = loop {
            if let Some(echo) = pong.receive()? {
                if echo.seq == seq {
                    break Some(echo.t_receive_ns.saturating_sub(echo.t_publish_ns));
                }
                continue;
            }
            if now_ns().saturating_sub(sent_ns) > timeout.as_nanos() as u64 {
                break None;
            }
            let _ = pong.listener.timed_wait(|_| {}, Duration::from_millis(10));
        };
        match answered {
            Some(ns) => times.one_way_ns.push(ns),
            None => times.unanswered += 1,
        }
    }
    Ok(times)
}
