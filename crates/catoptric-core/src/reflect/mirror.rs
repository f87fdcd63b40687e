//! The world-frame API: [`Mirror::reflections`] and its batch forms. A [`Mirror`] carries its
//! pose `world_from_mirror` (a rigid motion); every argument here is in the world frame, every
//! point of the answer too. The pose is applied on the way in (eye and target into the mirror
//! frame, where the solvers run with the mirror's axis along z) and on the way out (points,
//! rings; each point's error estimate grows by the rounding of that transform).

use super::{
    batch, solve, solve_f32_checked, Options, ReflectionPoint, Reflections, Solver, Target,
};
use crate::quadric::{Mirror, Surface};
use glam::DVec3;

/// `target` in the frame `m` maps into.
fn to_frame(m: &glam::DAffine3, target: Target) -> Target {
    match target {
        Target::Point(p) => Target::Point(m.transform_point3(p)),
        Target::Direction(d) => Target::Direction(m.transform_vector3(d)),
    }
}

/// Targets a task of [`Mirror::reflections_par_into`] solves (a few hundred microseconds of work
/// on the fast path, enough to outweigh a task's scheduling).
#[cfg(feature = "rayon")]
pub const PAR_CHUNK: usize = 256;

impl Mirror {
    /// Every visible reflection point where light from `target` reflects into the camera centre
    /// `eye` (both in the world frame), sorted by distance from the eye, in the world frame.
    /// `target` is a point (a [`DVec3`] converts) or a direction to a point at infinity
    /// ([`Target::Direction`]). How it is solved is `options` ([`Options::default`]: the fast
    /// exact path in f64). Each point passed the signed law of reflection, lies on the silvered
    /// piece, sees both eye and target from the reflective face, and neither segment meets the
    /// mirror again (module [`super`]).
    pub fn reflections(
        &self,
        eye: DVec3,
        target: impl Into<Target>,
        options: &Options,
    ) -> Reflections {
        self.solve_in_mirror_frame(eye, target.into(), |s, e, t| solve(s, e, t, options))
    }

    /// [`solve_f32_checked`] in world coordinates (`max_image_error_rad` as seen from `eye`).
    pub fn reflections_f32_checked(
        &self,
        eye: DVec3,
        target: Target,
        solver: Solver,
        max_image_error_rad: f64,
    ) -> (Reflections, bool) {
        let mut fell_back = false;
        let r = self.solve_in_mirror_frame(eye, target, |s, e, t| {
            let (r, f) = solve_f32_checked(s, e, t, solver, max_image_error_rad);
            fell_back = f;
            r
        });
        (r, fell_back)
    }

    /// [`Mirror::reflections`] for many targets seen from one eye, through the batched solvers
    /// ([`batch`]), into `out` (one answer per target, `out.len() == targets.len()`; each is
    /// overwritten in place: keep `out` from call to call, as a render loop does, and no answer
    /// is moved whole). The answers are those of [`Mirror::reflections`] one by one, up to the
    /// last digits of a converged point.
    ///
    /// # Panics
    /// If `out` and `targets` differ in length.
    pub fn reflections_into(
        &self,
        eye: DVec3,
        targets: &[Target],
        options: &Options,
        out: &mut [Reflections],
    ) {
        self.reflections_each_into(&[eye], targets, options, out);
    }

    /// [`Mirror::reflections_into`] with an eye per target: `eyes` holds one eye for all the
    /// targets or one for each (`eyes[i]` sees `targets[i]`). The answer for a target is the
    /// same bits whichever form is called and wherever in a batch it stands (each is solved
    /// on its own; the batching only runs [`batch::LANES`] of them side by side).
    ///
    /// # Panics
    /// If `out` and `targets` differ in length, or `eyes` holds neither one eye nor one per
    /// target.
    pub fn reflections_each_into(
        &self,
        eyes: &[DVec3],
        targets: &[Target],
        options: &Options,
        out: &mut [Reflections],
    ) {
        assert_eq!(targets.len(), out.len(), "one answer per target");
        assert!(
            eyes.len() == 1 || eyes.len() == targets.len(),
            "one eye, or one per target"
        );
        let eye_of = |i: usize| eyes[if eyes.len() == 1 { 0 } else { i }];
        let m = self.mirror_from_world();
        // One eye is carried into the mirror frame once.
        let one = (eyes.len() == 1).then(|| m.transform_point3(eyes[0]));
        let local_eye = |i: usize| one.unwrap_or_else(|| m.transform_point3(eyes[i]));
        let surface = self.surface();
        // Blocks of 64 configurations on the stack.
        for (b, (block, answers)) in targets.chunks(64).zip(out.chunks_mut(64)).enumerate() {
            let configs: arrayvec::ArrayVec<(DVec3, Target), 64> = block
                .iter()
                .enumerate()
                .map(|(j, &t)| (local_eye(64 * b + j), to_frame(&m, t)))
                .collect();
            batch::solve_into(&surface, &configs, options, answers);
        }
        for (i, (r, &t)) in out.iter_mut().zip(targets).enumerate() {
            self.answer_to_world(r, eye_of(i), t);
        }
    }

    /// [`Mirror::reflections_into`] split over rayon's thread pool, [`PAR_CHUNK`] targets a task
    /// (feature `rayon`): the same answers, in the same places.
    ///
    /// # Panics
    /// If `out` and `targets` differ in length.
    #[cfg(feature = "rayon")]
    pub fn reflections_par_into(
        &self,
        eye: DVec3,
        targets: &[Target],
        options: &Options,
        out: &mut [Reflections],
    ) {
        use rayon::prelude::*;
        assert_eq!(targets.len(), out.len(), "one answer per target");
        targets
            .par_chunks(PAR_CHUNK)
            .zip(out.par_chunks_mut(PAR_CHUNK))
            .for_each(|(t, o)| self.reflections_into(eye, t, options, o));
    }

    /// Runs `solve` in the mirror frame and maps its answer (points, rings, sensitivities) back
    /// to world coordinates.
    fn solve_in_mirror_frame(
        &self,
        eye: DVec3,
        target: Target,
        solve: impl FnOnce(&Surface<f64>, DVec3, Target) -> Reflections,
    ) -> Reflections {
        let m = self.mirror_from_world();
        let mut r = solve(
            &self.surface(),
            m.transform_point3(eye),
            to_frame(&m, target),
        );
        self.answer_to_world(&mut r, eye, target);
        r
    }

    /// Maps a mirror-frame answer for the world-space `eye` and `target` back to world
    /// coordinates (in place).
    fn answer_to_world(&self, r: &mut Reflections, eye: DVec3, target: Target) {
        let w = self.world_from_mirror;
        let target_world = match target {
            Target::Point(p) => p.length(),
            Target::Direction(_) => 0.0,
        };
        // The identity pose transforms exactly; any other rounds every coordinate once.
        let rounds = w != glam::DAffine3::IDENTITY;
        let to_world = |p: &mut ReflectionPoint| {
            p.point = w.transform_point3(p.point);
            if rounds {
                p.sensitivity
                    .add_pose_rounding(eye.length(), target_world, p.point.length());
            }
        };
        match r {
            Reflections::Visible(v) => v.iter_mut().for_each(to_world),
            Reflections::Degenerate(d) => {
                d.vertices.iter_mut().for_each(to_world);
                for ring in d.rings.iter_mut() {
                    ring.center = w.transform_point3(ring.center);
                    ring.sample = w.transform_point3(ring.sample);
                    ring.axis = w.transform_vector3(ring.axis);
                }
            }
            Reflections::NotVisible(_) => {}
        }
    }
}
