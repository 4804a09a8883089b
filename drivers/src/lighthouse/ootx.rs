//! OOTX: the slow data channel base stations broadcast their calibration on, one bit per
//! sync (LH1) or rotor turn (LH2).
//!
//! Frame: a preamble of 17 zeros and a one; then 16-bit words sent most significant bit
//! first, each followed by a stuffing bit 1 (so data never holds 17 zeros in a row). The
//! words carry, as bytes in memory order, the payload length (u16 little-endian), the
//! payload padded to an even length, and its CRC-32 (IEEE, little-endian).
//! The payload is the base-station info block ([`BaseStationInfo`]).

use crate::lighthouse::calibration::{StationCalibration, SweepCalibration};

/// Longest payload accepted (bytes); real blocks are 33 (LH1) and 43 (LH2).
pub(crate) const MAX_PAYLOAD: usize = 64;

/// Length of the LH1 info block (bytes).
pub(crate) const LH1_INFO_LEN: usize = 33;

/// Length of the LH2 info block (bytes).
pub(crate) const LH2_INFO_LEN: usize = 43;

/// Why a frame was rejected.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum OotxError {
    /// A stuffing bit was 0.
    #[error("OOTX framing error: stuffing bit was 0")]
    Stuffing,
    /// The announced length exceeds [`MAX_PAYLOAD`].
    #[error("OOTX payload length {0} exceeds {MAX_PAYLOAD} bytes")]
    Length(u16),
    /// The CRC does not match.
    #[error("OOTX CRC mismatch: received {received:#010x}, computed {computed:#010x}")]
    Crc {
        /// CRC in the frame.
        received: u32,
        /// CRC of the payload.
        computed: u32,
    },
}

/// A complete, CRC-checked payload.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct OotxPayload {
    len: usize,
    bytes: [u8; MAX_PAYLOAD],
}

impl OotxPayload {
    /// The payload bytes.
    pub fn as_slice(&self) -> &[u8] {
        &self.bytes[..self.len]
    }
}

/// Streaming OOTX decoder for one station; allocation-free.
#[derive(Debug, Clone)]
pub struct OotxDecoder {
    zeros: u32,
    synced: bool,
    bit_in_word: u32,
    word: u16,
    /// Bytes of length + payload + CRC received so far.
    buffer: [u8; MAX_PAYLOAD + 8],
    received: usize,
    needed: usize,
}

impl Default for OotxDecoder {
    fn default() -> Self {
        Self {
            zeros: 0,
            synced: false,
            bit_in_word: 0,
            word: 0,
            buffer: [0; MAX_PAYLOAD + 8],
            received: 0,
            needed: 2,
        }
    }
}

impl OotxDecoder {
    /// A decoder waiting for a preamble.
    pub fn new() -> Self {
        Self::default()
    }

    /// Feeds one bit; returns a frame (or why it failed) when one ends.
    pub fn push_bit(&mut self, bit: bool) -> Option<Result<OotxPayload, OotxError>> {
        if self.zeros >= 17 && bit {
            // Preamble found (a frame in progress is abandoned).
            *self = Self {
                synced: true,
                ..Self::default()
            };
            return None;
        }
        self.zeros = if bit { 0 } else { self.zeros + 1 };
        if !self.synced {
            return None;
        }
        if self.bit_in_word == 16 {
            self.bit_in_word = 0;
            if !bit {
                self.synced = false;
                return Some(Err(OotxError::Stuffing));
            }
            return None;
        }
        self.word = (self.word << 1) | u16::from(bit);
        self.bit_in_word += 1;
        if self.bit_in_word < 16 {
            return None;
        }
        let [hi, lo] = self.word.to_be_bytes();
        self.buffer[self.received] = hi;
        self.buffer[self.received + 1] = lo;
        self.received += 2;
        if self.received == 2 {
            let len = u16::from_le_bytes([self.buffer[0], self.buffer[1]]);
            if len as usize > MAX_PAYLOAD {
                self.synced = false;
                return Some(Err(OotxError::Length(len)));
            }
            self.needed = 2 + (len as usize).div_ceil(2) * 2 + 4;
            return None;
        }
        if self.received < self.needed {
            return None;
        }
        // Complete: the stuffing bit after the last CRC word is not needed.
        self.synced = false;
        let len = u16::from_le_bytes([self.buffer[0], self.buffer[1]]) as usize;
        let crc_at = self.needed - 4;
        let received = u32::from_le_bytes([
            self.buffer[crc_at],
            self.buffer[crc_at + 1],
            self.buffer[crc_at + 2],
            self.buffer[crc_at + 3],
        ]);
        let computed = crc32fast::hash(&self.buffer[2..2 + len]);
        if received != computed {
            return Some(Err(OotxError::Crc { received, computed }));
        }
        let mut payload = OotxPayload {
            len,
            bytes: [0; MAX_PAYLOAD],
        };
        payload.bytes[..len].copy_from_slice(&self.buffer[2..2 + len]);
        Some(Ok(payload))
    }
}

/// The bits of an OOTX frame carrying `payload` (preamble included), for simulators.
pub fn encode_frame(payload: &[u8]) -> Vec<bool> {
    let mut bytes = Vec::with_capacity(payload.len() + 8);
    bytes.extend_from_slice(&(payload.len() as u16).to_le_bytes());
    bytes.extend_from_slice(payload);
    if payload.len() % 2 == 1 {
        bytes.push(0);
    }
    bytes.extend_from_slice(&crc32fast::hash(payload).to_le_bytes());
    let mut bits = vec![false; 17];
    bits.push(true);
    for pair in bytes.chunks(2) {
        for byte in pair {
            bits.extend((0..8).rev().map(|i| byte >> i & 1 == 1));
        }
        bits.push(true);
    }
    bits
}

/// Converts an IEEE 754 half-precision value to f64.
pub(crate) fn f16_to_f64(bits: u16) -> f64 {
    let sign = if bits & 0x8000 != 0 { -1.0 } else { 1.0 };
    let exponent = i32::from((bits >> 10) & 0x1F);
    let mantissa = f64::from(bits & 0x3FF);
    match exponent {
        0 => sign * mantissa * 2f64.powi(-24),
        31 => {
            if mantissa == 0.0 {
                sign * f64::INFINITY
            } else {
                f64::NAN
            }
        }
        e => sign * (1.0 + mantissa / 1024.0) * 2f64.powi(e - 15),
    }
}

/// Converts f64 to the nearest IEEE 754 half-precision value (round to nearest even).
pub(crate) fn f64_to_f16(value: f64) -> u16 {
    if value.is_nan() {
        return 0x7E00;
    }
    let sign: u16 = if value.is_sign_negative() { 0x8000 } else { 0 };
    let a = value.abs();
    if a >= 65520.0 {
        return sign | 0x7C00;
    }
    if a < 2f64.powi(-14) {
        // Subnormal: units of 2^-24.
        let m = (a / 2f64.powi(-24)).round_ties_even() as u16;
        return sign | m;
    }
    let mut e = a.log2().floor() as i32;
    let mut m = (a / 2f64.powi(e) - 1.0) * 1024.0;
    m = m.round_ties_even();
    if m >= 1024.0 {
        m = 0.0;
        e += 1;
    }
    sign | (((e + 15) as u16) << 10) | m as u16
}

/// The base-station info block (LighthouseRedox layout; little-endian, packed).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BaseStationInfo {
    /// Protocol version (6 bits) and firmware version (10 bits).
    pub firmware_word: u16,
    /// Unique id.
    pub id: u32,
    /// Calibration, every field as broadcast (float16 rounded).
    pub calibration: StationCalibration,
    /// Unlock count.
    pub unlock_count: u8,
    /// Hardware version.
    pub hw_version: u8,
    /// Accelerometer direction of gravity (x, y, z), raw.
    pub accel: [i8; 3],
    /// Mode.
    pub mode: u8,
    /// Fault flags.
    pub faults: u8,
    /// Whether the block carried the LH2 ogee fields.
    pub has_ogee: bool,
}

impl BaseStationInfo {
    /// Parses an info block of 33 (LH1) or at least 41 (LH2, ogee) bytes.
    pub fn parse(payload: &[u8]) -> Option<Self> {
        if payload.len() < LH1_INFO_LEN {
            return None;
        }
        let u16_at = |o: usize| u16::from_le_bytes([payload[o], payload[o + 1]]);
        let f = |o: usize| f16_to_f64(u16_at(o));
        let has_ogee = payload.len() >= 41;
        let ogee = |o: usize| if has_ogee { f(o) } else { 0.0 };
        let sweep = |k: usize| SweepCalibration {
            phase: f(6 + 2 * k),
            tilt: f(10 + 2 * k),
            curve: f(16 + 2 * k),
            gibphase: f(23 + 2 * k),
            gibmag: f(27 + 2 * k),
            ogeephase: ogee(33 + 2 * k),
            ogeemag: ogee(37 + 2 * k),
        };
        let id = u32::from_le_bytes([payload[2], payload[3], payload[4], payload[5]]);
        Some(Self {
            firmware_word: u16_at(0),
            id,
            calibration: StationCalibration {
                sweeps: [sweep(0), sweep(1)],
                uid: id,
            },
            unlock_count: payload[14],
            hw_version: payload[15],
            accel: [payload[20] as i8, payload[21] as i8, payload[22] as i8],
            mode: payload[31],
            faults: payload[32],
            has_ogee,
        })
    }

    /// Serialises the block: 33 bytes without ogee, 43 with (two trailing bytes 0).
    pub fn to_bytes(&self) -> Vec<u8> {
        let mut out = vec![
            0u8;
            if self.has_ogee {
                LH2_INFO_LEN
            } else {
                LH1_INFO_LEN
            }
        ];
        let mut put = |o: usize, v: u16| out[o..o + 2].copy_from_slice(&v.to_le_bytes());
        put(0, self.firmware_word);
        for (k, sweep) in self.calibration.sweeps.iter().enumerate() {
            put(6 + 2 * k, f64_to_f16(sweep.phase));
            put(10 + 2 * k, f64_to_f16(sweep.tilt));
            put(16 + 2 * k, f64_to_f16(sweep.curve));
            put(23 + 2 * k, f64_to_f16(sweep.gibphase));
            put(27 + 2 * k, f64_to_f16(sweep.gibmag));
            if self.has_ogee {
                put(33 + 2 * k, f64_to_f16(sweep.ogeephase));
                put(37 + 2 * k, f64_to_f16(sweep.ogeemag));
            }
        }
        out[2..6].copy_from_slice(&self.id.to_le_bytes());
        out[14] = self.unlock_count;
        out[15] = self.hw_version;
        for (i, a) in self.accel.iter().enumerate() {
            out[20 + i] = *a as u8;
        }
        out[31] = self.mode;
        out[32] = self.faults;
        out
    }

    /// The block a station with `calibration` broadcasts (fields rounded to float16).
    pub fn for_calibration(calibration: &StationCalibration, has_ogee: bool) -> Self {
        let info = Self {
            firmware_word: 0x1B06,
            id: calibration.uid,
            calibration: *calibration,
            unlock_count: 0,
            hw_version: 9,
            accel: [0, 127, 0],
            mode: 0,
            faults: 0,
            has_ogee,
        };
        // Round-trip through the wire format so the value equals what a decoder reads.
        Self::parse(&info.to_bytes()).unwrap_or(info)
    }
}

/// Whether two calibrations differ by more than float16 rounding (relative 1e-3, abs 1e-6).
pub fn calibrations_differ(a: &StationCalibration, b: &StationCalibration) -> bool {
    let close = |x: f64, y: f64| (x - y).abs() <= 1e-6 + 1e-3 * x.abs().max(y.abs());
    a.uid != b.uid
        || a.sweeps.iter().zip(&b.sweeps).any(|(p, q)| {
            !(close(p.phase, q.phase)
                && close(p.tilt, q.tilt)
                && close(p.curve, q.curve)
                && close(p.gibmag, q.gibmag)
                && close(p.gibphase, q.gibphase)
                && close(p.ogeemag, q.ogeemag)
                && close(p.ogeephase, q.ogeephase))
        })
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// The demo station 0's calibration, of the magnitude real stations broadcast.
    fn calibration() -> StationCalibration {
        crate::pose::stations::StationSet::demo().stations[0]
            .calibration
            .unwrap_or_default()
    }

    fn decode_all(bits: &[bool]) -> Vec<Result<OotxPayload, OotxError>> {
        let mut decoder = OotxDecoder::new();
        bits.iter().filter_map(|&b| decoder.push_bit(b)).collect()
    }

    #[test]
    fn f16_known_values() {
        assert_eq!(f16_to_f64(0x3C00), 1.0);
        assert_eq!(f16_to_f64(0xC000), -2.0);
        assert_eq!(f16_to_f64(0x0001), 2f64.powi(-24));
        assert_eq!(f64_to_f16(1.0), 0x3C00);
        assert_eq!(f64_to_f16(-0.0048), 0x9CEA);
        for bits in (0u16..0x7C00).step_by(7) {
            assert_eq!(f64_to_f16(f16_to_f64(bits)), bits);
        }
    }

    #[test]
    fn info_block_round_trips_bit_for_bit() {
        for has_ogee in [false, true] {
            let info = BaseStationInfo::for_calibration(&calibration(), has_ogee);
            let bytes = info.to_bytes();
            assert_eq!(bytes.len(), if has_ogee { 43 } else { 33 });
            let frames = decode_all(&encode_frame(&bytes));
            assert_eq!(frames.len(), 1);
            let payload = frames[0].as_ref().unwrap();
            assert_eq!(payload.as_slice(), &bytes[..]);
            let back = BaseStationInfo::parse(payload.as_slice()).unwrap();
            assert_eq!(back, info);
            assert!(!calibrations_differ(&back.calibration, &calibration()) || !has_ogee);
        }
    }

    #[test]
    fn corrupted_frames_are_rejected() {
        let bytes = BaseStationInfo::for_calibration(&calibration(), true).to_bytes();
        let mut bits = encode_frame(&bytes);
        bits[18 + 17 * 3 + 5] ^= true; // a payload bit
        assert!(matches!(decode_all(&bits)[0], Err(OotxError::Crc { .. })));
        let mut bits = encode_frame(&bytes);
        bits[18 + 16] = false; // first stuffing bit
        assert_eq!(decode_all(&bits)[0], Err(OotxError::Stuffing));
    }

    #[test]
    fn differing_calibration_is_detected() {
        let a = calibration();
        let mut b = a;
        b.sweeps[1].tilt += 0.002;
        assert!(calibrations_differ(&a, &b));
        let rounded = BaseStationInfo::for_calibration(&a, true).calibration;
        assert!(
            !calibrations_differ(&a, &rounded),
            "float16 rounding is not a difference"
        );
    }

    proptest! {
        #[test]
        fn any_payload_round_trips_after_noise(payload in proptest::collection::vec(any::<u8>(), 0..MAX_PAYLOAD), noise in proptest::collection::vec(any::<bool>(), 0..50)) {
            let mut bits = noise;
            bits.extend(encode_frame(&payload));
            let frames = decode_all(&bits);
            let last = frames.last().unwrap().as_ref().unwrap();
            prop_assert_eq!(last.as_slice(), &payload[..]);
        }
    }
}
