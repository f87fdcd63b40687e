//! Scalar and 3-vector types the solvers are generic over, so that one implementation runs in
//! `f64` (the accuracy catoptric guarantees) and in `f32` (what a GPU would compute; its error is
//! measured, not hidden).
//!
//! Public geometry uses glam's `DVec3`; [`V3`] is the solvers' internal vector and converts to and
//! from `DVec3` in one visible place ([`V3::from_dvec3`], [`V3::to_dvec3`]).

use glam::DVec3;
use num_traits::Float;
use std::fmt::Debug;
use std::ops::{Add, AddAssign, Div, Mul, Neg, Sub, SubAssign};

/// A floating-point scalar the solvers can run in (`f64` or `f32`).
pub trait Real: Float + Debug + Send + Sync + AddAssign + SubAssign + Default + 'static {
    /// The precision's name as written in CSV/JSON (`"f64"` / `"f32"` / `"dd"`).
    const NAME: &'static str;
    /// At least f64's precision: the solvers' tolerances for f64 apply (f32 has looser ones).
    const AT_LEAST_F64: bool;
    /// The type is `f64` itself: a problem in it is its own f64 check, so the f64-only batched
    /// kernels (`reflect::batch`) may take it in place of the generic scalar code.
    const IS_F64: bool;
    /// Converts an `f64` constant (rounding to nearest for `f32`).
    fn k(x: f64) -> Self;
    /// Widens to `f64` for reporting.
    fn f64(self) -> f64;
}

impl Real for f64 {
    const NAME: &'static str = "f64";
    const AT_LEAST_F64: bool = true;
    const IS_F64: bool = true;
    #[inline(always)]
    fn k(x: f64) -> Self {
        x
    }
    #[inline(always)]
    fn f64(self) -> f64 {
        self
    }
}

impl Real for f32 {
    const NAME: &'static str = "f32";
    const AT_LEAST_F64: bool = false;
    const IS_F64: bool = false;
    #[inline(always)]
    fn k(x: f64) -> Self {
        x as f32
    }
    #[inline(always)]
    fn f64(self) -> f64 {
        self as f64
    }
}

/// A 3-vector of [`Real`]s (the solvers' working type).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct V3<R> {
    pub x: R,
    pub y: R,
    pub z: R,
}

impl<R: Real> V3<R> {
    #[inline(always)]
    pub fn new(x: R, y: R, z: R) -> Self {
        Self { x, y, z }
    }
    #[inline(always)]
    pub fn zero() -> Self {
        Self::new(R::zero(), R::zero(), R::zero())
    }
    #[inline(always)]
    pub fn from_dvec3(v: DVec3) -> Self {
        Self::new(R::k(v.x), R::k(v.y), R::k(v.z))
    }
    #[inline(always)]
    pub fn to_dvec3(self) -> DVec3 {
        DVec3::new(self.x.f64(), self.y.f64(), self.z.f64())
    }
    #[inline(always)]
    pub fn dot(self, o: Self) -> R {
        self.x * o.x + self.y * o.y + self.z * o.z
    }
    #[inline(always)]
    pub fn cross(self, o: Self) -> Self {
        Self::new(
            self.y * o.z - self.z * o.y,
            self.z * o.x - self.x * o.z,
            self.x * o.y - self.y * o.x,
        )
    }
    #[inline(always)]
    pub fn length_squared(self) -> R {
        self.dot(self)
    }
    /// Euclidean length. The plain `√(x² + y² + z²)` (≈ 4× faster than `hypot`) is used unless
    /// the squares over- or underflow, where the scaled `hypot` form keeps far points (1e200)
    /// and tiny offsets (1e-200) exact.
    #[inline(always)]
    pub fn length(self) -> R {
        let l2 = self.length_squared();
        if l2.is_normal() && l2 < R::max_value() {
            l2.sqrt()
        } else {
            self.x.hypot(self.y).hypot(self.z)
        }
    }
    /// Unit vector and the original length; the zero vector gives `(0, 0)`.
    #[inline(always)]
    pub fn normalize_len(self) -> (Self, R) {
        let l = self.length();
        if l > R::zero() {
            (self * (R::one() / l), l)
        } else {
            (Self::zero(), R::zero())
        }
    }
    #[inline(always)]
    pub fn normalize(self) -> Self {
        self.normalize_len().0
    }
    #[inline(always)]
    pub fn max_abs(self) -> R {
        self.x.abs().max(self.y.abs()).max(self.z.abs())
    }
    #[inline(always)]
    pub fn is_finite(self) -> bool {
        self.x.is_finite() && self.y.is_finite() && self.z.is_finite()
    }
    /// Some unit vector perpendicular to `self` (which need not be normalised).
    #[inline(always)]
    pub fn any_orthonormal(self) -> Self {
        let a = if self.x.abs() < self.y.abs() && self.x.abs() < self.z.abs() {
            Self::new(R::one(), R::zero(), R::zero())
        } else if self.y.abs() < self.z.abs() {
            Self::new(R::zero(), R::one(), R::zero())
        } else {
            Self::new(R::zero(), R::zero(), R::one())
        };
        self.cross(a).normalize()
    }
}

impl<R: Real> Add for V3<R> {
    type Output = Self;
    #[inline(always)]
    fn add(self, o: Self) -> Self {
        Self::new(self.x + o.x, self.y + o.y, self.z + o.z)
    }
}
impl<R: Real> Sub for V3<R> {
    type Output = Self;
    #[inline(always)]
    fn sub(self, o: Self) -> Self {
        Self::new(self.x - o.x, self.y - o.y, self.z - o.z)
    }
}
impl<R: Real> Neg for V3<R> {
    type Output = Self;
    #[inline(always)]
    fn neg(self) -> Self {
        Self::new(-self.x, -self.y, -self.z)
    }
}
impl<R: Real> Mul<R> for V3<R> {
    type Output = Self;
    #[inline(always)]
    fn mul(self, s: R) -> Self {
        Self::new(self.x * s, self.y * s, self.z * s)
    }
}
impl<R: Real> Div<R> for V3<R> {
    type Output = Self;
    #[inline(always)]
    fn div(self, s: R) -> Self {
        Self::new(self.x / s, self.y / s, self.z / s)
    }
}
impl<R: Real> AddAssign for V3<R> {
    #[inline(always)]
    fn add_assign(&mut self, o: Self) {
        *self = *self + o;
    }
}

/// √(x² + y²), falling back to the scaled `hypot` only when the squares leave the normal range
/// (the plain form is several times faster).
#[inline(always)]
pub fn hypot<R: Real>(x: R, y: R) -> R {
    let l2 = x * x + y * y;
    if l2.is_normal() && l2 < R::max_value() {
        l2.sqrt()
    } else {
        x.hypot(y)
    }
}

/// Angle between two vectors, accurate at all angles (from |a×b| and a·b, never acos).
#[inline(always)]
pub fn angle_between<R: Real>(a: V3<R>, b: V3<R>) -> R {
    let s = a.cross(b).length();
    let c = a.dot(b);
    // Small angles between nearly unit vectors (the case of every residual) without atan2:
    // sin θ = s/(|a||b|) with 1/√(l²) ≈ 1 − (l² − 1)/2 (error ⅜δ² < 4e-13 for δ = l² − 1 <
    // 1e-6), then asin u = u + u³/6 + O(u⁵), exact to rounding for u < 1e-3.
    let l2 = a.length_squared() * b.length_squared();
    let delta = l2 - R::one();
    if c > R::zero() && s < R::k(1e-3) && delta.abs() < R::k(1e-6) {
        let u = s * (R::one() - R::k(0.5) * delta);
        u * (R::one() + u * u / R::k(6.0))
    } else {
        s.atan2(c)
    }
}

/// `b² − a·c` without catastrophic cancellation (Kahan's fma-compensated discriminant), used by
/// every quadratic in the crate so that grazing ray hits and near-double roots keep full accuracy.
#[inline(always)]
pub fn discriminant<R: Real>(a: R, b: R, c: R) -> R {
    let w = a * c;
    let e = (-a).mul_add(c, w); // w − a·c exactly (the rounding error of w)
    let f = b.mul_add(b, -w);
    f + e
}

/// Double-double (≈ 106-bit) arithmetic ([`crate::double_double::Dd`]), for the high-precision
/// references of the stability suite: the same generic solver code, evaluated with about 32
/// significant digits.
impl Real for crate::double_double::Dd {
    const NAME: &'static str = "dd";
    const AT_LEAST_F64: bool = true;
    const IS_F64: bool = false;
    #[inline(always)]
    fn k(x: f64) -> Self {
        Self::new(x)
    }
    #[inline(always)]
    fn f64(self) -> f64 {
        self.to_f64()
    }
}
