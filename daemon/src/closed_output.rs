//! A command whose output goes to a reader that stops early (`pinpoint grasps list … |
//! head`) ends as Unix filters do: quietly, by SIGPIPE, at the first write after the
//! reader has gone. Rust ignores SIGPIPE, so `println!` would instead panic with "failed
//! printing to stdout" and exit 101. The long-running services keep it ignored: they
//! write to sockets and to their viewers, and a peer that goes away is theirs to handle.

/// Restores the default action of SIGPIPE (end the process), for the commands that write
/// their result to stdout.
pub(crate) fn end_quietly_when_the_reader_goes() {
    use nix::sys::signal::{signal, SigHandler, Signal};
    // SAFETY: the default action is no handler at all; nothing runs in signal context.
    let _ = unsafe { signal(Signal::SIGPIPE, SigHandler::SigDfl) };
}
