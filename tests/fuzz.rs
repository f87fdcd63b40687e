//! Bounded-time fuzzers (seeded, so a failure reproduces): the scene loader (and everything a
//! loaded scene feeds: tessellation, both renderers at a tiny resolution) and the CSV reader must
//! return a value or an error on any input, never panic. `CATOPTRIC_FUZZ_SECS` sets each
//! fuzzer's time budget (default 10 s); the executions are printed.

mod common;
use catoptric::project::parse_points;
use catoptric::scene::Scene;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

fn budget() -> Duration {
    common::fuzz_budget()
}

fn seeds() -> Vec<(PathBuf, String)> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut v = Vec::new();
    for dir in ["scenes", "scenes/hard"] {
        for e in std::fs::read_dir(root.join(dir)).unwrap() {
            let p = e.unwrap().path();
            if p.extension().is_some_and(|x| x == "toml") {
                v.push((p.clone(), std::fs::read_to_string(&p).unwrap()));
            }
        }
    }
    v.sort();
    v
}

const NUMBERS: &[&str] = &[
    "0",
    "-1",
    "1e308",
    "-1e308",
    "nan",
    "inf",
    "-inf",
    "1e-320",
    "0.0",
    "-0.0",
    "3",
    "100000",
    "4294967296",
    "18446744073709551616",
    "\"x\"",
    "[]",
    "[1.0]",
    "[0.0, 0.0, 0.0]",
    "{}",
    "true",
];
const KEYS: &[&str] = &[
    "radius",
    "size",
    "eye",
    "target",
    "fov_y_deg",
    "resolution",
    "shape",
    "kind",
    "z_range",
    "face",
    "axis",
    "tessellation",
    "texture",
    "path",
    "frames",
    "orbit",
    "intensity",
    "checker",
];

/// One random mutation of a scene text.
fn mutate(text: &str, rng: &mut ChaCha8Rng) -> String {
    let mut lines: Vec<String> = text.lines().map(String::from).collect();
    for _ in 0..rng.gen_range(1..4) {
        if lines.is_empty() {
            break;
        }
        let i = rng.gen_range(0..lines.len());
        match rng.gen_range(0..8) {
            0 => {
                lines.remove(i);
            }
            1 => {
                let j = rng.gen_range(0..lines.len());
                let l = lines[j].clone();
                lines.insert(i, l);
            }
            2 => {
                // Replace a value by a hostile number or type.
                if let Some(eq) = lines[i].find('=') {
                    let v = NUMBERS[rng.gen_range(0..NUMBERS.len())];
                    lines[i] = format!("{}= {v}", &lines[i][..eq]);
                }
            }
            3 => {
                // Replace a number inside the line.
                let l = &lines[i];
                if let Some(pos) = l.find(|c: char| c.is_ascii_digit()) {
                    let v = NUMBERS[rng.gen_range(0..NUMBERS.len())];
                    lines[i] = format!("{}{}{}", &l[..pos], v, &l[pos + 1..]);
                }
            }
            4 => {
                let k = KEYS[rng.gen_range(0..KEYS.len())];
                let v = NUMBERS[rng.gen_range(0..NUMBERS.len())];
                lines.insert(i, format!("{k} = {v}"));
            }
            5 => {
                // Flip a byte to a random printable character.
                let mut b = lines[i].clone().into_bytes();
                if !b.is_empty() {
                    let k = rng.gen_range(0..b.len());
                    b[k] = rng.gen_range(32u8..127);
                }
                lines[i] = String::from_utf8_lossy(&b).into_owned();
            }
            6 => {
                let cut = rng.gen_range(0..=lines[i].len());
                let cut = (0..=cut)
                    .rev()
                    .find(|&c| lines[i].is_char_boundary(c))
                    .unwrap_or(0);
                lines[i].truncate(cut);
            }
            _ => lines.insert(i, "[[objects]]".into()),
        }
    }
    lines.join("\n")
}

#[test]
fn the_scene_loader_and_everything_after_it_never_panic() {
    let seeds = seeds();
    let mut rng = ChaCha8Rng::seed_from_u64(0xF022);
    let start = Instant::now();
    let (mut runs, mut accepted, mut rendered) = (0u64, 0u64, 0u64);
    while start.elapsed() < budget() {
        let (path, text) = &seeds[rng.gen_range(0..seeds.len())];
        let t = mutate(text, &mut rng);
        runs += 1;
        let outcome = std::panic::catch_unwind(|| {
            let Ok(mut s) = Scene::from_str(&t, path) else {
                return (false, false);
            };
            // Small enough to render every accepted variant.
            s.camera.width = 12;
            s.camera.height = 9;
            s.frames = s.frames.min(2);
            s.tessellation.vertex_cap = 200_000;
            let Ok(mut fwd) = catoptric::forward::ForwardRenderer::new(&s, Default::default())
            else {
                return (true, false);
            };
            fwd.render(0);
            catoptric::reference::render_reference(&s, 0, &Default::default());
            (true, true)
        });
        match outcome {
            Ok((a, r)) => {
                accepted += a as u64;
                rendered += r as u64;
            }
            Err(_) => panic!("panic on input (seed path {}):\n{t}", path.display()),
        }
    }
    println!("scene fuzzer: {runs} inputs in {:.1} s, {accepted} accepted, {rendered} rendered, no panic", start.elapsed().as_secs_f64());
    assert!(runs > 50);
}

#[test]
fn the_csv_reader_never_panics() {
    let mut rng = ChaCha8Rng::seed_from_u64(0xC5F);
    let start = Instant::now();
    let pieces = [
        "x", "y", "z", ",", "\n", "\r\n", "1.5", "-2", "nan", "inf", "1e999", "\"", "a", " ",
        "\u{feff}", "é", "0x1p3", "",
    ];
    let mut runs = 0u64;
    let mut ok = 0u64;
    while start.elapsed() < budget() {
        let mut text = String::new();
        if rng.gen_bool(0.5) {
            // A well-formed file, then a few byte edits below (most stay valid).
            text.push_str("x,y,z,label\n");
            for _ in 0..rng.gen_range(0..20) {
                let v: [f64; 3] = [
                    rng.gen_range(-9.0..9.0),
                    rng.gen_range(-9.0..9.0),
                    rng.gen_range(-9.0..9.0),
                ];
                text.push_str(&format!("{},{},{},p\n", v[0], v[1], v[2]));
            }
        } else if rng.gen_bool(0.7) {
            text.push_str(["x,y,z\n", "y,z,x\n", "x,y\n", "z,x,y,w\n"][rng.gen_range(0..4)]);
        }
        for _ in 0..rng.gen_range(0..40) {
            text.push_str(pieces[rng.gen_range(0..pieces.len())]);
        }
        let mut bytes = text.into_bytes();
        if rng.gen_bool(0.3) && !bytes.is_empty() {
            let k = rng.gen_range(0..bytes.len());
            bytes[k] = rng.gen();
        }
        runs += 1;
        let r = std::panic::catch_unwind(|| parse_points(&bytes[..], "in.csv").is_ok());
        match r {
            Ok(good) => ok += good as u64,
            Err(_) => panic!("panic on CSV input {:?}", String::from_utf8_lossy(&bytes)),
        }
    }
    println!(
        "CSV fuzzer: {runs} inputs in {:.1} s, {ok} accepted, no panic",
        start.elapsed().as_secs_f64()
    );
    assert!(runs > 1000);
}
