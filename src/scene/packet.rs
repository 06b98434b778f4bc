//! Packet traversal of obvhs' compressed wide BVH (CWBVH8), which obvhs itself traverses one
//! ray at a time: up to eight rays of one octant walk the tree together, so each node is
//! fetched and decoded once for the packet instead of once per ray.
//!
//! Same hits, bit for bit, as [`CwBvh::ray_traverse`] and [`CwBvh::ray_traverse_miss`]: each
//! ray's child boxes are tested with obvhs' arithmetic (the same products, sums, minima and
//! maxima in the same order, its 1e-4 floor on the entry distance), and each ray meets its
//! nodes and primitives in obvhs' order (depth first, children by the octant's priority,
//! a node's primitives from the highest index down) with the same running `tmax`. Rays of
//! different octants would order children differently, so a packet is split by octant.
//!
//! The node test takes AVX2 (eight children in one register), chosen at run time; without it
//! every ray goes through obvhs alone.

#[cfg(target_arch = "x86_64")]
use crate::core::geometry::Ray;
use obvhs::cwbvh::node::CwBvhNode;
use obvhs::cwbvh::CwBvh;

/// Most rays in one packet.
pub const LANES: usize = 8;

/// obvhs' floor on a child box's entry distance (`cwbvh::node::EPSILON`, not exported).
const ENTRY_FLOOR: f32 = 0.0001;

/// Whether this CPU runs the packet path (AVX2), checked once.
pub fn available() -> bool {
    crate::core::cpu::has_avx2()
}

/// obvhs' octant code of a direction: bit 2, 1, 0 set where x, y, z are not negative
/// (its `ray_get_octant_inv4`, one byte of it).
#[inline(always)]
pub fn octant_inv(dir: glam::Vec3A) -> u32 {
    // The three `< 0` tests in one comparison.
    octant_of_negative(dir.cmplt(glam::Vec3A::ZERO).bitmask())
}

/// The octant code of the `< 0` tests' bits (bit 0, 1, 2 for x, y, z), reversed and
/// inverted by a table.
#[inline(always)]
fn octant_of_negative(negative: u32) -> u32 {
    const FROM_NEGATIVE: [u8; 8] = [7, 3, 5, 1, 6, 2, 4, 0];
    FROM_NEGATIVE[negative as usize & 7] as u32
}

/// What a query does at a primitive: test the rays `lanes` (a bit mask) against primitive
/// `id`, each within its current `tmax`.
pub trait PrimitiveTest {
    /// The mask of the `lanes` that hit `id` below their `tmax`, and their distances.
    fn test(&mut self, lanes: u8, id: usize, tmax: &[f32; LANES]) -> (u8, [f32; LANES]);
}

/// The query: nearest hit (every ray runs to the end, narrowing its `tmax`) or any hit (a
/// ray leaves the packet at its first hit).
#[derive(Clone, Copy, PartialEq, Eq)]
pub enum Query {
    /// Nearest hit.
    Nearest,
    /// Any hit.
    Any,
}

/// Traverses `bvh` with `rays` (one octant) for `query`, calling `prims` as obvhs calls its
/// closure. Returns the mask of lanes that hit (their hits are what `prims` recorded).
///
/// # Safety
/// The CPU must have AVX2 ([`available`]).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
pub unsafe fn traverse(
    bvh: &CwBvh,
    rays: &PacketRays,
    query: Query,
    prims: &mut impl PrimitiveTest,
) -> u8 {
    let mut tmax = rays.tmax;
    let all = rays.live;
    let mut hit = 0u8;
    if bvh.nodes.is_empty() || all == 0 {
        return hit;
    }
    let inv = rays.octant;
    let neg = [inv & 4 == 0, inv & 2 == 0, inv & 1 == 0];
    let bounds = Bounds::new(rays);
    let mut active = all;
    // (node, lanes whose parent test hit it): depth first, highest priority on top.
    let mut stack = Stack::default();
    stack.push((0, all, true));
    while let Some((index, lanes, try_bounds)) = stack.pop() {
        let lanes = lanes & active;
        if lanes == 0 {
            continue;
        }
        let node = bvh.nodes.get_unchecked(index as usize);
        let q = Decoded::new(node, neg);
        let contrib = HitBits::new(node, inv);
        // Below a node the bounds did not decide they rarely do: not tried there.
        let same = try_bounds
            .then(|| q.same_for_all(node, &bounds, lane_range(&tmax, lanes), &contrib))
            .flatten();
        let (by_lane, union) = match same {
            // Every lane would find these children: one mask serves them all.
            Some(children) => {
                let m = contrib.of(children);
                (LaneMasks::splat(m, lanes), m)
            }
            None => {
                let slabs = rays.slabs(node);
                let by_lane = contrib.of_lanes(lanes, |lane| q.entered(&slabs, lane, tmax[lane]));
                let union = by_lane.union();
                (by_lane, union)
            }
        };
        let (mut prim_union, node_union) = (union & 0x00ff_ffff, union & 0xff00_0000);
        // The node's primitives first, highest bit first, as obvhs does.
        while prim_union != 0 {
            let bit = 31 - prim_union.leading_zeros();
            prim_union &= !(1 << bit);
            let id = (node.primitive_base_idx + bit) as usize;
            let testing = by_lane.with(bit) & active;
            if testing == 0 {
                continue;
            }
            let (hits, t) = prims.test(testing, id, &tmax);
            hit |= hits;
            match query {
                Query::Nearest => {
                    each_lane(hits, |lane| tmax[lane] = t[lane]);
                }
                Query::Any => active &= !hits,
            }
        }
        if active == 0 {
            break;
        }
        // Children pushed lowest priority first, so the highest is visited next.
        let mut pending = node_union;
        while pending != 0 {
            let bit = pending.trailing_zeros();
            pending &= !(1 << bit);
            let slot = (bit - 24) ^ inv;
            let relative = (node.imask as u32 & !(u32::MAX << slot)).count_ones();
            stack.push((
                node.child_base_idx + relative,
                by_lane.with(bit),
                same.is_some(),
            ));
        }
    }
    hit
}

/// Each lane's hit mask (zero for lanes not traversing the node), to ask which lanes have a
/// given bit set in one step instead of lane by lane.
#[cfg(target_arch = "x86_64")]
struct LaneMasks(std::arch::x86_64::__m256i);

#[cfg(target_arch = "x86_64")]
impl LaneMasks {
    /// `m` for the `lanes`, zero for the others.
    #[target_feature(enable = "avx2")]
    #[inline]
    unsafe fn splat(m: u32, lanes: u8) -> Self {
        use std::arch::x86_64::*;
        LaneMasks(_mm256_and_si256(
            _mm256_set1_epi32(m as i32),
            bit_lanes(lanes as u32),
        ))
    }

    /// The OR of every lane's mask.
    #[target_feature(enable = "avx2")]
    #[inline]
    unsafe fn union(&self) -> u32 {
        or_across(self.0)
    }

    /// The lanes whose mask has `bit` set (bit i for lane i).
    #[target_feature(enable = "avx2")]
    #[inline]
    unsafe fn with(&self, bit: u32) -> u8 {
        use std::arch::x86_64::*;
        let top = _mm256_sll_epi32(self.0, _mm_cvtsi32_si128(31 - bit as i32));
        _mm256_movemask_ps(_mm256_castsi256_ps(top)) as u8
    }
}

/// Calls `f` with each lane set in `lanes`, lowest first: a loop of fixed length, which the
/// compiler unrolls, where all eight are set (most nodes of a coherent packet).
#[inline(always)]
pub fn each_lane(lanes: u8, f: impl FnMut(usize)) {
    if lanes == u8::MAX {
        (0..LANES).for_each(f);
    } else {
        Bits(lanes as u32).for_each(f);
    }
}

/// The smallest and largest `tmax` of the `lanes`.
#[inline(always)]
fn lane_range(tmax: &[f32; LANES], lanes: u8) -> (f32, f32) {
    let (mut lo, mut hi) = (f32::INFINITY, f32::NEG_INFINITY);
    each_lane(lanes, |lane| {
        (lo, hi) = (lo.min(tmax[lane]), hi.max(tmax[lane]))
    });
    (lo, hi)
}

/// The packet's rays as intervals: per axis the least and greatest origin and inverse
/// direction over its lanes.
struct Bounds {
    origin: [glam::Vec3A; 2],
    inv_dir: [glam::Vec3A; 2],
}

impl Bounds {
    /// Over every lane: those past the rays repeat a ray.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    #[inline]
    unsafe fn new(rays: &PacketRays) -> Self {
        let range = |v: &[[f32; LANES]; 3]| {
            let r = [
                lane_min_max(&v[0]),
                lane_min_max(&v[1]),
                lane_min_max(&v[2]),
            ];
            [
                glam::Vec3A::new(r[0].0, r[1].0, r[2].0),
                glam::Vec3A::new(r[0].1, r[1].1, r[2].1),
            ]
        };
        Bounds {
            origin: range(&rays.origin),
            inv_dir: range(&rays.inv_dir),
        }
    }
}

/// The least and greatest of eight values (none NaN).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
unsafe fn lane_min_max(v: &[f32; LANES]) -> (f32, f32) {
    use std::arch::x86_64::*;
    let v = _mm256_loadu_ps(v.as_ptr());
    let (lo, hi) = (_mm256_castps256_ps128(v), _mm256_extractf128_ps::<1>(v));
    let (min, max) = (_mm_min_ps(lo, hi), _mm_max_ps(lo, hi));
    let (min, max) = (
        _mm_min_ps(min, _mm_movehl_ps(min, min)),
        _mm_max_ps(max, _mm_movehl_ps(max, max)),
    );
    (
        _mm_cvtss_f32(_mm_min_ps(min, _mm_movehdup_ps(min))),
        _mm_cvtss_f32(_mm_max_ps(max, _mm_movehdup_ps(max))),
    )
}

/// Eight rays' seven floats each (origin, direction, `t_max`) as seven vectors of eight
/// lanes, and a vector of zeros: one masked load per ray and an 8 × 8 transpose.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
unsafe fn transposed(rays: &[&Ray; LANES]) -> [std::arch::x86_64::__m256; 8] {
    use std::arch::x86_64::*;
    // A `Ray` is seven floats (`repr(C)`); the masked load reads nothing past them.
    let seven = _mm256_setr_epi32(-1, -1, -1, -1, -1, -1, -1, 0);
    let r = rays.map(|r| _mm256_maskload_ps(std::ptr::from_ref(r).cast::<f32>(), seven));
    crate::core::lanes::transpose8(r)
}

/// Up to eight rays as lanes (structure of arrays), gathered once per packet for the node
/// tests ([`PacketRays::slabs`]) and the triangle tests ([`ShearedLanes`]). Lanes not live
/// repeat a live one and are never tested.
pub struct PacketRays {
    /// The lanes that hold a ray to trace (bit k for lane k).
    live: u8,
    origin: [[f32; LANES]; 3],
    /// The directions as given: the triangle test shears by them.
    dir: [[f32; LANES]; 3],
    /// obvhs' inverse directions: `Ray::new`'s `safe_inverse` of each direction + 0.
    inv_dir: [[f32; LANES]; 3],
    /// Each ray's `t_max`; ∞ where not live.
    tmax: [f32; LANES],
    /// The rays' shared octant code ([`octant_inv`]).
    octant: u32,
}

#[cfg(target_arch = "x86_64")]
impl PacketRays {
    /// The first `n` of `rays` (the rest copies of them). None unless every ray is in the
    /// same octant.
    ///
    /// # Safety
    /// The CPU must have AVX2.
    #[target_feature(enable = "avx2")]
    #[inline]
    pub unsafe fn new(rays: &[&Ray; LANES], n: usize) -> Option<Self> {
        let [ox, oy, oz, dx, dy, dz, t_max, _] = transposed(rays);
        Self::from_columns([ox, oy, oz], [dx, dy, dz], t_max, ((1u32 << n) - 1) as u8)
    }

    /// Rays of unlimited length from lane k of `origins` along `dir`, for the `live` lanes
    /// (at least one). One direction is one octant, so never None.
    ///
    /// # Safety
    /// The CPU must have AVX2.
    #[target_feature(enable = "avx2")]
    #[inline]
    pub unsafe fn toward(
        origins: &crate::core::lanes::V8,
        dir: glam::Vec3,
        live: u8,
    ) -> Option<Self> {
        use std::arch::x86_64::*;
        debug_assert!(live != 0);
        let mut o = [origins.x.0, origins.y.0, origins.z.0];
        if live != u8::MAX {
            // Lanes not live take the first live lane's origin, so the bounds stay tight.
            let first = live.trailing_zeros() as usize;
            for k in (0..LANES).filter(|&k| live & (1 << k) == 0) {
                for a in &mut o {
                    a[k] = a[first];
                }
            }
        }
        let load = |v: &[f32; LANES]| _mm256_loadu_ps(v.as_ptr());
        let d = dir.to_array().map(|c| _mm256_set1_ps(c));
        Self::from_columns(
            o.each_ref().map(load),
            d,
            _mm256_set1_ps(f32::INFINITY),
            live,
        )
    }

    /// The packet from its lanes, with obvhs' inverse directions in one vector division per
    /// axis: the same IEEE operations as its `safe_inverse`, so the same bits.
    #[target_feature(enable = "avx2")]
    #[inline]
    unsafe fn from_columns(
        origin: [std::arch::x86_64::__m256; 3],
        dir: [std::arch::x86_64::__m256; 3],
        t_max: std::arch::x86_64::__m256,
        live: u8,
    ) -> Option<Self> {
        use std::arch::x86_64::*;
        let store = |v: __m256| {
            let mut a = [0.0; LANES];
            _mm256_storeu_ps(a.as_mut_ptr(), v);
            a
        };
        let dead = _mm256_castsi256_ps(bit_lanes(!live as u32));
        let tmax = _mm256_blendv_ps(t_max, _mm256_set1_ps(f32::INFINITY), dead);
        let zero = _mm256_setzero_ps();
        let mut negative = [0; 3];
        let mut inv_dir = [zero; 3];
        for (a, d) in dir.into_iter().enumerate() {
            // + 0 turns -0 into +0, as `Accel`'s rays for obvhs do.
            let d = _mm256_add_ps(d, zero);
            negative[a] = _mm256_movemask_ps(_mm256_cmp_ps::<_CMP_LT_OQ>(d, zero));
            // safe_inverse: ±1/ε (exactly ±2^23) where |d| ≤ ε, else 1/d.
            let small = _mm256_cmp_ps::<_CMP_LE_OQ>(abs(d), _mm256_set1_ps(f32::EPSILON));
            let sign = _mm256_and_ps(d, _mm256_set1_ps(-0.0));
            let clamped = _mm256_or_ps(sign, _mm256_set1_ps(1.0 / f32::EPSILON));
            let inv = _mm256_div_ps(_mm256_set1_ps(1.0), d);
            inv_dir[a] = _mm256_blendv_ps(inv, clamped, small);
        }
        if negative.iter().any(|&m| m != 0 && m != 0xff) {
            return None;
        }
        // The shared signs, as octant_inv's bits.
        let code = (negative[0] & 1) | (negative[1] & 1) << 1 | (negative[2] & 1) << 2;
        Some(PacketRays {
            live,
            origin: origin.map(store),
            dir: dir.map(store),
            inv_dir: inv_dir.map(store),
            tmax: store(tmax),
            octant: octant_of_negative(code as u32),
        })
    }

    /// Lane `k`'s ray, as it was given.
    pub fn ray(&self, k: usize) -> Ray {
        let v = |c: &[[f32; LANES]; 3]| glam::Vec3::new(c[0][k], c[1][k], c[2][k]);
        Ray {
            origin: v(&self.origin),
            dir: v(&self.dir),
            t_max: self.tmax[k],
        }
    }

    /// `node`'s slab terms for every lane: per component the same product and difference
    /// obvhs' `Vec3A` arithmetic takes, so the same bits.
    #[target_feature(enable = "avx2")]
    #[inline]
    unsafe fn slabs(&self, node: &CwBvhNode) -> Slabs {
        use std::arch::x86_64::*;
        let extent = node.compute_extent();
        let mut s = Slabs {
            scale: [[0.0; LANES]; 3],
            offset: [[0.0; LANES]; 3],
        };
        for a in 0..3 {
            let inv = _mm256_loadu_ps(self.inv_dir[a].as_ptr());
            let origin = _mm256_loadu_ps(self.origin[a].as_ptr());
            let scale = _mm256_mul_ps(_mm256_set1_ps(extent[a]), inv);
            let d = _mm256_sub_ps(_mm256_set1_ps(node.p[a]), origin);
            _mm256_storeu_ps(s.scale[a].as_mut_ptr(), scale);
            _mm256_storeu_ps(s.offset[a].as_mut_ptr(), _mm256_mul_ps(d, inv));
        }
        s
    }
}

/// A node's slab terms per axis and lane: obvhs' `adj_dir_inv` (the quantization step times
/// the inverse direction) and `adj_origin` ((node origin − ray origin) × inverse direction).
struct Slabs {
    scale: [[f32; LANES]; 3],
    offset: [[f32; LANES]; 3],
}

/// A node to visit, the lanes whose parent test hit it, and whether to try the packet's
/// bounds on it.
type Entry = (u32, u8, bool);

/// The traversal stack: on the stack frame up to a depth no sane tree reaches, then spilling
/// to the heap. The inline slots start uninitialized: writing 96 entries for every traversal
/// cost more than a shallow traversal's pushes.
struct Stack {
    inline: [std::mem::MaybeUninit<Entry>; 96],
    len: usize,
    spill: Vec<Entry>,
}

impl Default for Stack {
    fn default() -> Self {
        Stack {
            // A constant repeat: a run-time one copies the (undefined) value into every
            // slot, which the compiler made a 760-byte memset per traversal.
            inline: [const { std::mem::MaybeUninit::uninit() }; 96],
            len: 0,
            spill: Vec::new(),
        }
    }
}

impl Stack {
    #[inline(always)]
    fn push(&mut self, entry: Entry) {
        if self.len < self.inline.len() {
            self.inline[self.len].write(entry);
            self.len += 1;
        } else {
            self.spill.push(entry);
        }
    }

    #[inline(always)]
    fn pop(&mut self) -> Option<Entry> {
        if let Some(e) = self.spill.pop() {
            return Some(e);
        }
        self.len = self.len.checked_sub(1)?;
        // SAFETY: slots below `len` were written by `push`.
        Some(unsafe { self.inline[self.len].assume_init() })
    }
}

/// Set bits of a word, lowest first, as indices.
struct Bits(u32);

impl Iterator for Bits {
    type Item = usize;
    #[inline(always)]
    fn next(&mut self) -> Option<usize> {
        if self.0 == 0 {
            return None;
        }
        let b = self.0.trailing_zeros();
        self.0 &= self.0 - 1;
        Some(b as usize)
    }
}

/// Per child position, what a hit on it adds to obvhs' 32-bit hit mask: for an inner child
/// one bit at 24 + its priority, for a leaf its primitives' bits (unary count at its offset).
/// This is obvhs' `get_child_and_index_bits` unpacked, one 32-bit word per child.
#[cfg(target_arch = "x86_64")]
struct HitBits(std::arch::x86_64::__m256i);

#[cfg(target_arch = "x86_64")]
impl HitBits {
    #[target_feature(enable = "avx2")]
    #[inline]
    unsafe fn new(node: &CwBvhNode, inv: u32) -> Self {
        use std::arch::x86_64::*;
        let mut out = [0u32; 8];
        for (c, o) in out.iter_mut().enumerate() {
            let meta = node.child_meta[c] as u32;
            let inner = (meta & (meta << 1)) & 0x10 != 0;
            let index = if inner { meta ^ inv } else { meta } & 0x1f;
            *o = ((meta >> 5) & 0x7) << index;
        }
        HitBits(_mm256_loadu_si256(out.as_ptr() as *const __m256i))
    }

    /// The child positions that add nothing to the hit mask (empty slots).
    #[target_feature(enable = "avx2")]
    #[inline]
    unsafe fn empty(&self) -> u32 {
        use std::arch::x86_64::*;
        let zero = _mm256_cmpeq_epi32(self.0, _mm256_setzero_si256());
        _mm256_movemask_ps(_mm256_castsi256_ps(zero)) as u32
    }

    /// obvhs' hit mask for the children set in `children` (bit c for position c): the OR of
    /// their words, without a branch per child.
    #[target_feature(enable = "avx2")]
    #[inline]
    unsafe fn of(&self, children: u32) -> u32 {
        use std::arch::x86_64::*;
        or_across(_mm256_and_si256(self.0, bit_lanes(children)))
    }

    /// Every lane's hit mask at once: lane `l` of the result is [`HitBits::of`] the children
    /// `entered(l)` sets (all bits of a child's word where entered) for the `lanes`, zero for
    /// the others. The eight ORs across words are one transposing reduction instead of eight.
    #[target_feature(enable = "avx2")]
    #[inline]
    unsafe fn of_lanes(
        &self,
        lanes: u8,
        mut entered: impl FnMut(usize) -> std::arch::x86_64::__m256,
    ) -> LaneMasks {
        use std::arch::x86_64::*;
        let mut picked = [_mm256_setzero_si256(); LANES];
        each_lane(lanes, |lane| {
            picked[lane] = _mm256_and_si256(self.0, _mm256_castps_si256(entered(lane)));
        });
        // Pairs, then quads, of lanes ORed within each 128-bit half...
        let pair = |a, b| _mm256_or_si256(_mm256_unpacklo_epi32(a, b), _mm256_unpackhi_epi32(a, b));
        let quad = |a, b| _mm256_or_si256(_mm256_unpacklo_epi64(a, b), _mm256_unpackhi_epi64(a, b));
        let [p0, p1, p2, p3, p4, p5, p6, p7] = picked;
        let low = quad(pair(p0, p1), pair(p2, p3));
        let high = quad(pair(p4, p5), pair(p6, p7));
        // ...then the halves: lanes 0-3 from `low`, 4-7 from `high`.
        LaneMasks(_mm256_or_si256(
            _mm256_permute2x128_si256::<0x20>(low, high),
            _mm256_permute2x128_si256::<0x31>(low, high),
        ))
    }
}

/// All bits of word `i` set where bit `i` of `bits` is, for `i` below 8.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
unsafe fn bit_lanes(bits: u32) -> std::arch::x86_64::__m256i {
    use std::arch::x86_64::*;
    let bit = _mm256_setr_epi32(1, 2, 4, 8, 16, 32, 64, 128);
    let set = _mm256_and_si256(_mm256_set1_epi32(bits as i32), bit);
    _mm256_cmpeq_epi32(set, bit)
}

/// The OR of a vector's eight words.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
unsafe fn or_across(v: std::arch::x86_64::__m256i) -> u32 {
    use std::arch::x86_64::*;
    let half = _mm_or_si128(_mm256_castsi256_si128(v), _mm256_extracti128_si256::<1>(v));
    let quarter = _mm_or_si128(half, _mm_shuffle_epi32::<0b01_00_11_10>(half));
    let word = _mm_or_si128(quarter, _mm_shuffle_epi32::<0b10_11_00_01>(quarter));
    _mm_cvtsi128_si32(word) as u32
}

/// A node's quantized child planes as floats, the near and far plane per axis already picked
/// by the packet's direction signs, as obvhs picks them per ray.
#[cfg(target_arch = "x86_64")]
struct Decoded {
    near: [std::arch::x86_64::__m256; 3],
    far: [std::arch::x86_64::__m256; 3],
}

#[cfg(target_arch = "x86_64")]
impl Decoded {
    #[target_feature(enable = "avx2")]
    #[inline]
    unsafe fn new(node: &CwBvhNode, neg: [bool; 3]) -> Self {
        let lo = [
            planes(&node.child_min_x),
            planes(&node.child_min_y),
            planes(&node.child_min_z),
        ];
        let hi = [
            planes(&node.child_max_x),
            planes(&node.child_max_y),
            planes(&node.child_max_z),
        ];
        let mut d = Decoded { near: lo, far: hi };
        for a in 0..3 {
            if neg[a] {
                d.near[a] = hi[a];
                d.far[a] = lo[a];
            }
        }
        d
    }

    /// Which of the eight children ray `lane` enters below `tmax` (all bits set where it
    /// does): obvhs' `intersect_ray_simd`, eight children at once instead of two times four.
    #[target_feature(enable = "avx2")]
    #[inline]
    unsafe fn entered(&self, slabs: &Slabs, lane: usize, tmax: f32) -> std::arch::x86_64::__m256 {
        use std::arch::x86_64::*;
        let mut t_near = [_mm256_setzero_ps(); 3];
        let mut t_far = [_mm256_setzero_ps(); 3];
        for a in 0..3 {
            let scale = _mm256_set1_ps(slabs.scale[a][lane]);
            let offset = _mm256_set1_ps(slabs.offset[a][lane]);
            t_near[a] = _mm256_add_ps(_mm256_mul_ps(self.near[a], scale), offset);
            t_far[a] = _mm256_add_ps(_mm256_mul_ps(self.far[a], scale), offset);
        }
        let entry = _mm256_max_ps(t_near[0], _mm256_max_ps(t_near[1], t_near[2]));
        let exit = _mm256_min_ps(t_far[0], _mm256_min_ps(t_far[1], t_far[2]));
        let entry = _mm256_max_ps(entry, _mm256_set1_ps(ENTRY_FLOOR));
        let exit = _mm256_min_ps(exit, _mm256_set1_ps(tmax));
        _mm256_cmp_ps::<_CMP_LE_OQ>(entry, exit)
    }
}

#[cfg(target_arch = "x86_64")]
impl Decoded {
    /// The children every ray of the packet enters below its `tmax` (in `tmax`'s range), where
    /// the packet's bounds decide every child for every lane; `None` where they do not.
    ///
    /// Exact, not approximate: each lane's distances are `q · s + o` with `s` and `o` from its
    /// origin and inverse direction, and rounded products and sums are monotone in each
    /// argument (q ≥ 0). So the same operations on the packet's bounds bound every lane's
    /// entry and exit as computed, and where the bounds say hit (or miss), each lane's own test
    /// ([`Decoded::hits`]) says so too. With a bound not finite it decides nothing.
    #[target_feature(enable = "avx2")]
    #[inline]
    unsafe fn same_for_all(
        &self,
        node: &CwBvhNode,
        b: &Bounds,
        tmax: (f32, f32),
        contrib: &HitBits,
    ) -> Option<u32> {
        use std::arch::x86_64::*;
        let extent = node.compute_extent();
        let p = glam::Vec3A::from(node.p);
        let scale = [extent * b.inv_dir[0], extent * b.inv_dir[1]];
        let (d_lo, d_hi) = (p - b.origin[1], p - b.origin[0]);
        let corners = [
            d_lo * b.inv_dir[0],
            d_lo * b.inv_dir[1],
            d_hi * b.inv_dir[0],
            d_hi * b.inv_dir[1],
        ];
        let offset = [
            corners[0].min(corners[1]).min(corners[2].min(corners[3])),
            corners[0].max(corners[1]).max(corners[2].max(corners[3])),
        ];
        let finite = scale[0].is_finite()
            && scale[1].is_finite()
            && offset[0].is_finite()
            && offset[1].is_finite();
        if !finite {
            return None;
        }
        // [lower, upper] bounds of each lane's entry and exit, eight children at once.
        let mut entry = [_mm256_set1_ps(ENTRY_FLOOR); 2];
        let mut exit = [_mm256_set1_ps(tmax.0), _mm256_set1_ps(tmax.1)];
        for a in 0..3 {
            for k in 0..2 {
                let s = _mm256_set1_ps(scale[k][a]);
                let o = _mm256_set1_ps(offset[k][a]);
                let near = _mm256_add_ps(_mm256_mul_ps(self.near[a], s), o);
                let far = _mm256_add_ps(_mm256_mul_ps(self.far[a], s), o);
                entry[k] = _mm256_max_ps(entry[k], near);
                exit[k] = _mm256_min_ps(exit[k], far);
            }
        }
        let hit = _mm256_movemask_ps(_mm256_cmp_ps::<_CMP_LE_OQ>(entry[1], exit[0])) as u32;
        let miss = _mm256_movemask_ps(_mm256_cmp_ps::<_CMP_GT_OQ>(entry[0], exit[1])) as u32;
        (hit | miss | contrib.empty() == 0xff).then_some(hit)
    }
}

/// Eight quantized planes (one per child) as floats.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
unsafe fn planes(q: &[u8; 8]) -> std::arch::x86_64::__m256 {
    use std::arch::x86_64::*;
    let bytes = _mm_loadl_epi64(q.as_ptr() as *const __m128i);
    _mm256_cvtepi32_ps(_mm256_cvtepu8_epi32(bytes))
}

/// Up to eight rays prepared for the watertight triangle test ([`crate::scene::shape::ShearedRay`])
/// that share one axis permutation, as a structure of arrays: the origin's and the shear's
/// components in the permuted order.
#[cfg(target_arch = "x86_64")]
pub struct ShearedLanes {
    axes: [usize; 3],
    origin: [std::arch::x86_64::__m256; 3],
    shear: [std::arch::x86_64::__m256; 3],
}

#[cfg(target_arch = "x86_64")]
impl ShearedLanes {
    /// The lanes of `rays` sheared as [`crate::scene::shape::ShearedRay::new`] does, with
    /// the same IEEE operations lane by lane; none unless every ray has the same axis
    /// permutation.
    ///
    /// # Safety
    /// The CPU must have AVX2.
    #[target_feature(enable = "avx2")]
    pub unsafe fn new(rays: &PacketRays) -> Option<Self> {
        use std::arch::x86_64::*;
        let load = |v: &[f32; LANES]| _mm256_loadu_ps(v.as_ptr());
        let ([ox, oy, oz], [dx, dy, dz]) = (
            rays.origin.each_ref().map(load),
            rays.dir.each_ref().map(load),
        );
        // ShearedRay::axes lane by lane: z is x where |x| is largest, else y if |y| > |z|.
        let abs = |v: __m256| _mm256_andnot_ps(_mm256_set1_ps(-0.0), v);
        let (ax, ay, az) = (abs(dx), abs(dy), abs(dz));
        let gt = |a: __m256, b: __m256| _mm256_cmp_ps::<_CMP_GT_OQ>(a, b);
        let x_largest = _mm256_movemask_ps(_mm256_and_ps(gt(ax, ay), gt(ax, az)));
        let y_over_z = _mm256_movemask_ps(gt(ay, az));
        let kz = match (x_largest, y_over_z) {
            (0xff, _) => 0,
            (0, 0xff) => 1,
            (0, 0) => 2,
            _ => return None,
        };
        let kx = (kz + 1) % 3;
        let axes = [kx, (kx + 1) % 3, kz];
        let (o, d) = ([ox, oy, oz], [dx, dy, dz]);
        let minus = |v: __m256| _mm256_xor_ps(v, _mm256_set1_ps(-0.0));
        let dz = d[axes[2]];
        Some(ShearedLanes {
            axes,
            origin: axes.map(|a| o[a]),
            shear: [
                _mm256_div_ps(minus(d[axes[0]]), dz),
                _mm256_div_ps(minus(d[axes[1]]), dz),
                _mm256_div_ps(_mm256_set1_ps(1.0), dz),
            ],
        })
    }
}

/// Eight lanes' results of one triangle: which hit, which must be decided by the scalar test
/// (an edge function is exactly zero, where it goes to f64), and the distances and
/// barycentrics.
#[cfg(target_arch = "x86_64")]
pub struct TriangleLanes {
    /// Lanes that hit, below their `tmax`.
    pub hit: u8,
    /// Lanes the scalar test must decide.
    pub scalar: u8,
    /// Hit distances (meaningful in the `hit` lanes only).
    pub t: [f32; LANES],
    /// Barycentrics of p1 (likewise).
    pub u: [f32; LANES],
    /// Barycentrics of p2 (likewise).
    pub v: [f32; LANES],
}

#[cfg(target_arch = "x86_64")]
impl TriangleLanes {
    /// No lane hits, none for the scalar test.
    const MISS: TriangleLanes = TriangleLanes {
        hit: 0,
        scalar: 0,
        t: [0.0; LANES],
        u: [0.0; LANES],
        v: [0.0; LANES],
    };
}

/// The watertight test of [`crate::scene::shape::Triangle::intersect`] on eight rays at
/// once: the same IEEE operations in the same order per lane, so the same results bit for
/// bit, except the lanes it hands back as `scalar`.
///
/// # Safety
/// The CPU must have AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
pub unsafe fn triangle(
    p: &[glam::Vec3; 3],
    r: &ShearedLanes,
    tmax: &[f32; LANES],
) -> TriangleLanes {
    use crate::core::geometry::gamma;
    use std::arch::x86_64::*;
    let [kx, ky, kz] = r.axes;
    let zero = _mm256_setzero_ps();
    let mut sheared = [[zero; 3]; 3];
    for (out, v) in sheared.iter_mut().zip(p) {
        // As an array: indexing a Vec3 by a run-time axis is a branch per component.
        let v = v.to_array();
        let qx = _mm256_sub_ps(_mm256_set1_ps(v[kx]), r.origin[0]);
        let qy = _mm256_sub_ps(_mm256_set1_ps(v[ky]), r.origin[1]);
        let qz = _mm256_sub_ps(_mm256_set1_ps(v[kz]), r.origin[2]);
        *out = [
            _mm256_add_ps(qx, _mm256_mul_ps(r.shear[0], qz)),
            _mm256_add_ps(qy, _mm256_mul_ps(r.shear[1], qz)),
            qz,
        ];
    }
    let [p0, p1, p2] = sheared;
    let (e0, e1, e2) = (edge(p1, p2), edge(p2, p0), edge(p0, p1));
    let on_edge = any_cmp::<_CMP_EQ_OQ>(e0, e1, e2);
    let any_neg = any_cmp::<_CMP_LT_OQ>(e0, e1, e2);
    let any_pos = any_cmp::<_CMP_GT_OQ>(e0, e1, e2);
    let outside = _mm256_and_ps(any_neg, any_pos);
    // Every lane passes beside the triangle: nothing after this can make a hit.
    if _mm256_movemask_ps(_mm256_andnot_ps(on_edge, outside)) == 0xff {
        return TriangleLanes::MISS;
    }
    let det = _mm256_add_ps(_mm256_add_ps(e0, e1), e2);
    let det_ok = _mm256_and_ps(
        _mm256_cmp_ps::<_CMP_NEQ_OQ>(det, zero),
        _mm256_cmp_ps::<_CMP_LT_OQ>(abs(det), _mm256_set1_ps(f32::INFINITY)),
    );
    let sz = r.shear[2];
    let t_scaled = _mm256_mul_ps(
        _mm256_add_ps(
            _mm256_add_ps(_mm256_mul_ps(e0, p0[2]), _mm256_mul_ps(e1, p1[2])),
            _mm256_mul_ps(e2, p2[2]),
        ),
        sz,
    );
    let tmax_v = _mm256_loadu_ps(tmax.as_ptr());
    let t_det = _mm256_mul_ps(tmax_v, det);
    let inside_neg = _mm256_and_ps(
        _mm256_cmp_ps::<_CMP_LT_OQ>(t_scaled, zero),
        _mm256_cmp_ps::<_CMP_GT_OQ>(t_scaled, t_det),
    );
    let inside_pos = _mm256_and_ps(
        _mm256_cmp_ps::<_CMP_GT_OQ>(t_scaled, zero),
        _mm256_cmp_ps::<_CMP_LT_OQ>(t_scaled, t_det),
    );
    let inside = _mm256_blendv_ps(
        inside_pos,
        inside_neg,
        _mm256_cmp_ps::<_CMP_LT_OQ>(det, zero),
    );
    // No lane within the triangle and (0, tmax), none left to the scalar test: the error
    // bound cannot make a hit.
    let open = _mm256_andnot_ps(outside, _mm256_and_ps(det_ok, inside));
    if _mm256_movemask_ps(_mm256_or_ps(open, on_edge)) == 0 {
        return TriangleLanes::MISS;
    }
    let inv = _mm256_div_ps(_mm256_set1_ps(1.0), det);
    let t = _mm256_mul_ps(t_scaled, inv);
    // pbrt-v3's bound on t's rounding error, as Triangle::t_error_bound computes it.
    let max_z = _mm256_mul_ps(max3(p0[2], p1[2], p2[2]), abs(sz));
    let max_x = max3(p0[0], p1[0], p2[0]);
    let max_y = max3(p0[1], p1[1], p2[1]);
    let (g2, g3, g5) = (
        _mm256_set1_ps(gamma(2.0)),
        _mm256_set1_ps(gamma(3.0)),
        _mm256_set1_ps(gamma(5.0)),
    );
    let delta_z = _mm256_mul_ps(g3, max_z);
    let delta_x = _mm256_mul_ps(g5, _mm256_add_ps(max_x, max_z));
    let delta_y = _mm256_mul_ps(g5, _mm256_add_ps(max_y, max_z));
    let delta_e = _mm256_mul_ps(
        _mm256_set1_ps(2.0),
        _mm256_add_ps(
            _mm256_add_ps(
                _mm256_mul_ps(_mm256_mul_ps(g2, max_x), max_y),
                _mm256_mul_ps(delta_y, max_x),
            ),
            _mm256_mul_ps(delta_x, max_y),
        ),
    );
    let max_e = max3(e0, e1, e2);
    let bound = _mm256_mul_ps(
        _mm256_mul_ps(
            _mm256_set1_ps(3.0),
            _mm256_add_ps(
                _mm256_add_ps(
                    _mm256_mul_ps(_mm256_mul_ps(g3, max_e), max_z),
                    _mm256_mul_ps(delta_e, max_z),
                ),
                _mm256_mul_ps(delta_z, max_e),
            ),
        ),
        abs(inv),
    );
    let beyond_error = _mm256_cmp_ps::<_CMP_GT_OQ>(t, bound);
    let below_tmax = _mm256_cmp_ps::<_CMP_LT_OQ>(t, tmax_v);
    let hit = _mm256_and_ps(open, _mm256_and_ps(beyond_error, below_tmax));
    let scalar = _mm256_movemask_ps(on_edge) as u8;
    let mut out = TriangleLanes {
        hit: _mm256_movemask_ps(hit) as u8 & !scalar,
        scalar,
        t: [0.0; LANES],
        u: [0.0; LANES],
        v: [0.0; LANES],
    };
    _mm256_storeu_ps(out.t.as_mut_ptr(), t);
    _mm256_storeu_ps(out.u.as_mut_ptr(), _mm256_mul_ps(e1, inv));
    _mm256_storeu_ps(out.v.as_mut_ptr(), _mm256_mul_ps(e2, inv));
    out
}

/// |v| lane by lane (the sign bit cleared, as `f32::abs`).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
unsafe fn abs(v: std::arch::x86_64::__m256) -> std::arch::x86_64::__m256 {
    use std::arch::x86_64::*;
    _mm256_and_ps(v, _mm256_castsi256_ps(_mm256_set1_epi32(0x7fff_ffff)))
}

/// max(max(|a|, |b|), |c|), as `a.abs().max(b.abs()).max(c.abs())` for finite values.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
unsafe fn max3(
    a: std::arch::x86_64::__m256,
    b: std::arch::x86_64::__m256,
    c: std::arch::x86_64::__m256,
) -> std::arch::x86_64::__m256 {
    use std::arch::x86_64::*;
    _mm256_max_ps(_mm256_max_ps(abs(a), abs(b)), abs(c))
}

/// The edge function a.x·b.y − a.y·b.x.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
unsafe fn edge(
    a: [std::arch::x86_64::__m256; 3],
    b: [std::arch::x86_64::__m256; 3],
) -> std::arch::x86_64::__m256 {
    use std::arch::x86_64::*;
    _mm256_sub_ps(_mm256_mul_ps(a[0], b[1]), _mm256_mul_ps(a[1], b[0]))
}

/// Lanes where the comparison `OP` against zero holds for any of three values.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
unsafe fn any_cmp<const OP: i32>(
    a: std::arch::x86_64::__m256,
    b: std::arch::x86_64::__m256,
    c: std::arch::x86_64::__m256,
) -> std::arch::x86_64::__m256 {
    use std::arch::x86_64::*;
    let z = _mm256_setzero_ps();
    _mm256_or_ps(
        _mm256_or_ps(_mm256_cmp_ps::<OP>(a, z), _mm256_cmp_ps::<OP>(b, z)),
        _mm256_cmp_ps::<OP>(c, z),
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use obvhs::ray::Ray as BvhRay;

    /// The gathered lanes hold each ray's fields, obvhs' inverse direction bit for bit
    /// (its `safe_inverse` branch included), ∞ past the rays, and the shared octant.
    #[cfg(target_arch = "x86_64")]
    #[test]
    fn packet_rays_hold_the_rays_and_obvhs_inverses() {
        if !available() {
            return;
        }
        let e = f32::EPSILON;
        let values = [-2.0, -0.0, 0.0, 0.7, 1e-9, -1e-9, e, -e, 1.5 * e, -1e-40];
        let mut checked = 0;
        for (i, &x) in values.iter().enumerate() {
            for (j, &y) in values.iter().enumerate() {
                let rays: Vec<Ray> = (0..LANES)
                    .map(|k| Ray {
                        origin: glam::Vec3::new(k as f32, -(i as f32), j as f32 * 0.5),
                        dir: glam::Vec3::new(x, y, values[(i + j + k) % values.len()]),
                        t_max: if k % 3 == 0 { f32::INFINITY } else { k as f32 },
                    })
                    .collect();
                for n in 1..=LANES {
                    let refs = std::array::from_fn(|k| &rays[k.min(n - 1)]);
                    // SAFETY: the CPU has AVX2, checked above.
                    let packet = unsafe { PacketRays::new(&refs, n) };
                    let octants: Vec<u32> = refs
                        .iter()
                        .map(|r| octant_inv((r.dir + glam::Vec3::ZERO).into()))
                        .collect();
                    let Some(p) = packet else {
                        assert!(octants.iter().any(|&o| o != octants[0]));
                        continue;
                    };
                    assert!(octants.iter().all(|&o| o == p.octant));
                    for (k, r) in refs.iter().enumerate() {
                        let dir = glam::Vec3A::from(r.dir + glam::Vec3::ZERO);
                        let b = BvhRay::new(r.origin.into(), dir, 0.0, r.t_max);
                        for a in 0..3 {
                            assert_eq!(p.origin[a][k].to_bits(), b.origin[a].to_bits());
                            assert_eq!(p.dir[a][k].to_bits(), r.dir[a].to_bits());
                            assert_eq!(p.inv_dir[a][k].to_bits(), b.inv_direction[a].to_bits());
                        }
                        let tmax = if k < n { r.t_max } else { f32::INFINITY };
                        assert_eq!(p.tmax[k].to_bits(), tmax.to_bits());
                    }
                    checked += 1;
                }
            }
        }
        assert!(checked > 100, "{checked}");
    }

    #[test]
    fn octant_codes_are_obvhs_sign_tests() {
        let values = [-2.0, -0.0, 0.0, 3.0, f32::NAN, -f32::NAN, f32::INFINITY];
        for &x in &values {
            for &y in &values {
                for &z in &values {
                    let d = glam::Vec3A::new(x, y, z);
                    let by_test = (if x < 0.0 { 0 } else { 4 })
                        | (if y < 0.0 { 0 } else { 2 })
                        | (if z < 0.0 { 0 } else { 1 });
                    assert_eq!(octant_inv(d), by_test, "{d}");
                }
            }
        }
    }
}
