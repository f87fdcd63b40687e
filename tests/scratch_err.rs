use catoptric::forward::{ForwardParams, ForwardRenderer};
use catoptric::reference::{render_reference, TraceParams};
use catoptric::scene::Scene;
use std::path::Path;
#[test]
fn error_rule() {
    let name = std::env::var("SCENE").unwrap_or("toy_room.toml".into());
    let base = std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes").join(&name)).unwrap();
    let variants: Vec<String> = std::env::var("VARIANTS").unwrap_or("rule = \"error\"\ntarget_px = 0.25;rule = \"error\"\ntarget_px = 0.15".into()).split(';').map(|s| s.to_string()).collect();
    for v in variants {
        let mut text = base.clone();
        for line in v.lines() {
            let k = line.split('=').next().unwrap().trim();
            let re: Vec<&str> = text.lines().filter(|l| l.starts_with(&format!("{k} ="))).collect();
            if let Some(old) = re.first() { text = text.replace(old, line); } else { text = text.replace("[tessellation]\n", &format!("[tessellation]\n{line}\n")); }
        }
        let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes").join(name.replace(".toml", "_tmp.toml"));
        std::fs::write(&p, text).unwrap();
        let s = Scene::load(&p);
        std::fs::remove_file(&p).unwrap();
        let s = s.unwrap();
        let t = std::time::Instant::now();
        let mut r = ForwardRenderer::new(&s, ForwardParams::default()).unwrap();
        let build = t.elapsed().as_secs_f64();
        let f = r.render(0);
        let reference = render_reference(&s, 0, &TraceParams::default());
        let cam = s.camera_at(0);
        let (c, _) = catoptric::compare::compare_frames(&s.mirror, &cam, &f, &reference);
        eprintln!("{}: build {:.2}s vertices {:?} refine {:?} p95 {:.3} max {:.2} cracks {:.3}% spurious {} colour {:.2}% ref {:.1}ms fwd {:.1}ms update {:.1}ms", v.replace('\n', " "), build, f.counters.get("vertices"), r.refinement, c.displacement_px.p95, c.displacement_px.max, 100.0*c.crack_fraction, c.spurious, 100.0*c.colour_agree_fraction, 1e3*reference.timings["trace"], 1e3*f.timings["total"], 1e3*f.timings["reflection_update"]);
    }
}
