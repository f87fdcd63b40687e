//! Lane-wise arithmetic for the batched kernels: [`LANES`] f64 values per [`F`] (`wide`'s
//! `f64x4`), masks as `wide`'s comparisons return them, 3-vectors of lanes, and the residual's
//! linearisation and error estimate of [`crate::reflect::condition`] evaluated lane-wise.

use super::LANES;
use crate::quadric::Surface;
use glam::DVec3;
use wide::{f64x4, CmpEq, CmpGe, CmpGt, CmpLe, CmpLt};

/// [`LANES`] f64 values, one per configuration.
pub type F = f64x4;

/// One flag per lane (all bits set = true), as `wide`'s comparisons return it.
pub type Mask = f64x4;

#[inline(always)]
pub fn splat(x: f64) -> F {
    F::splat(x)
}

#[inline(always)]
pub fn lane(x: F, i: usize) -> f64 {
    x.as_array_ref()[i]
}

#[inline(always)]
pub fn flag(m: Mask, i: usize) -> bool {
    m.move_mask() & (1 << i) != 0
}

#[inline(always)]
pub fn mask_from(bits: [bool; LANES]) -> Mask {
    F::new(bits.map(|b| if b { f64::from_bits(u64::MAX) } else { 0.0 }))
}

/// `m ? a : b` per lane.
#[inline(always)]
pub fn select(m: Mask, a: F, b: F) -> F {
    m.blend(a, b)
}

/// A 3-vector per lane.
#[derive(Clone, Copy, Debug)]
pub struct V {
    pub x: F,
    pub y: F,
    pub z: F,
}

impl V {
    #[inline(always)]
    pub fn gather(v: [DVec3; LANES]) -> V {
        V {
            x: F::new(v.map(|p| p.x)),
            y: F::new(v.map(|p| p.y)),
            z: F::new(v.map(|p| p.z)),
        }
    }
    #[inline(always)]
    pub fn lane(&self, i: usize) -> DVec3 {
        DVec3::new(lane(self.x, i), lane(self.y, i), lane(self.z, i))
    }
    #[inline(always)]
    pub fn add(self, o: V) -> V {
        V {
            x: self.x + o.x,
            y: self.y + o.y,
            z: self.z + o.z,
        }
    }
    #[inline(always)]
    pub fn sub(self, o: V) -> V {
        V {
            x: self.x - o.x,
            y: self.y - o.y,
            z: self.z - o.z,
        }
    }
    #[inline(always)]
    pub fn scale(self, k: F) -> V {
        V {
            x: self.x * k,
            y: self.y * k,
            z: self.z * k,
        }
    }
    #[inline(always)]
    pub fn dot(self, o: V) -> F {
        self.x * o.x + self.y * o.y + self.z * o.z
    }
    #[inline(always)]
    pub fn cross(self, o: V) -> V {
        V {
            x: self.y * o.z - self.z * o.y,
            y: self.z * o.x - self.x * o.z,
            z: self.x * o.y - self.y * o.x,
        }
    }
    #[inline(always)]
    pub fn length(self) -> F {
        self.dot(self).sqrt()
    }
    /// The unit vector and the length (one square root, one division).
    #[inline(always)]
    pub fn normalize_len(self) -> (V, F) {
        let l = self.length();
        (self.scale(splat(1.0) / l), l)
    }
    #[inline(always)]
    pub fn select(m: Mask, a: V, b: V) -> V {
        V {
            x: select(m, a.x, b.x),
            y: select(m, a.y, b.y),
            z: select(m, a.z, b.z),
        }
    }
}

impl V {
    /// A unit vector orthogonal to `self` (unit): `self × e_k` for the axis `e_k` of its smallest
    /// component, as [`crate::real::V3::any_orthonormal`].
    #[inline(always)]
    pub fn any_orthonormal(self) -> V {
        let (ax, ay, az) = (self.x.abs(), self.y.abs(), self.z.abs());
        let use_x = ax.cmp_lt(ay) & ax.cmp_lt(az);
        let use_y = !use_x & ay.cmp_lt(az);
        let zero = splat(0.0);
        // self × e_x = (0, z, −y), × e_y = (−z, 0, x), × e_z = (y, −x, 0)
        let cross = V {
            x: select(use_x, zero, select(use_y, -self.z, self.y)),
            y: select(use_x, self.z, select(use_y, zero, -self.x)),
            z: select(use_x, -self.y, select(use_y, self.x, zero)),
        };
        cross.normalize_len().0
    }
}

/// The normal `n = ½∇F = (x, y, A z + B/2)` of the mirror at `r`.
#[inline(always)]
pub fn normal(s: &Surface<f64>, r: V) -> V {
    V {
        x: r.x,
        y: r.y,
        z: r.z * s.a + 0.5 * s.b,
    }
}

/// Lanes whose `r` is within the mirror's extent, with the slack of
/// [`crate::quadric::Surface::in_extent`] at tolerance 16 ε.
#[inline(always)]
pub fn in_extent(s: &Surface<f64>, r: V) -> Mask {
    let eps = f64::EPSILON;
    let slack = 16.0 * eps * s.scale;
    let in_z = r.z.cmp_ge(splat(s.z_min - slack)) & r.z.cmp_le(splat(s.z_max + slack));
    if s.aperture_squared.is_infinite() {
        in_z
    } else {
        in_z & (r.x * r.x + r.y * r.y).cmp_le(splat(s.aperture_squared * (1.0 + 32.0 * eps)))
    }
}

/// `F(r) = x² + y² + A z² + B z − C`.
#[inline(always)]
pub fn value(s: &Surface<f64>, r: V) -> F {
    r.x * r.x + r.y * r.y + (r.z * s.a + s.b) * r.z - s.c
}

/// `F(o + t d) = qa t² + 2 qb t + qc` along the line `o + t d`: returns `qa`, `qc`,
/// `q = −(qb + sign(qb) √(qb² − qa qc))` (its roots are `q/qa` and `qc/q`, without cancellation
/// [PBRT4 §B.2]) and the lanes where the roots are real.
#[inline(always)]
pub fn line_quadratic(s: &Surface<f64>, o: V, d: V) -> (F, F, F, Mask) {
    let zero = splat(0.0);
    let qa = d.x * d.x + d.y * d.y + d.z * d.z * s.a;
    let qb = o.x * d.x + o.y * d.y + o.z * d.z * s.a + d.z * (0.5 * s.b);
    let qc = value(s, o);
    let disc = qb * qb - qa * qc;
    let root = disc.max(zero).sqrt();
    let q = -(qb + select(qb.cmp_lt(zero), -root, root));
    (qa, qc, q, disc.cmp_ge(zero))
}

/// Moves `x` onto the surface along the normal at `x` by the root of smallest magnitude of
/// `F(x + t n) = 0`, `qc/q` (as [`crate::reflect::problem::Problem::retract`]; `x` unchanged
/// where the normal line misses the surface).
#[inline(always)]
pub fn retract(s: &Surface<f64>, x: V) -> V {
    let zero = splat(0.0);
    let n = normal(s, x);
    let (_, qc, q, real) = line_quadratic(s, x, n);
    let t = select(!real | q.cmp_eq(zero), zero, qc / q);
    x.add(n.scale(t))
}

/// The Gauss–Newton step of [`crate::reflect::problem::Problem::polish`] for the residual `e`
/// at the linearisation `lin` (least squares in the tangent plane), shortened to at most
/// `max_step`, and its length.
#[inline(always)]
pub fn gauss_newton_step(lin: &Lin, e: V, max_step: F) -> (V, F) {
    let one = splat(1.0);
    let t1 = lin.nh.any_orthonormal();
    let t2 = lin.nh.cross(t1);
    let j1 = lin.d_eps(t1);
    let j2 = lin.d_eps(t2);
    let (a11, a12, a22) = (j1.dot(j1), j1.dot(j2), j2.dot(j2));
    let (b1, b2) = (-j1.dot(e), -j2.dot(e));
    let inv_det = one / (a11 * a22 - a12 * a12);
    let (d1, d2) = (
        (b1 * a22 - b2 * a12) * inv_det,
        (a11 * b2 - a12 * b1) * inv_det,
    );
    let step = t1.scale(d1).add(t2.scale(d2));
    let sl = step.length();
    let clamp = select(sl.cmp_gt(max_step), max_step / sl, one);
    (step.scale(clamp), sl * clamp)
}

/// The residual's linearisation at R per lane (as [`crate::reflect::problem::Linearization`]),
/// with the reciprocals of the distances and of |n| taken once.
pub struct Lin {
    pub a: f64,
    pub nh: V,
    pub inv_nl: F,
    pub uc: V,
    pub inv_lc: F,
    pub up: V,
    /// `1/|P − R|`, 0 for a direction (its û_P does not move with R).
    pub inv_lp: F,
    pub mu: F,
}

impl Lin {
    /// `m ? a : b` per lane.
    #[inline(always)]
    pub fn select(m: Mask, a: &Lin, b: &Lin) -> Lin {
        Lin {
            a: a.a,
            nh: V::select(m, a.nh, b.nh),
            inv_nl: select(m, a.inv_nl, b.inv_nl),
            uc: V::select(m, a.uc, b.uc),
            inv_lc: select(m, a.inv_lc, b.inv_lc),
            up: V::select(m, a.up, b.up),
            inv_lp: select(m, a.inv_lp, b.inv_lp),
            mu: select(m, a.mu, b.mu),
        }
    }

    /// `Dε · v` ([`crate::reflect::problem::Linearization::d_eps`]):
    ///
    /// ```text
    /// dû_c = −(I − û_c û_cᵀ) v / |c − R|        dn̂ = (I − n̂ n̂ᵀ) diag(1, 1, A) v / |n|
    /// dr̂  = 2 (dn̂·û_c + n̂·dû_c) n̂ + 2 (n̂·û_c) dn̂ − dû_c        dε = dû_P − dr̂
    /// ```
    #[inline(always)]
    pub fn d_eps(&self, v: V) -> V {
        let duc = v.sub(self.uc.scale(self.uc.dot(v))).scale(-self.inv_lc);
        let dup = v.sub(self.up.scale(self.up.dot(v))).scale(-self.inv_lp);
        let dn = V {
            x: v.x,
            y: v.y,
            z: v.z * self.a,
        };
        let dnh = dn.sub(self.nh.scale(self.nh.dot(dn))).scale(self.inv_nl);
        let dmu = dnh.dot(self.uc) + self.nh.dot(duc);
        let dr = self
            .nh
            .scale(dmu * 2.0)
            .add(dnh.scale(self.mu * 2.0))
            .sub(duc);
        dup.sub(dr)
    }

    /// `Dε · v` on a sphere (A = 1, so `dn = v`) for a tangent `v` (n̂·v = 0): `dn̂ = v/|n|`.
    #[inline(always)]
    pub fn d_eps_sphere_tangent(&self, v: V) -> V {
        let uc_v = self.uc.dot(v);
        let duc = v.sub(self.uc.scale(uc_v)).scale(-self.inv_lc);
        let dup = v.sub(self.up.scale(self.up.dot(v))).scale(-self.inv_lp);
        let dmu = uc_v * self.inv_nl + self.nh.dot(duc);
        let dr = self
            .nh
            .scale(dmu * 2.0)
            .add(v.scale(self.mu * self.inv_nl * 2.0))
            .sub(duc);
        dup.sub(dr)
    }

    /// `Dε · n̂` on a sphere (`dn̂ = 0`: moving along the normal does not turn it).
    #[inline(always)]
    pub fn d_eps_sphere_normal(&self) -> V {
        let v = self.nh;
        let duc = v.sub(self.uc.scale(self.mu)).scale(-self.inv_lc);
        let dup = v.sub(self.up.scale(self.up.dot(v))).scale(-self.inv_lp);
        let dr = self.nh.scale(self.nh.dot(duc) * 2.0).sub(duc);
        dup.sub(dr)
    }

    /// The reflected-ray residual `ε = û_P − r̂` itself.
    #[inline(always)]
    pub fn eps(&self) -> V {
        self.up.sub(self.nh.scale(self.mu * 2.0).sub(self.uc))
    }
}

/// [`crate::reflect::condition::Sensitivity`] per lane.
pub struct LaneSensitivity {
    pub to_eye: F,
    pub to_target: F,
    pub error: F,
    pub rounding_unit: f64,
}

/// The derivatives of ε the error estimate needs: along an orthonormal tangent basis (σ_min of
/// J_t = [j1 j2] does not depend on which one) and along the normal.
pub struct Jacobian {
    pub j1: V,
    pub j2: V,
    pub jn: V,
}

impl Jacobian {
    /// At the linearisation `lin`, in the tangent basis of [`V::any_orthonormal`].
    #[inline(always)]
    pub fn at(lin: &Lin) -> Jacobian {
        let t1 = lin.nh.any_orthonormal();
        Jacobian {
            j1: lin.d_eps(t1),
            j2: lin.d_eps(lin.nh.cross(t1)),
            jn: lin.d_eps(lin.nh),
        }
    }
}

/// The first-order error estimate of [`crate::reflect::condition`] (f64 solve), lane-wise: the
/// same formula as `Problem::<f64>::sensitivity`. `finite` marks point targets, `target` is P
/// (ignored for directions), `eye` is c.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
pub fn sensitivity(
    s: &Surface<f64>,
    lin: &Lin,
    jac: &Jacobian,
    eye: V,
    target: V,
    finite: Mask,
    r: V,
) -> LaneSensitivity {
    let u = 0.5 * f64::EPSILON;
    let (one, zero) = (splat(1.0), splat(0.0));
    let (j1, j2) = (jac.j1, jac.j2);
    let (a11, a12, a22) = (j1.dot(j1), j1.dot(j2), j2.dot(j2));
    let mean = (a11 + a22) * 0.5;
    let half_diff = (a11 - a22) * 0.5;
    let lam_max = mean + (half_diff * half_diff + a12 * a12).sqrt();
    let lam_min = select(
        lam_max.cmp_gt(zero),
        (a11 * a22 - a12 * a12).max(zero) / lam_max,
        zero,
    );
    let pinv = one
        / lam_min
            .sqrt()
            .max(lam_max.sqrt() * u)
            .max(splat(f64::MIN_POSITIVE));
    let lr = r.length();
    let to_target = select(finite, pinv * lin.inv_lp, pinv);
    let target_term = select(finite, (target.length() + lr) * lin.inv_lp, one);
    let z = r.z;
    let shift = (z * z * s.a.abs() + z.abs() * s.b.abs() + s.c.abs()) * lin.inv_nl * 0.5;
    let turn = {
        // d n̂ for a unit change of the normal's z component, and how far it turns r̂.
        let dnh = V {
            x: zero - lin.nh.x * lin.nh.z,
            y: zero - lin.nh.y * lin.nh.z,
            z: one - lin.nh.z * lin.nh.z,
        }
        .scale(lin.inv_nl);
        let dr = lin
            .nh
            .scale(dnh.dot(lin.uc) * 2.0)
            .add(dnh.scale(lin.mu * 2.0));
        dr.length() * (z.abs() * s.a.abs() + 0.5 * s.b.abs())
    };
    let normal_term = jac.jn.length() * shift + turn;
    let tangential = pinv * ((eye.length() + lr) * lin.inv_lc + target_term + normal_term);
    LaneSensitivity {
        to_eye: pinv * lin.inv_lc,
        to_target,
        error: (tangential + shift + lr) * u,
        rounding_unit: u * s.scale.max(f64::MIN_POSITIVE),
    }
}
