//! The forward renderer at the mirror's boundary and on the classic mirror set-ups: the
//! reflection reaches the rim and the occluding contour (triangles that straddle them are drawn
//! through points past the rim or cut at the contour, not dropped), second bounces follow the
//! reference's rule, and the set-ups whose camera sees the reflective face only over part of the
//! quadric load and render.

mod common;
use catoptric::forward::{ForwardParams, ForwardRenderer};
use catoptric::frame::Frame;
use catoptric::reference::{render_reference, TraceParams};
use catoptric::scene::Scene;
use std::path::Path;

fn shipped(name: &str) -> Scene {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("scenes")
        .join(name);
    Scene::load(&path).unwrap_or_else(|e| panic!("{e}"))
}

fn both(s: &Scene) -> (Frame, Frame) {
    let mut r = ForwardRenderer::new(s, ForwardParams::default()).unwrap();
    (r.render(0), render_reference(s, 0, &TraceParams::default()))
}

/// The share of the reference's mirror pixels showing object `id` that the forward frame also
/// shows something at (its coverage of that object's reflection).
fn coverage_of(forward: &Frame, reference: &Frame, id: u32) -> (f64, usize) {
    let shown: Vec<usize> = (0..reference.len())
        .filter(|&k| reference.mirror[k] && reference.object[k] == id)
        .collect();
    let covered = shown.iter().filter(|&&k| forward.object[k] != 0).count();
    (covered as f64 / shown.len() as f64, shown.len())
}

/// An 8 × 8 ceiling over a convex hyperboloid dome, at the paper's base level 4 (25 virtual
/// vertices): most of its triangles straddle the dome's rim or its occluding contour. Dropping
/// them left 64 % of the ceiling's reflection empty.
#[test]
fn a_big_quad_over_a_dome_is_reflected_up_to_the_rim() {
    let s = shipped("hard/big_quad_over_dome.toml");
    assert_eq!(s.tessellation.base_level, 4);
    let (f, reference) = both(&s);
    let (share, n) = coverage_of(&f, &reference, 1);
    assert!(n > 1500, "{n} ceiling pixels in the reference");
    eprintln!(
        "forward covers {:.2} % of {n} ceiling pixels",
        100.0 * share
    );
    assert!(
        share >= 0.99,
        "forward covers {:.2} % of the ceiling's reflection",
        100.0 * share
    );
}

/// Inside a concave bowl the reflected rays of many pixels meet the bowl again. The reference
/// shows them black (one bounce); the forward renderer must too, not the environment's grey.
#[test]
fn second_bounce_pixels_follow_the_references_rule() {
    let s = shipped("hard/concave_bowl_second_bounce.toml");
    let (f, reference) = both(&s);
    let rebound = (0..reference.len())
        .filter(|&k| {
            reference.mirror[k] && reference.object[k] == 0 && reference.rgb[k] == [0.0; 3]
        })
        .count();
    assert!(
        rebound > 1000,
        "{rebound} second-bounce pixels in the reference"
    );
    let (c, _) = catoptric::compare::compare_frames(&s.mirror, &s.camera_at(0), &f, &reference);
    assert_eq!(c.colour_only_second_bounce, 0, "{c:?}");
    assert!(c.colour_agree_fraction > 0.999, "{c:?}");
}

/// The classic set-ups whose camera is on the "wrong" side of F = 0 but sees the reflective
/// face: the hyperbolic catadioptric camera (at the far focus, inside the other sheet's body)
/// and a concave dish seen from outside its sphere. Both load and show their reflections, in
/// agreement with the reference.
#[test]
fn the_classic_set_ups_load_and_render_their_reflections() {
    for name in [
        "hard/hyperbolic_catadioptric.toml",
        "hard/concave_dish_outside.toml",
    ] {
        let s = shipped(name);
        let (f, reference) = both(&s);
        let (c, _) = catoptric::compare::compare_frames(&s.mirror, &s.camera_at(0), &f, &reference);
        let showing = (0..f.len())
            .filter(|&k| f.mirror[k] && f.object[k] != 0)
            .count();
        assert!(c.mirror_pixels > 2000 && showing > 1000, "{name}: {c:?}");
        assert_eq!(c.mask_mismatch, 0, "{name}");
        assert!(
            c.displacement_px.p95 < 0.5,
            "{name}: {:?}",
            c.displacement_px
        );
        assert!(
            c.crack_fraction < 0.005 && c.colour_agree_fraction > 0.97,
            "{name}: {c:?}"
        );
    }
}

/// Every shipped scene meets its own `[expect]` bounds, forward against reference at frame 0.
/// Prints the table of displacement, cracks and colour agreement (docs/measurements.md).
#[test]
fn every_shipped_scene_meets_its_expect_bounds() {
    let paths = common::shipped_scene_files();
    assert!(paths.len() >= 11, "{paths:?}");
    eprintln!("scene | p95 px | cracks % | colour within 0.01 %");
    for p in paths {
        let s = Scene::load(&p).unwrap_or_else(|e| panic!("{e}"));
        let (f, reference) = both(&s);
        let (c, _) = catoptric::compare::compare_frames(&s.mirror, &s.camera_at(0), &f, &reference);
        eprintln!(
            "{} | {:.3} | {:.2} | {:.2}",
            s.name,
            c.displacement_px.p95,
            100.0 * c.crack_fraction,
            100.0 * c.colour_agree_fraction
        );
        for v in catoptric::compare::check_expect(&s.expect, &c, None) {
            assert!(v.pass, "{}: {v:?}", p.display());
        }
        // Where the geometry is within half a pixel, so is the colour: it agrees within 0.01
        // on at least 95 % of the mirror pixels (the corridor's stone texture, minified to
        // sub-pixel texels in the mirror, needs its base level 8 for that: 89.8 % at level 4).
        if c.displacement_px.p95 <= 0.5 {
            assert!(
                c.colour_agree_fraction >= 0.95,
                "{}: p95 {:.3} px but colour agrees on {:.2} %",
                s.name,
                c.displacement_px.p95,
                100.0 * c.colour_agree_fraction
            );
        }
    }
}

/// A checker without `color` shows its own colours (`color` tints a pattern when given; a plain
/// surface defaults to 0.8 grey).
#[test]
fn a_checker_without_color_shows_its_own_colours() {
    let text = |extra: &str| {
        format!(
            "[camera]\neye = [3.0, 0.0, 1.0]\ntarget = [0.0, 0.0, 0.0]\nfov_y_deg = 40.0\nresolution = [32, 24]\n\n[mirror]\nshape = \"sphere\"\nradius = 1.0\n\n[[objects]]\nkind = \"quad\"\nsize = [1.0, 1.0]\nchecker = {{ colors = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]], cells = 2 }}\n{extra}"
        )
    };
    let load = |t: String| Scene::from_str(&t, Path::new("test.toml")).unwrap();
    let own = load(text(""));
    assert_eq!(own.objects[0].material.color, glam::DVec3::ONE);
    let tinted = load(text("color = [0.5, 0.5, 0.5]\n"));
    assert_eq!(tinted.objects[0].material.color, glam::DVec3::splat(0.5));
    let plain = load(text("").replace(
        "checker = { colors = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]], cells = 2 }\n",
        "",
    ));
    assert_eq!(plain.objects[0].material.color, glam::DVec3::splat(0.8));
}
