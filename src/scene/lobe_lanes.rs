//! A plain material's BSDF value for a packet's eight lanes at once, where every lane's hit
//! has that one material: the value [`Material::f`] gives each lane, bit for bit (the same
//! IEEE operations in the same order per lane, branches turned into selects).
//!
//! Only the matte and plastic materials have this form; any other answers `None` and is
//! evaluated lane by lane.

use crate::core::lanes::{F8, N, V8};
use crate::scene::material::Material;
use glam::Vec3;
use std::f32::consts::PI;

/// Each lane's `material.f(wo[k], wi[k], reflect[k])` (local frame directions), if the
/// material has a lane form.
#[inline(always)]
pub fn f_lanes(material: &Material, wo: V8, wi: V8, reflect: [bool; N]) -> Option<[Vec3; N]> {
    let (kd, glossy) = match *material {
        Material::Matte { kd } => (kd, None),
        Material::Plastic { kd, ks, .. } if ks == Vec3::ZERO => (kd, None),
        Material::Plastic { kd, ks, alpha } => (
            kd,
            Some((ks, microfacet_reflection(wo, wi, alpha, 1.5, 1.0))),
        ),
        _ => return None,
    };
    // Reflection only: black across the surface.
    let mut out = [Vec3::ZERO; N];
    for k in 0..N {
        if reflect[k] {
            let mut f = kd / PI;
            if let Some((ks, glossy)) = glossy {
                f += ks * glossy.0[k];
            }
            out[k] = f;
        }
    }
    Some(out)
}

/// `microfacet_reflection` of an isotropic alpha: Torrance-Sparrow with the dielectric
/// Fresnel term of indices `eta_i`, `eta_t`.
#[inline(always)]
fn microfacet_reflection(wo: V8, wi: V8, alpha: f32, eta_i: f32, eta_t: f32) -> F8 {
    let zero = F8::splat(0.0);
    let (cos_o, cos_i) = (wo.z.abs(), wi.z.abs());
    let wh = wi + wo;
    let no_half = wh.x.equals(zero) & wh.y.equals(zero) & wh.z.equals(zero);
    let none = cos_o.equals(zero) | cos_i.equals(zero) | no_half;
    let wh = wh.normalize();
    let wh_forward = V8::select(wh.z.lt(zero), -wh, wh);
    let fresnel = fresnel_dielectric(wi.dot(wh_forward), eta_i, eta_t);
    let one = F8::splat(1.0);
    let g = one / (one + tr_lambda(wo, alpha) + tr_lambda(wi, alpha));
    let f = tr_d(wh, alpha) * g * fresnel / (F8::splat(4.0) * cos_i * cos_o);
    F8::select(none, zero, f)
}

/// `fresnel_dielectric` per lane.
#[inline(always)]
fn fresnel_dielectric(cos_theta_i: F8, eta_i: f32, eta_t: f32) -> F8 {
    let (zero, one) = (F8::splat(0.0), F8::splat(1.0));
    let c = cos_theta_i.clamp(-1.0, 1.0);
    // From inside, the indices swap.
    let inside = c.le(zero);
    let cos_i = F8::select(inside, c.abs(), c);
    let (ei, et) = (F8::splat(eta_i), F8::splat(eta_t));
    let (ei, et) = (F8::select(inside, et, ei), F8::select(inside, ei, et));
    let sin_i = (one - cos_i * cos_i).max(zero).sqrt();
    let sin_t = ei / et * sin_i;
    let cos_t = (one - sin_t * sin_t).max(zero).sqrt();
    let r_parl = (et * cos_i - ei * cos_t) / (et * cos_i + ei * cos_t);
    let r_perp = (ei * cos_i - et * cos_t) / (ei * cos_i + et * cos_t);
    let f = F8::splat(0.5) * (r_parl * r_parl + r_perp * r_perp);
    // Total internal reflection.
    F8::select(sin_t.ge(one), one, f)
}

/// tan²θ of each lane's direction: (1 − cos²θ)⁺ / cos²θ, and cos²θ.
#[inline(always)]
fn tan2_cos2(w: V8) -> (F8, F8) {
    let cos2 = w.z * w.z;
    ((F8::splat(1.0) - cos2).max(F8::splat(0.0)) / cos2, cos2)
}

/// `tr_d` (Trowbridge-Reitz D) of an isotropic alpha.
#[inline(always)]
fn tr_d(wh: V8, alpha: f32) -> F8 {
    let (tan2, cos2) = tan2_cos2(wh);
    let e = F8::splat(1.0) + tan2 / F8::splat(alpha * alpha);
    let d = F8::splat(1.0) / (F8::splat(PI * alpha * alpha) * cos2 * cos2 * e * e);
    F8::select(tan2.finite(), d, F8::splat(0.0))
}

/// `tr_lambda` (Trowbridge-Reitz Λ) of an isotropic alpha.
#[inline(always)]
fn tr_lambda(w: V8, alpha: f32) -> F8 {
    let (tan2, _) = tan2_cos2(w);
    let root = (F8::splat(1.0) + F8::splat(alpha * alpha) * tan2).sqrt();
    let lambda = F8::splat(0.5) * (F8::splat(-1.0) + root);
    F8::select(tan2.finite(), lambda, F8::splat(0.0))
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    /// Directions of every kind the lanes meet: random on the sphere, in the surface's plane,
    /// mirror pairs (no half vector), grazing, straight up and down.
    fn directions(rng: &mut rand_pcg::Pcg32, n: usize) -> Vec<Vec3> {
        let mut out = vec![
            Vec3::Z,
            -Vec3::Z,
            Vec3::X,
            Vec3::new(0.6, 0.8, 0.0),
            Vec3::new(0.0, 1.0, 1e-20),
            Vec3::new(1.0, 0.0, -1e-7).normalize(),
            Vec3::new(-0.6, 0.0, 0.8),
            Vec3::new(0.6, 0.0, -0.8),
        ];
        while out.len() < n {
            let v = Vec3::new(
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
            );
            if v.length_squared() > 1e-6 {
                out.push(v.normalize());
            }
        }
        out
    }

    fn bits(v: Vec3) -> [u32; 3] {
        v.to_array().map(f32::to_bits)
    }

    #[test]
    fn lanes_are_the_scalar_bsdf_bit_for_bit() {
        let mut rng = rand_pcg::Pcg32::seed_from_u64(7);
        let materials = [
            Material::Matte {
                kd: Vec3::new(0.5, 0.25, 0.125),
            },
            Material::Plastic {
                kd: Vec3::new(0.9, 0.1, 0.1),
                ks: Vec3::new(0.9, 0.1, 0.1),
                alpha: 0.025,
            },
            Material::Plastic {
                kd: Vec3::new(0.1, 0.9, 0.1),
                ks: Vec3::new(0.1, 0.9, 0.1),
                alpha: 0.25,
            },
            Material::Plastic {
                kd: Vec3::splat(0.3),
                ks: Vec3::ZERO,
                alpha: 0.5,
            },
            Material::Plastic {
                kd: Vec3::splat(0.3),
                ks: Vec3::splat(0.7),
                alpha: 1e-4,
            },
        ];
        let wos = directions(&mut rng, 400);
        let mut wis = directions(&mut rng, 400);
        // Each fixed direction also meets its mirror image and its opposite.
        for &w in &wos[..8] {
            wis.push(Vec3::new(-w.x, -w.y, w.z));
            wis.push(-w);
        }
        for m in &materials {
            for (i, wo_chunk) in wos.chunks_exact(N).enumerate() {
                for wi_chunk in wis.chunks_exact(N).skip(i % 3).step_by(7) {
                    let wo: [Vec3; N] = wo_chunk.try_into().unwrap();
                    let mut wi: [Vec3; N] = wi_chunk.try_into().unwrap();
                    // Mirror pairs: wi = −wo leaves no half vector.
                    wi[3] = -wo[3];
                    let reflect = std::array::from_fn(|k| wo[k].z * wi[k].z > 0.0 || k == 5);
                    let got = f_lanes(m, V8::from_lanes(&wo), V8::from_lanes(&wi), reflect)
                        .expect("matte and plastic have a lane form");
                    for k in 0..N {
                        let want = m.f(wo[k], wi[k], reflect[k]);
                        assert_eq!(
                            bits(got[k]),
                            bits(want),
                            "{m:?} wo {:?} wi {:?} reflect {}",
                            wo[k],
                            wi[k],
                            reflect[k]
                        );
                    }
                }
            }
        }
        let metal = Material::Metal {
            eta: Vec3::ONE,
            k: Vec3::ONE,
            alpha: glam::Vec2::splat(0.1),
        };
        let z = V8::splat(Vec3::Z);
        assert!(f_lanes(&metal, z, z, [true; N]).is_none());
    }
}
