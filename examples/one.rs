use catoptric::bench::MirrorCase;
use catoptric::reflect::{solve_reflection_points, Precision, Solver, Target};
use catoptric::Face;
use glam::DVec3;
fn main() {
    let a: Vec<f64> = std::env::args().skip(2).map(|s| s.parse().unwrap()).collect();
    let case = match std::env::args().nth(1).unwrap().as_str() { "pro" => MirrorCase::ProlateEllipsoid, "obl" => MirrorCase::OblateEllipsoid, "par" => MirrorCase::Paraboloid, "hyp" => MirrorCase::HyperboloidSheet, _ => MirrorCase::Sphere };
    let face = if a[6] < 0.0 { Face::Negative } else { Face::Positive };
    let m = case.mirror(face);
    let s = m.surface::<f64>();
    let eye = DVec3::new(a[0], a[1], a[2]);
    let t = Target::Point(DVec3::new(a[3], a[4], a[5]));
    for sv in Solver::ALL {
        let r = solve_reflection_points(sv, Precision::F64, &s, eye, t);
        println!("{:?} {}", sv, r.status());
        for p in r.points() { println!("   {:?} res {:e} it {}", p.point, p.residual_rad, p.iterations); }
    }
}
