//! Forward renderer and ray-traced reference: exactness properties.

mod common;

use catoptric::compare::{compare_frames, displacement_px, Stats};
use catoptric::forward::{ForwardParams, ForwardRenderer, Occlusion};
use catoptric::reference::{
    intersect_watertight, reflection_pixels, render_reference, SceneBvh, TraceParams,
};
use catoptric::scene::Scene;
use glam::DVec3;
use std::path::Path;

fn scene(text: &str) -> Scene {
    Scene::from_str(text, Path::new("test.toml")).unwrap_or_else(|e| panic!("{e}"))
}

const CAMERA_SIDE: &str = "[camera]\neye = [3.0, 0.0, 0.4]\ntarget = [0.0, 0.0, 0.0]\nfov_y_deg = 40.0\nresolution = [96, 72]\n";

/// A unit sphere and a textured backdrop behind the camera, facing the mirror, at `level`.
fn backdrop_scene(level: u32) -> Scene {
    scene(&format!(
        "{CAMERA_SIDE}\n[mirror]\nshape = \"sphere\"\nradius = 1.0\n\n[[objects]]\nname = \"backdrop\"\nkind = \"quad\"\nsize = [12.0, 12.0]\nposition = [6.0, 0.0, 0.0]\nrotation_deg = [0.0, -90.0, 0.0]\ntessellation = {level}\nchecker = {{ colors = [[0.9, 0.2, 0.1], [0.9, 0.9, 0.9]], cells = 8 }}\n"
    ))
}

#[test]
fn forward_source_points_converge_to_the_exact_projection_as_tessellation_rises() {
    let mut means = Vec::new();
    for level in [2u32, 4, 8, 16, 32] {
        let s = backdrop_scene(level);
        let mut r = ForwardRenderer::new(&s, ForwardParams::default()).unwrap();
        let f = r.render(0);
        let d = Stats::of(&displacement_px(&s.mirror, &s.camera, &f));
        assert!(d.count > 500, "level {level}: {} pixels", d.count);
        means.push((level as f64, d.mean, d.max));
    }
    for w in means.windows(2) {
        assert!(w[1].1 < w[0].1, "{means:?}");
    }
    // Linear interpolation between exact vertices: error ∝ h², so the log-log slope is ≈ −2.
    let (a, b) = (means[1], means[4]);
    let rate = (b.1 / a.1).ln() / (b.0 / a.0).ln();
    assert!(rate < -1.5, "rate {rate}, {means:?}");
    assert!(means[4].2 < 0.05, "{means:?}");
}

#[test]
fn the_plane_mirror_limit_gives_the_exact_virtual_image() {
    // A sphere of radius 10⁴ whose top is the plane z = 0 near the origin: the image of P is its
    // mirror image P' = (x, y, −z), seen through the plane.
    let s = scene(
        "[camera]\neye = [0.0, -2.0, 1.5]\ntarget = [0.0, 0.5, 0.0]\nfov_y_deg = 50.0\nresolution = [80, 60]\n\n[mirror]\nshape = \"sphere\"\nradius = 10000.0\nposition = [0.0, 0.0, -10000.0]\nz_range = [9999.0, 10000.0]\naperture = 3.0\n\n[[objects]]\nkind = \"quad\"\nsize = [2.0, 2.0]\nposition = [0.0, 1.0, 1.0]\nrotation_deg = [90.0, 0.0, 0.0]\ntessellation = 16\ncolor = [0.8, 0.3, 0.2]\n",
    );
    let mut r = ForwardRenderer::new(&s, ForwardParams::default()).unwrap();
    let f = r.render(0);
    let cam = s.camera;
    let mut checked = 0;
    for (k, p) in f.source.iter().enumerate() {
        if !f.mirror[k] || !p.is_finite() {
            continue;
        }
        let virtual_image = DVec3::new(p.x, p.y, -p.z);
        let (x, y, _) = cam.project(virtual_image).unwrap();
        let (cx, cy) = ((k % 80) as f64 + 0.5, (k / 80) as f64 + 0.5);
        // Sagitta over the 3-unit aperture: x²/2R ≈ 4.5e-4, far below a pixel.
        assert!((x - cx).hypot(y - cy) < 0.02, "pixel {k}: {x},{y}");
        checked += 1;
    }
    assert!(checked > 200, "{checked}");
}

#[test]
fn shared_edges_leave_no_cracks_inside_the_reflection() {
    let s = backdrop_scene(8);
    let mut r = ForwardRenderer::new(&s, ForwardParams::default()).unwrap();
    let f = r.render(0);
    let reference = render_reference(&s, 0, &TraceParams::default());
    let (w, h) = (96usize, 72usize);
    let interior = |k: usize| {
        let (i, j) = ((k % w) as i64, (k / w) as i64);
        (-2..=2).all(|di: i64| {
            (-2..=2).all(|dj: i64| {
                let (x, y) = (i + di, j + dj);
                x >= 0 && y >= 0 && (x as usize) < w && (y as usize) < h && {
                    let q = y as usize * w + x as usize;
                    reference.mirror[q] && reference.object[q] == 1
                }
            })
        })
    };
    let mut n = 0;
    for k in 0..w * h {
        if interior(k) {
            n += 1;
            assert_eq!(f.object[k], 1, "crack at pixel ({}, {})", k % w, k / w);
        }
    }
    assert!(n > 300, "{n}");
}

#[test]
fn exact_occlusion_resolves_what_the_painters_algorithm_gets_wrong() {
    // A long wall beside the mirror and a small box behind it: the wall's centre is far from the
    // mirror (it extends away along x), the box's is near, so the Painter's order draws the box
    // last, over the wall that hides it.
    let s = scene(&format!(
        "{CAMERA_SIDE}\n[mirror]\nshape = \"sphere\"\nradius = 1.0\n\n[[objects]]\nname = \"wall\"\nkind = \"quad\"\nsize = [24.0, 3.0]\nposition = [11.0, 1.6, 0.0]\nrotation_deg = [90.0, 0.0, 0.0]\ncolor = [0.2, 0.6, 0.9]\n\n[[objects]]\nname = \"hidden box\"\nkind = \"box\"\nsize = [0.6, 0.6, 0.6]\nposition = [0.5, 2.4, 0.0]\ncolor = [0.9, 0.1, 0.1]\n"
    ));
    let count_box = |occ| {
        let mut r = ForwardRenderer::new(
            &s,
            ForwardParams {
                occlusion: occ,
                ..Default::default()
            },
        )
        .unwrap();
        let f = r.render(0);
        f.object
            .iter()
            .zip(&f.mirror)
            .filter(|(&o, &m)| m && o == 2)
            .count()
    };
    let reference = render_reference(&s, 0, &TraceParams::default());
    let truth = reference.object.iter().filter(|&&o| o == 2).count();
    assert_eq!(truth, 0);
    assert_eq!(count_box(Occlusion::Exact), 0);
    assert!(count_box(Occlusion::Painter) > 10);
}

#[test]
fn reference_rays_obey_the_law_of_reflection() {
    let s = backdrop_scene(4);
    let bvh = SceneBvh::build(&s, 0);
    let cam = s.camera;
    let mut n = 0;
    for j in 0..72 {
        for i in 0..96 {
            let d = cam.ray_direction(i as f64 + 0.5, j as f64 + 0.5);
            let Some(m) = bvh.mirror_hit(cam.eye, d, 0.0, f64::INFINITY) else {
                continue;
            };
            let r = (d - m.normal * (2.0 * d.dot(m.normal))).normalize();
            // Equal angles with the normal, and r in the plane of d and n.
            let incidence = (-d).dot(m.normal);
            assert!((incidence - r.dot(m.normal)).abs() < 1e-12);
            assert!(d.cross(m.normal).dot(r).abs() < 1e-12);
            // The reflected ray is what the core solver finds for a point along it.
            let p = m.point + r * 2.5;
            let px = reflection_pixels(&s.mirror, &cam, p);
            assert!(px
                .iter()
                .any(|(x, y, _)| (x - i as f64 - 0.5).hypot(y - j as f64 - 0.5) < 1e-6));
            n += 1;
        }
    }
    assert!(n > 1000);
}

#[test]
fn a_points_reflection_and_the_reference_pixel_that_shows_it_agree() {
    let s = backdrop_scene(4);
    let f = render_reference(&s, 0, &TraceParams::default());
    let mut worst: f64 = 0.0;
    let mut n = 0;
    for k in (0..f.len()).step_by(7) {
        if f.mirror[k] && f.source[k].is_finite() {
            let px = reflection_pixels(&s.mirror, &s.camera, f.source[k]);
            let (cx, cy) = ((k % 96) as f64 + 0.5, (k / 96) as f64 + 0.5);
            let d = px
                .iter()
                .map(|(x, y, _)| (x - cx).hypot(y - cy))
                .fold(f64::INFINITY, f64::min);
            worst = worst.max(d);
            n += 1;
        }
    }
    assert!(n > 100);
    assert!(worst < 1e-6, "{worst} px");
}

#[test]
fn the_watertight_test_leaves_no_holes_along_shared_edges() {
    // A 10 × 10 grid of triangles; rays exactly through every vertex and edge midpoint.
    let n = 10;
    let p = |i: usize, j: usize| {
        let jitter = if i > 0 && i < n && j > 0 && j < n {
            0.013 * (j % 3) as f64
        } else {
            0.0
        };
        DVec3::new(i as f64 * 0.1 + jitter, j as f64 * 0.1, 0.0)
    };
    let mut tris = Vec::new();
    for j in 0..n {
        for i in 0..n {
            tris.push([p(i, j), p(i + 1, j), p(i + 1, j + 1)]);
            tris.push([p(i, j), p(i + 1, j + 1), p(i, j + 1)]);
        }
    }
    let mut targets = Vec::new();
    for t in &tris {
        for k in 0..3 {
            targets.push(t[k]);
            targets.push(0.5 * (t[k] + t[(k + 1) % 3]));
        }
    }
    let eye = DVec3::new(0.37, 0.41, 1.7);
    for q in targets {
        // Edges on the grid's outer boundary are shared by no second triangle: not tested.
        let inside = q.x > 1e-9 && q.y > 1e-9 && q.x < 1.0 - 1e-9 && q.y < 1.0 - 1e-9;
        let d = (q - eye).normalize();
        let hits = tris
            .iter()
            .filter(|t| intersect_watertight(eye, d, t, 0.0, 10.0).is_some())
            .count();
        assert!(hits >= 1 || !inside, "ray through {q} missed");
    }
}

#[test]
fn undeclared_effects_cost_nothing() {
    let base = format!("{CAMERA_SIDE}\n[mirror]\nshape = \"sphere\"\nradius = 1.0\n\n[[objects]]\nkind = \"quad\"\nsize = [12.0, 12.0]\nposition = [0.0, 0.0, -1.5]\n");
    let light = |shadows: bool| {
        format!("{base}\n[[lights]]\nkind = \"point\"\nposition = [1.0, 1.0, 3.0]\nintensity = 5.0\nshadows = {shadows}\n")
    };
    let without = render_reference(&scene(&light(false)), 0, &TraceParams::default());
    let with = render_reference(&scene(&light(true)), 0, &TraceParams::default());
    let unlit = render_reference(&scene(&base), 0, &TraceParams::default());
    assert_eq!(without.stats.trace().counters.shadow_rays, 0);
    assert_eq!(
        without.stats.trace().counters.rays,
        unlit.stats.trace().counters.rays
    );
    assert!(with.stats.trace().counters.shadow_rays > 1000);
    let s = scene(&light(false));
    let mut fwd = ForwardRenderer::new(&s, ForwardParams::default()).unwrap();
    assert_eq!(fwd.render(0).stats.forward().counters.shadow_rays, 0);
}

#[test]
fn forward_and_reference_agree_on_the_toy_room() {
    let s =
        Scene::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/toy_room.toml")).unwrap();
    let mut r = ForwardRenderer::new(&s, ForwardParams::default()).unwrap();
    let f = r.render(0);
    let reference = render_reference(&s, 0, &TraceParams::default());
    let (c, _) = compare_frames(&s.mirror, &s.camera_at(0), &f, &reference);
    assert_eq!(c.mask_mismatch, 0);
    let verdicts = catoptric::compare::check_expect(&s.expect, &c, None);
    assert!(verdicts.len() >= 2);
    for v in verdicts {
        assert!(v.pass, "{v:?}");
    }
}

/// The real-time pass (RGB only, f32, eight pixels a lane group) shows what the analysis pass
/// (every output, f64) shows: on every shipped scene, at a few frames, the colours agree to
/// single precision except where a shadow ray grazes an edge and the two precisions decide
/// differently.
#[test]
fn the_real_time_rgb_pass_matches_the_analysis_pass() {
    use catoptric::frame::{Frame, Outputs};
    for name in ["toy_room", "ancient_corridor", "particles"] {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("scenes/{name}.toml"));
        let mut s = Scene::load(&path).unwrap();
        s.camera.width = 192;
        s.camera.height = 108;
        let mut all = ForwardRenderer::new(&s, ForwardParams::default()).unwrap();
        let mut rgb = ForwardRenderer::new(&s, ForwardParams::default()).unwrap();
        for frame in [0, 3] {
            let a = all.render(frame);
            let mut b = Frame::with_outputs(s.camera.width, s.camera.height, Outputs::Rgb);
            rgb.render_into(frame, &mut b);
            assert!(b.source.is_empty() && b.mirror.is_empty());
            let (mut close, mut worst) = (0usize, 0f32);
            for (p, q) in a.rgb.iter().zip(&b.rgb) {
                let d = (0..3)
                    .map(|c| (p[c] - q[c]).abs() / p[c].abs().max(0.05))
                    .fold(0f32, f32::max);
                if d <= 1e-4 {
                    close += 1;
                } else {
                    worst = worst.max(d);
                }
            }
            let share = 1.0 - close as f64 / a.len() as f64;
            assert!(
                share <= 1e-3,
                "{name} frame {frame}: {:.4} % of pixels differ (worst {worst})",
                100.0 * share
            );
            assert_eq!(
                a.stats.forward().counters.triangles_drawn,
                b.stats.forward().counters.triangles_drawn
            );
        }
    }
}

/// The renderer keeps the virtual vertices' world positions and normals from frame to frame and
/// transforms only the animated objects' again: on the toy room (a spinning top among static
/// toys) the kept ones equal a fresh transform exactly, frame after frame, backwards too.
#[test]
fn kept_world_positions_equal_a_fresh_transform() {
    let s =
        Scene::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/toy_room.toml")).unwrap();
    assert!(s.objects.iter().any(|o| o.animation.is_some()));
    let mesh = catoptric::tessellate::tessellate(&s).unwrap();
    let (mut world, mut normals) = (Vec::new(), Vec::new());
    let mut last = None;
    for frame in [0, 1, 2, 7, 3, 3, 0] {
        mesh.update_world(&s, (last, frame), &mut world, &mut normals);
        last = Some(frame);
        assert_eq!(world, mesh.world_positions(&s, frame), "frame {frame}");
        assert_eq!(normals, mesh.world_normals(&s, frame), "frame {frame}");
    }
}

/// The shadow rays' first-hit traversal (`SceneBvh::any_hit`) says "hit" exactly where the
/// nearest-hit search finds one: 20 000 seeded rays and segments among the corridor's columns,
/// at least 2 000 of each answer.
#[test]
fn the_shadow_rays_any_hit_answers_as_the_closest_hit_does() {
    use rand::{Rng, SeedableRng};
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/ancient_corridor.toml");
    let s = Scene::load(&path).unwrap();
    let bvh = SceneBvh::build(&s, 0);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(2026);
    let (mut hits, mut misses) = (0, 0);
    for _ in 0..20_000 {
        let o = DVec3::new(
            rng.gen_range(-2.0..2.0),
            rng.gen_range(-8.0..4.0),
            rng.gen_range(0.01..3.0),
        );
        let d = DVec3::new(
            rng.gen_range(-1.0..1.0),
            rng.gen_range(-1.0..1.0),
            rng.gen_range(-1.0..1.0),
        )
        .normalize();
        // Finite segments (point lights) and whole rays (directional lights).
        let t_max = if rng.gen_bool(0.5) {
            rng.gen_range(0.01..6.0)
        } else {
            f64::INFINITY
        };
        let any = bvh.any_hit(o, d, 0.0, t_max);
        assert_eq!(
            any,
            bvh.closest_hit(o, d, 0.0, t_max).is_some(),
            "{o} {d} {t_max}"
        );
        if any {
            hits += 1;
        } else {
            misses += 1;
        }
    }
    assert!(
        hits > 2_000 && misses > 2_000,
        "{hits} hits, {misses} misses"
    );
}

/// Shadows on tessellated curved surfaces: the forward renderer's shading points lie on its
/// lattice's flat facets, inside the surface the reference's finer mesh (the shadow rays'
/// occluder) stands for; started there, the rays of the corridor's lit columns met the columns
/// themselves (at 320 × 240, 12 % of the frame's pixels came out much darker than the
/// reference's before the shadow-terminator lift, 0.06 % after, at the silhouettes; at this
/// test's 160 × 120, 12.35 % without the lift).
#[test]
fn lit_curved_surfaces_do_not_shadow_themselves() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/ancient_corridor.toml");
    let mut s = Scene::load(&path).unwrap();
    (s.camera.width, s.camera.height) = (160, 120);
    let f = ForwardRenderer::new(&s, ForwardParams::default())
        .unwrap()
        .render(0);
    let reference = render_reference(&s, 0, &TraceParams::default());
    let luminance = |c: &[f32; 3]| c.iter().sum::<f32>();
    let darker = f
        .rgb
        .iter()
        .zip(&reference.rgb)
        .filter(|(a, b)| luminance(a) < 0.6 * luminance(b))
        .count();
    let fraction = darker as f64 / f.rgb.len() as f64;
    assert!(
        fraction < 0.01,
        "{:.2} % of the pixels much darker than the reference's",
        100.0 * fraction
    );
}

/// Every field of two frames, bit for bit.
fn same_bits(a: &catoptric::frame::Frame, b: &catoptric::frame::Frame) -> Result<(), String> {
    let bits = |v: &[DVec3]| {
        v.iter()
            .map(|p| p.to_array().map(f64::to_bits))
            .collect::<Vec<_>>()
    };
    let rgb = |f: &catoptric::frame::Frame| {
        f.rgb
            .iter()
            .map(|c| c.map(f32::to_bits))
            .collect::<Vec<_>>()
    };
    let checks = [
        ("rgb", rgb(a) == rgb(b)),
        ("mirror", a.mirror == b.mirror),
        ("object", a.object == b.object),
        ("source", bits(&a.source) == bits(&b.source)),
        ("reflection", bits(&a.reflection) == bits(&b.reflection)),
    ];
    match checks.iter().find(|(_, same)| !same) {
        Some((name, _)) => Err(format!("{name} differs")),
        None => Ok(()),
    }
}

/// The reference along each shipped scene's camera path — its static BVH built once, the
/// moving part (animated objects, particles) rebuilt each frame — renders every frame exactly as
/// one BVH over every triangle, built from scratch for that frame.
#[test]
fn the_reference_along_every_shipped_path_equals_a_whole_rebuild() {
    use catoptric::reference::{render_with, ReferenceRenderer};
    use catoptric::shade::{Occluder, Shader};
    let mut moving = 0;
    for path in common::shipped_scene_files() {
        let s = Scene::load(&path).unwrap_or_else(|e| panic!("{e}"));
        let params = TraceParams::default();
        let mut r = ReferenceRenderer::new(&s, 0, params);
        let build = r.bvh.build_time_s;
        for frame in 0..s.frames {
            let along = r.render(frame);
            let whole = SceneBvh::build_whole(&s, frame);
            let occluder = s.effects().shadows.then_some(&whole as &dyn Occluder);
            let shader = Shader::new(&s, occluder);
            let rebuilt = render_with(&s, &s.camera_at(frame), &whole, &shader, &params);
            if let Err(e) = same_bits(&along, &rebuilt) {
                panic!("{}, frame {frame}: {e}", path.display());
            }
            assert_eq!(
                along.stats.trace().timings.bvh_build,
                build,
                "the static part is built once"
            );
            moving += (along.stats.trace().timings.bvh_update > 0.0) as u32;
        }
    }
    // The toy room's spinning top and the particles move: their parts were rebuilt.
    assert!(moving > 20, "{moving} frames with a moving part");
}

/// The direct view draws a coarse triangle where the camera sees it, also when the triangle
/// reaches behind the camera or far outside the image: a floor of one cell under the camera
/// and a wall of one cell beside it, both level 1, show on the same pixels as in the reference
/// (which traces them), to the pixels on their silhouettes.
#[test]
fn the_direct_view_clips_triangles_that_reach_behind_the_camera() {
    let s = scene(
        "[camera]\neye = [0.0, -1.5, 0.6]\ntarget = [0.0, 0.0, 0.4]\nfov_y_deg = 60.0\nresolution = [96, 72]\n\n[mirror]\nshape = \"sphere\"\nradius = 0.3\nposition = [0.0, 0.0, 0.4]\n\n[[objects]]\nname = \"floor\"\nkind = \"quad\"\nsize = [20.0, 20.0]\ntessellation = 1\nchecker = { colors = [[0.9, 0.2, 0.1], [0.9, 0.9, 0.9]], cells = 8 }\n\n[[objects]]\nname = \"wall\"\nkind = \"quad\"\nsize = [20.0, 3.0]\nposition = [0.8, 0.0, 1.5]\nrotation_deg = [90.0, 0.0, 90.0]\ntessellation = 1\ncolor = [0.2, 0.5, 0.9]\n",
    );
    let mut r = ForwardRenderer::new(&s, ForwardParams::default()).unwrap();
    let f = r.render(0);
    let reference = render_reference(&s, 0, &TraceParams::default());
    let (mut shown, mut differ) = ([0usize; 3], 0usize);
    for k in 0..f.object.len() {
        if f.mirror[k] || reference.mirror[k] {
            continue;
        }
        shown[reference.object[k].min(2) as usize] += 1;
        differ += usize::from(f.object[k] != reference.object[k]);
    }
    assert!(shown[1] > 1000 && shown[2] > 1000, "{shown:?}");
    let total: usize = shown.iter().sum();
    assert!(differ * 200 <= total, "{differ} of {total} pixels differ");
}
