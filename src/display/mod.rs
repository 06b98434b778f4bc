//! The light field display of Doronin, Bregović and Gotchev (EUSIPCO 2020), in display space.
//!
//! Display space (docs/display.md, "The model"): the screen is the plane z = 0 centred at the origin,
//! +x right and +y up as the viewers see it, +z toward the viewers. Projectors sit behind the
//! screen (z < 0), viewers in front (z > 0). Pixel (u, v) of every image of the pipeline is the
//! screen point x = -W/2 + (u + 0.5)·W/res_x, y = H/2 - (v + 0.5)·H/res_y.
//!
//! All display-space arithmetic is f64.

pub mod cache;
pub mod cameras;
pub mod compare;
pub mod evaluate;
pub mod eye_lanes;
pub mod parse;
pub mod perceive;
pub mod pipeline;
pub mod report;
pub mod shard;

use crate::core::lanes::{F8, V8};
use glam::{DVec2, DVec3, UVec2, Vec3};

/// How a direction's horizontal coordinate ρ is measured (paper, eq. 2).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DiffuserModel {
    /// ρ = sign(dz)·dx/√(dy² + dz²): the diffuser scatters on cones around the x axis.
    Conical,
    /// ρ = dx/dz.
    Linear,
}

/// The map applied to differences of ρ and η before the Gaussian (paper, eq. 3).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum AngleMap {
    /// a(t) = atan(t), the paper's eq. 3.
    Atan,
    /// a(t) = t, as the authors' code does.
    Tan,
}

crate::names!(DiffuserModel {
    Conical => "conical",
    Linear => "linear",
});
crate::names!(AngleMap {
    Atan => "atan",
    Tan => "tan",
});

/// The anisotropic diffuser: I = exp(-a(Δρ)²/σρ² - a(Δη)²/ση²).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Diffuser {
    /// Horizontal width σρ (> 0).
    pub sigma_rho: f64,
    /// Vertical width ση (> 0), `None` for no vertical selectivity (ση = ∞).
    pub sigma_eta: Option<f64>,
    /// a(t).
    pub angle: AngleMap,
    /// How ρ is measured.
    pub model: DiffuserModel,
}

/// Where the screen sits in the scene's world, and its image size.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Screen {
    /// Physical width and height, display (= world) units.
    pub size: DVec2,
    /// Pixels of every image of the pipeline.
    pub resolution: UVec2,
    /// World position of the screen centre.
    pub center: Vec3,
    /// World unit vector of display +x.
    pub right: Vec3,
    /// World unit vector of display +y (orthogonal to `right`).
    pub up: Vec3,
    /// World unit vector of display +z, toward the viewers (`right × up` unless the scene
    /// gives one: a mirroring placement, as the paper's scene needs, has `−right × up`).
    pub normal: Vec3,
}

/// The display model: screen, projectors, viewers, diffuser, bounds.
#[derive(Clone, Debug, PartialEq)]
pub struct Display {
    /// The screen.
    pub screen: Screen,
    /// Projector positions, display space, z < 0.
    pub projectors: Vec<DVec3>,
    /// Viewer positions, display space, z > 0, on one line.
    pub viewers: Vec<DVec3>,
    /// Viewer probabilities μ_k, summing to 1.
    pub viewer_weights: Vec<f64>,
    /// The diffuser.
    pub diffuser: Diffuser,
    /// Bounds of projector values [c_min, c_max].
    pub bounds: [f64; 2],
}

impl Screen {
    /// Display-space screen point of continuous pixel coordinates (u, v) (pixel centres at +0.5).
    pub fn point(&self, u: f64, v: f64) -> DVec3 {
        let r = self.resolution.as_dvec2();
        DVec3::new(
            -0.5 * self.size.x + u * self.size.x / r.x,
            0.5 * self.size.y - v * self.size.y / r.y,
            0.0,
        )
    }

    /// The centre of pixel (x, y).
    pub fn pixel_center(&self, x: u32, y: u32) -> DVec3 {
        self.point(x as f64 + 0.5, y as f64 + 0.5)
    }

    /// Display space to world.
    pub fn to_world(&self, p: DVec3) -> Vec3 {
        self.center + self.right * p.x as f32 + self.up * p.y as f32 + self.normal * p.z as f32
    }

    /// [`Screen::to_world`] of eight points already converted to f32, lane by lane: the
    /// same operations in the same order, so the same bits.
    #[inline(always)]
    pub fn to_world_lanes(&self, x: F8, y: F8, z: F8) -> V8 {
        V8::splat(self.center)
            + V8::splat(self.right).scale(x)
            + V8::splat(self.up).scale(y)
            + V8::splat(self.normal).scale(z)
    }
}

impl Diffuser {
    /// (ρ, η) of direction `d` (paper, eq. 2, with the sign of dz so a ray continuing straight
    /// through the screen keeps its ρ).
    pub fn rho_eta(&self, d: DVec3) -> (f64, f64) {
        let rho = match self.model {
            DiffuserModel::Conical => d.z.signum() * d.x / (d.y * d.y + d.z * d.z).sqrt(),
            DiffuserModel::Linear => d.x / d.z,
        };
        (rho, d.y / d.z)
    }

    fn a(&self, t: f64) -> f64 {
        match self.angle {
            AngleMap::Atan => t.atan(),
            AngleMap::Tan => t,
        }
    }

    /// ln of the unnormalized weight for a ray leaving the screen toward (ρ, η) = `to_viewer`
    /// from a projector seen in direction (ρ, η) = `to_projector` (eq. 3).
    pub fn log_weight(&self, to_projector: (f64, f64), to_viewer: (f64, f64)) -> f64 {
        let dr = self.a(to_projector.0 - to_viewer.0) / self.sigma_rho;
        let mut e = -dr * dr;
        if let Some(se) = self.sigma_eta {
            let de = self.a(to_projector.1 - to_viewer.1) / se;
            e -= de * de;
        }
        e
    }
}

impl Display {
    /// Number of projectors.
    pub fn projector_count(&self) -> usize {
        self.projectors.len()
    }

    /// Normalized weights w_i(e, s) of every projector for viewer `e` at screen point `s`
    /// (eqs. 3-5), written to `out`. Safe where every raw weight underflows: the largest
    /// exponent is subtracted before exp, so the largest term is exactly 1 and the sum >= 1.
    pub fn weights(&self, s: DVec3, e: DVec3, out: &mut [f64]) {
        let to_projectors = self
            .projectors
            .iter()
            .map(|p| self.diffuser.rho_eta(*p - s));
        self.weights_from(to_projectors, s, e, out);
    }

    /// The (ρ, η) of every projector seen from screen point `s`, into `out`: they are the
    /// same for every viewer, so [`Display::weights_toward`] can take them once per point.
    pub fn projector_directions(&self, s: DVec3, out: &mut ProjectorDirections) {
        out.dirs.clear();
        out.dirs.extend(
            self.projectors
                .iter()
                .map(|p| self.diffuser.rho_eta(*p - s)),
        );
        out.row = evenly_spaced_row(&out.dirs);
    }

    /// [`Display::weights`] from the projector directions at `s` that
    /// [`Display::projector_directions`] gave. Where they form an evenly spaced row with one
    /// η (a row of projectors, as every `display` scene has) and a(t) = t, the Gaussian's
    /// exponents are a quadratic in the projector's index: the weights are then products of
    /// ratios from the peak outward (two exps per side instead of one per projector), equal
    /// to [`Display::weights`] to a few units of rounding (tests/display.rs bounds it).
    pub fn weights_toward(
        &self,
        to_projectors: &ProjectorDirections,
        s: DVec3,
        e: DVec3,
        out: &mut [f64],
    ) {
        match (to_projectors.row, self.diffuser.angle) {
            (Some(row), AngleMap::Tan) => self.row_weights(row, s, e, out),
            _ => self.weights_from(to_projectors.dirs.iter().copied(), s, e, out),
        }
    }

    /// [`Display::weights_toward`] for each of `viewers`, into `out` (one row of
    /// [`Display::projector_count`] weights per viewer): the same bits, viewer by viewer. Along
    /// a row of projectors a few viewers are computed side by side, so that their chains of
    /// products and sums overlap instead of waiting on one another.
    #[inline(always)]
    pub fn weights_toward_each(
        &self,
        to_projectors: &ProjectorDirections,
        s: DVec3,
        viewers: &[DVec3],
        out: &mut [f64],
    ) {
        let m = self.projector_count();
        assert_eq!(
            out.len(),
            viewers.len() * m,
            "one row of weights per viewer"
        );
        if m == 0 {
            return;
        }
        if let (Some(row), AngleMap::Tan) = (to_projectors.row, self.diffuser.angle) {
            let groups = viewers
                .chunks(VIEWER_LANES)
                .zip(out.chunks_mut(VIEWER_LANES * m));
            for (es, out) in groups {
                let mut rows = out.chunks_exact_mut(m);
                if let Ok(es) = <[DVec3; VIEWER_LANES]>::try_from(es) {
                    let rows = std::array::from_fn(|_| rows.next().expect("a row per viewer"));
                    self.row_weights_lanes(row, s, es, rows);
                } else {
                    for (&e, row_out) in es.iter().zip(rows) {
                        self.row_weights_lanes(row, s, [e], [row_out]);
                    }
                }
            }
            return;
        }
        for (&e, out) in viewers.iter().zip(out.chunks_mut(m)) {
            self.weights_toward(to_projectors, s, e, out);
        }
    }

    /// The weights along an evenly spaced row ρ_p = ρ₀ + p·δ (the η term, one value for every
    /// projector, cancels in the normalization): e_p = −(x₀ + p·b)², x₀ = (ρ₀ − ρ_v)/σρ,
    /// b = δ/σρ. From the peak p*, e_{p±1} − e_p changes by −2b² per step, so each weight is
    /// the previous times a ratio that is itself multiplied by exp(−2b²).
    fn row_weights(&self, row: (f64, f64), s: DVec3, e: DVec3, out: &mut [f64]) {
        self.row_weights_lanes(row, s, [e], [out]);
    }

    /// [`Display::row_weights`] for `L` viewers side by side, each with the operations of
    /// one viewer alone in their order.
    #[inline(always)]
    fn row_weights_lanes<const L: usize>(
        &self,
        (rho0, step): (f64, f64),
        s: DVec3,
        es: [DVec3; L],
        mut out: [&mut [f64]; L],
    ) {
        let m = out[0].len();
        let sigma = self.diffuser.sigma_rho;
        let mut walks = es.map(|e| {
            let (rho_v, _) = self.diffuser.rho_eta(e - s);
            let (a, b) = ((rho0 - rho_v) / sigma, step / sigma);
            let peak = if b == 0.0 {
                0
            } else {
                (-a / b).round().clamp(0.0, (m - 1) as f64) as usize
            };
            let x = a + peak as f64 * b;
            let q = (-2.0 * b * b).exp();
            let up = Walk::new((-(2.0 * x * b + b * b)).exp(), q);
            let down = Walk::new((2.0 * x * b - b * b).exp(), q);
            (peak, up, down)
        });
        for (out, (peak, _, _)) in out.iter_mut().zip(&walks) {
            out[*peak] = 1.0;
        }
        // Step t of every lane's walks away from its peak, lanes side by side.
        for t in 1..m {
            for (out, (peak, up, down)) in out.iter_mut().zip(&mut walks) {
                if let Some(w) = out.get_mut(*peak + t) {
                    *w = up.step();
                }
                if let Some(p) = peak.checked_sub(t) {
                    out[p] = down.step();
                }
            }
        }
        // From -0.0, as `Iterator::sum`.
        let mut sums = [-0.0f64; L];
        for p in 0..m {
            for (sum, out) in sums.iter_mut().zip(&out) {
                *sum += out[p];
            }
        }
        for (out, sum) in out.iter_mut().zip(sums) {
            for w in out.iter_mut() {
                *w /= sum;
            }
        }
    }

    /// The shared body of [`Display::weights`] and [`Display::weights_toward`].
    fn weights_from(
        &self,
        to_projectors: impl Iterator<Item = (f64, f64)>,
        s: DVec3,
        e: DVec3,
        out: &mut [f64],
    ) {
        let d = &self.diffuser;
        let to_viewer = d.rho_eta(e - s);
        let mut max = f64::NEG_INFINITY;
        for (w, p) in out.iter_mut().zip(to_projectors) {
            *w = d.log_weight(p, to_viewer);
            // A NaN never becomes the max, as with f64::max, without its call per weight.
            if *w > max {
                max = *w;
            }
        }
        let mut sum = 0.0;
        for w in out.iter_mut() {
            *w = (*w - max).exp();
            sum += *w;
        }
        for w in out.iter_mut() {
            *w /= sum;
        }
    }

    /// The held-out viewers: halfway between consecutive training viewers, equal weights.
    pub fn holdout_viewers(&self) -> (Vec<DVec3>, Vec<f64>) {
        let mids: Vec<DVec3> = self
            .viewers
            .windows(2)
            .map(|w| (w[0] + w[1]) * 0.5)
            .collect();
        let n = mids.len();
        (mids, vec![1.0 / n as f64; n])
    }

    /// The point of the viewer line with x coordinate `x`, if the line varies in x.
    pub fn viewer_on_line(&self, x: f64) -> Option<DVec3> {
        let a = self.viewers[0];
        let b = self.viewers[self.viewers.len() - 1] - a;
        (b.x.abs() > 1e-12 * b.length()).then(|| a + b * ((x - a.x) / b.x))
    }

    /// Where the cone of directions around `s` with horizontal coordinate `rho` meets the
    /// viewer line, on the viewers' side (z > 0) and with the same sign of ρ; `None` where
    /// it misses.
    pub fn cone_hit(&self, s: DVec3, rho: f64) -> Option<DVec3> {
        let a = self.viewers[0];
        let b = self.viewers[self.viewers.len() - 1] - a;
        let q0 = a - s;
        // q(t) = q0 + t·b must satisfy q.x = ρ·√(q.y² + q.z²) (conical) or q.x = ρ·q.z (linear).
        let ts: Roots = match self.diffuser.model {
            DiffuserModel::Linear => {
                let (c1, c0) = (b.x - rho * b.z, q0.x - rho * q0.z);
                if c1 == 0.0 {
                    Roots::NONE
                } else {
                    Roots::one(-c0 / c1)
                }
            }
            DiffuserModel::Conical => {
                let r2 = rho * rho;
                let qa = b.x * b.x - r2 * (b.y * b.y + b.z * b.z);
                let qb = 2.0 * (q0.x * b.x - r2 * (q0.y * b.y + q0.z * b.z));
                let qc = q0.x * q0.x - r2 * (q0.y * q0.y + q0.z * q0.z);
                solve_quadratic(qa, qb, qc)
            }
        };
        // Squaring admitted -ρ too: keep roots whose q.x has the sign of ρ.
        ts.as_slice()
            .iter()
            .map(|&t| (t, q0 + b * t))
            .filter(|(_, q)| q.z > 0.0 && q.x * rho >= 0.0)
            .min_by(|x, y| (x.0 - 0.5).abs().total_cmp(&(y.0 - 0.5).abs()))
            .map(|(_, q)| s + q)
    }
}

/// The (ρ, η) of every projector seen from one screen point, and whether they form an evenly
/// spaced row (ρ₀, δ) with one η.
#[derive(Clone, Debug, Default)]
pub struct ProjectorDirections {
    /// (ρ, η) per projector.
    pub dirs: Vec<(f64, f64)>,
    /// (ρ₀, δ) where ρ_p = ρ₀ + p·δ to 1e-12 of the row's span and every η is the same.
    pub row: Option<(f64, f64)>,
}

/// Viewers whose weights along a row [`Display::weights_toward_each`] makes side by side.
const VIEWER_LANES: usize = 4;

/// Weights from a row's peak outward: each the one before times a ratio, which is itself
/// multiplied by `q` at every step.
struct Walk {
    w: f64,
    ratio: f64,
    q: f64,
}

impl Walk {
    fn new(ratio: f64, q: f64) -> Self {
        Walk { w: 1.0, ratio, q }
    }

    /// The next weight out.
    #[inline(always)]
    fn step(&mut self) -> f64 {
        // Below this a weight is 0 for every use (and the products would turn subnormal).
        const TINY: f64 = 1e-300;
        self.w *= self.ratio;
        self.ratio *= self.q;
        if self.w < TINY {
            self.w = 0.0;
        }
        self.w
    }
}

/// (ρ₀, δ) if `dirs` is an evenly spaced row with one η (see [`ProjectorDirections`]).
fn evenly_spaced_row(dirs: &[(f64, f64)]) -> Option<(f64, f64)> {
    let (&(first, eta), &(last, _)) = (dirs.first()?, dirs.last()?);
    let n = dirs.len();
    let step = if n > 1 {
        (last - first) / (n - 1) as f64
    } else {
        0.0
    };
    let tol = 1e-12 * (last - first).abs().max(f64::MIN_POSITIVE);
    let even = dirs
        .iter()
        .enumerate()
        .all(|(p, &(rho, e))| e == eta && (rho - (first + p as f64 * step)).abs() <= tol);
    even.then_some((first, step))
}

/// At most two real roots, without an allocation (one cone hit per camera ray).
#[derive(Clone, Copy)]
struct Roots {
    t: [f64; 2],
    n: usize,
}

impl Roots {
    const NONE: Roots = Roots { t: [0.0; 2], n: 0 };

    fn one(t: f64) -> Self {
        Roots { t: [t, 0.0], n: 1 }
    }

    fn as_slice(&self) -> &[f64] {
        &self.t[..self.n]
    }
}

/// Real roots of a·t² + b·t + c = 0 (the linear case when a vanishes), computed without
/// cancellation.
fn solve_quadratic(a: f64, b: f64, c: f64) -> Roots {
    let scale = a.abs().max(b.abs()).max(c.abs());
    if scale == 0.0 {
        return Roots::NONE;
    }
    if a.abs() <= 1e-14 * scale {
        return if b == 0.0 {
            Roots::NONE
        } else {
            Roots::one(-c / b)
        };
    }
    let disc = b * b - 4.0 * a * c;
    if disc < 0.0 {
        return Roots::NONE;
    }
    let q = -0.5 * (b + b.signum() * disc.sqrt());
    if q == 0.0 {
        return Roots::one(0.0);
    }
    Roots {
        t: [q / a, c / q],
        n: 2,
    }
}
