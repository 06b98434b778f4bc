//! The display camera's eye points for four film samples at once: [`DisplayCamera`]'s
//! screen point, ρ and cone hit (paper, eq. 2) in AVX2, f64 × 4.
//!
//! Why: that chain is two square roots and four divisions deep, and one sample at a time its
//! latency, not its instruction count, was most of the time of a projector film's camera
//! rays. The lanes run the same IEEE operations in the same order as the scalar code
//! ([`crate::display::Screen::point`], [`crate::display::Diffuser::rho_eta`],
//! [`Display::cone_hit`]), so every decided lane is bit for bit the scalar result. A lane
//! the quadratic's two-root case does not cover (a degenerate quadratic, no real root, a
//! non-finite value) is left undecided, and the caller computes it the scalar way.
//!
//! [`DisplayCamera`]: crate::display::cameras::DisplayCamera

use super::{DiffuserModel, Display};
use glam::{DVec3, Vec2};

/// Lanes per call.
pub const LANES: usize = 4;

/// The eyes of four film samples, as lanes. Lane `i` is decided where bit `i` of `decided`
/// is set: its screen point is (s.x, s.y, 0), and its eye is `e` where bit `i` of `found` is
/// set too (where it is not, the scalar code finds no eye either).
#[derive(Clone, Copy, Debug)]
pub struct EyeLanes {
    /// The screen points' x and y.
    pub s: [[f64; LANES]; 2],
    /// The eyes' x, y and z (meaningful in the lanes `found` sets).
    pub e: [[f64; LANES]; 3],
    /// The lanes computed here.
    pub decided: u8,
    /// The decided lanes whose cone meets the viewer line on the viewers' side.
    pub found: u8,
}

/// The eyes of the four raster positions `films` for the projector at display-space
/// `projector`; no lane decided unless the diffuser is conical.
///
/// # Safety
/// The CPU must have AVX2 ([`crate::core::cpu::has_avx2`]).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
pub unsafe fn eye_lanes(d: &Display, projector: DVec3, films: &[Vec2; LANES]) -> EyeLanes {
    use std::arch::x86_64::*;
    let mut out = EyeLanes {
        s: [[0.0; LANES]; 2],
        e: [[0.0; LANES]; 3],
        decided: 0,
        found: 0,
    };
    if d.diffuser.model != DiffuserModel::Conical {
        return out;
    }
    let set1 = |v: f64| _mm256_set1_pd(v);
    let lanes = |f: fn(&Vec2) -> f32| {
        _mm256_setr_pd(
            f(&films[0]) as f64,
            f(&films[1]) as f64,
            f(&films[2]) as f64,
            f(&films[3]) as f64,
        )
    };
    let (u, v) = (lanes(|f| f.x), lanes(|f| f.y));
    // Screen::point: -W/2 + u·W/rx, H/2 - v·H/ry, 0.
    let (size, r) = (d.screen.size, d.screen.resolution.as_dvec2());
    let sx = _mm256_add_pd(
        set1(-0.5 * size.x),
        _mm256_div_pd(_mm256_mul_pd(u, set1(size.x)), set1(r.x)),
    );
    let sy = _mm256_sub_pd(
        set1(0.5 * size.y),
        _mm256_div_pd(_mm256_mul_pd(v, set1(size.y)), set1(r.y)),
    );
    // Diffuser::rho_eta of s - p (conical): sign(dz)·dx / √(dy² + dz²); dz is the lanes' own.
    let (dx, dy) = (
        _mm256_sub_pd(sx, set1(projector.x)),
        _mm256_sub_pd(sy, set1(projector.y)),
    );
    let dz = 0.0 - projector.z;
    let rho = _mm256_div_pd(
        _mm256_mul_pd(set1(dz.signum()), dx),
        _mm256_sqrt_pd(_mm256_add_pd(_mm256_mul_pd(dy, dy), set1(dz * dz))),
    );
    // Display::cone_hit: q(t) = q0 + t·b on the viewer line, q0 = a - s.
    let a = d.viewers[0];
    let b = d.viewers[d.viewers.len() - 1] - a;
    let (q0x, q0y, q0z) = (
        _mm256_sub_pd(set1(a.x), sx),
        _mm256_sub_pd(set1(a.y), sy),
        set1(a.z - 0.0),
    );
    let r2 = _mm256_mul_pd(rho, rho);
    let qa = _mm256_sub_pd(
        set1(b.x * b.x),
        _mm256_mul_pd(r2, set1(b.y * b.y + b.z * b.z)),
    );
    let yz = _mm256_add_pd(_mm256_mul_pd(q0y, set1(b.y)), _mm256_mul_pd(q0z, set1(b.z)));
    let qb = _mm256_mul_pd(
        set1(2.0),
        _mm256_sub_pd(_mm256_mul_pd(q0x, set1(b.x)), _mm256_mul_pd(r2, yz)),
    );
    let yz2 = _mm256_add_pd(_mm256_mul_pd(q0y, q0y), _mm256_mul_pd(q0z, q0z));
    let qc = _mm256_sub_pd(_mm256_mul_pd(q0x, q0x), _mm256_mul_pd(r2, yz2));
    let roots = two_roots(qa, qb, qc);
    out.decided = _mm256_movemask_pd(roots.decided) as u8;
    if out.decided == 0 {
        return out;
    }
    // Each root's q, whether it is on the viewers' side with ρ's sign, and its distance from
    // the segment's middle; the nearer valid root wins, the first on a tie (Iterator::min_by).
    let at = |t: __m256d| {
        let q = [
            _mm256_add_pd(q0x, _mm256_mul_pd(set1(b.x), t)),
            _mm256_add_pd(q0y, _mm256_mul_pd(set1(b.y), t)),
            _mm256_add_pd(q0z, _mm256_mul_pd(set1(b.z), t)),
        ];
        let side = _mm256_cmp_pd::<_CMP_GT_OQ>(q[2], _mm256_setzero_pd());
        let sign = _mm256_cmp_pd::<_CMP_GE_OQ>(_mm256_mul_pd(q[0], rho), _mm256_setzero_pd());
        let far = abs(_mm256_sub_pd(t, set1(0.5)));
        (q, _mm256_and_pd(side, sign), far)
    };
    let (q1, valid1, far1) = at(roots.t[0]);
    let (q2, valid2, far2) = at(roots.t[1]);
    let nearer = _mm256_cmp_pd::<_CMP_LT_OQ>(far2, far1);
    let second = _mm256_and_pd(
        valid2,
        _mm256_or_pd(_mm256_andnot_pd(valid1, valid2), nearer),
    );
    let pick = |a: __m256d, b: __m256d| _mm256_blendv_pd(a, b, second);
    let e = [
        _mm256_add_pd(sx, pick(q1[0], q2[0])),
        _mm256_add_pd(sy, pick(q1[1], q2[1])),
        _mm256_add_pd(_mm256_setzero_pd(), pick(q1[2], q2[2])),
    ];
    out.found = _mm256_movemask_pd(_mm256_or_pd(valid1, valid2)) as u8 & out.decided;
    let lane = |v: __m256d| std::mem::transmute::<__m256d, [f64; LANES]>(v);
    (out.s, out.e) = ([lane(sx), lane(sy)], e.map(lane));
    out
}

/// The two roots of a·t² + b·t + c = 0 where the scalar `solve_quadratic` finds two, and the
/// lanes where it does with every value finite.
#[cfg(target_arch = "x86_64")]
struct TwoRoots {
    t: [std::arch::x86_64::__m256d; 2],
    decided: std::arch::x86_64::__m256d,
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
unsafe fn two_roots(
    a: std::arch::x86_64::__m256d,
    b: std::arch::x86_64::__m256d,
    c: std::arch::x86_64::__m256d,
) -> TwoRoots {
    use std::arch::x86_64::*;
    let zero = _mm256_setzero_pd();
    // For finite values max is f64::max; a non-finite lane is undecided anyway.
    let scale = _mm256_max_pd(_mm256_max_pd(abs(a), abs(b)), abs(c));
    let quadratic =
        _mm256_cmp_pd::<_CMP_GT_OQ>(abs(a), _mm256_mul_pd(_mm256_set1_pd(1e-14), scale));
    let disc = _mm256_sub_pd(
        _mm256_mul_pd(b, b),
        _mm256_mul_pd(_mm256_mul_pd(_mm256_set1_pd(4.0), a), c),
    );
    let real = _mm256_cmp_pd::<_CMP_GE_OQ>(disc, zero);
    // f64::signum: ±1 with b's sign (b is finite where the lane is decided).
    let sign_bit = _mm256_set1_pd(-0.0);
    let signum = _mm256_or_pd(_mm256_and_pd(b, sign_bit), _mm256_set1_pd(1.0));
    let q = _mm256_mul_pd(
        _mm256_set1_pd(-0.5),
        _mm256_add_pd(b, _mm256_mul_pd(signum, _mm256_sqrt_pd(disc))),
    );
    let nonzero = _mm256_cmp_pd::<_CMP_NEQ_OQ>(q, zero);
    let t = [_mm256_div_pd(q, a), _mm256_div_pd(c, q)];
    let mut decided = _mm256_and_pd(_mm256_and_pd(quadratic, real), nonzero);
    for v in [a, b, c, t[0], t[1]] {
        decided = _mm256_and_pd(decided, finite(v));
    }
    // scale > 0 follows from |a| > 1e-14·scale ≥ 0.
    TwoRoots { t, decided }
}

/// |v| lane by lane.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
unsafe fn abs(v: std::arch::x86_64::__m256d) -> std::arch::x86_64::__m256d {
    use std::arch::x86_64::*;
    _mm256_andnot_pd(_mm256_set1_pd(-0.0), v)
}

/// All ones where `v` is finite.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
unsafe fn finite(v: std::arch::x86_64::__m256d) -> std::arch::x86_64::__m256d {
    use std::arch::x86_64::*;
    _mm256_cmp_pd::<_CMP_EQ_OQ>(_mm256_sub_pd(v, v), _mm256_setzero_pd())
}
