//! Reflected triangles at the mirror's boundary: the rim (the end of the extent) and the
//! occluding contour.
//!
//! A virtual triangle whose image straddles the mirror's boundary has vertices without a
//! reflection point on the mirror. Dropping it (the paper's rule) leaves a crack along the rim
//! whose width grows with the triangle; catoptric treats the two boundaries apart:
//!
//! - **Rim** (the point's reflection lies on the same quadric, past the extent): the vertex is
//!   solved on [`Mirror::extended`], the same sheet over a wider extent, so the triangle is drawn
//!   whole through exact points of the surface and the per-pixel mirror mask (an exact
//!   ray–quadric intersection against the true extent) cuts it at the rim's exact image. Used for
//!   the convex face of a convex sheet only, where a pixel ray meets the sheet at most once on
//!   each face, so no pixel of the true mirror is covered by a point beyond it, and each point
//!   has at most one image (a concave face's several images past the rim could not be matched
//!   to the branches on the mirror; there the rim's triangles are still dropped).
//! - **Contour** (no reflection point even on the extended sheet: the point is behind the
//!   mirror, in the shadow of its silhouette): each edge from a vertex with a point `a` to one
//!   without `b` is cut where visibility ends, `P(t) = a + t (b − a)`, by bisection on `t` (on a
//!   convex face seen from outside with a solve-free test, the segment from the eye to `P(t)`
//!   entering the mirror's body; elsewhere with a solve at every step), and the last visible
//!   point is solved: points on the boundary are solved, not interpolated. An edge is cut once a
//!   frame and shared by both its triangles, so neighbours meet at the same point. The visible
//!   part is fanned from a visible corner, with boundary points solved between the two cuts
//!   wherever the chord strays from the boundary's image by more than [`CHORD_PX`], and a skirt
//!   of `CONTOUR_SKIRT_PX` drawn past the chain of cuts (the mask trims it at the contour).
//!   Notches — edges whose two ends reflect but whose middle is in the shadow ([`Rim::notch`]) —
//!   split both their triangles at a hidden vertex, which is then cut like any.
//! - **Outlines** (edges no other triangle shares, [`outline_edges`]): split at solved midpoints
//!   where their image bends from the chord by more than [`CHORD_PX`] ([`Rim::split_edge`]).

use super::MirrorPoints;
use crate::quadric::{Mirror, Surface};
use crate::real::V3;
use crate::reflect::problem::{Problem, Source};
use crate::reflect::Options;
use crate::reflect::{Precision, Reflections, Solver, Target};
use glam::{DAffine3, DVec3};

/// Most bisection steps on an edge (2⁻³² of its length).
const MAX_STEPS: u32 = 32;

/// Bisection stops once the image of the last visible point can move by less than this (px)
/// before the boundary ([`Rim::cut`] bounds it from the last step's move).
const STEP_PX: f64 = 0.01;

/// A chord between two boundary points is split where the boundary's image strays from it by
/// more than this (px).
pub(super) const CHORD_PX: f64 = 0.1;

/// Most levels of chord and outline splitting (up to 2⁴ − 1 points between two ends).
const MAX_SPLITS: u32 = 4;

/// |n̂ · û_c| below which a reflection point counts as near the contour ([`Rim::grazes`]):
/// 75.5° from the normal.
const GRAZING_COS: f64 = 0.25;

/// How many of [`Mirror::extended`]'s margins the sheet [`Rim::cut`] solves on spans.
const WHOLE_SHEET_MARGINS: f64 = 64.0;

/// Edge parameters [`Rim::cut`] backs off from the contour by before it solves there (the
/// image moves with the square root of the distance to the contour: 1e-7 of an edge is well
/// under a hundredth of its image's length).
const CONTOUR_BACK_OFF: [f64; 3] = [1e-7, 1e-5, 1e-3];

/// Points of an edge tested for a notch ([`Rim::notch`]).
const NOTCH_SAMPLES: u32 = 7;

/// Solves for the boundary of the mirror's image: the points past the rim and the edges' cuts.
pub(super) struct Rim {
    mirror: Mirror,
    /// The extended sheet (`None` unless the face is the convex side of a convex sheet and the
    /// extent does not already span the whole sheet).
    extended: Option<Mirror>,
    /// The sheet far past the extended extent ([`WHOLE_SHEET_MARGINS`]), and the surface of
    /// the extent [`Rim::point_near`] finds points on (the extended one, or the mirror's own
    /// where nothing extends it) ([`Rim::cut_on_sheet`]).
    whole: (Mirror, Surface<f64>),
    /// The true extent, in the mirror frame.
    surface: Surface<f64>,
    mirror_from_world: DAffine3,
    solver: Solver,
}

/// Where visibility ends on an edge from a vertex with a reflection point (`t = 0`) toward one
/// without (`t = 1`).
#[derive(Clone, Copy, Debug)]
pub(super) struct Cut {
    /// The edge parameter of the last visible point.
    pub t: f64,
    /// Its reflection point (world frame), on the mirror or past its rim.
    pub point: DVec3,
}

impl Rim {
    pub fn new(mirror: &Mirror, solver: Solver) -> Self {
        let extended = mirror.extended();
        Self {
            mirror: *mirror,
            // Only on a convex face (one image per point: a concave face's points past the rim
            // belong to images whose branches the mirror's own points cannot be matched with);
            // a mirror that already spans its whole sheet has nothing past its rim.
            extended: (mirror.surface::<f64>().occlusion_impossible() && extended != *mirror)
                .then_some(extended),
            whole: (
                mirror.extended_by(WHOLE_SHEET_MARGINS),
                match mirror.surface::<f64>().occlusion_impossible() {
                    true => extended.surface(),
                    false => mirror.surface(),
                },
            ),
            surface: mirror.surface(),
            mirror_from_world: mirror.mirror_from_world(),
            solver,
        }
    }

    /// Whether `beyond` can find points (the quadric is convex).
    pub fn extends(&self) -> bool {
        self.extended.is_some()
    }

    /// Whether the eye sees a convex face from outside, where [`Rim::notch`] can test
    /// visibility without solving.
    pub fn finds_notches(&self, eye: DVec3) -> bool {
        let local_eye = V3::from_dvec3(self.mirror_from_world.transform_point3(eye));
        self.surface.occlusion_impossible() && self.surface.value(local_eye) > 0.0
    }

    /// Whether the view ray to mirror point `r` meets the mirror within [`GRAZING_COS`] of
    /// grazing (the only places an edge between two visible points can pass behind the
    /// contour: near its image).
    pub fn grazes(&self, eye: DVec3, r: DVec3) -> bool {
        let local = self.mirror_from_world.transform_point3(r);
        let n = self
            .surface
            .normal(V3::from_dvec3(local))
            .to_dvec3()
            .normalize();
        let u = (self.mirror_from_world.transform_point3(eye) - local).normalize();
        n.dot(u).abs() < GRAZING_COS
    }

    /// On an edge from `a` to `b` whose ends both have reflection points (a convex face seen
    /// from outside, [`Rim::finds_notches`]): an edge parameter where the middle has none
    /// (the segment from the eye to it enters the mirror's body), tried at
    /// [`NOTCH_SAMPLES`] evenly spaced points; `None` where all of them are visible.
    pub fn notch(&self, eye: DVec3, a: DVec3, b: DVec3) -> Option<f64> {
        let m = &self.mirror_from_world;
        let local_eye = V3::from_dvec3(m.transform_point3(eye));
        (1..=NOTCH_SAMPLES)
            .map(|k| k as f64 / (NOTCH_SAMPLES + 1) as f64)
            .find(|&s| self.hidden(local_eye, m.transform_point3(a.lerp(b, s))))
    }

    /// On a convex face seen from outside ([`Rim::finds_notches`]; `local_eye` and `q` in the
    /// mirror frame): whether `q` has no reflection point on the sheet, without solving: it is
    /// inside the sheet's convex body, or the segment from the eye to it enters the body
    /// ([`Problem::segment_enters_body`]).
    fn hidden(&self, local_eye: V3<f64>, q: DVec3) -> bool {
        let q = V3::from_dvec3(q);
        !(self.surface.value(q) > 0.0)
            || Problem::new(self.surface, local_eye, Source::Point(q)).segment_enters_body()
    }

    /// [`Rim::hidden`] in the world: on a convex face seen from outside
    /// ([`Rim::finds_notches`]), whether world point `q` has no reflection point into `eye` on
    /// the whole sheet, without solving.
    pub fn hidden_from(&self, eye: DVec3, q: DVec3) -> bool {
        let m = &self.mirror_from_world;
        self.hidden(
            V3::from_dvec3(m.transform_point3(eye)),
            m.transform_point3(q),
        )
    }

    /// The reflection points of `p` seen from `eye` on the extended sheet that lie past the
    /// mirror's extent (empty where the quadric is not convex).
    pub fn beyond(&self, eye: DVec3, p: DVec3) -> MirrorPoints {
        let mut out = MirrorPoints::new();
        let Some(ext) = &self.extended else {
            return out;
        };
        let r = ext.reflections(
            eye,
            Target::Point(p),
            &Options::new(self.solver, Precision::F64),
        );
        if let Reflections::Visible(points) = r {
            for rp in points.iter() {
                let local = V3::from_dvec3(self.mirror_from_world.transform_point3(rp.point));
                if !self.surface.in_extent(local, 0.0) && !out.is_full() {
                    out.push(rp.point);
                }
            }
        }
        out
    }

    /// The reflection point of `p` nearest `near` on the mirror or past its rim.
    pub fn point_near(&self, eye: DVec3, p: DVec3, near: DVec3) -> Option<DVec3> {
        let target = Target::Point(p);
        let on = self
            .mirror
            .reflections(eye, target, &Options::new(self.solver, Precision::F64));
        let nearest = |pts: &mut dyn Iterator<Item = DVec3>| {
            pts.min_by(|a, b| {
                a.distance_squared(near)
                    .total_cmp(&b.distance_squared(near))
            })
        };
        nearest(&mut on.points().iter().map(|rp| rp.point))
            .or_else(|| nearest(&mut self.beyond(eye, p).into_iter()))
    }

    /// The boundary points of a cut triangle between its two cuts `ends` (barycentrics in the
    /// triangle, reflection points), appended to `out` in order. The boundary is found along
    /// rays from the visible corner `anchor` (barycentrics, reflection point) through each
    /// chord's midpoint, so the polygon they bound with the corners stays star-shaped from it;
    /// `p` maps barycentrics to the scene point, `image` reflection points to the screen (px).
    /// A chord is split while the boundary's image lies more than [`CHORD_PX`] from it.
    pub fn boundary_between(
        &self,
        eye: DVec3,
        anchor: (DVec3, DVec3),
        ends: ((DVec3, DVec3), (DVec3, DVec3)),
        p: &dyn Fn(DVec3) -> DVec3,
        image: &dyn Fn(DVec3) -> Option<glam::DVec2>,
        out: &mut Vec<(DVec3, DVec3)>,
    ) {
        self.split_chord(eye, anchor, ends, p, image, out, 0);
    }

    #[allow(clippy::too_many_arguments)]
    fn split_chord(
        &self,
        eye: DVec3,
        (alpha, r_alpha): (DVec3, DVec3),
        ((b1, r1), (b2, r2)): ((DVec3, DVec3), (DVec3, DVec3)),
        p: &dyn Fn(DVec3) -> DVec3,
        image: &dyn Fn(DVec3) -> Option<glam::DVec2>,
        out: &mut Vec<(DVec3, DVec3)>,
        depth: u32,
    ) {
        if depth >= MAX_SPLITS {
            return;
        }
        let (Some(i1), Some(i2)) = (image(r1), image(r2)) else {
            return;
        };
        // A chord shorter than a pixel strays from an arc by its sagitta L²/(8ρ), far below
        // CHORD_PX for any image curvature radius ρ of a few pixels or more.
        if i1.distance(i2) < 1.0 {
            return;
        }
        // The ray from the anchor through the chord's midpoint, to the triangle's far side.
        let m = 0.5 * (b1 + b2);
        let d = m - alpha;
        let s_max = (0..3)
            .filter(|&k| d[k] < 0.0)
            .map(|k| alpha[k] / -d[k])
            .fold(f64::INFINITY, f64::min);
        if !s_max.is_finite() || s_max < 1.0 {
            return;
        }
        let far = alpha + d * s_max;
        if self.point_near(eye, p(far), r_alpha).is_some() {
            return; // the far side is visible here: nothing to cut along this ray
        }
        let cut = self.cut(eye, (p(alpha), r_alpha), p(far), image);
        let b = alpha + d * (s_max * cut.t);
        let Some(ib) = image(cut.point) else {
            return;
        };
        if distance_to_segment(ib, i1, i2) <= CHORD_PX {
            return;
        }
        let (anchor, mid) = ((alpha, r_alpha), (b, cut.point));
        self.split_chord(eye, anchor, ((b1, r1), mid), p, image, out, depth + 1);
        out.push(mid);
        self.split_chord(eye, anchor, (mid, (b2, r2)), p, image, out, depth + 1);
    }

    /// The points that split an outline edge from `a` to `b` (scene points with their
    /// reflection points) so that its drawn image follows its exact one: the edge's midpoint is
    /// solved, and where its image lies more than [`CHORD_PX`] from the chord's, it is kept and
    /// both halves are split again. Appends `(s, R)` to `out`, `s` the edge parameter from `a`,
    /// in order.
    pub fn split_edge(
        &self,
        eye: DVec3,
        a: (f64, DVec3, DVec3),
        b: (f64, DVec3, DVec3),
        image: &dyn Fn(DVec3) -> Option<glam::DVec2>,
        out: &mut Vec<(f64, DVec3)>,
        depth: u32,
    ) {
        let ((sa, pa, ra), (sb, pb, rb)) = (a, b);
        if depth >= MAX_SPLITS {
            return;
        }
        let (Some(ia), Some(ib)) = (image(ra), image(rb)) else {
            return;
        };
        let pm = 0.5 * (pa + pb);
        let Some(rm) = self.point_near(eye, pm, 0.5 * (ra + rb)) else {
            return;
        };
        let Some(im) = image(rm) else {
            return;
        };
        if im.distance(0.5 * (ia + ib)) <= CHORD_PX {
            return;
        }
        let m = (0.5 * (sa + sb), pm, rm);
        self.split_edge(eye, a, m, image, out, depth + 1);
        out.push((m.0, rm));
        self.split_edge(eye, m, b, image, out, depth + 1);
    }

    /// [`Rim::cut`] on a convex face seen from outside, below the contour's parameter `l`:
    /// there every point has one reflection point on the sheet, which one solve on the whole
    /// sheet finds (a solve on the mirror or the extended sheet that finds nothing costs as
    /// much as several that succeed). Where the point just before the contour (backed off by
    /// [`CONTOUR_BACK_OFF`], the solve converging badly at grazing) lies on the extended
    /// extent, that is the cut; where it lies past it, visibility ends at the extended
    /// extent's end, found by bisection on the sheet's solves as [`Rim::bisect`] does. `None`
    /// where no solve near the contour converges.
    fn cut_on_sheet(
        &self,
        eye: DVec3,
        (a, ra): (DVec3, DVec3),
        b: DVec3,
        l: f64,
        image: &impl Fn(DVec3) -> Option<glam::DVec2>,
    ) -> Option<Cut> {
        let (sheet, extended) = &self.whole;
        let on_sheet = |t: f64| -> Option<DVec3> {
            let r = sheet.reflections(
                eye,
                Target::Point(a.lerp(b, t)),
                &Options::new(self.solver, Precision::F64),
            );
            r.points().first().map(|rp| rp.point)
        };
        let on_extended = |r: DVec3| {
            extended.in_extent(
                V3::from_dvec3(self.mirror_from_world.transform_point3(r)),
                0.0,
            )
        };
        let r = CONTOUR_BACK_OFF
            .iter()
            .map(|&back| (l - back).max(0.0))
            .find_map(|t| on_sheet(t).map(|r| (t, r)));
        let (t, r) = r?;
        if on_extended(r) {
            return Some(Cut { t, point: r });
        }
        Some(self.bisect(
            (0.0, t),
            ra,
            |t, _| on_sheet(t).filter(|&r| on_extended(r)),
            image,
        ))
    }

    /// Bisection on `[lo, hi]` for where `point_at(t, near)` stops finding a point (it finds
    /// `last` at `lo`; `near` is the last point found), stopped once the image of the last point found can move by less than [`STEP_PX`]
    /// before the boundary, or after [`MAX_STEPS`].
    fn bisect(
        &self,
        (mut lo, mut hi): (f64, f64),
        mut last: DVec3,
        point_at: impl Fn(f64, DVec3) -> Option<DVec3>,
        image: &impl Fn(DVec3) -> Option<glam::DVec2>,
    ) -> Cut {
        for _ in 0..MAX_STEPS {
            let mid = 0.5 * (lo + hi);
            match point_at(mid, last) {
                Some(r) => {
                    let moved = match (image(r), image(last)) {
                        (Some(x), Some(y)) => x.distance(y),
                        _ => f64::INFINITY,
                    };
                    // How far the image can still move before the boundary: at most
                    // K √(hi − mid) where this step moved K (√(t* − lo) − √(t* − mid)) ≥
                    // K (√(mid − lo + hi − mid) − √(hi − mid)) (the image moves with √Δt
                    // near the contour, more slowly elsewhere).
                    let (gone, left) = (mid - lo, hi - mid);
                    let remaining = moved * left.sqrt() / ((gone + left).sqrt() - left.sqrt());
                    (lo, last) = (mid, r);
                    if remaining < STEP_PX {
                        break;
                    }
                }
                None => hi = mid,
            }
        }
        Cut { t: lo, point: last }
    }

    /// Cuts the edge from `a` (whose reflection point is `ra`) to `b` (which has none) where
    /// visibility ends; `image` maps a point to the screen (px), `None` behind the camera.
    pub fn cut(
        &self,
        eye: DVec3,
        (a, ra): (DVec3, DVec3),
        b: DVec3,
        image: impl Fn(DVec3) -> Option<glam::DVec2>,
    ) -> Cut {
        // A convex face seen from outside: P(t) has a reflection point on the sheet exactly
        // where it is outside the sheet's convex body and the segment c–P(t) does not enter
        // it ([`Rim::hidden`]), a test without a solve. The bisection runs on it to 2⁻⁴⁰ of the
        // edge, then solves on the sheet near its visible end ([`Rim::cut_on_sheet`]); where
        // no solve there converges it runs on solves as below.
        let local_eye = V3::from_dvec3(self.mirror_from_world.transform_point3(eye));
        if self.surface.occlusion_impossible() && self.surface.value(local_eye) > 0.0 {
            let (mut l, mut h) = (0.0_f64, 1.0_f64);
            for _ in 0..40 {
                let mid = 0.5 * (l + h);
                let q = self.mirror_from_world.transform_point3(a.lerp(b, mid));
                if self.hidden(local_eye, q) {
                    h = mid;
                } else {
                    l = mid;
                }
            }
            if l == 0.0 {
                return Cut { t: 0.0, point: ra };
            }
            if let Some(cut) = self.cut_on_sheet(eye, (a, ra), b, l, &image) {
                return cut;
            }
        }
        self.bisect(
            (0.0, 1.0),
            ra,
            |t, last| self.point_near(eye, a.lerp(b, t), last),
            &image,
        )
    }
}

/// For each triangle of `mesh`, the bits (1, 2, 4 for the edges 0–1, 1–2, 2–0) of its edges on
/// an object's outline: edges no other triangle has, by position (`world`, the vertices at some
/// frame; rounded to 1e-9 of the scene's size), so that the faces of a box, which share
/// corners but not vertices, and the pieces of different levels that meet at T-junctions do not
/// count their common edges. Only these edges are split ([`Rim::split_edge`]): splitting an edge
/// that another triangle shares unsplit would open a crack between them.
pub(super) fn outline_edges(triangles: &[[u32; 3]], world: &[DVec3]) -> Vec<u8> {
    use rustc_hash::FxHashMap;
    let size = world
        .iter()
        .fold(0.0_f64, |m, p| m.max(p.abs().max_element()))
        .max(1e-300);
    // Each vertex's place: the first vertex at its rounded position.
    let mut place: FxHashMap<[i64; 3], u32> = FxHashMap::default();
    let canonical: Vec<u32> = world
        .iter()
        .enumerate()
        .map(|(v, p)| {
            let key = (*p / size * 1e9).round().to_array().map(|c| c as i64);
            *place.entry(key).or_insert(v as u32)
        })
        .collect();
    let edge = |a: u32, b: u32| {
        let (ka, kb) = (canonical[a as usize], canonical[b as usize]);
        (ka.min(kb), ka.max(kb))
    };
    let mut count: FxHashMap<(u32, u32), u32> = FxHashMap::default();
    for t in triangles {
        for (i, j) in [(0, 1), (1, 2), (2, 0)] {
            *count.entry(edge(t[i], t[j])).or_default() += 1;
        }
    }
    triangles
        .iter()
        .map(|t| {
            [(0, 1), (1, 2), (2, 0)]
                .iter()
                .enumerate()
                .filter(|(_, &(i, j))| count[&edge(t[i], t[j])] == 1)
                .fold(0u8, |m, (k, _)| m | 1 << k)
        })
        .collect()
}

/// The distance from `q` to the segment `a`–`b`.
fn distance_to_segment(q: glam::DVec2, a: glam::DVec2, b: glam::DVec2) -> f64 {
    let ab = b - a;
    let t = ((q - a).dot(ab) / ab.length_squared()).clamp(0.0, 1.0);
    if t.is_finite() {
        q.distance(a + ab * t)
    } else {
        q.distance(a)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::quadric::Mirror;

    /// A unit sphere cap z ∈ [−1, 0.3] seen from (3, 0, 0.5): a point whose reflection is above
    /// the cap's rim has a point on the extended sphere there, and none on the cap.
    #[test]
    fn points_past_the_rim_are_on_the_extended_sphere_and_outside_the_cap() {
        let cap = Mirror::sphere(1.0)
            .unwrap()
            .with_z_range(-1.0, 0.3)
            .unwrap();
        let rim = Rim::new(&cap, Solver::Polynomial);
        let eye = DVec3::new(3.0, 0.0, 0.5);
        let p = DVec3::new(2.0, 0.5, 3.0);
        assert!(cap
            .reflections(
                eye,
                Target::Point(p),
                &Options::new(Solver::Polynomial, Precision::F64)
            )
            .points()
            .is_empty());
        let past = rim.beyond(eye, p);
        assert_eq!(past.len(), 1);
        let r = past[0];
        assert!((r.length() - 1.0).abs() < 1e-12, "on the sphere: {r}");
        assert!(r.z > 0.3, "past the rim: {r}");
        // The law of reflection holds at it.
        let n = r.normalize();
        let (uc, up) = ((eye - r).normalize(), (p - r).normalize());
        let refl = 2.0 * n.dot(uc) * n - uc;
        assert!(refl.angle_between(up) < 1e-10);
    }

    /// `hidden_from` says a point has no image only where the solver finds none, on the cap
    /// and past its rim: seeded random points around a sphere cap and a paraboloid dish seen
    /// from outside, hundreds of them hidden (inside the body or in its shadow).
    #[test]
    fn a_point_hidden_without_solving_has_no_reflection_point() {
        use rand::{Rng, SeedableRng};
        let cap = Mirror::sphere(1.0)
            .unwrap()
            .with_z_range(-1.0, 0.3)
            .unwrap();
        let dish = Mirror::paraboloid(0.25, 0.6).unwrap();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        for (mirror, eye) in [
            (cap, DVec3::new(3.0, 0.0, 0.5)),
            (dish, DVec3::new(2.0, 0.3, 0.4)),
        ] {
            let rim = Rim::new(&mirror, Solver::Fast);
            assert!(rim.finds_notches(eye));
            let solve = |m: &Mirror, p| {
                let o = Options::new(Solver::Polynomial, Precision::F64);
                m.reflections(eye, Target::Point(p), &o).points().len()
            };
            let mut hidden = 0;
            for _ in 0..4000 {
                let p = DVec3::new(
                    rng.gen_range(-4.0..2.0),
                    rng.gen_range(-3.0..3.0),
                    rng.gen_range(-3.0..3.0),
                );
                if rim.hidden_from(eye, p) {
                    hidden += 1;
                    assert_eq!(solve(&mirror, p) + solve(&mirror.extended(), p), 0, "{p}");
                }
            }
            assert!(hidden > 200, "{hidden}");
        }
    }

    /// An edge from one side of a ball to the other behind it, seen from the front: both ends
    /// reflect, its middle is in the ball's shadow, and `notch` finds a point there.
    #[test]
    fn an_edge_behind_the_ball_with_visible_ends_has_a_notch() {
        let ball = Mirror::sphere(1.0).unwrap();
        let rim = Rim::new(&ball, Solver::Polynomial);
        let eye = DVec3::new(0.0, 0.0, 5.0);
        assert!(rim.finds_notches(eye));
        let (a, b) = (DVec3::new(-1.6, 0.0, -2.0), DVec3::new(1.6, 0.0, -2.0));
        let solve = |p| {
            ball.reflections(
                eye,
                Target::Point(p),
                &Options::new(Solver::Polynomial, Precision::F64),
            )
            .points()
            .len()
        };
        assert_eq!((solve(a), solve(b)), (1, 1));
        let s = rim.notch(eye, a, b).expect("the middle is hidden");
        assert_eq!(solve(a.lerp(b, s)), 0);
        // An edge beside the ball has none.
        let (c, d) = (DVec3::new(-1.6, 3.0, -2.0), DVec3::new(1.6, 3.0, -2.0));
        assert_eq!(rim.notch(eye, c, d), None);
    }

    /// The cut of an edge that runs behind a sphere: the last visible point's reflection lies on
    /// the occluding contour (its view ray tangent to the sphere) within the bisection's stop.
    #[test]
    fn an_edge_into_the_shadow_is_cut_at_the_occluding_contour() {
        let ball = Mirror::sphere(1.0).unwrap();
        let rim = Rim::new(&ball, Solver::Polynomial);
        let eye = DVec3::new(0.0, 0.0, 5.0);
        // From beside the ball to straight behind it.
        let (a, b) = (DVec3::new(2.0, 0.0, -2.0), DVec3::new(0.0, 0.0, -3.0));
        let ra = ball
            .reflections(
                eye,
                Target::Point(a),
                &Options::new(Solver::Polynomial, Precision::F64),
            )
            .points()[0]
            .point;
        assert!(ball
            .reflections(
                eye,
                Target::Point(b),
                &Options::new(Solver::Polynomial, Precision::F64)
            )
            .points()
            .is_empty());
        // An image plane 1000 px per unit angle: steps below 0.01 px are 1e-5 rad.
        let image = |r: DVec3| {
            let d = (r - eye).normalize();
            Some(glam::DVec2::new(d.x, d.y) * 1000.0)
        };
        let cut = rim.cut(eye, (a, ra), b, image);
        assert!(cut.t > 0.0 && cut.t < 1.0);
        let r = cut.point;
        // Tangency: the view ray is perpendicular to the normal at the contour.
        let grazing = (r - eye).normalize().dot(r.normalize()).abs();
        assert!(
            grazing < 0.02,
            "cos of the view ray to the normal {grazing}"
        );
        // Just past the cut nothing is visible.
        let past = a.lerp(b, cut.t + 1e-3);

        assert!(ball
            .reflections(
                eye,
                Target::Point(past),
                &Options::new(Solver::Polynomial, Precision::F64)
            )
            .points()
            .is_empty());
    }
}
