use catoptric::bench::{workload, MirrorCase};
use catoptric::reflect::{solve_reflection_points, Precision, Solver, Reflection};
use catoptric::Face;
fn main() {
    let (m, cfgs) = workload(MirrorCase::Sphere, Face::Positive, 200000, 1);
    let s = m.surface::<f64>();
    let t = std::time::Instant::now();
    let mut n = 0; let mut it = 0u64;
    for _ in 0..5 { for c in &cfgs { if let Reflection::Visible(v) = solve_reflection_points(Solver::Fast, Precision::F64, &s, c.eye, c.target) { n += v.len(); it += v[0].iterations as u64; } } }
    println!("{} ns/pt, {} visible, mean iters {}", t.elapsed().as_nanos() as f64 / (5.0 * cfgs.len() as f64), n, it as f64 / n as f64);
}
