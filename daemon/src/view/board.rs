//! What the view shows now, shared between the thread reading the services and the
//! viewers' connections: the latest preview and health as ready-made event lines, and every
//! taught grasp. The reader replaces an event under a short lock and wakes the viewers;
//! each viewer sends what is newer than what it sent. No viewer can slow the reader.

use std::sync::{Arc, Condvar, Mutex, MutexGuard};
use std::time::Duration;

/// Viewers (event streams) served at once; the next one gets 503.
pub(crate) const MAX_VIEWERS: usize = 8;

/// One event as the `data:` line of Server-Sent Events, with its counter.
#[derive(Debug, Clone, Default)]
pub(crate) struct Posted {
    /// +1 per new event of this kind; 0 before the first.
    pub(crate) seq: u64,
    /// `data: {json}\n\n`.
    pub(crate) line: Arc<str>,
}

#[derive(Debug, Default)]
struct Events {
    preview: Posted,
    health: Posted,
    /// Every taught grasp of the library and of this run, oldest first.
    taught: Vec<Arc<str>>,
    viewers: usize,
    closed: bool,
}

/// The shared board.
#[derive(Debug, Default)]
pub(crate) struct Board {
    events: Mutex<Events>,
    changed: Condvar,
}

/// What one viewer has sent so far.
#[derive(Debug, Default, Clone, Copy)]
pub(crate) struct Sent {
    preview: u64,
    health: u64,
    taught: usize,
}

/// A viewer's place on the board; leaving (drop) frees it.
pub(crate) struct Seat<'a> {
    board: &'a Board,
}

impl Drop for Seat<'_> {
    fn drop(&mut self) {
        self.board.lock().viewers -= 1;
    }
}

/// Formats `json` as one Server-Sent Events message.
pub(crate) fn event_line(json: &str) -> Arc<str> {
    Arc::from(format!("data: {json}\n\n"))
}

impl Board {
    fn lock(&self) -> MutexGuard<'_, Events> {
        // A viewer thread that panicked while holding the lock leaves valid data behind.
        self.events.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// Replaces the latest preview event.
    pub(crate) fn post_preview(&self, json: &str) {
        self.replace(json, |events| &mut events.preview);
    }

    /// Replaces the latest health event.
    pub(crate) fn post_health(&self, json: &str) {
        self.replace(json, |events| &mut events.health);
    }

    /// Replaces the event `slot` picks with `json`, one more in its count.
    fn replace(&self, json: &str, slot: impl FnOnce(&mut Events) -> &mut Posted) {
        let line = event_line(json);
        let mut events = self.lock();
        let posted = slot(&mut events);
        *posted = Posted {
            seq: posted.seq + 1,
            line,
        };
        drop(events);
        self.changed.notify_all();
    }

    /// Adds a taught grasp.
    pub(crate) fn post_taught(&self, json: &str) {
        let line = event_line(json);
        self.lock().taught.push(line);
        self.changed.notify_all();
    }

    /// Tells every viewer to finish (the server is stopping).
    pub(crate) fn close(&self) {
        self.lock().closed = true;
        self.changed.notify_all();
    }

    /// A seat for one more viewer, `None` when [`MAX_VIEWERS`] are served.
    pub(crate) fn take_seat(&self) -> Option<Seat<'_>> {
        let mut events = self.lock();
        if events.viewers >= MAX_VIEWERS {
            return None;
        }
        events.viewers += 1;
        Some(Seat { board: self })
    }

    /// Viewers served now.
    pub(crate) fn viewers(&self) -> usize {
        self.lock().viewers
    }

    /// Waits up to `timeout` for events newer than `sent` and appends their lines to `out`
    /// (taught grasps first, then health, then the preview); `false` once the board is
    /// closed.
    pub(crate) fn wait_newer(
        &self,
        sent: &mut Sent,
        timeout: Duration,
        out: &mut Vec<Arc<str>>,
    ) -> bool {
        let newer = |e: &Events| {
            e.closed
                || e.preview.seq > sent.preview
                || e.health.seq > sent.health
                || e.taught.len() > sent.taught
        };
        let events = self.lock();
        let (events, _) = self
            .changed
            .wait_timeout_while(events, timeout, |e| !newer(e))
            .unwrap_or_else(|e| e.into_inner());
        if events.closed {
            return false;
        }
        out.extend(events.taught[sent.taught..].iter().cloned());
        sent.taught = events.taught.len();
        if events.health.seq > sent.health {
            out.push(events.health.line.clone());
            sent.health = events.health.seq;
        }
        if events.preview.seq > sent.preview {
            out.push(events.preview.line.clone());
            sent.preview = events.preview.seq;
        }
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_viewer_gets_each_newer_event_once_and_the_latest_preview_only() {
        let board = Board::default();
        board.post_taught("{\"id\":0}");
        board.post_preview("{\"seq\":1}");
        board.post_preview("{\"seq\":2}");
        let mut sent = Sent::default();
        let mut out = Vec::new();
        assert!(board.wait_newer(&mut sent, Duration::ZERO, &mut out));
        let lines: Vec<&str> = out.iter().map(|l| &**l).collect();
        assert_eq!(lines, ["data: {\"id\":0}\n\n", "data: {\"seq\":2}\n\n"]);
        out.clear();
        assert!(board.wait_newer(&mut sent, Duration::from_millis(1), &mut out));
        assert!(out.is_empty(), "nothing newer");
        board.post_health("{\"type\":\"health\"}");
        assert!(board.wait_newer(&mut sent, Duration::ZERO, &mut out));
        assert_eq!(out.len(), 1);
        board.close();
        assert!(!board.wait_newer(&mut sent, Duration::from_secs(60), &mut out));
    }

    #[test]
    fn at_most_eight_viewers_hold_a_seat() {
        let board = Board::default();
        let seats: Vec<_> = (0..MAX_VIEWERS)
            .map(|_| board.take_seat().unwrap())
            .collect();
        assert!(board.take_seat().is_none());
        drop(seats);
        assert_eq!(board.viewers(), 0);
        assert!(board.take_seat().is_some());
    }
}
