//! The forward renderer at the mirror's boundary and on the classic mirror set-ups: the
//! reflection reaches the rim and the occluding contour (triangles that straddle them are drawn
//! through points past the rim or cut at the contour, not dropped), second bounces follow the
//! reference's rule, and the set-ups whose camera sees the reflective face only over part of the
//! quadric load and render.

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
