//! Device I/O, the thin edges: the serial port reader and pseudo-terminals ([`serial`]).

pub(crate) mod serial;
