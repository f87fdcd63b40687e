//! The error rule (`[tessellation] rule = "error"`, `catoptric::tessellate::refine`): the refined
//! mesh is conforming, refinement terminates and says when it was capped, the bound holds inside
//! the triangles, and the result does not depend on the thread count.

mod common;
use catoptric::reflect::Options;
use catoptric::reflect::{Precision, Solver, Target};
use catoptric::scene::Scene;
use catoptric::tessellate::refine::{refine_for_view, RefineStats, MAX_PASSES};
use catoptric::tessellate::{tessellate, PieceShape, VirtualMesh};
use rand::{Rng, SeedableRng};
use std::collections::{HashMap, HashSet};
use std::path::Path;

fn shipped(name: &str) -> Scene {
    Scene::load(
        &Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("scenes")
            .join(name),
    )
    .unwrap_or_else(|e| panic!("{e}"))
}

fn with_error_rule(s: Scene, target_px: f64) -> Scene {
    s.with_error_rule(target_px)
}

fn refined(s: &Scene) -> (VirtualMesh, RefineStats) {
    let mut mesh = tessellate(s).unwrap();
    let stats = refine_for_view(s, &mut mesh, 0, Solver::Fast);
    (mesh, stats)
}

/// Edges used by one triangle, and a T-junction among them: a once-used edge (a, b) whose two
/// halves (a, m), (m, b) are once-used too — a triangle on one side not split where its
/// neighbour was, a crack along the edge.
fn t_junctions(mesh: &VirtualMesh) -> (usize, Vec<(u32, u32, u32)>) {
    let mut uses: HashMap<(u32, u32), u32> = HashMap::new();
    for t in &mesh.triangles {
        for (a, b) in [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])] {
            *uses.entry((a.min(b), a.max(b))).or_default() += 1;
        }
    }
    let overused = uses.values().filter(|&&n| n > 2).count();
    let mut once: HashMap<u32, HashSet<u32>> = HashMap::new();
    for (&(a, b), &n) in &uses {
        if n == 1 {
            once.entry(a).or_default().insert(b);
            once.entry(b).or_default().insert(a);
        }
    }
    let mut found = Vec::new();
    for (&(a, b), &n) in &uses {
        if n != 1 {
            continue;
        }
        for &m in once[&a].intersection(&once[&b]) {
            let (pa, pb, pm) = (
                mesh.positions[a as usize],
                mesh.positions[b as usize],
                mesh.positions[m as usize],
            );
            // m on the segment a–b (a T), not a triangle's third corner.
            if (pm - 0.5 * (pa + pb)).length() < 1e-9 * (1.0 + pa.length()) {
                found.push((a, b, m));
            }
        }
    }
    (overused, found)
}

/// Refinement adds vertices where the view needs them and the drawn mesh stays conforming:
/// every edge is shared by at most two triangles and no edge is split on one side only.
#[test]
fn the_refined_mesh_is_conforming() {
    for (name, target) in [
        ("toy_room.toml", 0.1),
        ("hard/grazing.toml", 0.25),
        ("hard/concave_multi.toml", 0.25),
        ("ancient_corridor.toml", 0.25),
    ] {
        let s = with_error_rule(shipped(name), target);
        let lattice = tessellate(&s).unwrap().vertex_count();
        let (mesh, stats) = refined(&s);
        assert!(stats.vertices_added > 0, "{name}: {stats:?}");
        assert_eq!(mesh.vertex_count(), lattice + stats.vertices_added as usize);
        let (overused, t) = t_junctions(&mesh);
        assert_eq!(overused, 0, "{name}");
        assert!(
            t.is_empty(),
            "{name}: {} T-junctions, e.g. {:?}",
            t.len(),
            &t[..t.len().min(3)]
        );
        // The pieces still own contiguous, complete triangle ranges.
        let total: u32 = mesh.pieces.iter().map(|p| p.triangle_count).sum();
        assert_eq!(total as usize, mesh.triangles.len(), "{name}");
    }
}

/// At the smallest target the vertex cap stops refinement, which says so; without a cap the
/// passes are bounded.
#[test]
fn refinement_terminates_and_reports_its_cap() {
    let mut s = with_error_rule(shipped("toy_room.toml"), 0.01);
    let lattice = tessellate(&s).unwrap().vertex_count() as u64;
    s.tessellation.vertex_cap = lattice + 500;
    let (mesh, stats) = refined(&s);
    assert!(stats.capped, "{stats:?}");
    assert!(stats.edges_failing_at_stop > 0);
    assert_eq!(mesh.vertex_count() as u64, lattice + 500);
    assert!(t_junctions(&mesh).1.is_empty());
    // Uncapped (but for the growth bound), a grazing view still ends within the passes.
    let s = with_error_rule(shipped("hard/grazing.toml"), 0.01);
    let (_, stats) = refined(&s);
    assert!(stats.passes <= MAX_PASSES, "{stats:?}");
}

/// The bound holds inside the refined triangles, not only at the midpoints tested: at four
/// seeded random points of every planar triangle whose corners and point have one image each, the
/// exact image lies within 2 × target_px of the interpolated one on ≥ 99 % of them.
#[test]
fn the_error_bound_holds_at_interior_points() {
    let target = 0.05;
    // From a coarse lattice (level 2): refinement, not the lattice, has to meet the bound.
    let mut s = with_error_rule(shipped("toy_room.toml"), target);
    s.tessellation.base_level = 2;
    let (mesh, _) = refined(&s);
    let cam = s.camera_at(0);
    let world: Vec<_> = s.objects.iter().map(|o| o.world_from_object(0)).collect();
    let image = |p: glam::DVec3| {
        let r = s.mirror.reflections(
            cam.eye,
            Target::Point(p),
            &Options::new(Solver::Fast, Precision::F64),
        );
        let pts = r.points();
        (pts.len() == 1)
            .then(|| cam.project(pts[0].point))
            .flatten()
            .map(|(x, y, _)| glam::DVec2::new(x, y))
    };
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(26);
    let (mut tested, mut within, mut worst) = (0usize, 0usize, 0.0f64);
    for pc in mesh
        .pieces
        .iter()
        .filter(|p| p.shape == PieceShape::AffineQuad)
    {
        let tris = &mesh.triangles
            [pc.first_triangle as usize..(pc.first_triangle + pc.triangle_count) as usize];
        for t in tris.iter().flat_map(|t| [t; 4]) {
            let xf = world[mesh.object[t[0] as usize] as usize];
            let p = t.map(|v| xf.transform_point3(mesh.positions[v as usize]));
            let Some(i) = p.iter().map(|&q| image(q)).collect::<Option<Vec<_>>>() else {
                continue;
            };
            let (a, b): (f64, f64) = (rng.gen(), rng.gen());
            let (a, b) = if a + b > 1.0 {
                (1.0 - a, 1.0 - b)
            } else {
                (a, b)
            };
            let w = [1.0 - a - b, a, b];
            let q = p[0] * w[0] + p[1] * w[1] + p[2] * w[2];
            let Some(exact) = image(q) else { continue };
            let interpolated = i[0] * w[0] + i[1] * w[1] + i[2] * w[2];
            let e = exact.distance(interpolated);
            tested += 1;
            within += (e <= 2.0 * target) as usize;
            worst = worst.max(e);
        }
    }
    eprintln!("{within} of {tested} interior points within 2 × target, worst {worst:.3} px");
    assert!(tested > 1000, "{tested}");
    assert!(
        within as f64 >= 0.99 * tested as f64,
        "{within} of {tested}, worst {worst}"
    );
}

/// The renderer settles a test without a solve where no corner has an image and the test point
/// surely has none (`Solve::surely_unseen`): its first refinement is the refinement from scratch
/// that solves every test (`refine_for_view`), vertex for vertex, on scenes where many tests are
/// settled so (the spherical mirror's shadow; a few under the dish).
#[test]
fn tests_settled_without_a_solve_leave_the_refinement_unchanged() {
    use catoptric::forward::{ForwardParams, ForwardRenderer};
    for (name, least) in [
        ("toy_room.toml", 2000),
        ("hard/torus_over_paraboloid.toml", 100),
    ] {
        let s = with_error_rule(shipped(name), 0.25);
        let (scratch, stats) = refined(&s);
        let mut r = ForwardRenderer::new(&s, ForwardParams::default()).unwrap();
        let settled = r.render(0).stats.forward().counters.refine.unwrap();
        eprintln!(
            "{name}: {} tests solved from scratch; the renderer {} solved, {} settled unseen",
            stats.solves, settled.solves, settled.tests_unseen
        );
        assert!(settled.tests_unseen > least, "{name}: {settled:?}");
        assert_eq!(
            settled.solves + settled.tests_unseen,
            stats.solves,
            "{name}"
        );
        assert_eq!(r.mesh.positions, scratch.positions, "{name}");
        assert_eq!(r.mesh.triangles, scratch.triangles, "{name}");
    }
}

/// The same refined mesh on one thread and on two.
#[test]
fn refinement_is_identical_on_one_and_two_threads() {
    let s = with_error_rule(shipped("toy_room.toml"), 0.1);
    let on = |threads: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| refined(&s))
    };
    let (a, sa) = on(1);
    let (b, sb) = on(2);
    assert_eq!(sa, sb);
    assert_eq!(a.positions, b.positions);
    assert_eq!(a.triangles, b.triangles);
    assert_eq!(a.cpvv, b.cpvv);
}

/// Over the camera path, refinement follows the view: with CPVV off every frame is refined
/// again (with hysteresis) and its p95 displacement stays within target + 0.1 px; the vertex
/// count's frame-to-frame change is printed (docs/measurements.md).
#[test]
fn refinement_follows_the_camera_path() {
    use catoptric::forward::{ForwardParams, ForwardRenderer};
    use catoptric::reference::{render_reference, TraceParams};
    let target = 0.25;
    let s = with_error_rule(shipped("toy_room.toml"), target);
    let frames = s.frames.min(12);
    assert!(frames >= 8, "{frames}");
    let params = ForwardParams {
        cpvv: Some(false),
        ..ForwardParams::default()
    };
    let mut r = ForwardRenderer::new(&s, params).unwrap();
    let mut last = None;
    let mut changes = Vec::new();
    for frame in 0..frames {
        let f = r.render(frame);
        let reference = render_reference(&s, frame, &TraceParams::default());
        let (c, _) =
            catoptric::compare::compare_frames(&s.mirror, &s.camera_at(frame), &f, &reference);
        let n = f.stats.forward().counters.vertices;
        assert_eq!(
            f.stats.forward().counters.refine.map_or(0, |r| r.refreshed),
            1,
            "frame {frame}"
        );
        eprintln!(
            "frame {frame}: {n} vertices, p95 {:.3} px, refinement {:.1} ms",
            c.displacement_px.p95,
            1e3 * f.stats.forward().timings.refine.unwrap_or(0.0)
        );
        assert!(
            c.displacement_px.p95 <= target + 0.1,
            "frame {frame}: p95 {}",
            c.displacement_px.p95
        );
        if let Some(l) = last {
            changes.push((n as f64 - l as f64).abs() / l as f64);
        }
        last = Some(n);
    }
    let worst = changes.iter().cloned().fold(0.0, f64::max);
    eprintln!(
        "largest frame-to-frame change in vertices: {:.1} %",
        100.0 * worst
    );
}

/// CPVV under the error rule: the mesh is adapted only when CPVV refreshes (every 6 frames
/// here), every vertex is projected each frame. Every frame of the path meets p95 ≤ 2 × target
/// — the toy room (a spinning top among the objects) and the torus, a closed mesh with no
/// border vertex (before, its interior waited for the refresh: worst frame 11.3 px).
#[test]
fn with_cpvv_on_every_frame_of_the_path_meets_twice_the_target() {
    use catoptric::forward::{ForwardParams, ForwardRenderer};
    use catoptric::reference::{render_reference, TraceParams};
    for name in ["toy_room.toml", "hard/torus_over_paraboloid.toml"] {
        let target = 0.25;
        let mut s = with_error_rule(shipped(name), target);
        s.cpvv.enabled = true;
        s.cpvv.refresh_every = 6;
        let frames = s.frames.min(13);
        let params = ForwardParams {
            cpvv: Some(true),
            ..ForwardParams::default()
        };
        let mut r = ForwardRenderer::new(&s, params).unwrap();
        let mut refreshed = 0;
        for frame in 0..frames {
            let f = r.render(frame);
            let reference = render_reference(&s, frame, &TraceParams::default());
            let (c, _) =
                catoptric::compare::compare_frames(&s.mirror, &s.camera_at(frame), &f, &reference);
            let counters = &f.stats.forward().counters;
            refreshed += counters.refine.map_or(0, |r| r.refreshed);
            assert_eq!(
                counters.vertices_projected, counters.vertices,
                "{name} {frame}"
            );
            eprintln!("{name} frame {frame}: p95 {:.3} px", c.displacement_px.p95);
            assert!(
                c.displacement_px.p95 <= 2.0 * target,
                "{name} frame {frame}: p95 {}",
                c.displacement_px.p95
            );
        }
        assert!(
            (2..=4).contains(&refreshed),
            "{name}: {refreshed} refreshes"
        );
    }
}

/// CPVV under the distance rule, the paper's: between refreshes only the constantly projected
/// vertices (the pieces' borders) are projected.
#[test]
fn with_cpvv_on_the_distance_rule_projects_only_the_border_between_refreshes() {
    use catoptric::forward::{ForwardParams, ForwardRenderer};
    let s = shipped("toy_room.toml");
    let params = ForwardParams {
        cpvv: Some(true),
        ..ForwardParams::default()
    };
    let mut r = ForwardRenderer::new(&s, params).unwrap();
    let border = r.mesh.cpvv.iter().filter(|&&c| c).count() as u64;
    let projected: Vec<u64> = (0..3)
        .map(|f| r.render(f).stats.forward().counters.vertices_projected)
        .collect();
    assert!(border < r.mesh.vertex_count() as u64 / 4, "{border}");
    assert_eq!(projected, [r.mesh.vertex_count() as u64, border, border]);
}

/// The error rule's bound on every shipped scene, frame 0, CPVV off: displacement p95 ≤ 2 ×
/// target (0.25 px, or the scene's own under the error rule), and against the ray-traced
/// reference no more cracks in all than the distance rule at the scene's level leaves, and no
/// more spurious pixels or drawn points without an exact reflection away from the mirror's
/// silhouette (more than two pixels from a pixel where the reference does not see the mirror: no
/// spurious image). Outlines count: an object's edge in the reflection drawn up to the target
/// from its exact place flips every pixel whose centre lies between the two — a crack on one
/// side, a spurious pixel on the other — unless the outline's edges are refined until none does
/// (`refine::OUTLINE_MIN_PX`; without that: the hyperboloid 35 cracks against the distance
/// rule's 31, the corridor 4 against 1, `hard/floating_outlines` 6 against 0). On the
/// silhouette ring, where a pixel's centre ray may just miss the grazing band its area shows
/// (`hard/grazing`: all its spurious pixels, 150 against the distance rule's 102, lie within two
/// pixels of it), the counts are printed, not bounded. Among them the views where the visible
/// part of an edge is shorter than half of it — the ground seen near a paraboloid's rim
/// (`hard/on_axis`), objects behind a sphere near its contour (`hard/grazing`), a concave face
/// (`hard/concave_multi`) — whose edges are probed for a reflected point past a midpoint that has
/// none (`refine::STRADDLE_PROBES`; without the probes: 1.38, 0.70 and 2.90 px).
#[test]
fn the_error_rule_meets_its_bound_on_every_shipped_scene() {
    use catoptric::forward::{ForwardParams, ForwardRenderer};
    use catoptric::reference::{render_reference, TraceParams};
    use catoptric::tessellate::Rule;
    let files = common::shipped_scene_files();
    assert!(files.len() >= 14, "{files:?}");
    let mut failures = Vec::new();
    for f in &files {
        let scene = Scene::load(f).unwrap();
        let error = match scene.tessellation.rule {
            Rule::Error => scene.clone(),
            Rule::Distance => scene.with_error_rule(0.25),
        };
        let mut distance = scene.clone();
        distance.tessellation.rule = Rule::Distance;
        let target = error.tessellation.target_px;
        let reference = render_reference(&scene, 0, &TraceParams::default());
        let (w, h) = (reference.width as i64, reference.height as i64);
        // Within `r` pixels of one where the reference does not see the mirror.
        let near = |k: usize, r: i64| {
            let (x, y) = (k as i64 % w, k as i64 / w);
            (-r..=r).any(|dy| {
                (-r..=r).any(|dx| {
                    let (u, v) = (x + dx, y + dy);
                    u < 0 || v < 0 || u >= w || v >= h || !reference.mirror[(v * w + u) as usize]
                })
            })
        };
        let silhouette = |k: usize| near(k, 2);
        // Within a pixel of where the reference's object changes (an outline in the image).
        let outline = |k: usize| {
            let (x, y) = (k as i64 % w, k as i64 / w);
            (-1..=1).any(|dy| {
                (-1..=1).any(|dx| {
                    let (u, v) = (x + dx, y + dy);
                    u >= 0
                        && v >= 0
                        && u < w
                        && v < h
                        && reference.object[(v * w + u) as usize] != reference.object[k]
                })
            })
        };
        // Cracks; spurious pixels and points without an exact reflection, away from the
        // silhouette and on it.
        let compare = |s: &Scene| {
            let params = ForwardParams {
                cpvv: Some(false),
                ..Default::default()
            };
            let frame = ForwardRenderer::new(s, params).unwrap().render(0);
            let (c, images) =
                catoptric::compare::compare_frames(&s.mirror, &s.camera_at(0), &frame, &reference);
            let mut n = [0usize; 6];
            let disp = catoptric::compare::displacement_px(&s.mirror, &s.camera_at(0), &frame);
            for (k, (&cov, &dk)) in images.coverage.iter().zip(&disp).enumerate() {
                let rim = silhouette(k) as usize;
                n[rim] += (cov == 2) as usize;
                n[2 + rim] += (dk == f64::INFINITY) as usize;
                if cov == 1 {
                    n[4 + (rim == 1 || outline(k)) as usize] += 1;
                }
            }
            (c, n, frame.stats.forward().counters.vertices)
        };
        let ((e, en, ev), (d, dn, dv)) = (compare(&error), compare(&distance));
        eprintln!(
            "{}: vertices {ev} / {dv}; p95 {:.4} px (target {target}); cracks {} / {} (inside {} / {}), spurious inside {} / {} (on the silhouette {} / {}), no exact reflection inside {} / {} ({} / {}) (error / distance rule, of {} mirror px)",
            scene.name, e.displacement_px.p95, e.cracks, d.cracks, en[4], dn[4], en[0], dn[0], en[1], dn[1],
            en[2], dn[2], en[3], dn[3], e.mirror_pixels
        );
        if e.displacement_px.p95 > 2.0 * target
            || e.cracks > d.cracks
            || en[0] > dn[0]
            || en[2] > dn[2]
        {
            failures.push(scene.name.clone());
        }
    }
    assert!(failures.is_empty(), "{failures:?}");
}

/// `refine::sliver_holds_centre`, on closed forms: a horizontal chord at `y = y0` from `x = 0`
/// to 10 with its curve's vertex `s` above the middle (the parabola `y0 + 4 t (1 − t) s`) holds
/// the pixel centre row `y = 10.5` exactly where the parabola passes it; the same transposed,
/// reversed and bent the other way; not below `min_sag`, not outside the image.
#[test]
fn the_sliver_test_finds_the_pixel_centres_between_a_chord_and_its_curve() {
    use catoptric::tessellate::refine::sliver_holds_centre;
    use glam::DVec2;
    let edge = |y0: f64, s: f64| {
        (
            DVec2::new(0.0, y0),
            DVec2::new(5.0, y0 + s),
            DVec2::new(10.0, y0),
        )
    };
    let t = |(a, m, b): (DVec2, DVec2, DVec2)| {
        let f = |p: DVec2| DVec2::new(p.y, p.x);
        (f(a), f(m), f(b))
    };
    let big = (64, 64);
    // Chord at 10.0, vertex at 10.3: the row 10.5 lies beyond the curve.
    assert!(!sliver_holds_centre(edge(10.0, 0.3), big, 0.0));
    // Chord at 10.3, vertex at 10.6: the curve passes 10.5 on 2.5 < x < 7.5 (t(1 − t) > 1/6).
    assert!(sliver_holds_centre(edge(10.3, 0.3), big, 0.0));
    assert!(!sliver_holds_centre(edge(10.3, 0.3), big, 0.31));
    // Only the columns x + ½ ∈ {0.5, 1.5, 2.5}: at 2.5 (t = ¼) the parabola is 0.225 above the
    // chord, past the row (0.2); the triangle (a, m, b) is 0.15 there and would miss it.
    assert!(sliver_holds_centre(edge(10.3, 0.3), (3, 64), 0.0));
    assert!(!sliver_holds_centre(edge(10.3, 0.3), (2, 64), 0.0));
    // Rows above 10 only: the row 10.5 is outside an image 10 rows high.
    assert!(!sliver_holds_centre(edge(10.3, 0.3), (64, 10), 0.0));
    // Bent down from 10.7 to 10.4: the row 10.5 lies between.
    assert!(sliver_holds_centre(edge(10.7, -0.3), big, 0.0));
    assert!(!sliver_holds_centre(edge(10.4, -0.3), big, 0.0));
    // Reversed and transposed (the column-by-column walk).
    let (a, m, b) = edge(10.3, 0.3);
    assert!(sliver_holds_centre((b, m, a), big, 0.0));
    assert!(sliver_holds_centre(t((a, m, b)), big, 0.0));
    assert!(!sliver_holds_centre(t(edge(10.0, 0.3)), big, 0.0));
    assert!(sliver_holds_centre(t(edge(10.3, 0.3)), (64, 3), 0.0));
    assert!(!sliver_holds_centre(t(edge(10.3, 0.3)), (64, 2), 0.0));
}

/// From a lattice too coarse to see the reflection — the particles scene at base level 2 (59
/// vertices, its floor's lattice points under the paraboloid or far from it) or 1 — refinement
/// still finds and follows the floor's reflection to the bound: an edge or triangle whose ends
/// have no reflection point but whose middle has is split (without: p95 11 px and 1 995 crack
/// pixels at level 2), and the growth bound is at least `refine::MIN_BUDGET` vertices, not only
/// 16 × the lattice (without: p95 0.75 px at level 1, capped at level 2 with target 0.1 px).
#[test]
fn refinement_finds_a_reflection_between_the_lattice_points() {
    use catoptric::forward::{ForwardParams, ForwardRenderer};
    use catoptric::reference::{render_reference, TraceParams};
    let particles = shipped("particles.toml");
    let reference = render_reference(&particles, 0, &TraceParams::default());
    for (level, target) in [(1, 0.25), (2, 0.25), (2, 0.1)] {
        let s = particles.with_base_level(level).with_error_rule(target);
        assert!(tessellate(&s).unwrap().vertex_count() < 100);
        let params = ForwardParams {
            cpvv: Some(false),
            ..Default::default()
        };
        let frame = ForwardRenderer::new(&s, params).unwrap().render(0);
        let (c, _) =
            catoptric::compare::compare_frames(&s.mirror, &s.camera_at(0), &frame, &reference);
        eprintln!(
            "level {level}, target {target} px: p95 {:.3} px, cracks {} of {} mirror px, {} vertices",
            c.displacement_px.p95, c.cracks, c.mirror_pixels, frame.stats.forward().counters.vertices
        );
        assert!(c.displacement_px.p95 <= 2.0 * target, "{c:?}");
        assert!(c.cracks <= 2, "{c:?}");
        assert_eq!(
            frame
                .stats
                .forward()
                .counters
                .refine
                .map_or(0, |r| r.capped),
            0
        );
    }
}

/// Along every shipped scene's whole camera path, CPVV off, the error rule's mesh adapted frame
/// after frame (`tessellate::follow`) meets the bound a refinement from scratch meets for the
/// same view: on every frame p95 displacement ≤ 2 × target and within 10 % (+ 0.005 px) of that
/// refinement's, and no more cracks than it leaves plus 0.1 % of the mirror's pixels. (Planted
/// mistake, kept tests never made again: the corridor drifts to 0.206 px against 0.152 px by
/// frame 11.) The toy room from base level 2 at 0.5 px too (tests with an unreflected corner
/// kept from frame to frame: p95 1.68 px at frame 14 against 0.34 px from scratch).
#[test]
fn the_followed_mesh_meets_the_bound_along_every_shipped_path() {
    use catoptric::compare::path_errors;
    use catoptric::forward::{ForwardParams, ForwardRenderer};
    use catoptric::reference::{ReferenceRenderer, TraceParams};
    use catoptric::tessellate::Rule;
    let params = ForwardParams {
        cpvv: Some(false),
        ..ForwardParams::default()
    };
    let mut failures = Vec::new();
    let mut scenes: Vec<(Scene, bool)> = common::shipped_scene_files()
        .iter()
        .map(|f| {
            let scene = Scene::load(f).unwrap();
            let s = match scene.tessellation.rule {
                Rule::Error => scene,
                Rule::Distance => scene.with_error_rule(0.25),
            };
            (s, true)
        })
        .collect();
    // From the report's coarsest lattice: parts of the scene smaller than the lattice come into
    // view between unreflected corners.
    // There the mesh followed along the path is shaped by where it has been: it is held to the
    // target itself where it is more than 10 % off the refinement from scratch.
    scenes.push((
        shipped("toy_room.toml")
            .with_base_level(2)
            .with_error_rule(0.5),
        false,
    ));
    for (s, strict) in scenes {
        let target = s.tessellation.target_px;
        let mut along = ForwardRenderer::new(&s, params).unwrap();
        let mut reference = ReferenceRenderer::new(&s, 0, TraceParams::default());
        for frame in 0..s.frames {
            let cam = s.camera_at(frame);
            let rf = reference.render(frame);
            let fa = along.render(frame);
            let (p95, cracks) = path_errors(&s.mirror, &cam, &fa, (&rf.mirror, &rf.object));
            let scratch = {
                let mut fresh = ForwardRenderer::new(&s, params).unwrap();
                fresh.refine_afresh(frame);
                fresh.render(frame)
            };
            let (p95_scratch, cracks_scratch) =
                path_errors(&s.mirror, &cam, &scratch, (&rf.mirror, &rf.object));
            eprintln!(
                "{} frame {frame}: vertices {} / {}, p95 {p95:.3} / {p95_scratch:.3} px, cracks {:.3} / {:.3} % (followed / from scratch)",
                s.name,
                fa.stats.forward().counters.vertices,
                scratch.stats.forward().counters.vertices,
                100.0 * cracks,
                100.0 * cracks_scratch
            );
            let near_scratch = p95 <= 1.1 * p95_scratch + 0.005 || (!strict && p95 <= target);
            if p95 > 2.0 * target || !near_scratch || cracks > cracks_scratch + 1e-3 {
                failures.push(format!("{} frame {frame}", s.name));
            }
        }
    }
    assert!(failures.is_empty(), "{failures:?}");
}
