//! [`crate::reflect::derivatives`] for [`LANES`] reflection points side by side: the same
//! implicit-function theorem, the same closed-form rows (`derivatives.rs`, `Rows`), with the
//! 3 × 3 inverse written as the adjugate (the columns of `(∂G/∂R)⁻¹` are `g₁ × g₂`, `g₂ × g₀`,
//! `g₀ × g₁` over `det = g₀ · (g₁ × g₂)` for the rows gᵢ of ∂G/∂R). The answers agree with the
//! scalar function's to rounding (tests/batch.rs); where the scalar one returns `None` (a fold,
//! a vanishing normal, R on c or P) so does this one, by the same test.

use super::lanes::{normal, splat, Mask, F, V};
use super::LANES;
use crate::quadric::Surface;
use crate::reflect::derivatives::Derivatives;
use glam::{DMat3, DVec3};
use wide::CmpGt;

/// The derivatives of every `(eye, point, r)` (mirror frame of `surface`; r a reflection point
/// of light from point into eye) into `out` (`out.len() == items.len()`), [`LANES`] at a time.
///
/// # Panics
/// If `out` and `items` differ in length.
pub fn derivatives_into(
    surface: &Surface<f64>,
    items: &[(DVec3, DVec3, DVec3)],
    out: &mut [Option<Derivatives>],
) {
    assert_eq!(items.len(), out.len(), "one answer per item");
    for (block, answers) in items.chunks(LANES).zip(out.chunks_mut(LANES)) {
        // A short tail is padded with its first item; the padding's answers are dropped.
        let pick = |k: usize| block[k.min(block.len() - 1)];
        let gather = |f: fn(&(DVec3, DVec3, DVec3)) -> DVec3| {
            V::gather(std::array::from_fn(|k| f(&pick(k))))
        };
        let (eye, point, r) = (gather(|t| t.0), gather(|t| t.1), gather(|t| t.2));
        let (mats, ok) = lanes(surface, eye, point, r);
        for (k, answer) in answers.iter_mut().enumerate() {
            *answer = super::lanes::flag(ok, k).then(|| {
                let m = |i: usize| {
                    DMat3::from_cols(mats[i][0].lane(k), mats[i][1].lane(k), mats[i][2].lane(k))
                };
                Derivatives {
                    d_point: m(0),
                    d_eye: m(1),
                    d_mirror: m(2),
                }
            });
        }
    }
}

/// Component `j` of `v`.
#[inline(always)]
fn comp(v: V, j: usize) -> F {
    match j {
        0 => v.x,
        1 => v.y,
        _ => v.z,
    }
}

/// `v` normalised and 1 / |v|.
#[inline(always)]
fn unit(v: V) -> (V, F) {
    let il = splat(1.0) / v.length();
    (v.scale(il), il)
}

/// The rows `b · ∂ε/∂R`, `b · ∂ε/∂P`, `b · ∂ε/∂c` and the factor m of `b · ∂ε/∂q = m (z, ½, 0)`
/// (`derivatives.rs`, `Rows::new`, lane-wise).
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn rows((uc, ilc): (V, F), ilp: F, (nh, inl): (V, F), mu: F, a: f64, b: V) -> (V, V, V, F) {
    let diag = |v: V| V {
        x: v.x,
        y: v.y,
        z: v.z * a,
    };
    let two = splat(2.0);
    let beta = nh.dot(b);
    let w1 = uc.sub(nh.scale(mu));
    let w2 = nh.sub(uc.scale(mu));
    let bc = b.sub(uc.scale(uc.dot(b)));
    let tangential = b.sub(nh.scale(beta));
    let by_r = b
        .scale(-ilp)
        .sub(diag(w1).scale(inl).sub(w2.scale(ilc)).scale(two * beta))
        .sub(diag(tangential).scale(two * mu * inl))
        .sub(bc.scale(ilc));
    let m = -(two * beta * w1.z + two * mu * tangential.z) * inl;
    (
        by_r,
        b.scale(ilp),
        bc.sub(w2.scale(two * beta)).scale(ilc),
        m,
    )
}

/// The derivatives of [`LANES`] configurations: `[∂R/∂P, ∂R/∂c, ∂R/∂q]`, each by columns,
/// and the lanes where they exist.
#[inline(always)]
fn lanes(s: &Surface<f64>, eye: V, point: V, r: V) -> ([[V; 3]; 3], Mask) {
    let (uc, ilc) = unit(eye.sub(r));
    let (up, ilp) = unit(point.sub(r));
    let n = normal(s, r);
    let (nh, inl) = unit(n);
    let mu = nh.dot(uc);
    let b1 = up.any_orthonormal();
    let b2 = up.cross(b1);
    let (g1, p1, e1, m1) = rows((uc, ilc), ilp, (nh, inl), mu, s.a, b1);
    let (g2, p2, e2, m2) = rows((uc, ilc), ilp, (nh, inl), mu, s.a, b2);
    let g0 = n.scale(splat(2.0));
    // −(∂G/∂R)⁻¹ by columns.
    let (c0, c1, c2) = (g1.cross(g2), g2.cross(g0), g0.cross(g1));
    let det = g0.dot(c0);
    let size = g0.length() * g1.length() * g2.length();
    let finite = ilc.is_finite() & ilp.is_finite() & inl.is_finite();
    let ok = finite & det.abs().cmp_gt(size * splat(1e-12));
    let k = splat(-1.0) / det;
    let (c0, c1, c2) = (c0.scale(k), c1.scale(k), c2.scale(k));
    // Column j of −(∂G/∂R)⁻¹ ∂G/∂θ: ∂G/∂θ's column j is (∂F/∂θ_j, b₁·∂ε/∂θ_j, b₂·∂ε/∂θ_j).
    let col = |f: F, x1: F, x2: F| c0.scale(f).add(c1.scale(x1)).add(c2.scale(x2));
    let zero = splat(0.0);
    let by = |v1: V, v2: V| std::array::from_fn(|j| col(zero, comp(v1, j), comp(v2, j)));
    let z = r.z;
    let fq = [z * z, z, splat(-1.0)];
    let sq = [z, splat(0.5), zero];
    let by_mirror = std::array::from_fn(|j| col(fq[j], m1 * sq[j], m2 * sq[j]));
    ([by(p1, p2), by(e1, e2), by_mirror], ok)
}
