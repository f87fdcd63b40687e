//! Double-double arithmetic (≈ 106 bits, ≈ 32 significant digits) for the high-precision
//! references of the stability suite: the same generic solver code, evaluated twice as precisely
//! as f64.
//!
//! [`Dd`] wraps `twofloat::TwoFloat` (addition, multiplication, square root and the elementary
//! functions are its error-free-transformation algorithms, Joldes, Muller & Popescu 2017) with two
//! corrections that matter here:
//!
//! - **Division.** twofloat 0.8's `TwoFloat / TwoFloat` (Joldes et al. Algorithm 18) forms the
//!   residual `1 − y_hi · (1/y_hi)` without a fused multiply-add, so the quotient is only about as
//!   accurate as f64 (measured: relative error ≈ 1e-17 instead of 1e-32). [`Dd`] divides by
//!   long division instead — `q₁ = a_hi / b_hi`, `r = a − q₁ b` exactly in double-double, twice
//!   more, `q = q₁ + q₂ + q₃` — the algorithm of the QD library (Hida, Li & Bailey 2001), accurate
//!   to a few units of 2⁻¹⁰⁴.
//! - **Machine epsilon.** `Float::epsilon()` is 2⁻¹⁰⁴ (twofloat reports f64's smallest normal),
//!   so that the solvers' relative tolerances mean what they say.

use num_traits::{Float, Num, NumCast, One, ToPrimitive, Zero};
use std::cmp::Ordering;
use std::num::FpCategory;
use std::ops::{Add, AddAssign, Div, Mul, Neg, Rem, Sub, SubAssign};
use twofloat::TwoFloat;

/// A double-double number (see the module docs).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Dd(pub TwoFloat);

/// An f64 as a twofloat (the `From` impl, named: num-traits' `NumCast::from` shadows it).
fn tf(x: f64) -> TwoFloat {
    <TwoFloat as From<f64>>::from(x)
}

impl Dd {
    /// The f64 `x`, exactly.
    pub fn new(x: f64) -> Self {
        Dd(tf(x))
    }
    /// The value rounded to the nearest f64.
    pub fn to_f64(self) -> f64 {
        <f64 as From<TwoFloat>>::from(self.0)
    }
}

impl From<f64> for Dd {
    fn from(x: f64) -> Self {
        Dd::new(x)
    }
}

impl PartialOrd for Dd {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        self.0.partial_cmp(&other.0)
    }
}

macro_rules! binary_op {
    ($tr:ident, $m:ident) => {
        impl $tr for Dd {
            type Output = Dd;
            #[inline(always)]
            fn $m(self, o: Dd) -> Dd {
                Dd($tr::$m(self.0, o.0))
            }
        }
    };
}
binary_op!(Add, add);
binary_op!(Sub, sub);
binary_op!(Mul, mul);
binary_op!(Rem, rem);

impl Div for Dd {
    type Output = Dd;
    /// Long division in double-double (QD's `ieee_div`): three f64 quotient digits, each
    /// remainder formed exactly enough by double-double multiply and subtract.
    #[inline]
    fn div(self, o: Dd) -> Dd {
        let (a, b) = (self.0, o.0);
        let q1 = a.hi() / b.hi();
        if !q1.is_finite() || b.hi() == 0.0 {
            return Dd(tf(q1));
        }
        let r = a - b * q1;
        let q2 = r.hi() / b.hi();
        let r = r - b * q2;
        let q3 = r.hi() / b.hi();
        let q = TwoFloat::new_add(q1, q2) + q3;
        Dd(q)
    }
}

impl Neg for Dd {
    type Output = Dd;
    #[inline(always)]
    fn neg(self) -> Dd {
        Dd(-self.0)
    }
}
impl AddAssign for Dd {
    #[inline(always)]
    fn add_assign(&mut self, o: Dd) {
        *self = *self + o;
    }
}
impl SubAssign for Dd {
    #[inline(always)]
    fn sub_assign(&mut self, o: Dd) {
        *self = *self - o;
    }
}

impl Zero for Dd {
    fn zero() -> Self {
        Dd(tf(0.0))
    }
    fn is_zero(&self) -> bool {
        self.0.hi() == 0.0 && self.0.lo() == 0.0
    }
}
impl One for Dd {
    fn one() -> Self {
        Dd(tf(1.0))
    }
}
impl Num for Dd {
    type FromStrRadixErr = <TwoFloat as Num>::FromStrRadixErr;
    fn from_str_radix(s: &str, radix: u32) -> Result<Self, Self::FromStrRadixErr> {
        TwoFloat::from_str_radix(s, radix).map(Dd)
    }
}
impl ToPrimitive for Dd {
    fn to_i64(&self) -> Option<i64> {
        self.0.to_i64()
    }
    fn to_u64(&self) -> Option<u64> {
        self.0.to_u64()
    }
    fn to_f64(&self) -> Option<f64> {
        Some(<f64 as From<TwoFloat>>::from(self.0))
    }
}
impl NumCast for Dd {
    fn from<T: ToPrimitive>(n: T) -> Option<Self> {
        <TwoFloat as NumCast>::from(n).map(Dd)
    }
}

macro_rules! unary {
    ($($m:ident),*) => {
        $(
            #[inline(always)]
            fn $m(self) -> Self {
                Dd(Float::$m(self.0))
            }
        )*
    };
}
macro_rules! predicate {
    ($($m:ident),*) => {
        $(
            #[inline(always)]
            fn $m(self) -> bool {
                Float::$m(self.0)
            }
        )*
    };
}
macro_rules! constant {
    ($($m:ident),*) => {
        $(
            #[inline(always)]
            fn $m() -> Self {
                Dd(<TwoFloat as Float>::$m())
            }
        )*
    };
}

impl Float for Dd {
    constant!(
        nan,
        infinity,
        neg_infinity,
        neg_zero,
        min_value,
        min_positive_value,
        max_value
    );
    predicate!(
        is_nan,
        is_infinite,
        is_finite,
        is_normal,
        is_sign_positive,
        is_sign_negative
    );
    unary!(
        floor, ceil, round, trunc, fract, abs, signum, sqrt, exp, exp2, ln, log2, log10, cbrt, sin,
        cos, tan, asin, acos, atan, exp_m1, ln_1p, sinh, cosh, tanh, asinh, acosh, atanh
    );
    fn epsilon() -> Self {
        Dd(tf(2f64.powi(-104)))
    }
    fn classify(self) -> FpCategory {
        Float::classify(self.0)
    }
    fn mul_add(self, a: Self, b: Self) -> Self {
        self * a + b
    }
    fn recip(self) -> Self {
        Dd::one() / self
    }
    fn powi(self, n: i32) -> Self {
        Dd(Float::powi(self.0, n))
    }
    fn powf(self, n: Self) -> Self {
        Dd(Float::powf(self.0, n.0))
    }
    fn log(self, base: Self) -> Self {
        Dd(Float::log(self.0, base.0))
    }
    fn max(self, o: Self) -> Self {
        if self >= o || o.is_nan() {
            self
        } else {
            o
        }
    }
    fn min(self, o: Self) -> Self {
        if self <= o || o.is_nan() {
            self
        } else {
            o
        }
    }
    #[allow(deprecated)]
    fn abs_sub(self, o: Self) -> Self {
        Dd(Float::abs_sub(self.0, o.0))
    }
    fn hypot(self, o: Self) -> Self {
        // Scaled so that the squares neither overflow nor underflow.
        let (a, b) = (self.abs(), o.abs());
        let m = if a > b { a } else { b };
        if m.is_zero() || !m.is_finite() {
            return m;
        }
        let (x, y) = (a / m, b / m);
        m * (x * x + y * y).sqrt()
    }
    fn atan2(self, o: Self) -> Self {
        Dd(Float::atan2(self.0, o.0))
    }
    fn sin_cos(self) -> (Self, Self) {
        let (s, c) = Float::sin_cos(self.0);
        (Dd(s), Dd(c))
    }
    fn integer_decode(self) -> (u64, i16, i8) {
        Float::integer_decode(self.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// |x − y| / |y| in double-double, as f64.
    fn rel(x: Dd, y: Dd) -> f64 {
        ((x - y) / y).abs().to_f64()
    }

    #[test]
    fn division_is_accurate_to_double_double() {
        // 1/3 · 3 and (p/q)·q for awkward p, q: twofloat's own division errs by ≈ 1e-17 here.
        let three = Dd::new(3.0);
        assert!(rel(Dd::one() / three * three, Dd::one()) < 1e-31);
        let t = Dd::new(0.3);
        let den = Dd::one() + t * t;
        assert!(rel(Dd::one() / den * den, Dd::one()) < 1e-31);
        let old = tf(1.0) / den.0 * den.0 - tf(1.0);
        assert!(
            <f64 as From<TwoFloat>>::from(old).abs() > 1e-20,
            "twofloat fixed upstream?"
        );
        for (p, q) in [
            (1.0, 7.0),
            (2.0f64.sqrt(), 1e-9),
            (1e200, 3.1e-100),
            (-5.5, 1.1),
        ] {
            let (p, q) = (Dd::new(p) + Dd::new(p * 1e-20), Dd::new(q));
            assert!(rel(p / q * q, p) < 1e-31, "{p:?} / {q:?}");
        }
    }

    #[test]
    fn square_root_and_epsilon() {
        let two = Dd::new(2.0);
        let s = two.sqrt();
        assert!(rel(s * s, two) < 1e-31);
        let e = Dd::epsilon();
        assert!(Dd::one() + e > Dd::one());
        assert_eq!(e.to_f64(), 2f64.powi(-104));
    }
}
