//! A 128-bit FNV-1a hash, for cache keys: stable across runs, platforms and compiler
//! versions (std's hashers promise none of that), and fed through `fmt::Write` so that a
//! value's `Debug` form can be hashed without building the string. Large data (the
//! executable, meshes) goes in by 64-bit words: formatting a float costs about a hundred
//! times more than hashing its bits.

use std::fmt;

const OFFSET: u128 = 0x6c62272e07bb014262b821756295c58d;
const PRIME: u128 = 0x0000000001000000000000000000013b;

/// The running hash.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Fingerprint(u128);

impl Default for Fingerprint {
    fn default() -> Self {
        Fingerprint(OFFSET)
    }
}

impl Fingerprint {
    /// Hashes `bytes`, then their length, so that consecutive fields cannot run together.
    pub fn bytes(&mut self, bytes: &[u8]) -> &mut Self {
        self.feed(bytes);
        self.feed(&(bytes.len() as u64).to_le_bytes());
        self
    }

    /// Hashes 64-bit words, one multiply each (eight times fewer than [`Fingerprint::bytes`]
    /// takes for the same data, for the executable and the meshes), then their count. Each
    /// step folds the high half back into the low one, so every bit of a word reaches all
    /// 128 bits of the hash.
    pub fn words(&mut self, words: impl IntoIterator<Item = u64>) -> &mut Self {
        let mut count = 0u64;
        for w in words {
            self.mix(w);
            count += 1;
        }
        self.mix(count);
        self
    }

    /// Hashes a byte string as [`Fingerprint::words`] (little-endian, the last one padded
    /// with zeros), then its length in bytes.
    pub fn bulk(&mut self, bytes: &[u8]) -> &mut Self {
        let whole = bytes.chunks_exact(8);
        let mut last = [0u8; 8];
        last[..whole.remainder().len()].copy_from_slice(whole.remainder());
        let tail = (!whole.remainder().is_empty()).then_some(last);
        let words = whole.map(|c| c.try_into().expect("8 bytes")).chain(tail);
        self.words(words.map(u64::from_le_bytes).chain([bytes.len() as u64]))
    }

    fn mix(&mut self, w: u64) {
        let h = (self.0 ^ w as u128).wrapping_mul(PRIME);
        self.0 = h ^ (h >> 64);
    }

    fn feed(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.0 = (self.0 ^ b as u128).wrapping_mul(PRIME);
        }
    }

    /// Hashes a value's `Debug` form (exact for floats: Rust prints the shortest string that
    /// reads back to the same bits).
    pub fn debug(&mut self, value: &impl fmt::Debug) -> &mut Self {
        let mut w = Writer(*self, 0);
        fmt::write(&mut w, format_args!("{value:?}")).expect("hashing cannot fail");
        *self = w.0;
        self.feed(&w.1.to_le_bytes());
        self
    }

    /// The hash as 32 hex digits.
    pub fn hex(&self) -> String {
        format!("{:032x}", self.0)
    }
}

/// Feeds formatted text into the hash as it is produced, counting its bytes.
struct Writer(Fingerprint, u64);

impl fmt::Write for Writer {
    fn write_str(&mut self, s: &str) -> fmt::Result {
        self.0.feed(s.as_bytes());
        self.1 += s.len() as u64;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fields_do_not_run_together_and_debug_matches_its_string() {
        let ab = Fingerprint::default().bytes(b"ab").bytes(b"c").hex();
        let a_bc = Fingerprint::default().bytes(b"a").bytes(b"bc").hex();
        assert_ne!(ab, a_bc);
        let v = (1.5f32, [2u8, 3]);
        let by_debug = Fingerprint::default().debug(&v).hex();
        let by_string = Fingerprint::default()
            .bytes(format!("{v:?}").as_bytes())
            .hex();
        assert_eq!(by_debug, by_string);
        assert_ne!(
            by_debug,
            Fingerprint::default()
                .debug(&(1.5000001f32, [2u8, 3]))
                .hex()
        );
    }

    #[test]
    fn every_bit_of_a_word_changes_the_whole_hash_and_padding_counts() {
        let base = Fingerprint::default().words([0, 7]).0;
        for bit in 0..64 {
            let flipped = Fingerprint::default().words([1 << bit, 7]).0;
            // Both halves move, whichever bit of the first word flips.
            assert_ne!(base as u64, flipped as u64, "bit {bit}");
            assert_ne!((base >> 64) as u64, (flipped >> 64) as u64, "bit {bit}");
        }
        let short = Fingerprint::default().bulk(b"abc").hex();
        let padded = Fingerprint::default().bulk(b"abc\0").hex();
        assert_ne!(short, padded);
        assert_ne!(
            Fingerprint::default().words([1, 2]).hex(),
            Fingerprint::default().words([1]).words([2]).hex()
        );
    }
}
