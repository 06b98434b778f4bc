//! Samplers against values computed by hand from the published algorithms.

use glam::UVec2;
use parallax::core::params::Params;
use parallax::render::sampler::{Sampler, SamplerContext};
use parallax::samplers::halton::{
    inverse_radical_inverse, permutation, radical_inverse, scrambled_radical_inverse, Halton,
};
use parallax::samplers::SAMPLERS;
use serde_json::json;

/// The radical inverse of `a` in `base`, digit by digit in f64 (the textbook definition).
fn phi(base: u64, mut a: u64) -> f64 {
    let (mut v, mut scale) = (0.0, 1.0 / base as f64);
    while a > 0 {
        v += (a % base) as f64 * scale;
        a /= base;
        scale /= base as f64;
    }
    v
}

#[test]
fn radical_inverse_first_values() {
    let base2 = [0.0, 0.5, 0.25, 0.75, 0.125, 0.625];
    for (i, &v) in base2.iter().enumerate() {
        assert_eq!(radical_inverse(0, i as u64), v);
    }
    let base3 = [0.0, 1.0 / 3.0, 2.0 / 3.0, 1.0 / 9.0, 4.0 / 9.0, 7.0 / 9.0];
    for (i, &v) in base3.iter().enumerate() {
        assert!((radical_inverse(1, i as u64) as f64 - v).abs() < 1e-7);
    }
    for a in [12345u64, 987654321] {
        assert!((radical_inverse(2, a) as f64 - phi(5, a)).abs() < 1e-6);
    }
}

#[test]
fn scrambled_radical_inverse_by_hand() {
    // Dimension 2 is base 5. 7 = 1·5 + 2: digits (least significant first) 2, 1, then zeros
    // forever, each mapped through the permutation: here one of our own choosing, so the
    // expectation does not come from the code under test.
    let p: [u16; 5] = [3, 0, 4, 1, 2];
    // 4/5 + 0/25 + (3/125)·(1 + 1/5 + 1/25 + …) = 0.8 + 0.024 / 0.8 = 0.83.
    let got = scrambled_radical_inverse(2, 7, &p) as f64;
    assert!((got - 0.83).abs() < 1e-6, "{got}");
    // pbrt's own permutation for the base is a permutation.
    let mut sorted = permutation(2).to_vec();
    sorted.sort_unstable();
    assert_eq!(sorted, vec![0, 1, 2, 3, 4]);
}

#[test]
fn inverse_radical_inverse_inverts() {
    for x in 0..128u64 {
        let i = inverse_radical_inverse(2, x, 7);
        assert_eq!((phi(2, i) * 128.0).floor() as u64, x);
    }
    for y in 0..243u64 {
        let i = inverse_radical_inverse(3, y, 5);
        assert_eq!((phi(3, i) * 243.0).round() as u64, y);
    }
}

#[test]
fn halton_samples_land_in_their_pixel() {
    // pbrt's HaltonSampler: the global point (Φ2(i)·128, Φ3(i)·243) of every sample index of
    // pixel (x, y) lies in pixel (x mod 128, y mod 128), and the sample's first two dimensions
    // are its fractional parts.
    let res = UVec2::new(800, 600);
    let h = Halton::new(8, res, false);
    for (x, y) in [(0, 0), (5, 7), (127, 127), (128, 3), (799, 599), (300, 200)] {
        for n in 0..8 {
            let i = h.global_index(UVec2::new(x, y), n);
            let gx = phi(2, i) * 128.0;
            let gy = phi(3, i) * 243.0;
            assert_eq!(gx.floor() as u32, x % 128, "pixel ({x},{y}) sample {n}");
            assert_eq!(gy.floor() as u32, y % 128, "pixel ({x},{y}) sample {n}");
            assert!((h.sample_dimension(i, 0) as f64 - gx.fract()).abs() < 1e-6);
            assert!((h.sample_dimension(i, 1) as f64 - gy.fract()).abs() < 1e-6);
        }
    }
    // Successive samples of one pixel are one stride (128 · 243) apart.
    let a = h.global_index(UVec2::new(9, 4), 0);
    assert_eq!(h.global_index(UVec2::new(9, 4), 3), a + 3 * 128 * 243);
}

#[test]
fn every_sampler_is_deterministic_and_in_range() {
    let ctx = SamplerContext {
        resolution: UVec2::new(64, 48),
        spp_override: None,
    };
    for (name, create) in SAMPLERS.entries {
        // 16: a square and a power of two, which every sampler takes.
        let v = json!({"type": name, "spp": 16});
        let p = Params::new(&v, "sampler").unwrap();
        p.type_name().unwrap(); // read, as the scene loader reads it, so finish() accepts it
        let s = create(&p, &ctx).unwrap();
        p.finish().unwrap();
        assert_eq!(s.samples_per_pixel(), 16);
        let draw = |s: &dyn Sampler| {
            let mut c = s.start(UVec2::new(13, 21), 4);
            (0..40).map(|_| s.get_1d(&mut c)).collect::<Vec<f32>>()
        };
        let a = draw(s.as_ref());
        assert_eq!(a, draw(s.as_ref()), "{name}");
        assert!(a.iter().all(|x| (0.0..1.0).contains(x)), "{name}: {a:?}");
    }
}

#[test]
fn stratified_covers_every_stratum_once() {
    let ctx = SamplerContext {
        resolution: UVec2::new(8, 8),
        spp_override: Some(16),
    };
    let v = json!({"type": "stratified"});
    let p = Params::new(&v, "sampler").unwrap();
    let s = parallax::samplers::stratified::create(&p, &ctx).unwrap();
    let mut cells = vec![0; 16];
    for i in 0..16 {
        let mut c = s.start(UVec2::new(2, 3), i);
        let u = s.get_2d(&mut c);
        cells[(u.y * 4.0) as usize * 4 + (u.x * 4.0) as usize] += 1;
    }
    assert_eq!(cells, vec![1; 16]);
}

#[test]
fn a_stratified_grid_is_nx_by_ny_as_pbrts_xsamples_and_ysamples() {
    let ctx = SamplerContext {
        resolution: UVec2::new(8, 8),
        spp_override: None,
    };
    let v = json!({"type": "stratified", "grid": [2, 3]});
    let p = Params::new(&v, "sampler").unwrap();
    let s = parallax::samplers::stratified::create(&p, &ctx).unwrap();
    assert_eq!(s.samples_per_pixel(), 6);
    // 2D samples: each cell of the 2 × 3 grid once; 1D: each of the 6 strata once.
    let (mut cells, mut strata) = (vec![0; 6], vec![0; 6]);
    for i in 0..6 {
        let mut c = s.start(UVec2::new(5, 1), i);
        let u = s.get_2d(&mut c);
        cells[(u.y * 3.0) as usize * 2 + (u.x * 2.0) as usize] += 1;
        strata[(s.get_1d(&mut c) * 6.0) as usize] += 1;
    }
    assert_eq!(cells, vec![1; 6]);
    assert_eq!(strata, vec![1; 6]);
    for bad in [
        json!({"grid": [2, 3], "spp": 6}),
        json!({"grid": [2]}),
        json!({"grid": [0, 2]}),
    ] {
        let p = Params::new(&bad, "sampler").unwrap();
        let e = parallax::samplers::stratified::create(&p, &ctx)
            .err()
            .expect("refused");
        assert!(e.to_string().contains("sampler.grid"), "{e}");
    }
}

#[test]
fn pcg32_gives_pbrt_v3s_numbers() {
    // pbrt-v3's RNG, default-constructed (src/core/rng.h at commit 13d871f, compiled and run
    // on its own): its first six UniformUInt32() and then four UniformUInt32(1000).
    let mut rng = parallax::samplers::halton::Pcg32::pbrt_default();
    let bits: Vec<u32> = (0..6).map(|_| rng.next_u32()).collect();
    assert_eq!(
        bits,
        [355248013, 41705475, 3406281715, 4186697710, 483882979, 2766312848]
    );
    let below: Vec<u32> = (0..4).map(|_| rng.uniform_below(1000)).collect();
    assert_eq!(below, [421, 30, 493, 365]);
}
