//! Whether a polished candidate is a reflection point the camera sees: the law's residual
//! within its tolerance, the visibility tests of [`super`]'s module docs, and the final answer
//! assembled from the settled candidates.

use super::*;

impl<R: Real> Problem<R> {
    /// The visibility tests of the module docs, on a polished candidate.
    pub fn validate(&self, r: V3<R>, check_occlusion: bool) -> Result<(), NotVisibleReason> {
        self.validate_with_residual(r, self.law_residual(r), check_occlusion)
    }

    /// [`Problem::validate`] with the law residual at `r` already evaluated.
    pub fn validate_with_residual(
        &self,
        r: V3<R>,
        law_residual: R,
        check_occlusion: bool,
    ) -> Result<(), NotVisibleReason> {
        if !r.is_finite() {
            return Err(NotVisibleReason::NoConvergence);
        }
        let nv = self.s.normal(r);
        let on_surface = self.s.value(r).abs()
            <= R::k(1e3)
                * R::epsilon()
                * (nv.length() * (self.s.scale + r.max_abs()) + self.s.c.abs());
        if !on_surface || law_residual > self.law_tolerance(r) {
            return Err(NotVisibleReason::NoConvergence);
        }
        let nh = nv.normalize();
        let (uc, lc) = (self.eye - r).normalize_len();
        let (up, lp) = self.u_target(r);
        if !(self.s.sigma * nh.dot(uc) > R::zero() && self.s.sigma * nh.dot(up) > R::zero()) {
            return Err(NotVisibleReason::WrongFace);
        }
        if !self.s.in_extent(r, R::k(16.0) * R::epsilon()) {
            return Err(NotVisibleReason::OutsideExtent);
        }
        if check_occlusion && self.segments_occluded(r, (uc, lc), (up, lp)) {
            return Err(NotVisibleReason::SelfOccluded);
        }
        Ok(())
    }

    /// Whether the mirror blocks R→c or R→P (unit directions and distances from R).
    #[inline(always)]
    pub(super) fn segments_occluded(
        &self,
        r: V3<R>,
        to_eye: (V3<R>, R),
        to_target: (V3<R>, R),
    ) -> bool {
        self.s.segment_hits_mirror(r, to_eye.0, to_eye.1)
            || self.s.segment_hits_mirror(r, to_target.0, to_target.1)
    }

    /// Whether the mirror blocks R→c or R→P.
    pub fn segment_occluded(&self, r: V3<R>) -> bool {
        self.segments_occluded(r, (self.eye - r).normalize_len(), self.u_target(r))
    }

    /// Whether no segment R→c or R→P can meet the mirror again, so that the occlusion test can
    /// be skipped: a convex face seen from outside (one convex sheet, σ = +1), or c and a finite
    /// P both strictly inside an ellipsoid (A > 0; its body K = {F ≤ 0} is convex, and the open
    /// segment from a point R of ∂K to a point of K's interior lies in the interior — whatever
    /// part of ∂K the extent keeps as mirror).
    pub fn occlusion_impossible(&self) -> bool {
        let s = &self.s;
        s.occlusion_impossible()
            || (s.a > R::zero()
                && s.value(self.eye) < R::zero()
                && self.target_point().is_some_and(|q| s.value(q) < R::zero()))
    }

    /// For a convex face seen from outside ([`Problem::occlusion_impossible`], c and P outside
    /// the convex body K of the mirror's sheet): whether the segment c–P (for a point at
    /// infinity, the ray from c along its direction) enters K clearly (deeper than 1e-9 of the
    /// mirror size). Then P has no reflection point (`Behind`): the ellipsoid of foci c, P
    /// through a reflection point touches K from outside and is separated from it by the
    /// tangent plane, so it — and the segment inside it — never enters K; conversely, when the
    /// segment misses K the smallest such ellipsoid touching K touches it at a reflection point.
    pub fn segment_enters_body(&self) -> bool {
        let s = &self.s;
        let c = self.eye;
        if self
            .target_point()
            .is_some_and(|q| !(s.value(q) > R::zero()))
        {
            return false; // P not outside K: the test does not apply
        }
        let (d, t_max) = match self.target {
            Source::Point(p) => (p - c, R::one()),
            Source::Direction(d) => (d, R::infinity()),
        };
        // f(t) = F(c + t d) = qa t² + 2 qb t + qc, lowest at t = −qb/qa when qa > 0.
        let qa = d.x * d.x + d.y * d.y + s.a * d.z * d.z;
        let qb = c.x * d.x + c.y * d.y + s.a * c.z * d.z + s.half() * s.b * d.z;
        if qa < R::zero() && t_max.is_infinite() {
            if let Some((_, side)) = s.mirror_sheet() {
                // A direction in the asymptotic cone: the ray ends inside the sheet it points
                // to (and never dips into the other one before).
                return d.z * side > R::zero();
            }
        }
        // The cheap refusals first (most segments): no minimum inside (0, t_max), or one that
        // stays outside K (f_min = qc − qb²/qa ≥ 0).
        let qc = s.value(c);
        if !(qa > R::zero() && -qb > R::zero() && qb * qb > qa * qc) {
            return false;
        }
        let t_min = -qb / qa;
        if !(t_min < t_max) {
            return false;
        }
        let x = c + d * t_min;
        let depth = -(qc - qb * qb / qa) / (R::k(2.0) * s.normal(x).length());
        let on_sheet = s
            .mirror_sheet()
            .is_none_or(|(z0, side)| (x.z - z0) * side > R::zero());
        on_sheet && depth > R::k(1e-9) * s.scale
    }

    /// Polishes and validates one candidate (the scalar path of [`Problem::finalize`]).
    pub(super) fn settle(
        &self,
        cand: V3<R>,
        check: &Problem<f64>,
        check_occlusion: bool,
    ) -> Judged {
        let p = self.polish(cand, POLISH_ITERATIONS);
        let point = p.point.to_dvec3();
        let residual_rad = check.law_residual(V3::<f64>::from_dvec3(point));
        // In f64 the check's residual is the solver's own.
        let own_residual = if R::AT_LEAST_F64 {
            R::k(residual_rad)
        } else {
            self.law_residual(p.point)
        };
        Judged {
            point,
            residual_rad,
            polish_residual: p.residual.f64(),
            iterations: p.iterations,
            verdict: self.validate_with_residual(p.point, own_residual, check_occlusion),
            sensitivity: None,
        }
    }

    /// Polishes and judges each candidate by the scalar polish (`Problem::settle`), appending
    /// one [`Judged`] per candidate in order; residuals are re-evaluated in f64 by `check` (the
    /// same problem in f64). The batched f64 lanes do the same for f64 problems
    /// (`reflect::batch::settle_candidates`; the driver picks).
    pub fn settle_each(
        &self,
        candidates: &[V3<R>],
        check: &Problem<f64>,
        check_occlusion: bool,
        out: &mut ArrayVec<Judged, MAX_CANDIDATES>,
    ) {
        out.extend(
            candidates
                .iter()
                .map(|&c| self.settle(c, check, check_occlusion)),
        );
    }

    /// The answer from the settled candidates: accepted points deduplicated (of two that
    /// polished onto one point the smaller residual stays) and sorted by distance from c, or
    /// the most telling reason none was accepted. Sensitivities not yet known are evaluated in
    /// f64 by `check` (the same problem in f64).
    pub fn finalize(
        &self,
        settled: &[Judged],
        search_iterations: u32,
        check: &Problem<f64>,
    ) -> Reflections {
        let mut found: ArrayVec<ReflectionPoint, MAX_SOLUTIONS> = ArrayVec::new();
        let mut worst = None::<NotVisibleReason>;
        let dedupe_tol = R::k(if R::AT_LEAST_F64 { 1e-7 } else { 1e-3 }) * self.s.scale;
        for c in settled {
            // A candidate that polished onto a point already accepted (several roots or seeds
            // of one solution) counts only if it is the better of the two.
            let dup = found
                .iter()
                .position(|q| q.point.distance(c.point) <= dedupe_tol.f64());
            if dup.is_some_and(|i| found[i].residual_rad <= c.residual_rad) {
                continue;
            }
            match c.verdict {
                Ok(()) => {
                    let rp = ReflectionPoint {
                        point: c.point,
                        residual_rad: c.residual_rad,
                        iterations: search_iterations + c.iterations,
                        sensitivity: c.sensitivity.unwrap_or_else(|| {
                            check.sensitivity(V3::from_dvec3(c.point), unit_roundoff::<R>())
                        }),
                    };
                    match dup {
                        Some(i) => found[i] = rp,
                        None if !found.is_full() => found.push(rp),
                        None => {}
                    }
                }
                // A candidate that polishes nowhere near a solution was spurious (an
                // anti-reflection, a piercing point): not a failure.
                Err(NotVisibleReason::NoConvergence) if !(c.polish_residual < 1e-3) => {}
                Err(reason) => worst = Some(merge_reason(worst, reason)),
            }
        }
        if found.is_empty() {
            return Reflections::NotVisible(worst.map_or(NotVisibleReason::Behind, |r| {
                if r == NotVisibleReason::WrongFace {
                    NotVisibleReason::Behind
                } else {
                    r
                }
            }));
        }
        let eye = self.eye.to_dvec3();
        found.sort_by(|a, b| a.point.distance(eye).total_cmp(&b.point.distance(eye)));
        Reflections::Visible(found)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::quadric::test_mirrors::{mirror, CASES};
    use crate::quadric::Face;
    use crate::reflect::planted::plant;

    fn judged(
        point: glam::DVec3,
        residual_rad: f64,
        verdict: Result<(), NotVisibleReason>,
    ) -> Judged {
        Judged {
            point,
            residual_rad,
            polish_residual: residual_rad,
            iterations: 3,
            verdict,
            sensitivity: None,
        }
    }

    #[test]
    fn finalize_keeps_the_better_of_two_copies_and_sorts_by_distance_from_the_eye() {
        let s = mirror(CASES[2], Face::Positive).surface::<f64>();
        let pl = plant(s, 0.5, [0.4, 0.3, 0.8], 0.5, 0.5).unwrap();
        let p = pl.problem();
        let eye = pl.eye.to_dvec3();
        let near = pl.r.to_dvec3();
        let far = near + (near - eye) * 0.5;
        let copy = near + glam::DVec3::splat(1e-9 * s.scale);
        let settled = [
            judged(far, 2e-15, Ok(())),
            judged(near, 5e-13, Ok(())),
            judged(copy, 1e-15, Ok(())),
            judged(near * 3.0, 0.4, Err(NotVisibleReason::NoConvergence)),
        ];
        let Reflections::Visible(found) = p.finalize(&settled, 7, &p) else {
            panic!("no points kept");
        };
        assert_eq!(found.len(), 2, "{found:?}");
        assert_eq!(
            found[0].point, copy,
            "the copy with the smaller residual stays, first"
        );
        assert_eq!(found[1].point, far);
        assert_eq!(found[0].iterations, 7 + 3);
        assert!(found[0].sensitivity.error > 0.0, "sensitivity evaluated");
    }

    #[test]
    fn finalize_reports_the_rejection_nearest_to_a_solution() {
        let s = mirror(CASES[2], Face::Positive).surface::<f64>();
        let p = plant(s, 0.5, [0.4, 0.3, 0.8], 0.5, 0.5).unwrap().problem();
        let x = glam::DVec3::new(0.1, 0.2, 0.3);
        let reasons = |rs: &[NotVisibleReason]| {
            let settled: Vec<Judged> = rs.iter().map(|&r| judged(x, 1e-14, Err(r))).collect();
            p.finalize(&settled, 0, &p)
        };
        use NotVisibleReason::*;
        assert_eq!(reasons(&[]), Reflections::NotVisible(Behind));
        // A point on the back face only: the camera is behind the mirror for it.
        assert_eq!(reasons(&[WrongFace]), Reflections::NotVisible(Behind));
        assert_eq!(
            reasons(&[WrongFace, OutsideExtent, NoConvergence]),
            Reflections::NotVisible(OutsideExtent)
        );
        assert_eq!(
            reasons(&[NoConvergence, SelfOccluded, OutsideExtent]),
            Reflections::NotVisible(SelfOccluded)
        );
        // A candidate that polished nowhere near a solution is no failure.
        let spurious = [Judged {
            polish_residual: 0.5,
            ..judged(x, 0.5, Err(NoConvergence))
        }];
        assert_eq!(
            p.finalize(&spurious, 0, &p),
            Reflections::NotVisible(Behind)
        );
    }

    #[test]
    fn validate_rejects_the_back_face_and_points_off_the_law() {
        let s = mirror(CASES[2], Face::Positive).surface::<f64>();
        let pl = plant(s, 0.5, [0.4, 0.3, 0.8], 0.5, 0.5).unwrap();
        let p = pl.problem();
        assert_eq!(p.validate(pl.r, true), Ok(()));
        let back = Problem::new(
            Surface {
                sigma: -s.sigma,
                ..s
            },
            pl.eye,
            Source::Point(pl.point),
        );
        assert_eq!(back.validate(pl.r, true), Err(NotVisibleReason::WrongFace));
        let off = p.retract(pl.r + V3::new(0.0, 0.0, 0.02));
        assert_eq!(p.validate(off, true), Err(NotVisibleReason::NoConvergence));
    }
}
