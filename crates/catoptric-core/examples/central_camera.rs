//! A central catadioptric camera: a camera centre at the near focus F1 of a hyperbolic mirror
//! sees the scene as if from the far focus F2 (light from P heading for F2 reflects into F1), so
//! each reflection point R lies on the segment from P to F2. The mirror is posed in a world
//! frame (tilted and moved); the camera centre, the points and the answers are all in that frame.
//!
//! Run with `cargo run -p catoptric-core --example central_camera`.

use catoptric_core::{Mirror, Options, Reflections, Sheet, Solver, Target};
use glam::{DAffine3, DQuat, DVec3};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    // (z − e)²/a² − ρ²/b² = 1 with a = 0.3, b = 0.4 (e = 0.5): foci at z = 0 and z = 1 in the
    // mirror frame; the upper sheet, 0.5 deep, is the mirror.
    let (a, b) = (0.3, 0.4);
    let pose = DAffine3::from_rotation_translation(
        DQuat::from_rotation_x(0.4) * DQuat::from_rotation_z(0.3),
        DVec3::new(0.5, -1.0, 2.0),
    );
    let mirror = Mirror::hyperboloid_sheet(a, b, Sheet::Upper, 0.5)?.with_pose(pose);
    let [f1, f2] = Mirror::hyperboloid_foci(a, b).map(|f| pose.transform_point3(f));

    // One point at a time: a few scene points around the mirror, in the world frame.
    let eye = f1;
    println!("camera centre (F1) {}, far focus F2 {}", v(eye), v(f2));
    println!(
        "{:^25}  {:^25}  {:>10}  {:>10}",
        "P", "R", "residual", "off P–F2"
    );
    let mut worst_line: f64 = 0.0;
    for k in 0..8 {
        let t = k as f64 * std::f64::consts::TAU / 8.0;
        let p = pose.transform_point3(DVec3::new(3.0 * t.cos(), 3.0 * t.sin(), 1.5));
        match mirror.reflections(eye, p, &Options::default()) {
            Reflections::Visible(points) => {
                let r = points[0].point;
                // Distance of R from the line P–F2: zero for a central camera.
                let off = (r - p).cross(f2 - p).length() / (f2 - p).length();
                worst_line = worst_line.max(off);
                println!(
                    "{}  {}  {:>10.1e}  {off:>10.1e}",
                    v(p),
                    v(r),
                    points[0].residual_rad
                );
            }
            other => println!("{}  not visible: {}", v(p), other.status()),
        }
    }

    // Many points at once, into a buffer kept from call to call (as a render loop would), with
    // the reference solver to check the fast one.
    let targets: Vec<Target> = (0..1000)
        .map(|k| {
            let t = k as f64 * 0.01;
            Target::Point(pose.transform_point3(DVec3::new(
                2.0 * (3.0 * t).cos(),
                2.0 * (5.0 * t).sin(),
                1.0 + t.sin(),
            )))
        })
        .collect();
    let mut fast =
        vec![Reflections::NotVisible(catoptric_core::NotVisibleReason::Behind); targets.len()];
    let mut reference = fast.clone();
    mirror.reflections_into(eye, &targets, &Options::default(), &mut fast);
    let careful = Options {
        solver: Solver::Reference,
        ..Options::default()
    };
    mirror.reflections_into(eye, &targets, &careful, &mut reference);
    let (mut visible, mut worst_gap, mut worst_residual) = (0, 0f64, 0f64);
    for (f, r) in fast.iter().zip(&reference) {
        if let (Reflections::Visible(f), Reflections::Visible(r)) = (f, r) {
            visible += 1;
            worst_gap = worst_gap.max(f[0].point.distance(r[0].point));
            worst_residual = worst_residual.max(f[0].residual_rad.abs());
        }
    }
    println!(
        "batch: {visible} of {} visible; fast vs reference solver at most {worst_gap:.1e} apart, residual at most {worst_residual:.1e} rad",
        targets.len()
    );
    println!("every R within {worst_line:.1e} of its line P–F2");
    assert!(
        worst_line < 1e-9 && worst_gap < 1e-9,
        "not a central camera"
    );
    Ok(())
}

/// A point as `(x, y, z)` in fixed width.
fn v(p: DVec3) -> String {
    format!("({:7.3}, {:7.3}, {:7.3})", p.x, p.y, p.z)
}
