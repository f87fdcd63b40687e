//! `catoptric project` end to end: output format, exact error messages, exit code 2 and no
//! OUT.csv left behind on bad input.

use std::path::Path;
use std::process::Command;

fn catoptric(args: &[&str]) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_catoptric"))
        .args(args)
        .output()
        .expect("run catoptric");
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

fn project(dir: &Path, csv: &str, extra: &[&str]) -> (i32, String, Option<String>) {
    let input = dir.join("in.csv");
    let out = dir.join("out.csv");
    let _ = std::fs::remove_file(&out);
    std::fs::write(&input, csv).unwrap();
    let mut args = vec![
        "project",
        "--points",
        input.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ];
    args.extend_from_slice(extra);
    for (flag, default) in [("--quadric", "1,0,1"), ("--eye", "0,0,3")] {
        if !extra.contains(&flag) {
            args.extend_from_slice(&[flag, default]);
        }
    }
    let (code, _, err) = catoptric(&args);
    (code, err, std::fs::read_to_string(&out).ok())
}

#[test]
fn project_writes_one_row_per_reflection_point() {
    let dir = tempfile::tempdir().unwrap();
    let (code, err, out) = project(dir.path(), "x,y,z,label\n3,0,0,a\n0,0,-3,b\n0,0,5,c\n", &[]);
    assert_eq!(code, 0, "{err}");
    let out = out.unwrap();
    let lines: Vec<&str> = out.lines().collect();
    assert_eq!(
        lines[0],
        "point,solution,x,y,z,rx,ry,rz,residual_rad,status"
    );
    // Point 0: symmetric (|c| = |P|): R = (c + P)/|c + P|.
    let f: Vec<&str> = lines[1].split(',').collect();
    assert_eq!((f[0], f[1], f[9]), ("0", "0", "ok"));
    let r: Vec<f64> = f[5..8].iter().map(|s| s.parse().unwrap()).collect();
    let want = glam::DVec3::new(3.0, 0.0, 3.0).normalize();
    assert!((glam::DVec3::new(r[0], r[1], r[2]) - want).length() < 1e-14);
    // Point 1: behind the sphere, on the axis → degenerate with nothing visible.
    assert_eq!(lines[2], "1,,0,0,-3,,,,,degenerate");
    // Point 2: on the axis in front: the vertex, normal incidence.
    assert_eq!(lines[3], "2,0,0,0,5,0,0,1,0,degenerate");
}

#[test]
fn every_solver_and_precision_runs() {
    let dir = tempfile::tempdir().unwrap();
    for solver in ["quadric-intersection", "polynomial", "reference", "fast"] {
        for precision in ["f64", "f32"] {
            let (code, err, out) = project(
                dir.path(),
                "x,y,z\n3,1,2\n",
                &["--solver", solver, "--precision", precision],
            );
            assert_eq!(code, 0, "{solver} {precision}: {err}");
            assert!(out.unwrap().lines().nth(1).unwrap().ends_with(",ok"));
        }
    }
}

#[test]
fn bad_input_exits_2_with_a_located_message_and_no_output() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("in.csv");
    let name = p.display().to_string();
    let cases = [
        ("", format!("error: {name}: the file is empty: expected a header row with the columns x,y,z")),
        ("x,y\n1,2\n", format!("error: {name}: line 1: the header has no column `z` (found: x,y); expected columns x,y,z")),
        ("x,y,z\n1,2\n", format!("error: {name}, line 2, column 3 (z): the row has 2 fields, the header needs at least 3")),
        ("x,y,z\n1,2,3\n1,two,3\n", format!("error: {name}, line 3, column 2 (y): `two` is not a number")),
        ("x,y,z\nnan,2,3\n", format!("error: {name}, line 2, column 1 (x): `nan`: coordinates must be finite")),
    ];
    for (csv, want) in cases {
        let (code, err, out) = project(dir.path(), csv, &[]);
        assert_eq!(code, 2, "{csv:?}: {err}");
        assert_eq!(err.trim_end(), want);
        assert!(out.is_none(), "OUT.csv left behind for {csv:?}");
    }
}

#[test]
fn bad_arguments_exit_2() {
    let dir = tempfile::tempdir().unwrap();
    let (code, err, out) = project(dir.path(), "x,y,z\n1,2,3\n", &["--quadric", "0,-1,0"]);
    assert_eq!(code, 2);
    assert_eq!(
        err.trim_end(),
        "error: --quadric 0,-1,0 is unbounded: give the mirror's extent with --z-range ZMIN,ZMAX"
    );
    assert!(out.is_none());
    let (code, err, _) = project(
        dir.path(),
        "x,y,z\n1,2,3\n",
        &["--quadric", "1,0,-1", "--z-range", "-1,1"],
    );
    assert_eq!(code, 2);
    assert_eq!(
        err.trim_end(),
        "error: invalid mirror: the quadric A=1, B=0, C=-1 has no real point with z in [-1, 1]"
    );
    let (code, err, _) = project(dir.path(), "x,y,z\n1,2,3\n", &["--z-range", "1,1"]);
    assert_eq!(code, 2);
    assert_eq!(
        err.trim_end(),
        "error: invalid mirror: the z range [1, 1] is empty: z_min must be below z_max"
    );
    let (code, err, _) = project(dir.path(), "x,y,z\n1,2,3\n", &["--eye", "0,0"]);
    assert_eq!(code, 2);
    assert!(
        err.contains("expected 3 comma-separated numbers, got 2 in `0,0`"),
        "{err}"
    );
    let (code, err, _) = project(dir.path(), "x,y,z\n1,2,3\n", &["--solver", "magic"]);
    assert_eq!(code, 2);
    assert!(err.contains("invalid value 'magic' for '--solver"), "{err}");
}

#[test]
fn bench_solvers_json_has_the_documented_fields() {
    let (code, out, err) = catoptric(&[
        "bench",
        "solvers",
        "--json",
        "--points",
        "300",
        "--repeats",
        "3",
        "--only",
        "fast sphere convex f64",
    ]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    let rows = v.as_array().unwrap();
    assert!(!rows.is_empty());
    for r in rows {
        for k in [
            "solver",
            "mirror",
            "precision",
            "threads",
            "points_per_s_median",
        ] {
            assert!(r.get(k).is_some(), "missing {k} in {r}");
        }
        assert!(r["points_per_s_median"].as_f64().unwrap() > 0.0);
    }
}

#[test]
fn check_prints_the_summary_or_the_located_error() {
    let (code, out, _) = catoptric(&["check", "scenes/toy_room.toml"]);
    assert_eq!(code, 0);
    assert!(out.contains("scene       toy_room"), "{out}");
    assert!(
        out.contains("effects     textures, lighting, animation, camera motion"),
        "{out}"
    );
    let (code, out, _) = catoptric(&["check", "scenes/toy_room.toml", "--json"]);
    assert_eq!(code, 0);
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert!(v["virtual_vertices"].as_u64().unwrap() > v["cpvv_vertices"].as_u64().unwrap());
    let dir = tempfile::tempdir().unwrap();
    let bad = dir.path().join("bad.toml");
    std::fs::write(&bad, "[camera]\neye = [1.0, 2.0]\n").unwrap();
    let (code, _, err) = catoptric(&["check", bad.to_str().unwrap()]);
    assert_eq!(code, 2);
    assert_eq!(
        err.trim(),
        format!(
            "error: {}:2:7: camera.eye: invalid length 2, expected an array of length 3",
            bad.display()
        )
    );
}

#[test]
fn report_with_a_bad_mitsuba_directory_exits_2_before_measuring() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let report_with = |mitsuba: &Path| {
        catoptric(&[
            "report",
            "--out",
            out.to_str().unwrap(),
            "--mitsuba",
            mitsuba.to_str().unwrap(),
        ])
    };
    let missing = dir.path().join("nothing");
    let (code, _, err) = report_with(&missing);
    assert_eq!(code, 2);
    assert_eq!(
        err.trim(),
        format!(
            "error: {}: not found (run scripts/mitsuba_check.py first, see README)",
            missing.join("summary.json").display()
        )
    );
    let bad = dir.path().join("bad");
    std::fs::create_dir_all(&bad).unwrap();
    std::fs::write(bad.join("summary.json"), "{\"mirror\":\n 3,,}").unwrap();
    let (code, _, err) = report_with(&bad);
    assert_eq!(code, 2);
    assert!(
        err.contains("summary.json:2:4: not a Mitsuba check summary"),
        "{err}"
    );
    std::fs::write(bad.join("summary.json"), "{\"mirror\": 3}").unwrap();
    let (code, _, err) = report_with(&bad);
    assert_eq!(code, 2);
    assert!(
        err.contains("summary.json: field `mirror` is missing or not a string"),
        "{err}"
    );
    // Nothing was measured or written.
    assert!(!out.exists());
}

/// `render --outputs rgb` (the real-time pass) writes the colour image and the frame's
/// metadata only; the default writes every output. The frame's timings name its sub-stages.
#[test]
fn render_outputs_rgb_writes_only_the_colour_image() {
    let dir = tempfile::tempdir().unwrap();
    let out = |name: &str| dir.path().join(name);
    for (outputs, name) in [("rgb", "rgb"), ("all", "all")] {
        let target = out(name);
        let (code, _, err) = catoptric(&[
            "render",
            "scenes/toy_room.toml",
            "--frames",
            "0",
            "--outputs",
            outputs,
            "--out",
            target.to_str().unwrap(),
        ]);
        assert_eq!(code, 0, "{err}");
        let frame = target.join("forward/frame_0000");
        let mut files: Vec<String> = std::fs::read_dir(&frame)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        files.sort();
        if outputs == "rgb" {
            assert_eq!(files, ["frame.json", "rgb.exr", "rgb.png"]);
        } else {
            for f in [
                "mirror_mask.png",
                "source_point.exr",
                "reflection_point.exr",
            ] {
                assert!(files.iter().any(|x| x == f), "{files:?}");
            }
        }
        let meta: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(frame.join("frame.json")).unwrap())
                .unwrap();
        assert_eq!(meta["outputs"], outputs);
        for stage in [
            "project",
            "raster",
            "direct_visibility",
            "mirror_probe",
            "shade",
        ] {
            assert!(meta["timings_s"][stage].as_f64().unwrap() >= 0.0, "{stage}");
        }
    }
}

/// Every file under `dir` with its contents, for before/after comparisons.
fn snapshot(dir: &Path) -> Vec<(std::path::PathBuf, Vec<u8>)> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p.clone());
                out.push((p, Vec::new()));
            } else {
                out.push((p.clone(), std::fs::read(&p).unwrap()));
            }
        }
    }
    out.sort();
    out
}

/// Bad input, round two: counts and levels at their type limits, conflicting flags, an output
/// that is the input, a merge with nothing to merge, two reports of one name. Each exits 2 with
/// its message and changes no file that existed before it.
#[test]
fn bad_input_round_two_exits_2_and_changes_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let scene = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/hard/grazing.toml");
    let scene = scene.to_str().unwrap();
    std::fs::write(d.join("in.csv"), "x,y,z\n3,0,0\n").unwrap();
    std::fs::create_dir(d.join("sweep")).unwrap();
    std::fs::write(d.join("sweep/sweep.csv"), "a complete sweep\n").unwrap();
    std::fs::write(d.join("sweep/sweep.shard-0-of-2.csv"), "config\n").unwrap();
    std::fs::write(d.join("file"), "not a folder").unwrap();
    let p = |name: &str| d.join(name).to_str().unwrap().to_string();
    let (csv, sweep, file, out) = (p("in.csv"), p("sweep"), p("file"), p("o.csv"));
    let cases: Vec<(Vec<&str>, &str)> = vec![
        (
            vec!["report", scene, "--spp", "0"],
            "invalid value '0' for '--spp <SPP>'",
        ),
        (
            vec!["report", scene, "--levels", "4294967295"],
            "4294967295 is not in 1..=4096",
        ),
        (vec!["report", scene, "--out", &file], "is not a directory"),
        (
            vec!["report", scene, scene, "--out", &sweep],
            "are both named \"grazing\"",
        ),
        (
            vec!["sweep", scene, "--tessellation", "4294967295"],
            "4294967295 is not in 1..=4096",
        ),
        (
            vec!["sweep", scene, "--merge", "--shard", "0/2"],
            "'--merge' cannot be used with '--shard <SHARD>'",
        ),
        (
            vec!["sweep", scene, "--merge", "--out", &sweep],
            "cannot merge: shards 1/2 are missing",
        ),
        (
            vec![
                "render",
                scene,
                "--method",
                "reference",
                "--solver",
                "polynomial",
            ],
            "--solver applies to --method forward only",
        ),
        (
            vec!["render", scene, "--method", "reference", "--cpvv", "on"],
            "--cpvv applies to --method forward only",
        ),
        (
            vec!["render", scene, "--spp", "4"],
            "--spp applies to --method reference only",
        ),
        (
            vec!["render", scene, "--frames", "4294967295"],
            "expected N or A..B with A < B",
        ),
        (
            vec!["bench", "reference", "--repeats", "0"],
            "invalid value '0' for '--repeats <REPEATS>'",
        ),
        (
            vec!["report", scene, "--targets", "0.5,0.001"],
            "invalid value '0.001' for '--targets <TARGETS>': must be between 0.01 and 100 (px), got 0.001",
        ),
        (
            vec!["sweep", scene, "--targets", "nan"],
            "invalid value 'nan' for '--targets <TARGETS>': must be between 0.01 and 100 (px), got nan",
        ),
        (
            vec!["bench", "solvers", "--points", "0"],
            "invalid value '0' for '--points <POINTS>'",
        ),
        (
            vec!["export", "mitsuba", scene, "--out", &sweep, "--spp", "0"],
            "invalid value '0' for '--spp <SPP>'",
        ),
        (
            vec![
                "project",
                "--quadric",
                "0,0,0",
                "--z-range",
                "-1,1",
                "--eye",
                "0,0,3",
                "--points",
                &csv,
                "--out",
                &out,
            ],
            "x² + y² = 0: the z axis, a line, not a mirror surface",
        ),
        (
            vec![
                "project",
                "--quadric",
                "1,0,1",
                "--eye",
                "0,0,0.2",
                "--points",
                &csv,
                "--out",
                &out,
            ],
            "sees no part of the mirror's reflective face",
        ),
        (
            vec![
                "project",
                "--quadric",
                "1,0,1",
                "--eye",
                "0,0,3",
                "--points",
                &csv,
                "--out",
                &csv,
            ],
            "is the input --points file",
        ),
    ];
    for (args, message) in cases {
        let before = snapshot(d);
        let (code, _, err) = catoptric(&args);
        assert_eq!(code, 2, "{args:?}: {err}");
        assert!(err.contains(message), "{args:?}: {err}");
        assert_eq!(snapshot(d), before, "{args:?} changed the folder");
    }
    // Merging no shards at all is refused too (it truncated sweep.csv).
    std::fs::remove_file(d.join("sweep/sweep.shard-0-of-2.csv")).unwrap();
    let (code, _, err) = catoptric(&["sweep", scene, "--merge", "--out", &sweep]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("cannot merge: no shard files"), "{err}");
    assert_eq!(
        std::fs::read_to_string(d.join("sweep/sweep.csv")).unwrap(),
        "a complete sweep\n"
    );
}

/// A sweep refuses, before measuring or writing anything, a configuration the vertex cap
/// refuses and a resume whose configurations are not those of the rows already written.
#[test]
fn a_sweep_validates_every_configuration_before_it_writes() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let text = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/hard/grazing.toml"),
    )
    .unwrap()
    .replace("[expect]", "[tessellation]\nvertex_cap = 5000\n\n[expect]");
    let scene = d.join("capped.toml");
    std::fs::write(&scene, text).unwrap();
    let (scene, out) = (scene.to_str().unwrap(), d.join("sweep"));
    let out = out.to_str().unwrap();
    let run = |levels: &str, resume: bool| {
        let mut args = vec![
            "sweep",
            scene,
            "--tessellation",
            levels,
            "--repeats",
            "1",
            "--out",
            out,
        ];
        if resume {
            args.push("--resume");
        }
        catoptric(&args)
    };
    let (code, _, err) = run("2", false);
    assert_eq!(code, 0, "{err}");
    let csv = std::path::Path::new(out).join("sweep.csv");
    let complete = std::fs::read_to_string(&csv).unwrap();
    // Level 512 is far above the cap: refused up front, sweep.csv untouched.
    let (code, _, err) = run("2,512", false);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("above tessellation.vertex_cap = 5000"),
        "{err}"
    );
    assert_eq!(std::fs::read_to_string(&csv).unwrap(), complete);
    // Resuming with another level list: row 0 was level 2, now level 4.
    let (code, _, err) = run("4", true);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("belongs to sweep definition"), "{err}");
    assert_eq!(std::fs::read_to_string(&csv).unwrap(), complete);
    // Shards of two different sweeps are not merged.
    let split = d.join("split");
    let split = split.to_str().unwrap();
    for (shard, levels) in [("0/2", "2,3"), ("1/2", "2,4")] {
        let (code, _, err) = catoptric(&[
            "sweep",
            scene,
            "--tessellation",
            levels,
            "--repeats",
            "1",
            "--shard",
            shard,
            "--out",
            split,
        ]);
        assert_eq!(code, 0, "{err}");
    }
    let (code, _, err) = catoptric(&["sweep", scene, "--merge", "--out", split]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("shards of different sweeps"), "{err}");
    assert!(!std::path::Path::new(split).join("sweep.csv").exists());
    // A failed first run leaves no folder behind.
    let fresh = d.join("fresh");
    let (code, _, _) = catoptric(&[
        "sweep",
        scene,
        "--tessellation",
        "512",
        "--out",
        fresh.to_str().unwrap(),
    ]);
    assert_eq!(code, 2);
    assert!(!fresh.exists());
}

/// Scene warnings (an unreadable `mtllib`) are printed by every command that loads the scene,
/// not by `check` alone.
#[test]
fn scene_warnings_are_printed_by_render_too() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    std::fs::write(
        d.join("m.obj"),
        "mtllib nope.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n",
    )
    .unwrap();
    std::fs::write(
        d.join("s.toml"),
        "[camera]\neye = [3.0, 0.0, 1.0]\ntarget = [0.0, 0.0, 0.0]\nfov_y_deg = 40.0\nresolution = [32, 24]\n\n[mirror]\nshape = \"sphere\"\nradius = 1.0\n\n[[objects]]\nkind = \"mesh\"\npath = \"m.obj\"\n",
    )
    .unwrap();
    let scene = d.join("s.toml");
    let out = d.join("out");
    for args in [
        vec!["check", scene.to_str().unwrap()],
        vec![
            "render",
            scene.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ],
    ] {
        let (code, stdout, err) = catoptric(&args);
        assert_eq!(code, 0, "{args:?}: {err}");
        assert!(
            format!("{stdout}{err}").contains("its material library could not be read"),
            "{args:?}: {stdout}{err}"
        );
    }
}

/// A shard that stopped early (its task killed after some configurations) is not merged: the
/// merge names it, exits 2 and writes no sweep.csv; `--shard I/N --resume` completes it, and then
/// the merge gives the rows of the same sweep run in one process.
#[test]
fn a_merge_refuses_an_incomplete_shard_until_it_is_resumed() {
    let dir = tempfile::tempdir().unwrap();
    let scene = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/hard/on_axis.toml");
    let scene = scene.to_str().unwrap();
    let split = dir.path().join("split");
    let split = split.to_str().unwrap();
    let shard = |i: &str, resume: bool| {
        let mut args = vec![
            "sweep",
            scene,
            "--tessellation",
            "2,3,4",
            "--repeats",
            "1",
            "--shard",
            i,
            "--out",
            split,
        ];
        if resume {
            args.push("--resume");
        }
        let (code, _, err) = catoptric(&args);
        assert_eq!(code, 0, "{err}");
    };
    shard("0/2", false);
    shard("1/2", false);
    // Shard 0/2 has configurations 0 and 2; drop its last row, as if its task had been killed.
    let file = Path::new(split).join("sweep.shard-0-of-2.csv");
    let text = std::fs::read_to_string(&file).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines.len(), 3, "{text}");
    std::fs::write(&file, format!("{}\n{}\n", lines[0], lines[1])).unwrap();
    let (code, _, err) = catoptric(&["sweep", scene, "--merge", "--out", split]);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("shards 0/2 (1 of 2 configurations) are incomplete"),
        "{err}"
    );
    assert!(!Path::new(split).join("sweep.csv").exists());
    shard("0/2", true);
    let (code, _, err) = catoptric(&["sweep", scene, "--merge", "--out", split]);
    assert_eq!(code, 0, "{err}");
    let merged = std::fs::read_to_string(Path::new(split).join("sweep.csv")).unwrap();
    assert_eq!(merged.lines().count(), 4, "{merged}");
}

/// `sweep --slurm` checks the sweep before it writes the job: more tasks than configurations
/// are refused (exit 2, no job folder); a valid one writes the array, merge and submit scripts.
#[test]
fn sweep_slurm_writes_a_job_only_for_a_valid_sweep() {
    let dir = tempfile::tempdir().unwrap();
    let scene = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/hard/on_axis.toml");
    let scene = scene.to_str().unwrap();
    let job = dir.path().join("job");
    let out = dir.path().join("out");
    let run = |tasks: &str| {
        catoptric(&[
            "sweep",
            scene,
            "--tessellation",
            "2,3,4",
            "--out",
            out.to_str().unwrap(),
            "--slurm",
            job.to_str().unwrap(),
            "--tasks",
            tasks,
        ])
    };
    let (code, _, err) = run("4");
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("--tasks 4: the sweep has 3 configurations; give at most 3 tasks"),
        "{err}"
    );
    assert!(!job.exists());
    let (code, stdout, err) = run("3");
    assert_eq!(code, 0, "{err}");
    assert!(stdout.contains("submit.sh"), "{stdout}");
    let array = std::fs::read_to_string(job.join("sweep.sbatch")).unwrap();
    assert!(array.contains("#SBATCH --array=0-2\n"), "{array}");
    assert!(array.contains("--shard \"${SLURM_ARRAY_TASK_ID}/3\" --resume"));
    assert!(job.join("merge.sbatch").is_file() && job.join("README.md").is_file());
    assert!(!out.exists(), "writing the job ran nothing");
    // Without --tasks, a sweep of fewer than four configurations gets one task each (it was
    // refused: "--tasks 4: the sweep has 2 configurations").
    let small = dir.path().join("small");
    let (code, _, err) = catoptric(&[
        "sweep",
        scene,
        "--tessellation",
        "2,3",
        "--out",
        out.to_str().unwrap(),
        "--slurm",
        small.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    let array = std::fs::read_to_string(small.join("sweep.sbatch")).unwrap();
    assert!(array.contains("#SBATCH --array=0-1\n"), "{array}");
}

/// Without `XDG_RUNTIME_DIR` (Slurm, cron, CI runners, plain ssh shells) nothing but catoptric's
/// own lines reaches the standard error stream — Mesa's Vulkan drivers printed `error:
/// XDG_RUNTIME_DIR is invalid or not set in the environment.` twice — and `bench solvers` with
/// no GPU row asked for does not probe the GPU (it said "no GPU rows").
#[test]
fn no_driver_words_reach_the_terminal() {
    let run = |args: &[&str]| {
        let out = Command::new(env!("CARGO_BIN_EXE_catoptric"))
            .args(args)
            .env_remove("XDG_RUNTIME_DIR")
            .output()
            .expect("run catoptric");
        assert!(out.status.success(), "{args:?}");
        String::from_utf8_lossy(&out.stderr).into_owned()
    };
    let scene = concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/toy_room.toml");
    let forward = run(&[
        "bench",
        "forward",
        scene,
        "--width",
        "64",
        "--height",
        "48",
        "--vertices",
        "300",
        "--frames",
        "1",
    ]);
    // catoptric's own lines start with the command's name (its progress bar aside); none is
    // the driver's `error: …`.
    assert!(!forward.contains("XDG_RUNTIME_DIR"), "{forward}");
    assert!(
        !forward.lines().any(|l| l.starts_with("error:")),
        "{forward}"
    );
    let solvers = run(&[
        "bench",
        "solvers",
        "--points",
        "100",
        "--repeats",
        "1",
        "--only",
        "fast f64",
    ]);
    assert!(!solvers.contains("GPU"), "{solvers}");
}

/// A report folder is one run's: while another run holds it (its lock names a running process)
/// a second `report` into it exits 1 naming that process and changes no file there; a lock left
/// by a process that has ended is taken over. (Two reports into one folder both exited 0, the
/// folder holding whichever wrote each file last.)
#[test]
fn a_report_folder_is_written_by_one_run_at_a_time() {
    let dir = tempfile::tempdir().unwrap();
    let scene = concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/hard/close_camera.toml");
    let folder = dir.path().join("close_camera");
    std::fs::create_dir_all(&folder).unwrap();
    let lock = folder.join(".catoptric.lock");
    let mine = std::process::id();
    std::fs::write(&lock, format!("{mine}\n")).unwrap();
    std::fs::write(folder.join("index.html"), "earlier run").unwrap();
    let out = dir.path().to_str().unwrap();
    let args = [
        "report",
        scene,
        "--out",
        out,
        "--repeats",
        "1",
        "--levels",
        "2",
        "--targets",
        "0.5",
        "--path-frames",
        "1",
        "--cpvv-frames",
        "1",
        "--spp",
        "1",
        "--device",
        "cpu",
    ];
    let (code, _, err) = catoptric(&args);
    assert_eq!(code, 1, "{err}");
    assert!(
        err.contains(&format!(
            "is being written by another catoptric run (process {mine})"
        )),
        "{err}"
    );
    assert_eq!(
        std::fs::read_to_string(folder.join("index.html")).unwrap(),
        "earlier run"
    );
    // A process that has ended.
    let mut child = Command::new("true").spawn().unwrap();
    let gone = child.id();
    child.wait().unwrap();
    std::fs::write(&lock, format!("{gone}\n")).unwrap();
    let (code, _, err) = catoptric(&args);
    assert_eq!(code, 0, "{err}");
    assert_ne!(
        std::fs::read_to_string(folder.join("index.html")).unwrap(),
        "earlier run"
    );
    assert!(!lock.exists(), "the run removed its lock");
}
