//! The janitor: a background thread of a long-running process that removes, every so often,
//! the iceoryx2 resources of peers that died without cleaning up (a SIGKILLed selector, a
//! crashed viewer). A sweep costs about 8 ms of CPU on the 2-vCPU VM (BENCHMARKS.md), so it
//! runs on its own thread, with its own node, under `SCHED_IDLE`: the threads that read,
//! solve, re-score and publish never stop for it.

use crate::IpcError;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{mpsc, Arc};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// How often the janitor's thread looks at its stop flag.
const STOP_POLL: Duration = Duration::from_millis(50);

/// A running janitor thread; dropping it stops the thread and removes its node.
#[derive(Debug)]
pub struct Janitor {
    stop: Arc<AtomicBool>,
    thread: Option<JoinHandle<()>>,
}

impl Janitor {
    /// Starts a janitor whose node is named `<process>-janitor`, sweeping every `interval`.
    /// Fails when the thread or its node cannot be created.
    pub fn spawn(process: &str, interval: Duration) -> Result<Self, IpcError> {
        let stop = Arc::new(AtomicBool::new(false));
        let (ready_tx, ready_rx) = mpsc::sync_channel(1);
        let name = format!("{process}-janitor");
        let thread = {
            let (stop, node_name) = (stop.clone(), name.clone());
            std::thread::Builder::new()
                .name(name.chars().take(15).collect())
                .spawn(move || {
                    lower_priority();
                    let node = match crate::node(&node_name) {
                        Ok(node) => {
                            let _ = ready_tx.send(Ok(()));
                            node
                        }
                        Err(e) => {
                            let _ = ready_tx.send(Err(e));
                            return;
                        }
                    };
                    let mut last = Instant::now();
                    while !stop.load(Ordering::Relaxed) {
                        std::thread::sleep(STOP_POLL);
                        if last.elapsed() >= interval {
                            node.try_cleanup_dead_nodes();
                            last = Instant::now();
                        }
                    }
                })
                .map_err(|e| IpcError::Thread {
                    name: name.clone(),
                    reason: e.to_string(),
                })?
        };
        let janitor = Self {
            stop,
            thread: Some(thread),
        };
        match ready_rx.recv() {
            Ok(Ok(())) => Ok(janitor),
            Ok(Err(e)) => Err(e),
            Err(_) => Err(IpcError::Thread {
                name,
                reason: "the thread ended before its node was created".into(),
            }),
        }
    }
}

impl Drop for Janitor {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(thread) = self.thread.take() {
            let _ = thread.join();
        }
    }
}

/// Puts the calling thread under `SCHED_IDLE` (Linux), so it runs only when a core has
/// nothing else to do. Best effort: lowering one's own priority needs no privilege, and a
/// refusal leaves the thread at normal priority.
fn lower_priority() {
    #[cfg(target_os = "linux")]
    {
        let param = libc::sched_param { sched_priority: 0 };
        // SAFETY: `param` is a valid sched_param; pid 0 names the calling thread.
        unsafe {
            libc::sched_setscheduler(0, libc::SCHED_IDLE, &param);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The scheduling policy of the calling thread.
    fn policy() -> i32 {
        // SAFETY: no arguments but the calling thread's id 0.
        unsafe { libc::sched_getscheduler(0) }
    }

    #[test]
    fn the_janitor_runs_idle_and_stops_when_dropped() {
        let janitor =
            Janitor::spawn("pinpoint-test-janitor", Duration::from_millis(100)).expect("janitor");
        std::thread::sleep(Duration::from_millis(250));
        let started = Instant::now();
        drop(janitor);
        assert!(started.elapsed() < Duration::from_secs(2));
        // The policy is set on the janitor's thread only.
        assert_ne!(policy(), libc::SCHED_IDLE);
        let handle = std::thread::spawn(|| {
            lower_priority();
            policy()
        });
        assert_eq!(handle.join().unwrap(), libc::SCHED_IDLE);
    }
}
