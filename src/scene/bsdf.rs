//! The scattering at one surface point as the integrators see it: one material, or several
//! scaled materials in one BSDF: pbrt-v3's `mix` of two (its MixMaterial: every lobe of the
//! first scaled by `amount`, every lobe of the second by 1 − `amount`; mixes within mixes
//! flattened), and the lobes of an `uber`, a rough `glass` and a `translucent` material.
//!
//! pbrt-v3's BSDF picks one of its N lobes uniformly and averages the N lobes' densities.
//! Here part k (with n_k lobes) is picked with probability n_k/N and picks among its own
//! lobes with the same sample remapped, so each lobe is picked with 1/N, as in pbrt-v3.

use std::borrow::Cow;

use crate::scene::material::{
    BsdfSample, Material, SpecularSample, ONE_MINUS_EPSILON, TRANSLUCENT_ETA,
};
use glam::{Vec2, Vec3};

/// A surface point's BSDF: small, as the integrators' inner loops hold one per sample.
#[derive(Clone, Debug, PartialEq)]
pub enum Bsdf<'a> {
    /// One material (the hit's own, or evaluated at the hit where textured), never one that
    /// is several lobes (uber, rough glass, translucent).
    One(Cow<'a, Material>),
    /// Several materials' lobes, each material scaled: a mix, or the lobes of an uber, a rough
    /// glass or a translucent material.
    Mix(Box<Mix>),
}

/// Materials, each scaled (pbrt's ScaledBxDF on each of their lobes), in one BSDF.
#[derive(Clone, Debug, PartialEq)]
pub struct Mix {
    /// The materials (none itself several lobes) and their scales.
    pub parts: Vec<(Material, Vec3)>,
    /// The BSDF's index of refraction (pbrt's `BSDF::eta`), where it has one.
    pub eta: Option<f32>,
}

impl<'a> Bsdf<'a> {
    /// Whether a lobe is anisotropic (its shading frame must follow ∂p/∂u).
    pub fn is_anisotropic(&self) -> bool {
        match self {
            Bsdf::One(m) => m.is_anisotropic(),
            Bsdf::Mix(mix) => mix.parts.iter().any(|(m, _)| m.is_anisotropic()),
        }
    }

    /// The BSDF of one material: itself, or for an uber, a rough glass or a translucent
    /// material its lobes as pbrt-v3's material makes them.
    pub fn of(m: &'a Material) -> Self {
        match composite_lobes(m) {
            Some(lobes) => Bsdf::Mix(Box::new(lobes)),
            None => Bsdf::One(Cow::Borrowed(m)),
        }
    }

    /// [`Bsdf::of`] a material made for this point alone (a textured one).
    pub fn of_owned(m: Material) -> Bsdf<'static> {
        match composite_lobes(&m) {
            Some(lobes) => Bsdf::Mix(Box::new(lobes)),
            None => Bsdf::One(Cow::Owned(m)),
        }
    }

    /// A mix of `first` and `second` with the first's weight `amount` (clamped, as pbrt-v3):
    /// every lobe of each, scaled; the index of refraction is the first's.
    pub fn mix(first: &Bsdf, second: &Bsdf, amount: Vec3) -> Bsdf<'static> {
        let s1 = amount.clamp(Vec3::ZERO, Vec3::ONE);
        let s2 = (Vec3::ONE - s1).clamp(Vec3::ZERO, Vec3::ONE);
        let eta = first.refraction_index();
        let parts = (first.parts().map(|(p, k)| (p, s1 * k)))
            .chain(second.parts().map(|(p, k)| (p, s2 * k)))
            .collect();
        Bsdf::Mix(Box::new(Mix { parts, eta }))
    }

    /// Its materials and their scales.
    pub fn parts(&self) -> impl Iterator<Item = (Material, Vec3)> + '_ {
        let (one, many) = match self {
            Bsdf::One(m) => (Some((**m, Vec3::ONE)), &[][..]),
            Bsdf::Mix(mix) => (None, &mix.parts[..]),
        };
        one.into_iter().chain(many.iter().copied())
    }

    /// Non-delta BSDF value f(wo, wi), local frame; `reflect` as in [`Material::f`].
    #[inline]
    pub fn f(&self, wo: Vec3, wi: Vec3, reflect: bool) -> Vec3 {
        match self {
            Bsdf::One(m) => m.f(wo, wi, reflect),
            Bsdf::Mix(mix) => (mix.parts.iter())
                .map(|(m, s)| *s * m.f(wo, wi, reflect))
                .fold(Vec3::ZERO, |a, b| a + b),
        }
    }

    /// pbrt-v3's BSDF::Pdf over the non-delta lobes (its flags BSDF_ALL & ~BSDF_SPECULAR, as
    /// direct lighting asks): their mean density.
    pub fn pdf(&self, wo: Vec3, wi: Vec3) -> f32 {
        match self {
            Bsdf::One(m) => m.pdf(wo, wi),
            Bsdf::Mix(mix) => {
                let n = matching(&mix.parts, false);
                mean_pdf(&mix.parts, &n[..mix.parts.len()], wo, wi)
            }
        }
    }

    /// pbrt-v3's BSDF::Sample_f ([`Material::sample_f`]) over every lobe, or the non-delta
    /// ones only without `with_delta`; `f` is the whole BSDF's non-delta value at a direction
    /// (with the geometric reflection test).
    pub fn sample_f(
        &self,
        wo: Vec3,
        u: Vec2,
        with_delta: bool,
        f: impl Fn(Vec3) -> Vec3,
    ) -> Option<BsdfSample> {
        let parts = match self {
            Bsdf::One(m) => return m.sample_f(wo, u, f),
            Bsdf::Mix(mix) => &mix.parts,
        };
        let n = matching(parts, with_delta);
        let n = &n[..parts.len()];
        let (k, ux) = pick(u.x, n)?;
        let (part, scale) = parts[k];
        // One instance for every closure: an uber's own sample_f comes back here.
        let whole: &dyn Fn(Vec3) -> Vec3 = &f;
        let s = part.sample_f(wo, Vec2::new(ux, u.y), whole)?;
        if s.specular {
            // A delta lobe: its own value, scaled, and its pdf times 1/N of being picked
            // (a material with a delta lobe has just that one).
            let pdf = s.pdf * n[k] as f32 / n.iter().sum::<u32>() as f32;
            return Some(BsdfSample::delta(s.wi, scale * s.f, pdf));
        }
        let pdf = mean_pdf(parts, n, wo, s.wi);
        let value = f(s.wi);
        (pdf > 0.0 && value != Vec3::ZERO).then(|| BsdfSample::glossy(s.wi, value, pdf))
    }

    /// The specular reflection as pbrt-v3's Whitted samples it: one of the matching lobes
    /// picked with `u.x`, its weight divided by the 1/M of picking it.
    pub fn sample_specular_reflection(&self, wo: Vec3, u: Vec2) -> Option<SpecularSample> {
        self.sample_specular(
            wo,
            u,
            Material::specular_reflection_lobes,
            Material::sample_specular_reflection,
        )
    }

    /// The specular transmission, as [`Bsdf::sample_specular_reflection`].
    pub fn sample_specular_transmission(&self, wo: Vec3, u: Vec2) -> Option<SpecularSample> {
        self.sample_specular(
            wo,
            u,
            Material::specular_transmission_lobes,
            Material::sample_specular_transmission,
        )
    }

    /// One lobe of a kind (`lobes` counts a material's, `sample` draws one) picked with `u.x`.
    fn sample_specular(
        &self,
        wo: Vec3,
        u: Vec2,
        lobes: fn(&Material) -> u32,
        sample: fn(&Material, Vec3) -> Option<SpecularSample>,
    ) -> Option<SpecularSample> {
        match self {
            Bsdf::One(m) => sample(m, wo),
            Bsdf::Mix(mix) => {
                let n = counts(&mix.parts, lobes);
                let n = &n[..mix.parts.len()];
                let (k, _) = pick(u.x, n)?;
                let (part, scale) = mix.parts[k];
                let s = sample(&part, wo)?;
                Some(scaled(s, scale * n.iter().sum::<u32>() as f32))
            }
        }
    }

    /// Whether a non-delta lobe exists (light sampling can reach the surface).
    pub fn has_glossy_lobe(&self) -> bool {
        match self {
            Bsdf::One(m) => m.has_glossy_lobe(),
            Bsdf::Mix(mix) => mix.parts.iter().any(|(m, _)| m.has_glossy_lobe()),
        }
    }

    /// The index of refraction of the BSDF (pbrt-v3's mix keeps the first material's).
    pub fn refraction_index(&self) -> Option<f32> {
        match self {
            Bsdf::One(m) => m.refraction_index(),
            Bsdf::Mix(mix) => mix.eta,
        }
    }
}

/// The lobes of a material that is several (uber, rough glass, translucent), as pbrt-v3's
/// materials add them; `None` for one that is one.
fn composite_lobes(m: &Material) -> Option<Mix> {
    match *m {
        Material::Uber { .. } => Some(uber_lobes(m)),
        Material::RoughGlass { kr, kt, alpha, eta } => {
            // pbrt-v3's GlassMaterial with roughness: MicrofacetReflection with
            // FresnelDielectric(1, eta), and MicrofacetTransmission.
            let coat = Material::Coat { ks: kr, alpha, eta };
            let through = Material::RoughTransmission { kt, alpha, eta };
            Some(lobes_of([coat, through], eta))
        }
        Material::Translucent {
            kd,
            ks,
            reflect,
            transmit,
            alpha,
        } => {
            // pbrt-v3's TranslucentMaterial: the glossy pair only where ks is not black.
            let (eta, alpha) = (TRANSLUCENT_ETA, glam::Vec2::splat(alpha));
            let glossy = if ks != Vec3::ZERO { 1.0 } else { 0.0 };
            Some(lobes_of(
                [
                    Material::Matte { kd: reflect * kd },
                    Material::DiffuseTransmission { kt: transmit * kd },
                    Material::Coat {
                        ks: glossy * reflect * ks,
                        alpha,
                        eta,
                    },
                    Material::RoughTransmission {
                        kt: glossy * transmit * ks,
                        alpha,
                        eta,
                    },
                ],
                eta,
            ))
        }
        _ => None,
    }
}

/// The non-black ones of `lobes`, unscaled, with the BSDF's index of refraction.
fn lobes_of<const N: usize>(lobes: [Material; N], eta: f32) -> Mix {
    let parts = (lobes.into_iter())
        .filter(|m| m.lobes() > 0)
        .map(|m| (m, Vec3::ONE))
        .collect();
    Mix {
        parts,
        eta: Some(eta),
    }
}

/// pbrt-v3's UberMaterial: a pass-through (straight transmission, 1 − opacity) where the
/// opacity is below 1, then Lambertian, the glossy coat, specular reflection and specular
/// transmission, each scaled by the opacity and present only where not black. The BSDF's
/// index of refraction is 1 with the pass-through, else `eta`.
fn uber_lobes(m: &Material) -> Mix {
    let Material::Uber {
        kd,
        ks,
        kr,
        kt,
        alpha,
        eta,
        opacity,
    } = *m
    else {
        unreachable!("only an uber has uber lobes")
    };
    let op = opacity.clamp(Vec3::ZERO, Vec3::ONE);
    let through = (Vec3::ONE - op).clamp(Vec3::ZERO, Vec3::ONE);
    let black = Vec3::ZERO;
    let lobes = [
        Material::Glass {
            kr: black,
            kt: through,
            eta: 1.0,
        },
        Material::Matte { kd: op * kd },
        Material::Coat {
            ks: op * ks,
            alpha,
            eta,
        },
        Material::Glass {
            kr: op * kr,
            kt: black,
            eta,
        },
        Material::Glass {
            kr: black,
            kt: op * kt,
            eta,
        },
    ];
    let eta = if through != black { 1.0 } else { eta };
    lobes_of(lobes, eta)
}

/// The lobes of each part that match: all, or the non-delta ones (a material's lobes are
/// all delta or none).
fn matching(parts: &[(Material, Vec3)], with_delta: bool) -> [u32; MAX_PARTS] {
    match with_delta {
        true => counts(parts, Material::lobes),
        false => counts(parts, |m| if m.is_specular() { 0 } else { m.lobes() }),
    }
}

/// Most parts of a BSDF: a mix of two ubers, each with its five lobes (pbrt-v3 allows 8).
pub const MAX_PARTS: usize = 10;

/// `count` of each part, on the stack (the first `parts.len()` entries).
fn counts(parts: &[(Material, Vec3)], count: fn(&Material) -> u32) -> [u32; MAX_PARTS] {
    debug_assert!(parts.len() <= MAX_PARTS);
    let mut n = [0; MAX_PARTS];
    for (n, (m, _)) in n.iter_mut().zip(parts) {
        *n = count(m);
    }
    n
}

/// The mean density of the matching lobes (`n` per part), delta lobes counting with 0.
fn mean_pdf(parts: &[(Material, Vec3)], n: &[u32], wo: Vec3, wi: Vec3) -> f32 {
    let total: u32 = n.iter().sum();
    if total == 0 {
        return 0.0;
    }
    // Each material's pdf is the mean over its own lobes.
    let sum: f32 = (parts.iter().zip(n))
        .map(|((m, _), &k)| {
            if k == 0 {
                0.0
            } else {
                k as f32 * m.pdf(wo, wi)
            }
        })
        .sum();
    sum / total as f32
}

/// Which part a sample `u` picks when part k has `n[k]` lobes and each lobe is equally
/// likely, with `u` remapped to [0, 1) within that part; none without lobes.
fn pick(u: f32, n: &[u32]) -> Option<(usize, f32)> {
    let total: u32 = n.iter().sum();
    if total == 0 {
        return None;
    }
    let lobe = ((u * total as f32) as u32).min(total - 1);
    let (mut k, mut first) = (0, 0);
    while lobe >= first + n[k] {
        first += n[k];
        k += 1;
    }
    let within = ((u * total as f32 - first as f32) / n[k] as f32).min(ONE_MINUS_EPSILON);
    Some((k, within))
}

fn scaled(s: SpecularSample, by: Vec3) -> SpecularSample {
    SpecularSample {
        wi: s.wi,
        f: by * s.f,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f32::consts::PI;

    const MATTE: Material = Material::Matte {
        kd: Vec3::new(0.8, 0.4, 0.2),
    };
    const PLASTIC: Material = Material::Plastic {
        kd: Vec3::new(0.1, 0.5, 0.3),
        ks: Vec3::new(0.6, 0.6, 0.6),
        alpha: 0.3,
    };
    const MIRROR: Material = Material::Mirror { kr: Vec3::ONE };

    #[test]
    fn a_mix_of_two_mattes_is_the_matte_of_the_blend() {
        let other = Material::Matte {
            kd: Vec3::new(0.2, 0.2, 0.6),
        };
        let amount = Vec3::new(0.25, 0.5, 1.5);
        let mix = Bsdf::mix(&Bsdf::of(&MATTE), &Bsdf::of(&other), amount);
        let (wo, wi) = (
            Vec3::new(0.3, 0.1, 0.95).normalize(),
            Vec3::new(-0.5, 0.2, 0.8).normalize(),
        );
        // amount 1.5 clamps to 1: all of the first.
        let kd = Vec3::new(0.25 * 0.8 + 0.75 * 0.2, 0.5 * 0.4 + 0.5 * 0.2, 0.2);
        let blended = Material::Matte { kd };
        assert!(
            (mix.f(wo, wi, true) - blended.f(wo, wi, true))
                .abs()
                .max_element()
                < 1e-7
        );
        assert_eq!(mix.pdf(wo, wi), blended.pdf(wo, wi));
        assert_eq!(mix.f(wo, wi, false), Vec3::ZERO);
    }

    /// Importance-sampled ∫ f cos over the sphere (n² stratified samples) and a midpoint
    /// quadrature of it (m² cells): equal where the sampled density is the one `pdf` reports.
    fn sampled_and_quadrature(bsdf: &Bsdf, wo: Vec3) -> (Vec3, Vec3) {
        let f = |wi: Vec3| bsdf.f(wo, wi, wi.z * wo.z > 0.0);
        // f64 sums: 160,000 f32 additions drift by 1e-3.
        let (mut sampled, n) = (glam::DVec3::ZERO, 400);
        for i in 0..n {
            for j in 0..n {
                let u = Vec2::new((i as f32 + 0.5) / n as f32, (j as f32 + 0.5) / n as f32);
                if let Some(s) = bsdf.sample_f(wo, u, true, f) {
                    assert!(!s.specular);
                    let pdf = bsdf.pdf(wo, s.wi);
                    assert!((s.pdf - pdf).abs() <= 1e-5 * pdf, "{} vs {pdf}", s.pdf);
                    sampled += (s.f * s.wi.z.abs() / s.pdf).as_dvec3();
                }
            }
        }
        sampled /= (n * n) as f64;
        let (mut quad, m) = (glam::DVec3::ZERO, 1200);
        for i in 0..m {
            for j in 0..m / 2 {
                let cos = -1.0 + 2.0 * (i as f32 + 0.5) / m as f32;
                let phi = (j as f32 + 0.5) / (m / 2) as f32 * std::f32::consts::TAU;
                let sin = (1.0 - cos * cos).sqrt();
                let wi = Vec3::new(sin * phi.cos(), sin * phi.sin(), cos);
                quad += (f(wi) * cos.abs()).as_dvec3();
            }
        }
        quad *= 2.0 * std::f64::consts::TAU / (m * m / 2) as f64;
        (sampled.as_vec3(), quad.as_vec3())
    }

    fn assert_close(sampled: Vec3, quad: Vec3, tol: f32, what: &str) {
        let err = ((sampled - quad) / quad).abs().max_element();
        assert!(err < tol, "{what}: sampled {sampled} vs quadrature {quad}");
    }

    #[test]
    fn a_mix_samples_the_density_it_reports() {
        let mix = Bsdf::mix(&Bsdf::of(&PLASTIC), &Bsdf::of(&MATTE), Vec3::splat(0.3));
        let wo = Vec3::new(0.4, -0.2, 0.89).normalize();
        let (sampled, quad) = sampled_and_quadrature(&mix, wo);
        assert_close(sampled, quad, 0.01, "mix");
    }

    /// Rough glass and translucent, from outside and from inside, transmission included.
    #[test]
    fn rough_dielectrics_sample_the_density_they_report() {
        let glass = Material::RoughGlass {
            kr: Vec3::ONE,
            kt: Vec3::new(0.9, 0.7, 0.5),
            alpha: Vec2::splat(0.4),
            eta: 1.5,
        };
        let translucent = Material::Translucent {
            kd: Vec3::new(0.7, 0.3, 0.1),
            ks: Vec3::splat(0.3),
            reflect: Vec3::splat(0.4),
            transmit: Vec3::splat(0.6),
            alpha: 0.5,
        };
        for m in [glass, translucent] {
            for wo in [Vec3::new(0.4, -0.2, 0.89), Vec3::new(-0.3, 0.1, -0.95)] {
                let (sampled, quad) = sampled_and_quadrature(&Bsdf::of(&m), wo.normalize());
                assert_close(sampled, quad, 0.01, &format!("{m:?} from {wo}"));
            }
        }
    }

    /// Anisotropic metal, substrate and uber, seen from several azimuths.
    #[test]
    fn anisotropic_lobes_sample_the_density_they_report() {
        let alpha = Vec2::new(0.5, 0.12);
        let metal = Material::Metal {
            eta: Vec3::new(0.2, 0.9, 1.1),
            k: Vec3::new(3.9, 2.4, 2.1),
            alpha,
        };
        let substrate = Material::Substrate {
            kd: Vec3::new(0.5, 0.3, 0.2),
            ks: Vec3::splat(0.1),
            alpha,
        };
        let uber = Material::Uber {
            kd: Vec3::splat(0.2),
            ks: Vec3::splat(0.5),
            kr: Vec3::ZERO,
            kt: Vec3::ZERO,
            alpha,
            eta: 1.5,
            opacity: Vec3::ONE,
        };
        for m in [metal, substrate, uber] {
            for wo in [Vec3::new(0.4, -0.2, 0.89), Vec3::new(-0.1, 0.6, 0.5)] {
                let (sampled, quad) = sampled_and_quadrature(&Bsdf::of(&m), wo.normalize());
                assert_close(sampled, quad, 0.01, &format!("{m:?} from {wo}"));
            }
        }
    }

    /// Without the glossy pair, translucent reflects r·kd and transmits t·kd exactly.
    #[test]
    fn diffuse_translucent_reflects_and_transmits_its_shares() {
        let (kd, r, t) = (Vec3::new(0.8, 0.5, 0.2), Vec3::splat(0.3), Vec3::splat(0.6));
        let m = Material::Translucent {
            kd,
            ks: Vec3::ZERO,
            reflect: r,
            transmit: t,
            alpha: 0.5,
        };
        let wo = Vec3::new(0.2, 0.3, 0.93).normalize();
        let bsdf = Bsdf::of(&m);
        let (up, down) = (Vec3::new(0.1, -0.4, 0.9), Vec3::new(0.3, 0.2, -0.93));
        assert!(
            (bsdf.f(wo, up.normalize(), true) - r * kd / PI)
                .abs()
                .max_element()
                < 1e-7
        );
        assert!(
            (bsdf.f(wo, down.normalize(), false) - t * kd / PI)
                .abs()
                .max_element()
                < 1e-7
        );
        let (sampled, _) = sampled_and_quadrature(&bsdf, wo);
        assert_close(sampled, (r + t) * kd, 1e-3, "r kd + t kd");
    }

    #[test]
    fn an_uber_has_pbrt_v3s_lobes() {
        let uber = |kr: f32, opacity: f32| Material::Uber {
            kd: Vec3::splat(0.25),
            ks: Vec3::splat(0.25),
            kr: Vec3::splat(kr),
            kt: Vec3::ZERO,
            alpha: Vec2::splat(0.1),
            eta: 1.5,
            opacity: Vec3::splat(opacity),
        };
        // pbrt-v3's defaults: Lambertian and the glossy coat, index 1.5.
        let m = uber(0.0, 1.0);
        let coat = Material::Coat {
            ks: Vec3::splat(0.25),
            alpha: Vec2::splat(0.1),
            eta: 1.5,
        };
        let lobes: Vec<_> = Bsdf::of(&m).parts().collect();
        let kd = Material::Matte {
            kd: Vec3::splat(0.25),
        };
        assert_eq!(lobes, vec![(kd, Vec3::ONE), (coat, Vec3::ONE)]);
        assert_eq!(Bsdf::of(&m).refraction_index(), Some(1.5));
        assert!(!m.is_specular() && m.has_glossy_lobe());
        // Opacity 0.6: a pass-through of 0.4 first, every other lobe scaled by 0.6; the
        // index of refraction becomes 1.
        let m = uber(0.5, 0.6);
        let b = Bsdf::of(&m);
        let lobes: Vec<_> = b.parts().map(|(m, _)| m).collect();
        assert_eq!(lobes.len(), 4);
        let through = Material::Glass {
            kr: Vec3::ZERO,
            kt: Vec3::splat(0.4),
            eta: 1.0,
        };
        assert!(
            (lobes[0].base_color() - through.base_color())
                .abs()
                .max_element()
                < 1e-6
        );
        assert!(
            matches!(lobes[3], Material::Glass { kr, .. } if (kr - Vec3::splat(0.3)).abs().max_element() < 1e-6)
        );
        assert_eq!(b.refraction_index(), Some(1.0));
        assert!(m.is_specular());
        // Straight through: the pass-through lobe keeps the direction and weighs 0.4.
        let wo = Vec3::new(0.3, 0.0, 0.954).normalize();
        let t = lobes[0].sample_specular_transmission(wo).expect("through");
        assert!((t.wi + wo).length() < 1e-6);
        assert!((t.f * t.wi.z.abs() - Vec3::splat(0.4)).abs().max_element() < 1e-6);
    }

    #[test]
    fn a_mix_picks_its_lobes_as_pbrt_v3_does() {
        // Plastic has two lobes and mirror one: the mirror is picked for u in [2/3, 1), with
        // probability 1/3, and weighs its scale over that.
        let mix = Bsdf::mix(&Bsdf::of(&PLASTIC), &Bsdf::of(&MIRROR), Vec3::splat(0.25));
        let wo = Vec3::new(0.0, 0.6, 0.8);
        let s = mix
            .sample_f(wo, Vec2::new(0.9, 0.5), true, |_| Vec3::ZERO)
            .expect("mirror");
        assert!(s.specular);
        assert!((s.pdf - 1.0 / 3.0).abs() < 1e-7);
        assert!((s.f - Vec3::splat(0.75) / 0.8).abs().max_element() < 1e-6);
        assert_eq!(pick(0.5, &[2, 1]), Some((0, 0.75)));
        assert_eq!(pick(0.5, &[0, 1, 1]), Some((2, 0.0)));
        assert_eq!(pick(0.5, &[0, 0]), None);
        // Whitted's specular reflection: the mirror is the one matching lobe, picked always.
        let r = mix
            .sample_specular_reflection(wo, Vec2::new(0.1, 0.1))
            .expect("mirror");
        assert!((r.f - Vec3::splat(0.75) / 0.8).abs().max_element() < 1e-6);
        assert!(mix.sample_specular_transmission(wo, Vec2::ZERO).is_none());
        // Two mirrors: either is picked with 1/2, so each weighs twice its scale.
        let half = Material::Mirror {
            kr: Vec3::splat(0.5),
        };
        let two = Bsdf::mix(&Bsdf::of(&MIRROR), &Bsdf::of(&half), Vec3::splat(0.5));
        let a = two
            .sample_specular_reflection(wo, Vec2::new(0.2, 0.0))
            .expect("first");
        let b = two
            .sample_specular_reflection(wo, Vec2::new(0.7, 0.0))
            .expect("second");
        assert!((a.f - Vec3::splat(1.0) / 0.8).abs().max_element() < 1e-6);
        assert!((b.f - Vec3::splat(0.5) / 0.8).abs().max_element() < 1e-6);
    }
}
