//! `project`: a CSV of points through a mirror.

use super::args::*;
use super::*;
use catoptric::files::write_atomically;
use catoptric::project::{project_points, read_points, write_csv};
use catoptric::{Extent, Mirror, Quadric};
use glam::DVec3;

pub fn project(a: ProjectArgs) -> CmdResult {
    let input = CliError::Input;
    let q = Quadric::new(a.quadric[0], a.quadric[1], a.quadric[2]);
    let [z_min, z_max] = match a.z_range.or(q.bounded_z_range().map(|(lo, hi)| [lo, hi])) {
        Some(r) => r,
        None => {
            return Err(input(anyhow::anyhow!(
            "--quadric {},{},{} is unbounded: give the mirror's extent with --z-range ZMIN,ZMAX",
            q.a, q.b, q.c
        )))
        }
    };
    let face = face_of(a.face);
    let mirror = Mirror::new(
        q,
        Extent {
            z_min,
            z_max,
            aperture_radius: None,
        },
        face,
    )
    .map_err(|e| input(anyhow::Error::new(e).context("invalid mirror")))?;
    let eye = DVec3::from_array(a.eye);
    // The scene loader's rule: the eye must see the reflective face somewhere.
    if !mirror
        .surface::<f64>()
        .reflective_face_visible_from(catoptric::real::V3::from_dvec3(eye))
    {
        return Err(input(anyhow::anyhow!(
            "--eye {},{},{} sees no part of the mirror's reflective face: it is inside the mirror, behind its reflective face, or the mirror hides that face from it",
            eye.x,
            eye.y,
            eye.z
        )));
    }
    // --out must not overwrite the input.
    let same = |x: &std::path::Path, y: &std::path::Path| matches!((x.canonicalize(), y.canonicalize()), (Ok(p), Ok(q)) if p == q);
    if same(&a.points, &a.out) {
        return Err(input(anyhow::anyhow!(
            "--out {} is the input --points file: give another path",
            a.out.display()
        )));
    }
    within_budget(
        catoptric::limits::Footprint {
            csv_bytes: std::fs::metadata(&a.points).map_or(0, |m| m.len()),
            ..Default::default()
        },
        format!("project {}", a.points.display()),
    )?;
    let points = read_points(&a.points).map_err(|e| input(e.into()))?;
    let solver = solver_of(a.solver);
    let precision = precision_of(a.precision);
    let reflections = project_points(&mirror, eye, &points, solver, precision);
    let mut buf = Vec::new();
    write_csv(&points, &reflections, &mut buf).map_err(|e| CliError::Failure(e.into()))?;
    write_atomically(&a.out, &buf)
        .with_context(|| format!("cannot write {}", a.out.display()))
        .map_err(CliError::Failure)?;
    let found = reflections
        .iter()
        .filter(|r| !r.points().is_empty())
        .count();
    eprintln!(
        "{} points, {found} with a reflection point → {}",
        points.len(),
        a.out.display()
    );
    Ok(())
}
