//! Eight f32 lanes as plain arrays, for structure-of-arrays arithmetic over a packet's hits.
//!
//! Every operation is one IEEE operation per lane, in the order the scalar code does it, so
//! each lane's result is the scalar code's bit for bit whatever the compiler vectorizes the
//! loops to. Functions here mirror the glam `Vec3` methods the scalar paths call (`dot`,
//! `cross`, `normalize_or_zero`, `any_orthonormal_pair`), with glam's operation order.

use glam::Vec3;
use std::ops::{Add, Div, Mul, Neg, Sub};

/// How many lanes.
pub const N: usize = 8;

/// Eight f32 values.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct F8(pub [f32; N]);

/// Eight lanes' yes or no, as a comparison leaves them: all bits set for yes, none for no
/// (so that comparisons, their combinations and selects vectorize without packing bools).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub struct M8(pub [u32; N]);

impl M8 {
    /// Sets lane `lane` to `yes`.
    #[inline(always)]
    pub fn set(&mut self, lane: usize, yes: bool) {
        self.0[lane] = lane_mask(yes);
    }
}

/// All bits for yes, none for no.
#[inline(always)]
fn lane_mask(yes: bool) -> u32 {
    (yes as u32).wrapping_neg()
}

macro_rules! mask_op {
    ($trait:ident, $f:ident, $op:tt) => {
        impl std::ops::$trait for M8 {
            type Output = M8;
            #[inline(always)]
            fn $f(self, o: M8) -> M8 {
                let mut out = self.0;
                for (v, o) in out.iter_mut().zip(o.0) {
                    *v $op o;
                }
                M8(out)
            }
        }
    };
}
mask_op!(BitAnd, bitand, &=);
mask_op!(BitOr, bitor, |=);

impl std::ops::Not for M8 {
    type Output = M8;
    #[inline(always)]
    fn not(self) -> M8 {
        M8(self.0.map(|v| !v))
    }
}

impl F8 {
    /// Every lane `v`.
    #[inline(always)]
    pub fn splat(v: f32) -> Self {
        F8([v; N])
    }

    #[inline(always)]
    fn map(self, f: impl Fn(f32) -> f32) -> Self {
        let mut out = self.0;
        for v in &mut out {
            *v = f(*v);
        }
        F8(out)
    }

    #[inline(always)]
    fn zip(self, o: Self, f: impl Fn(f32, f32) -> f32) -> Self {
        let mut out = self.0;
        for (v, o) in out.iter_mut().zip(o.0) {
            *v = f(*v, o);
        }
        F8(out)
    }

    /// |v| per lane.
    #[inline(always)]
    pub fn abs(self) -> Self {
        self.map(f32::abs)
    }

    /// √v per lane.
    #[inline(always)]
    pub fn sqrt(self) -> Self {
        self.map(f32::sqrt)
    }

    /// `f32::max` per lane (the other value where one is NaN).
    #[inline(always)]
    pub fn max(self, o: Self) -> Self {
        self.zip(o, f32::max)
    }

    /// `f32::clamp` per lane (NaN stays NaN).
    #[inline(always)]
    pub fn clamp(self, lo: f32, hi: f32) -> Self {
        self.map(|v| v.clamp(lo, hi))
    }

    /// Lanes neither infinite nor NaN.
    #[inline(always)]
    pub fn finite(self) -> M8 {
        self.abs().lt(F8::splat(f32::INFINITY))
    }

    /// `f32::next_up` per lane, without a branch (std's, written as selects).
    #[inline(always)]
    pub fn next_up(self) -> Self {
        self.step(1, f32::INFINITY)
    }

    /// `f32::next_down` per lane, without a branch.
    #[inline(always)]
    pub fn next_down(self) -> Self {
        self.step(0x8000_0001, f32::NEG_INFINITY)
    }

    /// The next float toward `end` (±∞): `tiny` (the least subnormal of that sign) from
    /// a zero, `end` and NaN kept.
    #[inline(always)]
    fn step(self, tiny: u32, end: f32) -> Self {
        let up = end > 0.0;
        let mut out = self.0;
        for v in &mut out {
            let bits = v.to_bits();
            let abs = bits & 0x7fff_ffff;
            // Away from zero where the value's sign is the direction's, else toward it.
            let outward = (bits == abs) == up;
            let stepped = if outward {
                bits.wrapping_add(1)
            } else {
                bits.wrapping_sub(1)
            };
            let next = if abs == 0 { tiny } else { stepped };
            let keep = v.is_nan() || *v == end;
            *v = if keep { *v } else { f32::from_bits(next) };
        }
        F8(out)
    }

    /// `f32::signum` per lane.
    #[inline(always)]
    pub fn signum(self) -> Self {
        self.map(f32::signum)
    }

    #[inline(always)]
    fn compare(self, o: Self, f: impl Fn(f32, f32) -> bool) -> M8 {
        M8(std::array::from_fn(|i| lane_mask(f(self.0[i], o.0[i]))))
    }

    /// Lanes below `o`.
    #[inline(always)]
    pub fn lt(self, o: Self) -> M8 {
        self.compare(o, |a, b| a < b)
    }

    /// Lanes at or below `o`.
    #[inline(always)]
    pub fn le(self, o: Self) -> M8 {
        self.compare(o, |a, b| a <= b)
    }

    /// Lanes at or above `o`.
    #[inline(always)]
    pub fn ge(self, o: Self) -> M8 {
        self.compare(o, |a, b| a >= b)
    }

    /// Lanes above `o`.
    #[inline(always)]
    pub fn gt(self, o: Self) -> M8 {
        self.compare(o, |a, b| a > b)
    }

    /// Lanes equal to `o` (IEEE: −0 equals 0, NaN equals nothing); named apart from
    /// `PartialEq::eq`, which compares all lanes at once.
    #[inline(always)]
    pub fn equals(self, o: Self) -> M8 {
        self.compare(o, |a, b| a == b)
    }

    /// `a` where `m`, else `b` (by bits, without a branch per lane).
    #[inline(always)]
    pub fn select(m: M8, a: Self, b: Self) -> Self {
        let mut out = a.0;
        for ((v, b), keep) in out.iter_mut().zip(b.0).zip(m.0) {
            *v = f32::from_bits((v.to_bits() & keep) | (b.to_bits() & !keep));
        }
        F8(out)
    }
}

macro_rules! lane_op {
    ($trait:ident, $f:ident, $op:tt) => {
        impl $trait for F8 {
            type Output = F8;
            #[inline(always)]
            fn $f(self, o: F8) -> F8 {
                self.zip(o, |a, b| a $op b)
            }
        }
    };
}
lane_op!(Add, add, +);
lane_op!(Sub, sub, -);
lane_op!(Mul, mul, *);
lane_op!(Div, div, /);

impl Neg for F8 {
    type Output = F8;
    #[inline(always)]
    fn neg(self) -> F8 {
        self.map(|a| -a)
    }
}

/// Eight 3-vectors, one per lane, as three [`F8`].
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct V8 {
    /// x of each lane.
    pub x: F8,
    /// y of each lane.
    pub y: F8,
    /// z of each lane.
    pub z: F8,
}

impl V8 {
    /// Every lane `v`.
    #[inline(always)]
    pub fn splat(v: Vec3) -> Self {
        V8 {
            x: F8::splat(v.x),
            y: F8::splat(v.y),
            z: F8::splat(v.z),
        }
    }

    /// The lanes from eight vectors.
    #[inline(always)]
    pub fn from_lanes(v: &[Vec3; N]) -> Self {
        V8 {
            x: F8(v.map(|v| v.x)),
            y: F8(v.map(|v| v.y)),
            z: F8(v.map(|v| v.z)),
        }
    }

    /// Lane `i` as a vector.
    #[inline(always)]
    pub fn lane(&self, i: usize) -> Vec3 {
        Vec3::new(self.x.0[i], self.y.0[i], self.z.0[i])
    }

    /// Each component times the lane's `s`.
    #[inline(always)]
    pub fn scale(self, s: F8) -> Self {
        V8 {
            x: self.x * s,
            y: self.y * s,
            z: self.z * s,
        }
    }

    /// `Vec3::dot`: (x·x' + y·y') + z·z'.
    #[inline(always)]
    pub fn dot(self, o: Self) -> F8 {
        self.x * o.x + self.y * o.y + self.z * o.z
    }

    /// `Vec3::cross`.
    #[inline(always)]
    pub fn cross(self, o: Self) -> Self {
        V8 {
            x: self.y * o.z - o.y * self.z,
            y: self.z * o.x - o.z * self.x,
            z: self.x * o.y - o.x * self.y,
        }
    }

    /// Componentwise |v|.
    #[inline(always)]
    pub fn abs(self) -> Self {
        V8 {
            x: self.x.abs(),
            y: self.y.abs(),
            z: self.z.abs(),
        }
    }

    /// `Vec3::normalize`: times 1/√(v·v).
    #[inline(always)]
    pub fn normalize(self) -> Self {
        self.scale(F8::splat(1.0) / self.dot(self).sqrt())
    }

    /// `Vec3::normalize_or_zero`: times 1/√(v·v) where that is finite and positive, else 0.
    #[inline(always)]
    pub fn normalize_or_zero(self) -> Self {
        let rcp = F8::splat(1.0) / self.dot(self).sqrt();
        // Finite and positive: 0 < rcp < ∞ (NaN fails both).
        let ok = rcp.gt(F8::splat(0.0)) & rcp.lt(F8::splat(f32::INFINITY));
        V8::select(ok, self.scale(rcp), V8::default())
    }

    /// `Vec3::any_orthonormal_pair` of unit vectors (Duff et al.'s branchless frame).
    #[inline(always)]
    pub fn any_orthonormal_pair(self) -> (Self, Self) {
        let one = F8::splat(1.0);
        let sign = self.z.signum();
        let a = -one / (sign + self.z);
        let b = self.x * self.y * a;
        (
            V8 {
                x: one + sign * self.x * self.x * a,
                y: sign * b,
                z: -sign * self.x,
            },
            V8 {
                x: b,
                y: sign + self.y * self.y * a,
                z: -self.y,
            },
        )
    }

    /// Lane by lane `a` where `m`, else `b`.
    #[inline(always)]
    pub fn select(m: M8, a: Self, b: Self) -> Self {
        V8 {
            x: F8::select(m, a.x, b.x),
            y: F8::select(m, a.y, b.y),
            z: F8::select(m, a.z, b.z),
        }
    }
}

impl Add for V8 {
    type Output = V8;
    #[inline(always)]
    fn add(self, o: V8) -> V8 {
        V8 {
            x: self.x + o.x,
            y: self.y + o.y,
            z: self.z + o.z,
        }
    }
}

impl Sub for V8 {
    type Output = V8;
    #[inline(always)]
    fn sub(self, o: V8) -> V8 {
        V8 {
            x: self.x - o.x,
            y: self.y - o.y,
            z: self.z - o.z,
        }
    }
}

impl Neg for V8 {
    type Output = V8;
    #[inline(always)]
    fn neg(self) -> V8 {
        V8 {
            x: -self.x,
            y: -self.y,
            z: -self.z,
        }
    }
}

/// Splits `px` into its channels: `planes[c][i] = px[i][c]` for the pixels both hold (the
/// shortest of the four lengths). With AVX2 eight pixels at a time, in registers.
pub fn split_channels(px: &[Vec3], planes: [&mut [f32]; 3]) {
    #[cfg(target_arch = "x86_64")]
    if crate::core::cpu::has_avx2() {
        // SAFETY: the processor has AVX2.
        return unsafe { split_channels_avx2(px, planes) };
    }
    split_channels_in(px, planes, 0);
}

/// [`split_channels`] from pixel `from` on, one value at a time.
#[inline(always)]
fn split_channels_in(px: &[Vec3], [x, y, z]: [&mut [f32]; 3], from: usize) {
    let n = px.len().min(x.len()).min(y.len()).min(z.len());
    for i in from..n {
        (x[i], y[i], z[i]) = (px[i].x, px[i].y, px[i].z);
    }
}

/// [`split_channels`] in AVX2: eight pixels are three loads of eight values; each channel's
/// eight sit in distinct lanes of the three (x0 x1 x2 in lanes 0 3 6 of the first, ...), so
/// two blends gather them and one permute puts them in order.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn split_channels_avx2(px: &[Vec3], [x, y, z]: [&mut [f32]; 3]) {
    use std::arch::x86_64::*;
    let n = px.len().min(x.len()).min(y.len()).min(z.len());
    // Per channel: the lanes of the second and third load it takes (blend masks), and the
    // permute that orders the gathered lanes.
    let order = |i: [i32; 8]| _mm256_setr_epi32(i[0], i[1], i[2], i[3], i[4], i[5], i[6], i[7]);
    let (ox, oy, oz) = (
        order([0, 3, 6, 1, 4, 7, 2, 5]),
        order([1, 4, 7, 2, 5, 0, 3, 6]),
        order([2, 5, 0, 3, 6, 1, 4, 7]),
    );
    let src = px.as_ptr() as *const f32;
    let whole = n / 8 * 8;
    for i in (0..whole).step_by(8) {
        // SAFETY: pixels i..i + 8 are within `px` (24 values) and every plane.
        let a = _mm256_loadu_ps(src.add(3 * i));
        let b = _mm256_loadu_ps(src.add(3 * i + 8));
        let c = _mm256_loadu_ps(src.add(3 * i + 16));
        // x: lanes 0 3 6 of a, 1 4 7 of b, 2 5 of c; y: 1 4 7 / 2 5 / 0 3 6; z: 2 5 / 0 3 6 / 1 4 7.
        let gx = _mm256_blend_ps::<0b0010_0100>(_mm256_blend_ps::<0b1001_0010>(a, b), c);
        let gy = _mm256_blend_ps::<0b0100_1001>(_mm256_blend_ps::<0b0010_0100>(a, b), c);
        let gz = _mm256_blend_ps::<0b1001_0010>(_mm256_blend_ps::<0b0100_1001>(a, b), c);
        _mm256_storeu_ps(x.as_mut_ptr().add(i), _mm256_permutevar8x32_ps(gx, ox));
        _mm256_storeu_ps(y.as_mut_ptr().add(i), _mm256_permutevar8x32_ps(gy, oy));
        _mm256_storeu_ps(z.as_mut_ptr().add(i), _mm256_permutevar8x32_ps(gz, oz));
    }
    split_channels_in(px, [x, y, z], whole);
}

/// The 8 × 8 transpose of eight rows of eight floats: lane `i` of output `j` is lane `j` of
/// row `i`. Pairs of rows interleaved, then quads, then the 128-bit halves exchanged.
///
/// # Safety
/// The CPU must have AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
pub unsafe fn transpose8(r: [std::arch::x86_64::__m256; 8]) -> [std::arch::x86_64::__m256; 8] {
    use std::arch::x86_64::*;
    let (lo, hi) = (_mm256_unpacklo_ps, _mm256_unpackhi_ps);
    let t = [
        lo(r[0], r[1]),
        hi(r[0], r[1]),
        lo(r[2], r[3]),
        hi(r[2], r[3]),
        lo(r[4], r[5]),
        hi(r[4], r[5]),
        lo(r[6], r[7]),
        hi(r[6], r[7]),
    ];
    let (even, odd) = (
        |a, b| _mm256_shuffle_ps::<0x44>(a, b),
        |a, b| _mm256_shuffle_ps::<0xee>(a, b),
    );
    let u = [
        even(t[0], t[2]),
        odd(t[0], t[2]),
        even(t[1], t[3]),
        odd(t[1], t[3]),
        even(t[4], t[6]),
        odd(t[4], t[6]),
        even(t[5], t[7]),
        odd(t[5], t[7]),
    ];
    let (first, second) = (
        |a, b| _mm256_permute2f128_ps::<0x20>(a, b),
        |a, b| _mm256_permute2f128_ps::<0x31>(a, b),
    );
    [
        first(u[0], u[4]),
        first(u[1], u[5]),
        first(u[2], u[6]),
        first(u[3], u[7]),
        second(u[0], u[4]),
        second(u[1], u[5]),
        second(u[2], u[6]),
        second(u[3], u[7]),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Vectors with every kind of value the scalar paths meet: unit, tiny, huge, zero,
    /// negative zero, infinite and NaN components.
    fn vectors() -> [Vec3; N] {
        [
            Vec3::new(0.3, -0.8, 0.52).normalize(),
            Vec3::new(1e-30, 2e-30, -1e-30),
            Vec3::new(3e30, -1e30, 2e30),
            Vec3::ZERO,
            Vec3::new(-0.0, 0.0, -1.0),
            Vec3::new(f32::INFINITY, 1.0, 0.0),
            Vec3::new(f32::NAN, 0.5, 0.5),
            Vec3::new(-0.6, 0.0, 0.8),
        ]
    }

    #[cfg(target_arch = "x86_64")]
    #[test]
    fn transpose8_exchanges_rows_and_lanes() {
        use std::arch::x86_64::*;
        if !crate::core::cpu::has_avx2() {
            return;
        }
        let m: [[f32; 8]; 8] =
            std::array::from_fn(|i| std::array::from_fn(|j| (10 * i + j) as f32));
        // SAFETY: the CPU has AVX2, checked above.
        let out = unsafe { transpose8(m.map(|r| _mm256_loadu_ps(r.as_ptr()))) };
        for (j, col) in out.iter().enumerate() {
            let mut v = [0f32; 8];
            // SAFETY: as above.
            unsafe { _mm256_storeu_ps(v.as_mut_ptr(), *col) };
            assert_eq!(v, std::array::from_fn(|i| m[i][j]), "output {j}");
        }
    }

    fn bits(v: Vec3) -> [u32; 3] {
        v.to_array().map(f32::to_bits)
    }

    #[test]
    fn next_floats_are_stds() {
        let specials = [
            0.0,
            -0.0,
            1.0,
            -1.0,
            f32::MIN_POSITIVE,
            -f32::MIN_POSITIVE,
            f32::from_bits(1),
            -f32::from_bits(1),
            f32::MAX,
            f32::MIN,
            f32::INFINITY,
            f32::NEG_INFINITY,
            f32::NAN,
            123.456,
            -7.5e-30,
            3.0e30,
        ];
        for chunk in specials.chunks_exact(N) {
            let v = F8(chunk.try_into().unwrap());
            for (i, &x) in chunk.iter().enumerate() {
                assert_eq!(v.next_up().0[i].to_bits(), x.next_up().to_bits(), "up {x}");
                assert_eq!(
                    v.next_down().0[i].to_bits(),
                    x.next_down().to_bits(),
                    "down {x}"
                );
            }
        }
    }

    #[test]
    fn lanes_are_glams_scalar_results_bit_for_bit() {
        let a = vectors();
        let mut b = vectors();
        b.rotate_left(3);
        let (la, lb) = (V8::from_lanes(&a), V8::from_lanes(&b));
        let (s, t) = la.normalize_or_zero().any_orthonormal_pair();
        for i in 0..N {
            let (x, y) = (a[i], b[i]);
            assert_eq!(la.dot(lb).0[i].to_bits(), x.dot(y).to_bits(), "dot {i}");
            assert_eq!(bits(la.cross(lb).lane(i)), bits(x.cross(y)), "cross {i}");
            if x.length_squared() > 0.0 && x.is_finite() {
                assert_eq!(bits(la.normalize().lane(i)), bits(x.normalize()), "{i}");
            }
            let n = x.normalize_or_zero();
            assert_eq!(
                bits(la.normalize_or_zero().lane(i)),
                bits(n),
                "normalize {i}"
            );
            let (ss, tt) = n.any_orthonormal_pair();
            assert_eq!(
                (bits(s.lane(i)), bits(t.lane(i))),
                (bits(ss), bits(tt)),
                "{i}"
            );
        }
    }

    #[test]
    fn split_channels_puts_each_channel_in_its_plane() {
        for n in [0usize, 1, 7, 8, 9, 16, 23, 41] {
            let px: Vec<Vec3> = (0..n)
                .map(|i| Vec3::new(i as f32, 1000.0 + i as f32, -(i as f32) - 0.5))
                .collect();
            let (mut x, mut y, mut z) = (vec![f32::NAN; n], vec![f32::NAN; n], vec![f32::NAN; n]);
            split_channels(&px, [&mut x, &mut y, &mut z]);
            for (i, p) in px.iter().enumerate() {
                assert_eq!([x[i], y[i], z[i]], p.to_array(), "n {n}, pixel {i}");
            }
            // The scalar path gives the same planes.
            let (mut sx, mut sy, mut sz) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
            split_channels_in(&px, [&mut sx, &mut sy, &mut sz], 0);
            assert_eq!((sx, sy, sz), (x, y, z), "n {n}");
        }
    }
}
