//! `halton`: pbrt-v3's HaltonSampler (src/samplers/halton.cpp).
//!
//! The first two dimensions are the unpermuted radical inverses in bases 2 and 3 over the whole
//! image, tiled every 128 pixels, so each pixel gets its own samples of one global sequence;
//! the sample index of (pixel, i) is found by inverting the radical inverse (the Chinese
//! remainder theorem over 2^j · 3^k). Dimensions from 2 on are radical inverses in the next
//! primes, each with a digit permutation drawn once, as pbrt does, from a PCG32 with its
//! default state. Arithmetic follows pbrt's f32 steps so values match pbrt's.

use crate::core::error::Result;
use crate::core::params::Params;
use crate::render::sampler::{
    hashed_value, samples_per_pixel, SampleCursor, Sampler, SamplerContext, ONE_MINUS_EPSILON,
};
use glam::{UVec2, Vec2};
use std::sync::OnceLock;

/// Type name in scene files.
pub const NAME: &str = "halton";

/// pbrt's kMaxResolution: the pixel tile over which the first two dimensions are spread.
const MAX_RESOLUTION: u32 = 128;

/// Number of prime bases, as pbrt's PrimeTableSize; dimensions beyond fall back to hashed
/// uniform values (pbrt stops with an error there).
pub const PRIME_TABLE_SIZE: usize = 1000;

/// The Halton sampler.
pub struct Halton {
    spp: u32,
    base_exponents: [u32; 2],
    sample_stride: u64,
    /// Per axis and pixel coordinate modulo 128: that coordinate's term of pbrt's sample
    /// offset (the inverse radical inverse times the axis's offset factor), modulo the
    /// stride. The offset of a pixel is the two terms' sum modulo the stride.
    offset_terms: [[u64; MAX_RESOLUTION as usize]; 2],
    /// Divides a sample index by 3^base_exponents[1] (dimension 1's digits) with a
    /// multiplication.
    by_base_scale_y: ExactDivision,
    center: bool,
}

/// Creates the sampler: `spp` (default 16), `pixel_center` (default false: pbrt's
/// samplepixelcenter).
pub fn create(p: &Params, ctx: &SamplerContext) -> Result<Box<dyn Sampler>> {
    let spp = samples_per_pixel(p, ctx, 16)?;
    let center = p.bool("pixel_center", false)?;
    Ok(Box::new(Halton::new(spp, ctx.resolution, center)))
}

impl Halton {
    /// A sampler for an image of `resolution` pixels.
    pub fn new(spp: u32, resolution: UVec2, center: bool) -> Self {
        let mut base_scales = [1u64; 2];
        let mut base_exponents = [0u32; 2];
        for (i, base) in [2u64, 3].into_iter().enumerate() {
            let limit = resolution[i].min(MAX_RESOLUTION) as u64;
            while base_scales[i] < limit {
                base_scales[i] *= base;
                base_exponents[i] += 1;
            }
        }
        let sample_stride = base_scales[0] * base_scales[1];
        let mult_inverse = [
            multiplicative_inverse(base_scales[1] as i64, base_scales[0] as i64),
            multiplicative_inverse(base_scales[0] as i64, base_scales[1] as i64),
        ];
        // pbrt's per-pixel offset factor, (sample_stride / base_scale) · multiplicative inverse.
        let factors: [u64; 2] =
            std::array::from_fn(|i| sample_stride / base_scales[i] * mult_inverse[i]);
        let offset_terms = std::array::from_fn(|i| {
            std::array::from_fn(|p| {
                let digits = inverse_radical_inverse([2, 3][i], p as u64, base_exponents[i]);
                digits * factors[i] % sample_stride
            })
        });
        Halton {
            spp,
            base_exponents,
            sample_stride,
            offset_terms,
            by_base_scale_y: ExactDivision::new(base_scales[1]),
            center,
        }
    }

    /// pbrt's GetIndexForSample: the global sequence index of sample `n` of `pixel`. pbrt
    /// sums both axes' terms, then takes the sum modulo the stride; each term is kept
    /// modulo the stride, so one subtraction does.
    pub fn global_index(&self, pixel: UVec2, n: u32) -> u64 {
        let pm = [pixel.x % MAX_RESOLUTION, pixel.y % MAX_RESOLUTION];
        let [x, y] = [0, 1].map(|i| self.offset_terms[i][pm[i] as usize]);
        let mut offset = x + y;
        if offset >= self.sample_stride {
            offset -= self.sample_stride;
        }
        offset + n as u64 * self.sample_stride
    }

    /// pbrt's SampleDimension. Inlined, so that a constant `dim` leaves only its own arm.
    #[inline(always)]
    pub fn sample_dimension(&self, index: u64, dim: u32) -> f32 {
        match dim {
            0 | 1 if self.center => 0.5,
            0 => radical_inverse(0, index >> self.base_exponents[0]),
            1 => radical_inverse(1, self.by_base_scale_y.of(index)),
            _ => scrambled_radical_inverse(dim as usize, index, permutation(dim as usize)),
        }
    }
}

impl Sampler for Halton {
    fn samples_per_pixel(&self) -> u32 {
        self.spp
    }

    fn for_resolution(&self, resolution: UVec2) -> Box<dyn Sampler> {
        Box::new(Halton::new(self.spp, resolution, self.center))
    }

    fn start(&self, pixel: UVec2, index: u32) -> SampleCursor {
        SampleCursor::new(pixel, index, self.global_index(pixel, index))
    }

    fn get_1d(&self, c: &mut SampleCursor) -> f32 {
        let dim = c.take(1);
        if dim as usize >= PRIME_TABLE_SIZE {
            return hashed_value(c, dim, 0x4a17);
        }
        self.sample_dimension(c.state(), dim)
    }

    /// Dimensions 0 and 1 straight from the global index: `get_2d`'s values, without its two
    /// calls through the trait object (every sample of a render makes this one).
    fn start_film(&self, pixel: UVec2, index: u32) -> (u64, Vec2) {
        let global = self.global_index(pixel, index);
        let film = Vec2::new(
            self.sample_dimension(global, 0),
            self.sample_dimension(global, 1),
        );
        (global, film)
    }
}

/// Division by a constant `d` (at most 2^32) as a multiplication: ⌊n·m / 2^64⌋ with
/// m = ⌊2^64 / d⌋ + 1 is ⌊n / d⌋ for every n below 2^64 / d (m·d = 2^64 + e with 0 < e ≤ d,
/// so the product's excess n·e / (d·2^64) stays below 1/d). Larger n divide.
#[derive(Clone, Copy, Debug)]
struct ExactDivision {
    d: u64,
    /// m, or 0 where d is 1 (n is its own quotient).
    m: u64,
    /// The multiplication serves every n below this.
    below: u64,
}

impl ExactDivision {
    fn new(d: u64) -> Self {
        assert!((1..=1 << 32).contains(&d), "divisor out of range");
        let m = if d > 1 { u64::MAX / d + 1 } else { 0 };
        let below = if d > 1 { u64::MAX / d } else { 0 };
        ExactDivision { d, m, below }
    }

    #[inline(always)]
    fn of(&self, n: u64) -> u64 {
        if n < self.below {
            ((n as u128 * self.m as u128) >> 64) as u64
        } else if self.d == 1 {
            n
        } else {
            n / self.d
        }
    }
}

/// pbrt's multiplicativeInverse: x with a·x ≡ 1 (mod n), by the extended Euclid algorithm.
fn multiplicative_inverse(a: i64, n: i64) -> u64 {
    fn extended_gcd(a: i64, b: i64) -> (i64, i64) {
        if b == 0 {
            return (1, 0);
        }
        let (xp, yp) = extended_gcd(b, a % b);
        (yp, xp - (a / b) * yp)
    }
    let (x, _) = extended_gcd(a, n);
    x.rem_euclid(n) as u64
}

/// pbrt's InverseRadicalInverse: the integer whose first `digits` reversed base-`base`
/// digits are `inverse`.
pub fn inverse_radical_inverse(base: u64, mut inverse: u64, digits: u32) -> u64 {
    let mut index = 0;
    for _ in 0..digits {
        index = index * base + inverse % base;
        inverse /= base;
    }
    index
}

/// The first `n` primes.
fn primes(n: usize) -> Vec<u64> {
    let mut ps: Vec<u64> = Vec::with_capacity(n);
    let mut k = 2u64;
    while ps.len() < n {
        if ps.iter().take_while(|&&p| p * p <= k).all(|&p| !k.is_multiple_of(p)) {
            ps.push(k);
        }
        k += 1;
    }
    ps
}

/// The first `count` prime bases' digit permutations in one table, and where each starts.
struct Tables {
    offsets: Vec<usize>,
    perms: Vec<u16>,
}

/// Dimensions whose permutations are made without the rest: renders rarely draw more, and
/// making all 1000 (3.7 M entries) cost every process about 120 M instructions.
const FIRST_DIMENSIONS: usize = 64;

/// The prime bases, [`PRIME_TABLE_SIZE`] of them.
fn prime_table() -> &'static [u64] {
    static PRIMES: OnceLock<Vec<u64>> = OnceLock::new();
    PRIMES.get_or_init(|| primes(PRIME_TABLE_SIZE))
}

/// pbrt's permutations of the first `count` bases: one RNG shuffles them in order, so the
/// first dimensions' permutations are the same whichever `count`.
fn make_tables(count: usize) -> Tables {
    let primes = &prime_table()[..count];
    let mut offsets = Vec::with_capacity(count);
    let mut perms = Vec::new();
    let mut rng = Pcg32::pbrt_default();
    for &p in primes {
        offsets.push(perms.len());
        let start = perms.len();
        perms.extend(0..p as u16);
        // pbrt's Shuffle with one dimension.
        let slice = &mut perms[start..];
        let count = slice.len() as u32;
        for i in 0..count {
            let other = i + rng.uniform_below(count - i);
            slice.swap(i as usize, other as usize);
        }
    }
    Tables { offsets, perms }
}

/// The tables that hold dimension `dim`'s permutation.
fn tables(dim: usize) -> &'static Tables {
    static FIRST: OnceLock<Tables> = OnceLock::new();
    static ALL: OnceLock<Tables> = OnceLock::new();
    if dim < FIRST_DIMENSIONS {
        FIRST.get_or_init(|| make_tables(FIRST_DIMENSIONS))
    } else {
        ALL.get_or_init(|| make_tables(PRIME_TABLE_SIZE))
    }
}

/// The digit permutation pbrt uses for dimension `dim`.
pub fn permutation(dim: usize) -> &'static [u16] {
    let t = tables(dim);
    let start = t.offsets[dim];
    &t.perms[start..start + prime(dim) as usize]
}

/// The `i`-th prime (`i` = 0 is 2).
pub fn prime(i: usize) -> u64 {
    prime_table()[i]
}

/// pbrt's RadicalInverse in the `base_index`-th prime, with pbrt's f32 arithmetic.
pub fn radical_inverse(base_index: usize, a: u64) -> f32 {
    let (reversed, inv_base_n) = match base_index {
        0 => return ((a.reverse_bits() as f64 * 2f64.powi(-64)) as f32).min(ONE_MINUS_EPSILON),
        1 => base3::reversed(a),
        _ => digits_reversed(base_index, a, |d| d),
    };
    (reversed as f32 * inv_base_n).min(ONE_MINUS_EPSILON)
}

/// [`reverse_in`] for base 3 (dimension 1 of every sample), five digits a step from tables:
/// the same integer (modulo 2^64, as the digit loop wraps) and the same power of 1/3, which
/// is pbrt's product of one f32 factor per digit.
mod base3 {
    use std::sync::OnceLock;

    /// 3^5: the digits one table step takes.
    const CHUNK: u64 = 243;
    /// Base-3 digits of u64::MAX.
    const MAX_DIGITS: usize = 41;

    struct Tables {
        /// The five digits of c < 243, reversed.
        five: [u16; CHUNK as usize],
        /// The digits of c < 243 (as many as it has), reversed, with 3^(their count) and
        /// their count.
        last: [(u16, u16, u8); CHUNK as usize],
        /// (1/3)^n as the digit loop multiplies it up, for n digits.
        inv_power: [f32; MAX_DIGITS + 1],
    }

    fn tables() -> &'static Tables {
        static T: OnceLock<Tables> = OnceLock::new();
        T.get_or_init(|| {
            let digits = |mut c: u64, count: Option<u32>| {
                let (mut reversed, mut scale, mut n) = (0u64, 1u64, 0);
                while count.map_or(c != 0, |k| n < k) {
                    (reversed, c, scale, n) = (reversed * 3 + c % 3, c / 3, scale * 3, n + 1);
                }
                (reversed as u16, scale as u16, n as u8)
            };
            let mut inv_power = [1.0f32; MAX_DIGITS + 1];
            let inv_base = 1.0f32 / 3.0;
            for n in 1..=MAX_DIGITS {
                inv_power[n] = inv_power[n - 1] * inv_base;
            }
            Tables {
                five: std::array::from_fn(|c| digits(c as u64, Some(5)).0),
                last: std::array::from_fn(|c| digits(c as u64, None)),
                inv_power,
            }
        })
    }

    /// `a`'s base-3 digits reversed, and (1/3)^(their count).
    #[inline]
    pub(super) fn reversed(mut a: u64) -> (u64, f32) {
        let t = tables();
        let (mut reversed, mut n) = (0u64, 0usize);
        while a >= CHUNK {
            let c = a % CHUNK;
            a /= CHUNK;
            reversed = reversed.wrapping_mul(CHUNK).wrapping_add(t.five[c as usize] as u64);
            n += 5;
        }
        let (last, scale, count) = t.last[a as usize];
        reversed = reversed.wrapping_mul(scale as u64).wrapping_add(last as u64);
        n += count as usize;
        (reversed, t.inv_power[n])
    }
}

/// The digits of `a` in `base`, each mapped by `digit`, in reverse order as an integer, and
/// base^-(number of digits), with pbrt's f32 steps.
#[inline(always)]
fn reverse_in(base: u64, mut a: u64, digit: impl Fn(u64) -> u64) -> (u64, f32) {
    let inv_base = 1.0f32 / base as f32;
    let mut reversed: u64 = 0;
    let mut inv_base_n = 1.0f32;
    while a != 0 {
        let next = a / base;
        reversed = reversed * base + digit(a - next * base);
        inv_base_n *= inv_base;
        a = next;
    }
    (reversed, inv_base_n)
}

/// [`reverse_in`] the `base_index`-th prime: for the first primes the base is a constant, so
/// the division per digit compiles to a multiplication (the same quotient).
#[inline(always)]
fn digits_reversed(base_index: usize, a: u64, digit: impl Fn(u64) -> u64) -> (u64, f32) {
    macro_rules! constant_bases {
        ($($i:literal => $p:literal),*) => {
            match base_index {
                $($i => reverse_in($p, a, digit),)*
                _ => reverse_in(prime(base_index), a, digit),
            }
        };
    }
    constant_bases!(1 => 3, 2 => 5, 3 => 7, 4 => 11, 5 => 13, 6 => 17, 7 => 19, 8 => 23,
        9 => 29, 10 => 31, 11 => 37, 12 => 41, 13 => 43, 14 => 47, 15 => 53)
}

/// pbrt's ScrambledRadicalInverse: digits mapped through `perm`, including the infinite tail
/// of zero digits (each becoming perm[0]), summed in closed form.
pub fn scrambled_radical_inverse(base_index: usize, a: u64, perm: &[u16]) -> f32 {
    let (reversed, inv_base_n) = digits_reversed(base_index, a, |d| perm[d as usize] as u64);
    let inv_base = 1.0f32 / prime(base_index) as f32;
    let tail = inv_base * perm[0] as f32 / (1.0 - inv_base);
    (inv_base_n * (reversed as f32 + tail)).min(ONE_MINUS_EPSILON)
}

/// pbrt-v3's RNG (PCG32, XSH-RR) in its default-constructed state.
pub struct Pcg32 {
    state: u64,
    inc: u64,
}

impl Pcg32 {
    /// The state of pbrt's `RNG()` (PCG32_DEFAULT_STATE, PCG32_DEFAULT_STREAM).
    pub fn pbrt_default() -> Self {
        Pcg32 {
            state: 0x853c_49e6_748f_ea9b,
            inc: 0xda3e_39cb_94b9_5bdb,
        }
    }

    /// Next 32 random bits.
    pub fn next_u32(&mut self) -> u32 {
        let old = self.state;
        self.state = old
            .wrapping_mul(0x5851_f42d_4c95_7f2d)
            .wrapping_add(self.inc);
        let xorshifted = (((old >> 18) ^ old) >> 27) as u32;
        let rot = (old >> 59) as u32;
        xorshifted.rotate_right(rot)
    }

    /// Uniform in 0..b without modulo bias (pbrt's UniformUInt32(b)).
    pub fn uniform_below(&mut self, b: u32) -> u32 {
        let threshold = b.wrapping_neg() % b;
        loop {
            let r = self.next_u32();
            if r >= threshold {
                return r % b;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn constant_bases_are_the_table_primes() {
        // The literal bases must be the primes they stand for: compare with the table's.
        for i in 1..20 {
            for a in [0u64, 1, 7, 12345, 987_654_321, u64::MAX] {
                let general = reverse_in(prime(i), a, |d| d * 3 + 1);
                assert_eq!(digits_reversed(i, a, |d| d * 3 + 1), general, "base index {i}");
            }
        }
    }

    #[test]
    fn base_3_tables_reverse_as_the_digit_loop_does() {
        let mut rng = Pcg32::pbrt_default();
        let mut check = |a: u64| {
            let (r, inv) = base3::reversed(a);
            let (r0, inv0) = reverse_in(3, a, |d| d);
            assert_eq!((r, inv.to_bits()), (r0, inv0.to_bits()), "a = {a}");
        };
        (0..100_000).for_each(&mut check);
        // Around every power of 3 (where the digit count changes), and large values.
        let mut p = 1u64;
        while let Some(next) = p.checked_mul(3) {
            (p.saturating_sub(3)..p + 3).for_each(&mut check);
            p = next;
        }
        for _ in 0..10_000 {
            check((rng.next_u32() as u64) << 32 | rng.next_u32() as u64);
        }
        check(u64::MAX);
    }

    /// pbrt's GetIndexForSample as written: both axes' terms summed, then the modulo.
    fn pbrt_index(res: UVec2, pixel: UVec2, n: u32) -> u64 {
        let (mut scale, mut exponent) = ([1u64; 2], [0u32; 2]);
        for (i, base) in [2u64, 3].into_iter().enumerate() {
            while scale[i] < res[i].min(MAX_RESOLUTION) as u64 {
                (scale[i], exponent[i]) = (scale[i] * base, exponent[i] + 1);
            }
        }
        let stride = scale[0] * scale[1];
        let inverse = [
            multiplicative_inverse(scale[1] as i64, scale[0] as i64),
            multiplicative_inverse(scale[0] as i64, scale[1] as i64),
        ];
        let mut offset = 0;
        if stride > 1 {
            for i in 0..2 {
                let p = (pixel[i] % MAX_RESOLUTION) as u64;
                let digits = inverse_radical_inverse([2, 3][i], p, exponent[i]);
                offset += digits * (stride / scale[i] * inverse[i]);
            }
            offset %= stride;
        }
        offset + n as u64 * stride
    }

    #[test]
    fn sample_indices_and_first_dimensions_are_pbrts() {
        for (w, h) in [(1, 1), (2, 3), (37, 21), (127, 200), (128, 128), (800, 600)] {
            let res = UVec2::new(w, h);
            let halton = Halton::new(8, res, false);
            let pixels = (0..w.max(260)).step_by(3).flat_map(|x| (0..h.max(260)).step_by(5).map(move |y| (x, y)));
            for (x, y) in pixels {
                for n in [0, 1, 7, 1000] {
                    let pixel = UVec2::new(x, y);
                    let index = halton.global_index(pixel, n);
                    assert_eq!(index, pbrt_index(res, pixel, n), "{res} {pixel} {n}");
                    let scale_y = 3u64.pow(halton.base_exponents[1]);
                    let dim1 = reverse_in(3, index / scale_y, |d| d);
                    let expect = (dim1.0 as f32 * dim1.1).min(ONE_MINUS_EPSILON);
                    assert_eq!(halton.sample_dimension(index, 1).to_bits(), expect.to_bits());
                }
            }
        }
    }

    #[test]
    fn film_points_are_the_first_two_dimensions_drawn() {
        for (w, h, center) in [(1, 1, false), (37, 21, false), (800, 600, false), (9, 7, true)] {
            let halton = Halton::new(8, UVec2::new(w, h), center);
            for (x, y, n) in [(0, 0, 0), (w - 1, h - 1, 7), (w / 2, h / 3, 3), (5, 2, 1000)] {
                let pixel = UVec2::new(x, y);
                let mut cursor = halton.start(pixel, n);
                let film = halton.get_2d(&mut cursor);
                let (state, direct) = halton.start_film(pixel, n);
                assert_eq!(state, cursor.state());
                assert_eq!(direct.to_array().map(f32::to_bits), film.to_array().map(f32::to_bits));
            }
        }
    }

    #[test]
    fn exact_division_is_the_quotient() {
        let mut rng = Pcg32::pbrt_default();
        for d in [1u64, 2, 3, 9, 81, 243, 729, 1 << 20, 3u64.pow(20), 1 << 32] {
            let div = ExactDivision::new(d);
            let big = (rng.next_u32() as u64) << 32 | rng.next_u32() as u64;
            let edges = [div.below.saturating_sub(1), div.below, div.below + 1, u64::MAX];
            for n in (0..5000).chain(edges).chain([big]) {
                assert_eq!(div.of(n), n / d, "{n} / {d}");
            }
            for _ in 0..5000 {
                let n = ((rng.next_u32() as u64) << 32 | rng.next_u32() as u64) % div.below.max(1);
                assert_eq!(div.of(n), n / d, "{n} / {d}");
            }
        }
    }

    #[test]
    fn the_first_dimensions_table_is_the_start_of_the_whole_one() {
        let (first, all) = (make_tables(FIRST_DIMENSIONS), make_tables(PRIME_TABLE_SIZE));
        let end = first.perms.len();
        assert_eq!(first.offsets[..], all.offsets[..FIRST_DIMENSIONS]);
        assert_eq!(first.perms[..], all.perms[..end]);
        // Each dimension's slice is a permutation of its base's digits.
        for dim in [0, 5, FIRST_DIMENSIONS - 1, FIRST_DIMENSIONS, PRIME_TABLE_SIZE - 1] {
            let mut p = permutation(dim).to_vec();
            p.sort_unstable();
            assert!(p.iter().copied().eq(0..prime(dim) as u16), "dimension {dim}");
        }
    }
}
