use catoptric::reflect::{solve_reflection_points, Precision, Solver, Target};
use catoptric::{Mirror, Sheet};
use glam::DVec3;
fn main() {
    let m = Mirror::hyperboloid_sheet(1.0, 0.8, Sheet::Upper, 3.0).unwrap();
    let s = m.surface::<f64>();
    for p in [DVec3::new(4.0, 1.0, 2.0), DVec3::new(-2.0, 3.0, 6.0), DVec3::new(0.5, -5.0, 0.5)] {
        for sv in Solver::ALL {
            let r = solve_reflection_points(sv, Precision::F64, &s, DVec3::ZERO, Target::Point(p));
            println!("{p:?} {sv:?} {:?}", r);
        }
    }
}
