//! Wire and lighthouse decoding: deck UART frames ([`uart`]), the LFSR of LH2 offsets
//! ([`lfsr`]), frames → blocks → per-station rotor turns ([`lh2_assembler`]), offsets → plane
//! angles ([`lh2`], [`lh1`]), the stations' OOTX broadcast ([`ootx`]) and calibration
//! ([`calibration`]), the whole stream decoder ([`decoder`]) and light time → host time
//! ([`clock`]).

pub(crate) mod calibration;
pub(crate) mod clock;
pub(crate) mod decoder;
pub(crate) mod lfsr;
pub(crate) mod lh1;
pub(crate) mod lh2;
pub(crate) mod lh2_assembler;
pub(crate) mod ootx;
pub(crate) mod uart;
