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

use obvhs::cwbvh::node::CwBvhNode;
use obvhs::cwbvh::CwBvh;
use obvhs::ray::Ray as BvhRay;

/// Most rays in one packet.
pub const LANES: usize = 8;

/// obvhs' floor on a child box's entry distance (`cwbvh::node::EPSILON`, not exported).
const ENTRY_FLOOR: f32 = 0.0001;

/// Whether this CPU runs the packet path (AVX2), checked once.
pub fn available() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::is_x86_feature_detected!("avx2")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

/// obvhs' octant code of a direction: bit 2, 1, 0 set where x, y, z are not negative
/// (its `ray_get_octant_inv4`, one byte of it).
pub fn octant_inv(dir: glam::Vec3A) -> u32 {
    (if dir.x < 0.0 { 0 } else { 4 })
        | (if dir.y < 0.0 { 0 } else { 2 })
        | (if dir.z < 0.0 { 0 } else { 1 })
}

/// What a query does at a primitive: test ray `lane` against primitive `id` within the
/// lane's current `tmax` and return the hit distance (infinity for none).
pub trait PrimitiveTest {
    /// The hit distance of ray `lane` and primitive `id` below `tmax`, else infinity.
    fn test(&mut self, lane: usize, id: usize, tmax: f32) -> f32;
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

/// Traverses `bvh` with `rays` (at most [`LANES`], one octant) for `query`, calling `prims`
/// as obvhs calls its closure. Returns each lane's final `tmax` (its hit distance, or the
/// ray's own `tmax` where nothing was hit) and the mask of lanes that hit.
///
/// # Safety
/// The CPU must have AVX2 ([`available`]).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
pub unsafe fn traverse(
    bvh: &CwBvh,
    rays: &[BvhRay],
    query: Query,
    prims: &mut impl PrimitiveTest,
) -> ([f32; LANES], u8) {
    debug_assert!(rays.len() <= LANES);
    let mut tmax = [f32::INFINITY; LANES];
    for (t, r) in tmax.iter_mut().zip(rays) {
        *t = r.tmax;
    }
    let all = ((1u32 << rays.len()) - 1) as u8;
    let mut hit = 0u8;
    if bvh.nodes.is_empty() || rays.is_empty() {
        return (tmax, hit);
    }
    let inv = octant_inv(rays[0].direction);
    debug_assert!(rays.iter().all(|r| octant_inv(r.direction) == inv));
    let neg = [inv & 4 == 0, inv & 2 == 0, inv & 1 == 0];
    let mut active = all;
    // (node, lanes whose parent test hit it): depth first, highest priority on top.
    let mut stack: Vec<(u32, u8)> = Vec::with_capacity(64);
    stack.push((0, all));
    while let Some((index, lanes)) = stack.pop() {
        let lanes = lanes & active;
        if lanes == 0 {
            continue;
        }
        let node = bvh.nodes.get_unchecked(index as usize);
        let q = Decoded::new(node, neg);
        let contrib = HitBits::new(node, inv);
        let mut masks = [0u32; LANES];
        let (mut prim_union, mut node_union) = (0u32, 0u32);
        for lane in Bits(lanes as u32) {
            let m = contrib.of(q.hits(node, &rays[lane], tmax[lane]));
            masks[lane] = m;
            prim_union |= m & 0x00ff_ffff;
            node_union |= m & 0xff00_0000;
        }
        // The node's primitives first, highest bit first, as obvhs does.
        while prim_union != 0 {
            let bit = 31 - prim_union.leading_zeros();
            prim_union &= !(1 << bit);
            let id = (node.primitive_base_idx + bit) as usize;
            for lane in Bits(lanes as u32) {
                if masks[lane] & (1 << bit) == 0 || active & (1 << lane) == 0 {
                    continue;
                }
                let t = prims.test(lane, id, tmax[lane]);
                if t < tmax[lane] {
                    hit |= 1 << lane;
                    match query {
                        Query::Nearest => tmax[lane] = t,
                        Query::Any => active &= !(1 << lane),
                    }
                }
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
            let mut child_lanes = 0u8;
            for lane in Bits(lanes as u32) {
                if masks[lane] & (1 << bit) != 0 {
                    child_lanes |= 1 << lane;
                }
            }
            stack.push((node.child_base_idx + relative, child_lanes));
        }
    }
    (tmax, hit)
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

    /// obvhs' hit mask for the children set in `children` (bit c for position c): the OR of
    /// their words, without a branch per child.
    #[target_feature(enable = "avx2")]
    #[inline]
    unsafe fn of(&self, children: u32) -> u32 {
        use std::arch::x86_64::*;
        let bit = _mm256_setr_epi32(1, 2, 4, 8, 16, 32, 64, 128);
        let set = _mm256_and_si256(_mm256_set1_epi32(children as i32), bit);
        let picked = _mm256_and_si256(self.0, _mm256_cmpeq_epi32(set, bit));
        let half = _mm_or_si128(
            _mm256_castsi256_si128(picked),
            _mm256_extracti128_si256::<1>(picked),
        );
        let quarter = _mm_or_si128(half, _mm_shuffle_epi32::<0b01_00_11_10>(half));
        let word = _mm_or_si128(quarter, _mm_shuffle_epi32::<0b10_11_00_01>(quarter));
        _mm_cvtsi128_si32(word) as u32
    }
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

    /// Which of the eight children `ray` enters below `tmax`: obvhs' `intersect_ray_simd`,
    /// eight lanes at once instead of two times four.
    #[target_feature(enable = "avx2")]
    #[inline]
    unsafe fn hits(&self, node: &CwBvhNode, ray: &BvhRay, tmax: f32) -> u32 {
        use std::arch::x86_64::*;
        let adj_dir_inv = node.compute_extent() * ray.inv_direction;
        let adj_origin = (glam::Vec3A::from(node.p) - ray.origin) * ray.inv_direction;
        let mut t_near = [_mm256_setzero_ps(); 3];
        let mut t_far = [_mm256_setzero_ps(); 3];
        for a in 0..3 {
            let scale = _mm256_set1_ps(adj_dir_inv[a]);
            let offset = _mm256_set1_ps(adj_origin[a]);
            t_near[a] = _mm256_add_ps(_mm256_mul_ps(self.near[a], scale), offset);
            t_far[a] = _mm256_add_ps(_mm256_mul_ps(self.far[a], scale), offset);
        }
        let entry = _mm256_max_ps(t_near[0], _mm256_max_ps(t_near[1], t_near[2]));
        let exit = _mm256_min_ps(t_far[0], _mm256_min_ps(t_far[1], t_far[2]));
        let entry = _mm256_max_ps(entry, _mm256_set1_ps(ENTRY_FLOOR));
        let exit = _mm256_min_ps(exit, _mm256_set1_ps(tmax));
        _mm256_movemask_ps(_mm256_cmp_ps::<_CMP_LE_OQ>(entry, exit)) as u32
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
