//! Configurations with a known reflection point, for the solvers' unit tests: R is chosen on the
//! mirror, the camera centre c placed along a direction û_c tilted by θ from the reflective
//! face's unit normal n̂ (σ∇F/|∇F|, [`Surface::sigma`]), and P along the mirrored direction
//! `û_P = 2 (n̂·û_c) n̂ − û_c`, so that R satisfies the law of reflection exactly (up to the
//! rounding of the construction). R may still be occluded or have other solutions beside it.

use super::problem::{Problem, Source};
use super::Candidates;
use crate::quadric::test_mirrors::{mirror, CASES};
use crate::quadric::{Face, Surface};
use crate::real::V3;
use rand::{Rng, SeedableRng};

/// One planted configuration (mirror frame, f64).
#[derive(Clone, Copy, Debug)]
pub struct Planted {
    pub surface: Surface<f64>,
    pub eye: V3<f64>,
    pub point: V3<f64>,
    /// The reflection point built in.
    pub r: V3<f64>,
}

impl Planted {
    pub fn problem(&self) -> Problem<f64> {
        Problem::new(self.surface, self.eye, Source::Point(self.point))
    }
}

/// The configuration with R at height fraction `zf` of the extent and azimuth `phi`, c at
/// `d_eye` and P at `d_point` from R (in units of the mirror's scale), tilted by `tilt` (rad)
/// from the normal toward the tangent `cos ψ t̂_φ + sin ψ t̂_m` (`psi` = ψ; t̂_φ = n̂ × e_z the
/// horizontal tangent, t̂_m = t̂_φ × n̂ the meridian's; any tangents on the axis). `None` where the
/// height has no circle or the circle is outside the aperture.
///
/// With ψ = 0 (or π) the plane of incidence holds the horizontal tangent, so the S-section line
/// at R's height is the circle's tangent at R: R is a junction of the curve's two branches
/// (`t² = 0` in [`super::quadric_intersection::SectionLines`]).
pub fn plant(
    s: Surface<f64>,
    zf: f64,
    [phi, tilt, psi]: [f64; 3],
    d_eye: f64,
    d_point: f64,
) -> Option<Planted> {
    let z = s.z_min + zf * (s.z_max - s.z_min);
    let rho2 = s.radius_squared_at(z);
    if !(rho2 > 0.0) || rho2 > s.aperture_squared {
        return None;
    }
    let rho = rho2.sqrt();
    let r = V3::new(rho * phi.cos(), rho * phi.sin(), z);
    let n = s.normal(r).normalize() * s.sigma;
    let t_phi = n.cross(V3::new(0.0, 0.0, 1.0));
    let t_phi = if t_phi.length() > 1e-6 {
        t_phi.normalize()
    } else {
        n.any_orthonormal()
    };
    let t = t_phi * psi.cos() + t_phi.cross(n) * psi.sin();
    let u_c = n * tilt.cos() + t * tilt.sin();
    let u_p = n * tilt.cos() - t * tilt.sin();
    Some(Planted {
        surface: s,
        eye: r + u_c * (d_eye * s.scale),
        point: r + u_p * (d_point * s.scale),
        r,
    })
}

/// `per_case` seeded configurations on each test mirror and face: heights 10–90 % of the
/// extent, tilts 0.1–1.0 rad toward a tangent at a uniform angle ψ (`junctions`: ψ = 0, every R
/// a junction of the branches), c and P 0.2–0.6 mirror sizes from R.
pub fn seeded(per_case: usize, seed: u64, junctions: bool) -> Vec<Planted> {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let mut out = Vec::new();
    for case in CASES {
        for face in [Face::Positive, Face::Negative] {
            let s = mirror(case, face).surface::<f64>();
            let mut made = 0;
            while made < per_case {
                let p = plant(
                    s,
                    rng.gen_range(0.1..0.9),
                    [
                        rng.gen_range(0.0..std::f64::consts::TAU),
                        rng.gen_range(0.1..1.0),
                        match junctions {
                            true => 0.0,
                            false => rng.gen_range(0.0..std::f64::consts::TAU),
                        },
                    ],
                    rng.gen_range(0.2..0.6),
                    rng.gen_range(0.2..0.6),
                );
                if let Some(p) = p {
                    out.push(p);
                    made += 1;
                }
            }
        }
    }
    out
}

/// The candidate nearest R, polished by [`Problem::polish`]: its distance from R in units of the
/// mirror's scale (∞ when there is no candidate).
fn polished_miss(p: &Planted, candidates: &[V3<f64>]) -> f64 {
    let prob = p.problem();
    candidates
        .iter()
        .map(|&c| prob.polish(c, super::problem::POLISH_ITERATIONS).point)
        .map(|q| (q - p.r).length() / p.surface.scale)
        .fold(f64::INFINITY, f64::min)
}

/// Asserts that `candidates` (one solver's candidate search) holds every planted reflection
/// point — polished, within 10⁻⁹ of the mirror's size — on every test mirror and face, in general
/// position and at the S-curve's branch junctions (12 configurations a mirror and face each).
pub fn assert_candidates_hold(candidates: impl Fn(&Problem<f64>, &mut Candidates<f64>)) {
    for junctions in [false, true] {
        let planted = seeded(12, 21, junctions);
        let mut missed = Vec::new();
        for pl in &planted {
            let mut cands: Candidates<f64> = arrayvec::ArrayVec::new();
            candidates(&pl.problem(), &mut cands);
            let miss = polished_miss(pl, &cands);
            if !(miss < 1e-9) {
                missed.push((miss, cands.len(), *pl));
            }
        }
        assert!(
            missed.is_empty(),
            "{} of {} planted points missed (junctions: {junctions}): {missed:#?}",
            missed.len(),
            planted.len()
        );
    }
}
