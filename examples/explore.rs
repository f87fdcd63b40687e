use catoptric::bench::{workload, MirrorCase};
use catoptric::reflect::{solve_reflection_points, Precision, Reflection, Solver};
use catoptric::Face;
fn main() {
    let n: usize = std::env::args().nth(1).and_then(|s| s.parse().ok()).unwrap_or(2000);
    for case in MirrorCase::ALL {
        for face in [Face::Positive, Face::Negative] {
            let (m, cfgs) = workload(case, face, n, 7);
            let s = m.surface::<f64>();
            let mut disagree = [0usize; 4];
            let mut counts = [0usize; 4];
            let mut maxres = [0f64; 4];
            let mut shown = 0;
            for c in &cfgs {
                let res: Vec<Reflection> = Solver::ALL.iter().map(|&sv| solve_reflection_points(sv, Precision::F64, &s, c.eye, c.target)).collect();
                let refp = res[2].points();
                for (k, r) in res.iter().enumerate() {
                    counts[k] += r.points().len();
                    for p in r.points() { maxres[k] = maxres[k].max(p.residual_rad); }
                    let same = r.points().len() == refp.len() && r.points().iter().all(|p| refp.iter().any(|q| (p.point - q.point).length() <= 1e-9 * (1.0 + q.point.length())));
                    if !same { disagree[k] += 1; if shown < 3 && k != 2 { shown += 1; println!("  {:?} eye {:?} tgt {:?}\n    {:?}: {:?}\n    ref: {:?}", Solver::ALL[k], c.eye, c.target, r.status(), r.points().iter().map(|p| p.point).collect::<Vec<_>>(), refp.iter().map(|p| p.point).collect::<Vec<_>>()); } }
                }
            }
            println!("{} {:?}: pts {:?} disagree {:?} maxres {:?}", case.name(), face, counts, disagree, maxres);
        }
    }
}
