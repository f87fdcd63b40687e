//! Every scene validation error class, with its exact located message.

mod common;
use catoptric::scene::Scene;
use std::path::Path;

const BASE: &str = r#"[camera]
eye = [3.0, 0.0, 1.0]
target = [0.0, 0.0, 0.0]
fov_y_deg = 40.0
resolution = [64, 48]

[mirror]
shape = "sphere"
radius = 1.0

[[objects]]
kind = "quad"
size = [2.0, 2.0]
position = [0.0, 0.0, -1.5]
"#;

/// The message of loading `text` as `scenes/test.toml` (assets resolve in `scenes/`).
fn error_of(text: &str) -> String {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/test.toml");
    match Scene::from_str(text, &path) {
        Ok(_) => panic!("accepted:\n{text}"),
        Err(e) => e
            .to_string()
            .replace(&format!("{}/", env!("CARGO_MANIFEST_DIR")), ""),
    }
}

fn with(old: &str, new: &str) -> String {
    assert!(BASE.contains(old), "{old}");
    BASE.replacen(old, new, 1)
}

fn object(extra: &str) -> String {
    format!("{BASE}\n[[objects]]\n{extra}\n")
}

#[test]
fn the_base_scene_is_valid() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/test.toml");
    Scene::from_str(BASE, &path).unwrap();
}

/// (class, scene text, expected message)
fn cases() -> Vec<(&'static str, String, &'static str)> {
    vec![
        ("toml syntax", with("fov_y_deg = 40.0", "fov_y_deg = = 40.0"), "scenes/test.toml:4:13: invalid string\nexpected `\"`, `'`"),
        ("unknown key", with("fov_y_deg = 40.0", "fov_y_deg = 40.0\nfov = 3"), "scenes/test.toml:5:1: camera.fov: unknown field `fov`, expected one of `eye`, `target`, `up`, `fov_y_deg`, `resolution`, `orbit`, `keyframes`"),
        ("missing key", with("fov_y_deg = 40.0\n", ""), "scenes/test.toml:1:1: camera: missing field `fov_y_deg`"),
        ("wrong type", with("fov_y_deg = 40.0", "fov_y_deg = \"wide\""), "scenes/test.toml:4:13: camera.fov_y_deg: invalid type: string \"wide\", expected f64"),
        ("wrong array length", with("eye = [3.0, 0.0, 1.0]", "eye = [3.0, 0.0]"), "scenes/test.toml:2:7: camera.eye: invalid length 2, expected an array of length 3"),
        ("non-finite number", with("fov_y_deg = 40.0", "fov_y_deg = nan"), "scenes/test.toml:4:1: camera.fov_y_deg: must be a finite number, got NaN"),
        ("zero field of view", with("fov_y_deg = 40.0", "fov_y_deg = 0.0"), "scenes/test.toml:4:1: camera.fov_y_deg: must be between 0 and 180 degrees (exclusive), got 0"),
        ("zero resolution", with("resolution = [64, 48]", "resolution = [0, 48]"), "scenes/test.toml:5:1: camera.resolution: must be at least 1 × 1 pixels, got 0 × 48"),
        ("absurd resolution", with("resolution = [64, 48]", "resolution = [100000, 100000]"), "scenes/test.toml:5:1: camera.resolution: 100000 × 100000 = 10000000000 pixels (≈ 1211 GiB of frame and visibility buffers) exceeds the limit of 67108864 pixels: lower camera.resolution"),
        ("target equals eye", with("target = [0.0, 0.0, 0.0]", "target = [3.0, 0.0, 1.0]"), "scenes/test.toml:3:1: camera.target: must differ from camera.eye"),
        ("up parallel to view", with("fov_y_deg = 40.0", "fov_y_deg = 40.0\nup = [-3.0, 0.0, -1.0]"), "scenes/test.toml:5:1: camera.up: is parallel to the viewing direction"),
        ("negative radius", with("radius = 1.0", "radius = -1.0"), "scenes/test.toml:9:1: mirror.radius: must be positive, got -1"),
        ("unknown mirror shape", with("shape = \"sphere\"", "shape = \"torus\""), "scenes/test.toml:8:1: mirror.shape: unknown mirror shape \"torus\" (expected sphere, ellipsoid, paraboloid, hyperboloid or raw)"),
        ("missing mirror parameter", with("radius = 1.0", "along = 1.0"), "scenes/test.toml:8:1: mirror.shape: shape \"sphere\" needs `radius`"),
        ("parameter of another shape", with("radius = 1.0", "radius = 1.0\nfocal_length = 2.0"), "scenes/test.toml:10:1: mirror.focal_length: is not a parameter of shape \"sphere\" (it takes radius)"),
        ("degenerate mirror", with("shape = \"sphere\"\nradius = 1.0", "shape = \"raw\"\ncoefficients = [1.0, 0.0, -1.0]\nz_range = [-1.0, 1.0]"), "scenes/test.toml:8:1: mirror.shape: the quadric A=1, B=0, C=-1 has no real point with z in [-1, 1]"),
        ("empty extent", with("radius = 1.0", "radius = 1.0\nz_range = [0.5, 0.2]"), "scenes/test.toml:10:1: mirror.z_range: the z range [0.5, 0.2] is empty: z_min must be below z_max"),
        ("bad face", with("radius = 1.0", "radius = 1.0\nface = \"inside\""), "scenes/test.toml:10:1: mirror.face: must be \"positive\" or \"negative\", got \"inside\""),
        ("camera inside the mirror", with("eye = [3.0, 0.0, 1.0]", "eye = [0.2, 0.0, 0.1]"), "scenes/test.toml:2:1: camera.eye: at frame 0 the camera (0.2000, 0.0000, 0.1000) sees no part of the mirror's reflective (positive) face: it is inside the mirror, behind its reflective face, or the mirror hides that face from it"),
        ("camera on the wrong face", with("radius = 1.0", "radius = 1.0\nface = \"negative\""), "scenes/test.toml:2:1: camera.eye: at frame 0 the camera (3.0000, 0.0000, 1.0000) sees no part of the mirror's reflective (negative) face: it is inside the mirror, behind its reflective face, or the mirror hides that face from it"),
        ("unknown object kind", object("kind = \"torus\""), "scenes/test.toml:17:1: objects[1].kind: unknown object kind \"torus\" (expected quad, box, sphere, cylinder, disc or mesh)"),
        ("object missing size", object("kind = \"box\""), "scenes/test.toml:17:1: objects[1].kind: kind \"box\" needs `size`"),
        ("size of wrong length", object("kind = \"box\"\nsize = [1.0, 2.0]"), "scenes/test.toml:18:1: objects[1].size: needs 3 numbers for kind \"box\", got 2"),
        ("zero-size primitive", object("kind = \"sphere\"\nradius = 0.0"), "scenes/test.toml:18:1: objects[1].radius: must be positive, got 0"),
        ("missing texture file", object("kind = \"quad\"\nsize = [1.0, 1.0]\ntexture = \"assets/nope.png\""), "scenes/test.toml:19:1: objects[1].texture: file not found: scenes/assets/nope.png"),
        ("unreadable image", object("kind = \"quad\"\nsize = [1.0, 1.0]\ntexture = \"assets/top.mtl\""), "scenes/test.toml:19:1: objects[1].texture: scenes/assets/top.mtl: cannot decode image: The file extension `.\"mtl\"` was not recognized as an image format"),
        ("missing OBJ", object("kind = \"mesh\"\npath = \"assets/nope.obj\""), "scenes/test.toml:18:1: objects[1].path: cannot read scenes/assets/nope.obj: No such file or directory (os error 2)"),
        ("negative colour", object("kind = \"disc\"\nradius = 1.0\ncolor = [0.5, -0.1, 0.2]"), "scenes/test.toml:19:1: objects[1].color: colour components must be ≥ 0"),
        ("texture and checker", object("kind = \"disc\"\nradius = 1.0\ntexture = \"assets/wood.png\"\nchecker = { colors = [[0.0, 0.0, 0.0], [1.0, 1.0, 1.0]], cells = 2 }"), "scenes/test.toml:20:1: objects[1].checker: give either `texture` or `checker`, not both"),
        ("zero frames", format!("frames = 0\n{BASE}"), "scenes/test.toml:1:1: frames: must be between 1 and 100000, got 0"),
        ("unknown light kind", format!("{BASE}\n[[lights]]\nkind = \"spot\"\nintensity = 1.0\n"), "scenes/test.toml:17:1: lights[0].kind: unknown light kind \"spot\" (expected point or directional)"),
        ("point light without position", format!("{BASE}\n[[lights]]\nkind = \"point\"\nintensity = 1.0\n"), "scenes/test.toml:17:1: lights[0].kind: a point light needs `position`"),
        ("zero-length direction", format!("{BASE}\n[[lights]]\nkind = \"directional\"\ndirection = [0.0, 0.0, 0.0]\nintensity = 1.0\n"), "scenes/test.toml:18:1: lights[0].direction: must be a nonzero direction"),
        ("keyframes out of order", with("resolution = [64, 48]", "resolution = [64, 48]\nkeyframes = [{ frame = 2.0, eye = [3.0, 0.0, 1.0], target = [0.0, 0.0, 0.0] }, { frame = 1.0, eye = [3.0, 0.0, 1.0], target = [0.0, 0.0, 0.0] }]"), "scenes/test.toml:6:82: camera.keyframes[1].frame: keyframes must be in increasing frame order (1 after 2)"),
        ("orbit through the mirror", with("resolution = [64, 48]", "resolution = [64, 48]\norbit = { center = [0.0, 0.0, 0.0], radius = 0.5, height = 0.0, degrees_per_frame = 5.0 }"), "scenes/test.toml:6:1: camera.orbit: at frame 0 the camera (0.5000, 0.0000, 0.0000) sees no part of the mirror's reflective (positive) face: it is inside the mirror, behind its reflective face, or the mirror hides that face from it"),
        ("tessellation max below base", format!("{BASE}\n[tessellation]\nbase_level = 8\nmax_level = 4\n"), "scenes/test.toml:18:1: tessellation.max_level: must be ≥ base_level (8), got 4"),
        ("cpvv refresh zero", format!("{BASE}\n[cpvv]\nrefresh_every = 0\n"), "scenes/test.toml:17:1: cpvv.refresh_every: must be at least 1"),
        ("unknown expect bound", format!("{BASE}\n[expect]\npsnr = 30.0\n"), "scenes/test.toml:17:1: expect.psnr: unknown field `psnr`, expected one of `displacement_px_p95_max`, `displacement_px_max`, `crack_fraction_max`, `object_mismatch_fraction_max`, `psnr_db_min`, `vertex_error_px_max`"),
        ("too many particles", format!("{BASE}\n[particles]\nposition = [0.0, 0.0, 2.0]\ndirection = [0.0, 0.0, 1.0]\nspread_deg = 10.0\nspeed = 0.1\nrate_per_frame = 100000.0\nlifetime_frames = 100.0\nsize = 0.1\ncolor = [1.0, 1.0, 1.0]\nseed = 1\n"), "scenes/test.toml:21:1: particles.rate_per_frame: rate × lifetime = 10000000 live particles exceeds the limit of 1000000"),
        // Found by the fuzzer: an f32 BVH cannot hold a sphere of radius 1e308.
        ("coordinate beyond the f32 range", object("kind = \"sphere\"\nradius = 1e308"), "scenes/test.toml:18:1: objects[1].radius: 1e308 is beyond ±1e6, the largest coordinate or length a scene may use"),
        ("name with a separator", format!("name = \"../escaped\"\n{BASE}"), "scenes/test.toml:1:1: name: must be a plain file name (no /, \\, :, control characters, `.` or `..`): it names the output folder, got \"../escaped\""),
        ("absolute name", format!("name = \"/tmp/x\"\n{BASE}"), "scenes/test.toml:1:1: name: must be a plain file name (no /, \\, :, control characters, `.` or `..`): it names the output folder, got \"/tmp/x\""),
        ("line as a mirror", with("shape = \"sphere\"\nradius = 1.0", "shape = \"raw\"\ncoefficients = [0.0, 0.0, 0.0]\nz_range = [-1.0, 1.0]"), "scenes/test.toml:8:1: mirror.shape: the quadric A=0, B=0, C=0 is x² + y² = 0: the z axis, a line, not a mirror surface"),
        ("tessellation level at the u32 maximum", format!("{BASE}\n[tessellation]\nbase_level = 4294967295\nmax_level = 4294967295\n"), "scenes/test.toml:17:1: tessellation.base_level: must be at most 4096, got 4294967295"),
        ("vertex cap without bound", format!("{BASE}\n[tessellation]\nvertex_cap = 9223372036854775807\n"), "scenes/test.toml:17:1: tessellation.vertex_cap: must be between 1 and 16000000, got 9223372036854775807"),
        ("subnormal radius", with("radius = 1.0", "radius = 1e-320"), "scenes/test.toml:9:1: mirror.radius: 1e-320 is below 1e-6, the smallest length or rate a scene may use"),
        ("missing mirror table", BASE.replace("[mirror]\nshape = \"sphere\"\nradius = 1.0\n", ""), "scenes/test.toml:1:1: missing table `mirror` (every scene needs [camera] and [mirror])"),
        ("empty texture path", object("kind = \"quad\"\nsize = [1.0, 1.0]\ntexture = \"\""), "scenes/test.toml:19:1: objects[1].texture: is empty: give the path of an image file"),
        ("directory as a texture", object("kind = \"quad\"\nsize = [1.0, 1.0]\ntexture = \"assets\""), "scenes/test.toml:19:1: objects[1].texture: scenes/assets is not a regular file"),
        ("environment with both", format!("{BASE}\n[environment]\ncolor = [0.0, 0.0, 0.0]\nmap = \"assets/sky.exr\"\n"), "scenes/test.toml:18:1: environment.map: give either `color` or `map`, not both"),
    ]
}

#[test]
fn every_error_class_has_its_located_message() {
    let mut failures = Vec::new();
    for (class, text, expected) in cases() {
        let got = error_of(&text);
        if got != expected {
            failures.push(format!("{class}:\n  got      {got}\n  expected {expected}"));
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

/// OBJ problems, located in the OBJ file (line of the face) and the scene key that loads it.
#[test]
fn obj_errors_name_the_obj_line_and_the_scene_key() {
    let dir = tempfile::tempdir().unwrap();
    let scene = format!("{BASE}\n[[objects]]\nkind = \"mesh\"\npath = \"m.obj\"\n");
    let cases = [
        (
            "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 7\n",
            "m.obj:4: face 1 uses vertex 7 but the file has 3",
        ),
        (
            "v 0 0 0\nv 1 0 0\nv 2 0 0\nv 0 1 0\nf 1 2 4\nf 1 2 3\n",
            "m.obj:6: face 2 has zero area",
        ),
        (
            "v 0 0 0\nv nan 0 0\nv 0 1 0\nf 1 2 3\n",
            "m.obj:4: face 1 uses vertex 2 with a non-finite coordinate",
        ),
        // Syntax errors that the OBJ parser reports without a line.
        (
            "v one 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n",
            "m.obj:1: vertex 1: \"one\" is not a number",
        ),
        (
            "v 0 0 0\nv 1 0\nv 0 1 0\nf 1 2 3\n",
            "m.obj:2: vertex 2 has 2 numbers; give 3",
        ),
        (
            "v 0 0 0\nv 1 0 0\nv 0 1 0\nvn 0 0 x\nf 1//1 2//1 3//1\n",
            "m.obj:4: normal 1: \"x\" is not a number",
        ),
    ];
    for (obj, expected) in cases {
        std::fs::write(dir.path().join("m.obj"), obj).unwrap();
        let path = dir.path().join("s.toml");
        let err = Scene::from_str(&scene, &path).unwrap_err().to_string();
        let err = err.replace(&format!("{}/", dir.path().display()), "");
        let want = format!("{expected} (referenced by objects[1].path at s.toml:18:1)");
        assert_eq!(err, want);
    }
}

/// A PNG file of `w × h` 1-bit grey texels, header only.
fn huge_png(w: u32, h: u32) -> Vec<u8> {
    common::png_header_only(w, h, 1, 0)
}

/// Assets that would fill memory or render wrong are refused from their headers and texels:
/// a small PNG of a 20000 × 20000 image (6.3 GiB while it loads, above the default budget), an
/// EXR environment map with a NaN texel.
#[test]
fn oversized_and_non_finite_images_are_refused_before_decoding() {
    let dir = tempfile::tempdir().unwrap();
    let png = dir.path().join("huge.png");
    std::fs::write(&png, huge_png(20_000, 20_000)).unwrap();
    assert!(std::fs::metadata(&png).unwrap().len() < 100);
    let exr = dir.path().join("nan.exr");
    exr::prelude::write_rgb_file(&exr, 2, 2, |x, y| {
        if (x, y) == (1, 0) {
            (f32::NAN, 0.5, 0.5)
        } else {
            (0.5, 0.5, 0.5)
        }
    })
    .unwrap();
    let load = |text: String| {
        let path = dir.path().join("s.toml");
        std::fs::write(&path, &text).unwrap();
        Scene::load(&path).map(|_| ()).unwrap_err().to_string()
    };
    let err = load(format!("{BASE}texture = \"huge.png\"\n"));
    assert!(
        err.contains("objects[0].texture:")
            && err.contains(
                "the image is 20000 × 20000 = 400000000 texels: loading it would hold about 6.33 GiB, above the memory budget of 1.00 GiB: use a smaller image, or raise the budget with --max-memory <GiB>"
            ),
        "{err}"
    );
    let err = load(format!("{BASE}\n[environment]\nmap = \"nan.exr\"\n"));
    assert!(
        err.contains("environment.map:")
            && err.contains("texel (1, 0) is [NaN, 0.5, 0.5]: texels must be finite and ≥ 0"),
        "{err}"
    );
}

/// The common size of a latitude–longitude HDR map, 8192 × 4096, loads under the default
/// budget (it was refused at 4096 × 4096 texels, each kept three times), every texel where the
/// image has it and the wrap intact; held as three f32 planes, 12 bytes a texel and a padding.
#[test]
fn an_8k_environment_map_loads_under_the_default_budget() {
    use catoptric::scene::Texture;
    let (w, h) = (8192u32, 4096u32);
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("sky8k.png");
    let code = |i: u32, j: u32| {
        [
            (i % 256) as u8,
            (j % 256) as u8,
            ((i / 256 + j / 256) % 256) as u8,
        ]
    };
    image::RgbImage::from_fn(w, h, |i, j| image::Rgb(code(i, j)))
        .save(&path)
        .unwrap();
    let t = Texture::load(&path).unwrap();
    assert_eq!((t.width, t.height), (w, h));
    let linear = |c: u8| catoptric::scene::texture::srgb_to_linear(c as f32 / 255.0);
    for (i, j) in [(0, 0), (8191, 0), (4000, 2047), (8191, 4095), (257, 3001)] {
        assert_eq!(
            t.texel(i as usize, j as usize),
            code(i, j).map(linear),
            "({i}, {j})"
        );
    }
    // Texel centres sample to themselves, across the seam too.
    let centre = |i: u32, j: u32| {
        (
            (i as f64 + 0.5) / w as f64,
            1.0 - (j as f64 + 0.5) / h as f64,
        )
    };
    let (u, v) = centre(8191, 10);
    let c = t.sample(u, v);
    let want = code(8191, 10).map(linear);
    assert!((c.x - want[0] as f64).abs() < 1e-6 && (c.z - want[2] as f64).abs() < 1e-6);
}
