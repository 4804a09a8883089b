//! Byte sources, the thin I/O edge of the driver: a serial port (reconnecting), a recorded
//! byte file, and pseudo-terminals for tests and the demo.

use crate::lighthouse::clock::monotonic_ns;
use crossbeam_channel::{Sender, TrySendError};
use std::io::Read;
use std::os::fd::{AsFd, OwnedFd};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::time::Duration;

/// Bytes per chunk handed from the reader thread to the decoder thread.
pub(crate) const CHUNK_LEN: usize = 480;

/// Baud rate of the Lighthouse-deck UART (DESIGN §4).
pub const DECK_BAUD: u32 = 230_400;

/// A chunk of received bytes, passed by value so the channel allocates nothing per chunk.
#[derive(Debug, Clone, Copy)]
pub struct ByteChunk {
    /// Host time (ns, monotonic) at which the read returned.
    pub t_receive_ns: u64,
    /// Valid bytes in `bytes`.
    pub len: usize,
    /// The bytes.
    pub bytes: [u8; CHUNK_LEN],
}

impl ByteChunk {
    /// The valid bytes.
    pub fn as_slice(&self) -> &[u8] {
        &self.bytes[..self.len]
    }
}

/// What a byte source reports to the decoder thread.
// The chunk is held inline on purpose: boxing it would allocate per chunk.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone, Copy)]
pub enum SourceEvent {
    /// The device is open.
    Connected,
    /// Bytes arrived.
    Bytes(ByteChunk),
    /// The device is gone; the reader retries with backoff.
    Disconnected,
    /// The source has ended (end of a file, or stop requested).
    Ended,
}

/// Counters shared between the reader thread and whoever reports on it.
#[derive(Debug, Default)]
pub struct SourceCounters {
    /// Chunks dropped because the decoder thread lagged (channel full).
    pub chunks_dropped: AtomicU64,
    /// Successful (re)connections.
    pub connects: AtomicU64,
    /// Disconnections seen.
    pub disconnects: AtomicU64,
}

/// Serial port settings.
#[derive(Debug, Clone)]
pub struct SerialSettings {
    /// Device path, e.g. `/dev/ttyACM0` or a pty's `/dev/pts/N`.
    pub path: PathBuf,
    /// Baud rate (8N1).
    pub baud: u32,
}

/// Reads a serial port until `stop` is set, reopening it with backoff (100 ms doubling to
/// 2 s) whenever it cannot be opened or disappears. Never blocks on the consumer: a chunk
/// that does not fit in the channel is dropped and counted.
pub(crate) fn run_serial_reader(
    settings: &SerialSettings,
    tx: &Sender<SourceEvent>,
    stop: &AtomicBool,
    counters: &SourceCounters,
) {
    let mut backoff = Duration::from_millis(100);
    let mut reported_down = false;
    while !stop.load(Ordering::Relaxed) {
        let path = settings.path.to_string_lossy();
        let port = serialport::new(path.as_ref(), settings.baud)
            .timeout(Duration::from_millis(100))
            .open();
        let mut port = match port {
            Ok(port) => port,
            Err(error) => {
                if !reported_down {
                    tracing::warn!("cannot open {}: {error}; retrying", settings.path.display());
                    counters.disconnects.fetch_add(1, Ordering::Relaxed);
                    let _ = tx.try_send(SourceEvent::Disconnected);
                    reported_down = true;
                }
                std::thread::sleep(backoff);
                backoff = (backoff * 2).min(Duration::from_secs(2));
                continue;
            }
        };
        tracing::info!(
            "opened {} at {} baud",
            settings.path.display(),
            settings.baud
        );
        counters.connects.fetch_add(1, Ordering::Relaxed);
        let _ = tx.try_send(SourceEvent::Connected);
        backoff = Duration::from_millis(100);
        reported_down = false;
        let mut chunk = ByteChunk {
            t_receive_ns: 0,
            len: 0,
            bytes: [0; CHUNK_LEN],
        };
        while !stop.load(Ordering::Relaxed) {
            match port.read(&mut chunk.bytes) {
                // A timeout is an error; zero bytes means end of file: the device hung up.
                Ok(0) => {
                    tracing::warn!("{} hung up; reconnecting", settings.path.display());
                    counters.disconnects.fetch_add(1, Ordering::Relaxed);
                    let _ = tx.try_send(SourceEvent::Disconnected);
                    reported_down = true;
                    break;
                }
                Ok(n) => {
                    chunk.len = n;
                    chunk.t_receive_ns = monotonic_ns();
                    send_chunk(tx, chunk, counters);
                }
                Err(e)
                    if e.kind() == std::io::ErrorKind::TimedOut
                        || e.kind() == std::io::ErrorKind::Interrupted => {}
                Err(error) => {
                    tracing::warn!("{} failed: {error}; reconnecting", settings.path.display());
                    counters.disconnects.fetch_add(1, Ordering::Relaxed);
                    let _ = tx.try_send(SourceEvent::Disconnected);
                    reported_down = true;
                    break;
                }
            }
        }
    }
    let _ = tx.try_send(SourceEvent::Ended);
}

fn send_chunk(tx: &Sender<SourceEvent>, chunk: ByteChunk, counters: &SourceCounters) {
    match tx.try_send(SourceEvent::Bytes(chunk)) {
        Ok(()) => {}
        Err(TrySendError::Full(_)) => {
            counters.chunks_dropped.fetch_add(1, Ordering::Relaxed);
        }
        Err(TrySendError::Disconnected(_)) => {}
    }
}

/// Replays a recorded byte file. Without `pace`, as fast as the consumer takes it
/// (blocking send: a file has no real-time source to fall behind); with `pace`, at the pace
/// the deck's own timestamps say the bytes were recorded.
pub(crate) fn run_file_reader(
    path: &Path,
    pace: bool,
    tx: &Sender<SourceEvent>,
    stop: &AtomicBool,
) -> std::io::Result<()> {
    let mut file = std::fs::File::open(path)?;
    let _ = tx.send(SourceEvent::Connected);
    let mut chunk = ByteChunk {
        t_receive_ns: 0,
        len: 0,
        bytes: [0; CHUNK_LEN],
    };
    // Pacing reads a frame at a time and sleeps until its deck time.
    let read_len = if pace {
        crate::lighthouse::uart::FRAME_LEN
    } else {
        CHUNK_LEN
    };
    let mut pacer = Pacer::default();
    while !stop.load(Ordering::Relaxed) {
        let n = file.read(&mut chunk.bytes[..read_len])?;
        if n == 0 {
            break;
        }
        if pace {
            pacer.wait_for(&chunk.bytes[..n]);
        }
        chunk.len = n;
        chunk.t_receive_ns = monotonic_ns();
        if tx.send(SourceEvent::Bytes(chunk)).is_err() {
            break;
        }
    }
    let _ = tx.send(SourceEvent::Ended);
    Ok(())
}

/// Sleeps so that bytes are released at the pace of the deck timestamps they carry.
#[derive(Debug, Default)]
struct Pacer {
    decoder: crate::lighthouse::uart::UartDecoder,
    unwrapper: crate::lighthouse::clock::TimestampUnwrapper,
    start: Option<(u64, u64)>,
}

impl Pacer {
    fn wait_for(&mut self, bytes: &[u8]) {
        let mut last_ticks = None;
        for frame in self.decoder.feed(bytes) {
            last_ticks = Some(self.unwrapper.unwrap(frame.timestamp));
        }
        let Some(ticks) = last_ticks else { return };
        let now = monotonic_ns();
        let (t0_ticks, t0_host) = *self.start.get_or_insert((ticks, now));
        let due = t0_host + crate::lighthouse::clock::ticks_to_ns(ticks.saturating_sub(t0_ticks));
        if due > now {
            std::thread::sleep(Duration::from_nanos(due - now));
        }
    }
}

/// Where a reader thread takes its bytes from.
#[derive(Debug, Clone)]
pub enum ByteSource {
    /// A serial device, reopened with backoff.
    Serial(SerialSettings),
    /// A recorded byte file, as fast as possible or at its recorded pace.
    File {
        /// File path.
        path: PathBuf,
        /// Replay at the pace of the deck timestamps.
        pace: bool,
    },
}

/// Spawns the reader thread of `source`, feeding `tx` until `stop` is set or a file ends.
pub fn spawn_reader(
    source: ByteSource,
    tx: Sender<SourceEvent>,
    stop: std::sync::Arc<AtomicBool>,
    counters: std::sync::Arc<SourceCounters>,
) -> std::io::Result<std::thread::JoinHandle<()>> {
    std::thread::Builder::new()
        .name("deck-reader".into())
        .spawn(move || match source {
            ByteSource::Serial(settings) => run_serial_reader(&settings, &tx, &stop, &counters),
            ByteSource::File { path, pace } => {
                if let Err(e) = run_file_reader(&path, pace, &tx, &stop) {
                    tracing::error!("{}: {e}", path.display());
                }
            }
        })
}

/// A pseudo-terminal pair in raw mode: the master side is the "pen", the slave path is
/// what the driver opens as its serial device.
#[derive(Debug)]
pub struct Pty {
    master: OwnedFd,
    /// Held open so the pty does not hang up while the driver restarts.
    _slave: OwnedFd,
    slave_path: PathBuf,
}

/// Errors creating or writing a pseudo-terminal.
#[derive(Debug, thiserror::Error)]
pub enum PtyError {
    /// A system call failed.
    #[error("pseudo-terminal {what}: {source}")]
    Sys {
        /// What was attempted.
        what: &'static str,
        /// The OS error.
        source: nix::Error,
    },
}

impl Pty {
    /// Opens a new pty pair, raw mode on both sides, master non-blocking.
    pub fn open() -> Result<Self, PtyError> {
        use nix::fcntl::{fcntl, FcntlArg, OFlag};
        use nix::sys::termios::{cfmakeraw, tcgetattr, tcsetattr, SetArg};
        let sys = |what| move |source| PtyError::Sys { what, source };
        let pair = nix::pty::openpty(None, None).map_err(sys("openpty"))?;
        let slave_path = nix::unistd::ttyname(pair.slave.as_fd()).map_err(sys("ttyname"))?;
        for fd in [&pair.master, &pair.slave] {
            let mut attrs = tcgetattr(fd.as_fd()).map_err(sys("tcgetattr"))?;
            cfmakeraw(&mut attrs);
            tcsetattr(fd.as_fd(), SetArg::TCSANOW, &attrs).map_err(sys("tcsetattr"))?;
        }
        // Close-on-exec: a child process must not keep the pen's end open (an unplug would
        // then never reach the driver).
        for fd in [&pair.master, &pair.slave] {
            fcntl(
                fd.as_fd(),
                FcntlArg::F_SETFD(nix::fcntl::FdFlag::FD_CLOEXEC),
            )
            .map_err(sys("F_SETFD"))?;
        }
        let flags = fcntl(pair.master.as_fd(), FcntlArg::F_GETFL).map_err(sys("F_GETFL"))?;
        let flags = OFlag::from_bits_truncate(flags) | OFlag::O_NONBLOCK;
        fcntl(pair.master.as_fd(), FcntlArg::F_SETFL(flags)).map_err(sys("F_SETFL"))?;
        Ok(Self {
            master: pair.master,
            _slave: pair.slave,
            slave_path,
        })
    }

    /// Path of the slave device (`/dev/pts/N`).
    pub fn slave_path(&self) -> &Path {
        &self.slave_path
    }

    /// Writes as much of `bytes` as the pty buffer takes without blocking; returns the
    /// number of bytes written (the rest is dropped, like a UART overrun).
    pub fn write_nonblocking(&self, bytes: &[u8]) -> Result<usize, PtyError> {
        let mut written = 0;
        while written < bytes.len() {
            match nix::unistd::write(&self.master, &bytes[written..]) {
                Ok(n) => written += n,
                Err(nix::Error::EAGAIN) => break,
                Err(nix::Error::EINTR) => continue,
                Err(source) => {
                    return Err(PtyError::Sys {
                        what: "write",
                        source,
                    })
                }
            }
        }
        Ok(written)
    }
}
