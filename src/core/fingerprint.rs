//! A 128-bit FNV-1a hash, for cache keys: stable across runs, platforms and compiler
//! versions (std's hashers promise none of that), and fed through `fmt::Write` so that a
//! value's `Debug` form can be hashed without building the string.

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
}
