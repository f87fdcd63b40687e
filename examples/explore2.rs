use catoptric::bench::{workload, MirrorCase};
use catoptric::reflect::{solve_reflection_points, Precision, Solver, Target};
use catoptric::Face;
fn main() {
    let n: usize = std::env::args().nth(1).and_then(|s| s.parse().ok()).unwrap_or(2000);
    for case in MirrorCase::ALL {
        let (m, cfgs) = workload(case, Face::Negative, n, 7);
        let s = m.surface::<f64>();
        for c in &cfgs {
            let all: Vec<_> = Solver::ALL[..3].iter().map(|&sv| solve_reflection_points(sv, Precision::F64, &s, c.eye, c.target).points().to_vec()).collect();
            let mut union: Vec<glam::DVec3> = vec![];
            for v in &all { for p in v { if !union.iter().any(|q| (*q - p.point).length() < 1e-7) { union.push(p.point); } } }
            for u in &union {
                let who: Vec<bool> = all.iter().map(|v| v.iter().any(|p| (p.point - *u).length() < 1e-7)).collect();
                if who.iter().all(|&w| w) { continue; }
                let nearest = union.iter().filter(|q| (**q - *u).length() > 1e-7).map(|q| (*q - *u).length()).fold(f64::INFINITY, f64::min);
                let n = m.quadric.normal(*u).normalize();
                let graze_c = n.dot((c.eye - *u).normalize()).abs();
                let graze_p = match c.target { Target::Point(p) => n.dot((p - *u).normalize()).abs(), Target::Direction(d) => n.dot(d).abs() };
                let dz = (u.z - m.extent.z_min).abs().min((u.z - m.extent.z_max).abs());
                let dc = (c.eye - *u).length(); let dp = match c.target { Target::Point(p) => (p - *u).length(), _ => 1e9 };
                println!("{} found_by {:?} nearest {:.2e} graze_c {:.2e} graze_p {:.2e} d_extent {:.2e} dc {:.2e} dp {:.2e}", case.name(), who, nearest, graze_c, graze_p, dz, dc, dp);
            }
        }
    }
}
