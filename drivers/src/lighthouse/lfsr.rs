//! The 17-bit LFSRs that LH2 base stations modulate their beams with.
//!
//! The beam word in a deck frame is the LFSR state after `offset` steps from state 1, where
//! one step is `b = parity(state & poly); state = ((state << 1) | b) & 0x1FFFF`. Each
//! channel has two polynomials, selected by the slow OOTX bit.

/// The 32 LH2 LFSR polynomials: index `2·(channel − 1) + slow_bit` (base-station spec, as
/// listed by libsurvive and the Crazyflie firmware).
pub(crate) const POLYNOMIALS: [u32; 32] = [
    0x0001_D258,
    0x0001_7E04,
    0x0001_FF6B,
    0x0001_3F67,
    0x0001_B9EE,
    0x0001_98D1,
    0x0001_78C7,
    0x0001_8A55,
    0x0001_5777,
    0x0001_D911,
    0x0001_5769,
    0x0001_991F,
    0x0001_2BD0,
    0x0001_CF73,
    0x0001_365D,
    0x0001_97F5,
    0x0001_94A0,
    0x0001_B279,
    0x0001_3A34,
    0x0001_AE41,
    0x0001_80D4,
    0x0001_7891,
    0x0001_2E64,
    0x0001_7C72,
    0x0001_9C6D,
    0x0001_3F32,
    0x0001_AE14,
    0x0001_4E76,
    0x0001_3C97,
    0x0001_30CB,
    0x0001_3750,
    0x0001_CB8D,
];

/// Mask of the 17-bit state.
pub(crate) const STATE_MASK: u32 = 0x1_FFFF;

/// The polynomial of `channel` (1..=16) and `slow_bit` (0 or 1).
pub(crate) fn polynomial(channel: u8, slow_bit: u8) -> Option<u32> {
    if !(1..=16).contains(&channel) || slow_bit > 1 {
        return None;
    }
    Some(POLYNOMIALS[2 * (channel as usize - 1) + slow_bit as usize])
}

/// One LFSR step.
pub(crate) const fn step(state: u32, poly: u32) -> u32 {
    let bit = (state & poly).count_ones() & 1;
    ((state << 1) | bit) & STATE_MASK
}

/// Bits of the state, and of the largest step count a jump handles.
const STATE_BITS: usize = 17;

/// One linear map of the 17-bit state over GF(2): the images of the 17 unit states.
type StateMap = [u32; STATE_BITS];

/// Applies `map` to `state`: the XOR of the images of its set bits (branch-free).
const fn apply(map: &StateMap, state: u32) -> u32 {
    let mut image = 0;
    let mut bit = 0;
    while bit < STATE_BITS {
        image ^= map[bit] & ((state >> bit) & 1).wrapping_neg();
        bit += 1;
    }
    image
}

/// The maps of 2^k steps, k = 0..17, of one polynomial.
const fn jumps_of(poly: u32) -> [StateMap; STATE_BITS] {
    let mut jumps = [[0; STATE_BITS]; STATE_BITS];
    let mut bit = 0;
    while bit < STATE_BITS {
        jumps[0][bit] = step(1 << bit, poly);
        bit += 1;
    }
    let mut k = 1;
    while k < STATE_BITS {
        let mut bit = 0;
        while bit < STATE_BITS {
            jumps[k][bit] = apply(&jumps[k - 1], jumps[k - 1][bit]);
            bit += 1;
        }
        k += 1;
    }
    jumps
}

/// The jump maps of all 32 polynomials, built at compile time (37 KB).
static JUMPS: [[StateMap; STATE_BITS]; 32] = {
    let mut all = [[[0; STATE_BITS]; STATE_BITS]; 32];
    let mut index = 0;
    while index < 32 {
        all[index] = jumps_of(POLYNOMIALS[index]);
        index += 1;
    }
    all
};

/// The state after `steps` (< 2^17) steps from state 1 under polynomial `index`
/// (`2·(channel − 1) + slow_bit`, that is a valid nPoly), by at most 17 jumps: no table of
/// the sequence, no allocation. `None` for an index beyond 31 or a step count beyond 17 bits.
pub(crate) fn jump_from_one(index: u8, steps: u32) -> Option<u32> {
    let jumps = JUMPS.get(index as usize)?;
    if steps > STATE_MASK {
        return None;
    }
    let mut state = 1;
    let mut rest = steps;
    while rest != 0 {
        state = apply(&jumps[rest.trailing_zeros() as usize], state);
        rest &= rest - 1;
    }
    Some(state)
}

#[cfg(test)]
/// The state after `steps` steps from state 1 (O(steps); use [`LfsrTable`] on hot paths).
pub(crate) fn state_after(poly: u32, steps: u32) -> u32 {
    (0..steps).fold(1, |state, _| step(state, poly))
}

/// Forward and inverse tables of one polynomial over the first `len` steps.
#[derive(Debug, Clone)]
pub(crate) struct LfsrTable {
    forward: Vec<u32>,
    /// `inverse[state]` = first step count reaching `state`, or `u32::MAX`.
    inverse: Vec<u32>,
}

impl LfsrTable {
    /// Builds the tables for `len` steps (a rotor period in 6 MHz ticks is enough).
    pub(crate) fn new(poly: u32, len: u32) -> Self {
        let mut forward = Vec::with_capacity(len as usize);
        let mut inverse = vec![u32::MAX; STATE_MASK as usize + 1];
        let mut state = 1;
        for n in 0..len {
            forward.push(state);
            if inverse[state as usize] == u32::MAX {
                inverse[state as usize] = n;
            }
            state = step(state, poly);
        }
        Self { forward, inverse }
    }

    /// The state after `steps` steps, `None` beyond the table.
    pub(crate) fn state_after(&self, steps: u32) -> Option<u32> {
        self.forward.get(steps as usize).copied()
    }

    /// The step count that produces `state`, `None` if it is not within the table.
    pub(crate) fn steps_to(&self, state: u32) -> Option<u32> {
        let n = *self.inverse.get(state as usize)?;
        (n != u32::MAX).then_some(n)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn design_test_vectors() {
        let poly = polynomial(1, 0).unwrap();
        assert_eq!(poly, 0x1D258);
        assert_eq!(state_after(poly, 28992), 0x1a639);
        assert_eq!(state_after(poly, 70714), 0x175a5);
    }

    #[test]
    fn table_inverts_the_sequence() {
        let table = LfsrTable::new(polynomial(1, 0).unwrap(), 119_875);
        assert_eq!(table.state_after(28992), Some(0x1a639));
        assert_eq!(table.steps_to(0x1a639), Some(28992));
        assert_eq!(table.steps_to(0x175a5), Some(70714));
        assert_eq!(polynomial(17, 0), None);
    }

    #[test]
    fn jumps_agree_with_stepping() {
        assert_eq!(jump_from_one(0, 28992), Some(0x1a639));
        assert_eq!(jump_from_one(0, 70714), Some(0x175a5));
        assert_eq!(jump_from_one(0, 0), Some(1));
        assert_eq!(jump_from_one(32, 1), None);
        assert_eq!(jump_from_one(0, 1 << 17), None);
        for (index, &poly) in POLYNOMIALS.iter().enumerate() {
            for steps in [1, 2, 3, 1000, 59_937, 119_875, 131_071] {
                assert_eq!(
                    jump_from_one(index as u8, steps),
                    Some(state_after(poly, steps)),
                    "poly {index} steps {steps}"
                );
            }
        }
    }
}
