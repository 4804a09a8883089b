//! Progress of the long offline commands on stderr: one line rewritten in place (`\r`)
//! when stderr is a terminal, nothing when it is a file or a pipe, so logs get the closing
//! summary and not hundreds of overwritten lines. (indicatif was weighed: the commands show
//! one counter each, and this is the part of it they need; see the README's decisions.)

use std::io::{IsTerminal, Write};

/// Whether stderr is a terminal, so that progress lines are shown.
fn shown() -> bool {
    std::io::stderr().is_terminal()
}

/// Replaces the progress line with `message` (terminal only).
pub(crate) fn line(message: &str) {
    if shown() {
        eprint!("\r{message:<72}");
        let _ = std::io::stderr().flush();
    }
}

/// A line that stays, printed below the progress line (always shown).
pub(crate) fn note(message: &str) {
    if shown() {
        eprintln!();
    }
    eprintln!("{message}");
}

/// Ends the progress with `message` in its place (always shown).
pub(crate) fn done(message: &str) {
    if shown() {
        eprintln!("\r{message:<72}");
    } else {
        eprintln!("{message}");
    }
}

/// Ends the progress line without a message (terminal only).
pub(crate) fn clear() {
    if shown() {
        eprintln!();
    }
}
