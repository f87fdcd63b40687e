//! The Rust side of `python/benches/reflect.py`: solves the points of a raw little-endian f64
//! file (x, y, z per point) seen from one eye on a unit sphere, point by point on rayon's
//! threads, and prints the median of five runs in ms: one by one through `Mirror::reflections`
//! (each answer counted and dropped, and collected into a `Vec` of answers), and through the
//! batched solvers that `catoptric.reflect` runs, into answers kept from run to run (as a
//! render loop keeps them: the Rust batch `reflect` is measured against).
//!
//!     cargo run --release -p catoptric-core --features rayon --example batch_throughput -- POINTS.bin EX EY EZ

use catoptric_core::reflect::{NotVisibleReason, Options, Reflections, Target};
use catoptric_core::Mirror;
use glam::DVec3;
use rayon::prelude::*;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    assert!(
        args.len() == 5,
        "usage: batch_throughput POINTS.bin EX EY EZ"
    );
    let bytes = std::fs::read(&args[1]).expect("readable points file");
    let xs: Vec<f64> = bytes
        .chunks_exact(8)
        .map(|b| f64::from_le_bytes(b.try_into().unwrap()))
        .collect();
    let points: Vec<DVec3> = xs
        .chunks_exact(3)
        .map(|c| DVec3::new(c[0], c[1], c[2]))
        .collect();
    let eye = DVec3::new(
        args[2].parse().unwrap(),
        args[3].parse().unwrap(),
        args[4].parse().unwrap(),
    );
    let mirror = Mirror::sphere(1.0).unwrap();
    let options = Options::default();
    let solve = |p: DVec3| mirror.reflections(eye, p, &options);
    let only = median_ms(|| {
        let n: usize = points.par_iter().map(|&p| solve(p).points().len()).sum();
        std::hint::black_box(n);
    });
    let collected = median_ms(|| {
        let found: Vec<Reflections> = points.par_iter().map(|&p| solve(p)).collect();
        std::hint::black_box(found.len());
    });
    let targets: Vec<Target> = points.iter().map(|&p| Target::from(p)).collect();
    let mut out = vec![Reflections::NotVisible(NotVisibleReason::NoConvergence); points.len()];
    let batched = median_ms(|| {
        mirror.reflections_par_into(eye, &targets, &options, &mut out);
        std::hint::black_box(&out);
    });
    println!(
        "rust {} points, {} threads: one by one (`Mirror::reflections`): solves alone median \
         {only:.1} ms, collected into a Vec {collected:.1} ms; the batched solvers \
         (`Mirror::reflections_par_into`) into kept answers {batched:.1} ms",
        points.len(),
        rayon::current_num_threads(),
    );
}

fn median_ms(mut f: impl FnMut()) -> f64 {
    let mut times: Vec<f64> = (0..5)
        .map(|_| {
            let t = std::time::Instant::now();
            f();
            t.elapsed().as_secs_f64() * 1e3
        })
        .collect();
    times.sort_by(f64::total_cmp);
    times[2]
}
