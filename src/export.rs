//! `catoptric export mitsuba`: everything Mitsuba 3 needs to render the same view, for the
//! independent cross-check in `scripts/mitsuba_check.py`. Two views ([`View`]):
//!
//! - Objects: their real triangles (those the reference traces; curved primitives at level 32) as
//!   binary PLY with normals and uv, one file per object and material. **Unlit** (the default):
//!   surfaces are black diffuse **area emitters** whose radiance is the material's albedo
//!   (colour × texture or checker), so Mitsuba's image is exactly catoptric's unlit shading
//!   (`catoptric render --unlit`): the check compares geometry, textures, the mirror and the
//!   environment, not light transport models. The integrator is `path` with `max_depth = 2`:
//!   emission seen directly or after one mirror bounce, catoptric's single-bounce model (a
//!   reflected ray that meets the mirror again is black in both). **Lit** (`--lit`): surfaces
//!   are `twosided` `diffuse` with the albedo as reflectance and interpolated vertex normals, and
//!   the scene's lights are Mitsuba's `point` (`intensity` = catoptric's) and `directional`
//!   (`irradiance` = catoptric's intensity) emitters; the check evaluates catoptric's model
//!   ([`crate::shade`]: ambient 0.1, cosine, 1/d², shadow rays) at pixel centres with those
//!   plugins (see `surface_xml` for the factor π), since Mitsuba's path tracer has no ambient
//!   term and adds interreflection.
//!   Images are written as linear EXR; a checker becomes a `cells × cells` EXR looked up with
//!   nearest filtering (exact squares). PLY v is written as 1 − v because Mitsuba's bitmap lookup
//!   puts uv (0, 0) at the image's top-left.
//! - The mirror: Mitsuba's analytic `sphere` for a whole sphere; any other quadric (or a cut
//!   sphere) a mesh of `MIRROR_SEGMENTS × MIRROR_RINGS` quads, evenly spaced in azimuth and in
//!   arc length along the meridian, with the analytic normals as vertex normals. Its reflective
//!   face is a `conductor` with `material = none` (a perfect mirror), its other face catoptric's
//!   opaque unlit grey 0.2 (an area emitter over a black BSDF, inside a `twosided`).
//! - The environment: `constant`, or an `envmap` resampled so that Mitsuba's bilinear lookup equals
//!   ours exactly (columns mirrored, 2h + 1 rows: see the code), under a `to_world` rotation that
//!   maps Mitsuba's y-up convention (`u = atan2(x, −z)/2π`,
//!   `v = acos(y)/π`) onto catoptric's z-up one.
//! - The camera: `perspective`, `fov_axis = y` (Mitsuba's default is x), near clip 1e-4 of the
//!   scene size, a box reconstruction filter, `hdrfilm` at the scene's resolution.

use crate::files::write_atomically;
use crate::frame::write_exr;
use crate::scene::{Environment, LightKind, Material, Pattern, Scene, Shape};
use crate::tessellate::{object_triangles, RealTriangle, REFERENCE_CURVED_LEVEL};
use glam::DVec3;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// Azimuthal segments of a tessellated mirror.
pub const MIRROR_SEGMENTS: usize = 512;
/// Rings (along the meridian) of a tessellated mirror.
pub const MIRROR_RINGS: usize = 256;

/// Errors of the export.
#[derive(Debug, thiserror::Error)]
pub enum ExportError {
    #[error("cannot write {path}")]
    Io {
        path: String,
        #[source]
        source: std::io::Error,
    },
    #[error("object {object}: {what} cannot be exported to Mitsuba yet")]
    Unsupported { object: String, what: String },
}

fn io(path: &Path) -> impl FnOnce(std::io::Error) -> ExportError + '_ {
    move |e| ExportError::Io {
        path: path.display().to_string(),
        source: e,
    }
}

/// One triangle for PLY: corners, vertex normals, corner uvs.
type PlyTriangle = ([DVec3; 3], [DVec3; 3], [[f64; 2]; 3]);

/// Binary little-endian PLY of unindexed triangles with normals and uv (v flipped, see above).
fn ply(tris: &[PlyTriangle]) -> Vec<u8> {
    let mut out = format!(
        "ply\nformat binary_little_endian 1.0\ncomment catoptric export\nelement vertex {}\nproperty float x\nproperty float y\nproperty float z\nproperty float nx\nproperty float ny\nproperty float nz\nproperty float u\nproperty float v\nelement face {}\nproperty list uchar int vertex_indices\nend_header\n",
        3 * tris.len(),
        tris.len()
    )
    .into_bytes();
    for (p, n, uv) in tris {
        for k in 0..3 {
            for x in [
                p[k].x,
                p[k].y,
                p[k].z,
                n[k].x,
                n[k].y,
                n[k].z,
                uv[k][0],
                1.0 - uv[k][1],
            ] {
                out.extend_from_slice(&(x as f32).to_le_bytes());
            }
        }
    }
    for f in 0..tris.len() as i32 {
        out.push(3);
        for k in 0..3 {
            out.extend_from_slice(&(3 * f + k).to_le_bytes());
        }
    }
    out
}

/// A material's albedo as a Mitsuba spectrum or texture parameter called `name` (the emitted
/// `radiance` of the unlit view, the diffuse `reflectance` of the lit one), writing its texture.
fn albedo_xml(
    m: &Material,
    name: &str,
    dir: &Path,
    stem: &str,
    object: &str,
) -> Result<String, ExportError> {
    if m.lightmap.is_some() {
        return Err(ExportError::Unsupported {
            object: object.into(),
            what: "a lightmap".into(),
        });
    }
    let rgb = |c: DVec3| {
        format!(
            "<rgb name=\"{name}\" value=\"{:.9}, {:.9}, {:.9}\"/>",
            c.x, c.y, c.z
        )
    };
    let bitmap = |file: &str, filter: &str| {
        format!(
            "<texture type=\"bitmap\" name=\"{name}\"><string name=\"filename\" value=\"{file}\"/><boolean name=\"raw\" value=\"true\"/><string name=\"filter_type\" value=\"{filter}\"/><string name=\"wrap_mode\" value=\"repeat\"/></texture>"
        )
    };
    match &m.pattern {
        Pattern::Plain => Ok(rgb(m.color)),
        Pattern::Image(t) => {
            let file = format!("{stem}.exr");
            let px: Vec<[f32; 3]> = t
                .texels()
                .iter()
                .map(|c| {
                    [
                        c[0] * m.color.x as f32,
                        c[1] * m.color.y as f32,
                        c[2] * m.color.z as f32,
                    ]
                })
                .collect();
            let p = dir.join(&file);
            write_exr(&p, t.width, t.height, &px).map_err(io(&p))?;
            Ok(bitmap(&file, "bilinear"))
        }
        Pattern::Checker { colors, cells } => {
            let n = *cells;
            let file = format!("{stem}.exr");
            // Texel (i, row): u-cell i, v-cell n − 1 − row (row 0 at the top, v = 1).
            let px: Vec<[f32; 3]> = (0..n * n)
                .map(|k| {
                    let (i, row) = (k % n, k / n);
                    let j = n - 1 - row;
                    let c = m.color * colors[((i + j) % 2) as usize];
                    [c.x as f32, c.y as f32, c.z as f32]
                })
                .collect();
            let p = dir.join(&file);
            write_exr(&p, n, n, &px).map_err(io(&p))?;
            Ok(bitmap(&file, "nearest"))
        }
    }
}

/// The mirror as Mitsuba XML (writing its mesh when it is not a whole sphere).
fn mirror_xml(scene: &Scene, dir: &Path) -> Result<String, ExportError> {
    let m = &scene.mirror;
    let q = &m.quadric;
    // The shape's front (where its normals point) is the mirror's non-reflective side: there it
    // is catoptric's opaque unlit grey (a black diffuse BSDF under a one-sided area emitter of
    // 0.2); its back, the reflective face, is a perfect conductor (Mitsuba's `twosided` takes the
    // front BSDF first and flips the frame for the back).
    let bsdf = "<bsdf type=\"twosided\"><bsdf type=\"diffuse\"><rgb name=\"reflectance\" value=\"0, 0, 0\"/></bsdf><bsdf type=\"conductor\"><string name=\"material\" value=\"none\"/></bsdf></bsdf><emitter type=\"area\"><rgb name=\"radiance\" value=\"0.2, 0.2, 0.2\"/></emitter>";
    let whole_sphere =
        q.kind() == crate::quadric::QuadricKind::Sphere && m.extent.aperture_radius.is_none() && {
            let r = (q.c + 0.25 * q.b * q.b).sqrt();
            let zc = -0.5 * q.b;
            m.extent.z_min <= zc - r && m.extent.z_max >= zc + r
        };
    if whole_sphere {
        let r = (q.c + 0.25 * q.b * q.b).sqrt();
        let c = m
            .world_from_mirror
            .transform_point3(DVec3::new(0.0, 0.0, -0.5 * q.b));
        return Ok(format!(
            "<shape type=\"sphere\" id=\"mirror\"><point name=\"center\" x=\"{}\" y=\"{}\" z=\"{}\"/><float name=\"radius\" value=\"{r}\"/><boolean name=\"flip_normals\" value=\"{}\"/>{bsdf}</shape>",
            c.x,
            c.y,
            c.z,
            // Outward normals are the front; the reflective outside must be the back.
            m.face == crate::quadric::Face::Positive
        ));
    }
    // The meridian z ↦ ρ(z) inside the extent, resampled evenly in arc length.
    let (z0, z1) = (m.extent.z_min, m.extent.z_max);
    let ap2 = m.extent.aperture_radius.map_or(f64::INFINITY, |a| a * a);
    let fine = 1 << 14;
    let mut curve: Vec<(f64, f64)> = (0..=fine)
        .map(|i| z0 + (z1 - z0) * i as f64 / fine as f64)
        .filter_map(|z| {
            let r2 = q.radius_squared_at(z);
            (r2 >= 0.0 && r2 <= ap2).then(|| (z, r2.sqrt()))
        })
        .collect();
    if curve.len() < 2 {
        curve = vec![(z0, 0.0), (z1, 0.0)];
    }
    let mut arc = vec![0.0];
    for w in curve.windows(2) {
        let d = ((w[1].0 - w[0].0).powi(2) + (w[1].1 - w[0].1).powi(2)).sqrt();
        arc.push(arc.last().unwrap() + d);
    }
    let total = *arc.last().unwrap();
    let ring: Vec<(f64, f64)> = (0..=MIRROR_RINGS)
        .map(|k| {
            let s = total * k as f64 / MIRROR_RINGS as f64;
            let i = arc.partition_point(|&a| a < s).clamp(1, arc.len() - 1);
            let t = if arc[i] > arc[i - 1] {
                (s - arc[i - 1]) / (arc[i] - arc[i - 1])
            } else {
                0.0
            };
            let (za, ra) = curve[i - 1];
            let (zb, rb) = curve[i];
            (za + t * (zb - za), ra + t * (rb - ra))
        })
        .collect();
    let w = m.world_from_mirror;
    let point = |j: usize, k: usize| {
        let phi = std::f64::consts::TAU * j as f64 / MIRROR_SEGMENTS as f64;
        let (z, r) = ring[k];
        let local = DVec3::new(r * phi.cos(), r * phi.sin(), z);
        let n = q.normal(local);
        let n = if n.length() > 0.0 {
            n.normalize()
        } else {
            DVec3::Z
        } * -m.face.sigma(); // toward the non-reflective side: the shape's front
        (
            w.transform_point3(local),
            w.transform_vector3(n).normalize(),
        )
    };
    let mut tris = Vec::with_capacity(2 * MIRROR_SEGMENTS * MIRROR_RINGS);
    for k in 0..MIRROR_RINGS {
        for j in 0..MIRROR_SEGMENTS {
            let a = point(j, k);
            let b = point(j + 1, k);
            let c = point(j + 1, k + 1);
            let d = point(j, k + 1);
            for mut t in [[a, b, c], [a, c, d]] {
                // Wound so that the geometric normal agrees with the vertex normals (front =
                // non-reflective side).
                let g = (t[1].0 - t[0].0).cross(t[2].0 - t[0].0);
                if g.dot(t[0].1 + t[1].1 + t[2].1) < 0.0 {
                    t.swap(1, 2);
                }
                tris.push((
                    [t[0].0, t[1].0, t[2].0],
                    [t[0].1, t[1].1, t[2].1],
                    [[0.0; 2]; 3],
                ));
            }
        }
    }
    let p = dir.join("mirror.ply");
    write_atomically(&p, &ply(&tris)).map_err(io(&p))?;
    Ok(format!(
        "<shape type=\"ply\" id=\"mirror\"><string name=\"filename\" value=\"mirror.ply\"/><boolean name=\"face_normals\" value=\"false\"/>{bsdf}</shape>"
    ))
}

/// Which of catoptric's two shading models the export reproduces.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum View {
    /// `render --unlit`: albedo only, as emission (Mitsuba renders it with its path tracer).
    Unlit,
    /// The scene's lights ([`crate::shade`]): two-sided diffuse surfaces, Mitsuba's `point` and
    /// `directional` emitters; the model is evaluated through Mitsuba's scene by the check.
    Lit,
}

/// Whether a mesh's triangles enclose a volume with their own winding: `Some(1)` when they are
/// closed and consistently wound (each edge, by its ends' positions, used once each way) and
/// the signed volume `Σ p₀ · (p₁ × p₂) / 6` is positive (wound outward), `Some(−1)` when it is
/// negative; `None` for an open or inconsistently wound mesh, whose triangles are then faced
/// away from its centroid. A torus's inner side faces its centroid: only the winding says
/// which side is out.
fn mesh_winding<'t>(tris: impl Iterator<Item = &'t RealTriangle>) -> Option<f64> {
    let mut directed: std::collections::HashMap<([u64; 3], [u64; 3]), u32> = Default::default();
    let mut volume = 0.0;
    for t in tris {
        let p = t.positions;
        volume += p[0].dot(p[1].cross(p[2])) / 6.0;
        for (i, j) in [(0, 1), (1, 2), (2, 0)] {
            let key = |q: DVec3| q.to_array().map(f64::to_bits);
            *directed.entry((key(p[i]), key(p[j]))).or_default() += 1;
        }
    }
    let closed = !directed.is_empty()
        && directed
            .iter()
            .all(|(&(a, b), &n)| n == 1 && directed.get(&(b, a)) == Some(&1));
    (closed && volume != 0.0).then(|| volume.signum())
}

/// An object surface's BSDF (and emitter) for `view`; `albedo(name)` gives the albedo parameter.
///
/// Unlit: a black diffuse BSDF under an area emitter whose radiance is the albedo, with flat
/// facets (shading normals do not matter there). Lit: `twosided(diffuse(reflectance = albedo))`
/// with the PLY's vertex normals, which catoptric interpolates too. Mitsuba's diffuse BSDF
/// evaluates `ρ/π · cos θ` (the cosine included), so catoptric's `ρ · I cos θ / d²` is π times
/// Mitsuba's BSDF value times the light's `I / d²`; the check multiplies by π, so the lights are
/// written with catoptric's own intensities.
fn surface_xml(
    view: View,
    albedo: impl FnOnce(&str) -> Result<String, ExportError>,
) -> Result<String, ExportError> {
    Ok(match view {
        View::Unlit => format!(
            "<boolean name=\"face_normals\" value=\"true\"/><bsdf type=\"diffuse\"><rgb name=\"reflectance\" value=\"0, 0, 0\"/></bsdf><emitter type=\"area\">{}</emitter>",
            albedo("radiance")?
        ),
        View::Lit => format!(
            "<boolean name=\"face_normals\" value=\"false\"/><bsdf type=\"twosided\"><bsdf type=\"diffuse\">{}</bsdf></bsdf>",
            albedo("reflectance")?
        ),
    })
}

/// The scene's lights as Mitsuba emitters with ids `light_<k>` (lit view only): a point light of
/// radiant intensity `I` is `point` with `intensity = I`; a directional light of intensity `I`
/// travelling along `d` is `directional` with `direction = d`, `irradiance = I`.
fn lights_xml(scene: &Scene) -> String {
    let mut xml = String::new();
    for (k, l) in scene.lights.iter().enumerate() {
        let i = l.intensity;
        let _ = match l.kind {
            LightKind::Point(p) => writeln!(
                xml,
                "  <emitter type=\"point\" id=\"light_{k}\"><point name=\"position\" x=\"{}\" y=\"{}\" z=\"{}\"/><rgb name=\"intensity\" value=\"{}, {}, {}\"/></emitter>",
                p.x, p.y, p.z, i.x, i.y, i.z
            ),
            LightKind::Directional(d) => writeln!(
                xml,
                "  <emitter type=\"directional\" id=\"light_{k}\"><vector name=\"direction\" x=\"{}\" y=\"{}\" z=\"{}\"/><rgb name=\"irradiance\" value=\"{}, {}, {}\"/></emitter>",
                d.x, d.y, d.z, i.x, i.y, i.z
            ),
        };
    }
    xml
}

/// Writes the Mitsuba scene of frame 0 for `view` into `dir`; returns the path of `scene.xml`.
pub fn export_mitsuba(
    scene: &Scene,
    dir: &Path,
    spp: u32,
    view: View,
) -> Result<PathBuf, ExportError> {
    std::fs::create_dir_all(dir).map_err(io(dir))?;
    let cam = scene.camera_at(0);
    let mut xml = format!(
        "<?xml version=\"1.0\" encoding=\"utf-8\"?>\n<!-- catoptric export: the {} view of frame 0 (see catoptric::export) -->\n<scene version=\"3.0.0\">\n",
        if view == View::Lit { "lit" } else { "unlit" }
    );
    let _ = writeln!(
        xml,
        "  <integrator type=\"path\"><integer name=\"max_depth\" value=\"2\"/></integrator>"
    );
    let (centre, radius) = crate::tessellate::mirror_bounds(scene);
    let size = (cam.eye - centre).length() + radius;
    let _ = writeln!(
        xml,
        "  <sensor type=\"perspective\"><float name=\"fov\" value=\"{}\"/><string name=\"fov_axis\" value=\"y\"/><float name=\"near_clip\" value=\"{}\"/><float name=\"far_clip\" value=\"{}\"/><transform name=\"to_world\"><lookat origin=\"{}, {}, {}\" target=\"{}, {}, {}\" up=\"{}, {}, {}\"/></transform><sampler type=\"independent\"><integer name=\"sample_count\" value=\"{spp}\"/></sampler><film type=\"hdrfilm\"><integer name=\"width\" value=\"{}\"/><integer name=\"height\" value=\"{}\"/><string name=\"pixel_format\" value=\"rgb\"/><rfilter type=\"box\"/></film></sensor>",
        cam.fov_y_deg, 1e-4 * size, 1e4 * size,
        cam.eye.x, cam.eye.y, cam.eye.z, cam.target.x, cam.target.y, cam.target.z, cam.up.x, cam.up.y, cam.up.z,
        cam.width, cam.height
    );
    objects_xml(scene, dir, view, centre, &mut xml)?;
    particles_xml(scene, dir, view, &mut xml)?;
    let _ = writeln!(xml, "  {}", mirror_xml(scene, dir)?);
    if view == View::Lit {
        xml.push_str(&lights_xml(scene));
    }
    environment_xml(scene, dir, &mut xml)?;
    xml.push_str("</scene>\n");
    let p = dir.join("scene.xml");
    write_atomically(&p, xml.as_bytes()).map_err(io(&p))?;
    write_export_meta(scene, dir, view)?;
    Ok(dir.join("scene.xml"))
}

/// Objects: one emissive PLY per object and material.
fn objects_xml(
    scene: &Scene,
    dir: &Path,
    view: View,
    centre: DVec3,
    xml: &mut String,
) -> Result<(), ExportError> {
    let tris = object_triangles(scene, 0, REFERENCE_CURVED_LEVEL);
    for obj in &scene.objects {
        let materials: Vec<&Material> = match &obj.shape {
            Shape::Mesh(m) => m.materials.iter().collect(),
            _ => vec![&obj.material],
        };
        let winding = mesh_winding(tris.iter().filter(|t| t.object == obj.id));
        for (mi, mat) in materials.iter().enumerate() {
            let mine: Vec<&RealTriangle> = tris
                .iter()
                .filter(|t| t.object == obj.id && t.material as usize == mi)
                .collect();
            if mine.is_empty() {
                continue;
            }
            let stem = format!("object_{}_{}", obj.id, mi);
            let data = facing(obj, &mine, winding, centre);
            let p = dir.join(format!("{stem}.ply"));
            write_atomically(&p, &ply(&data)).map_err(io(&p))?;
            let material = surface_xml(view, |name| albedo_xml(mat, name, dir, &stem, &obj.name))?;
            let _ = writeln!(
                xml,
                "  <shape type=\"ply\" id=\"obj_{}_{}\"><string name=\"filename\" value=\"{stem}.ply\"/>{material}</shape>",
                obj.id, mi
            );
        }
    }
    Ok(())
}

/// An object's triangles (one material's), each wound to face where Mitsuba's one-sided area
/// emitter must emit (Mitsuba's area emitters emit from the front side only, catoptric's
/// surfaces are two-sided): closed primitives keep their outward winding; open ones (quads,
/// discs) face the mirror (its centre `centre`); a closed mesh faces out ([`mesh_winding`]:
/// `winding`), an open one's triangles face away from its centroid.
fn facing(
    obj: &crate::scene::Object,
    mine: &[&RealTriangle],
    winding: Option<f64>,
    centre: DVec3,
) -> Vec<PlyTriangle> {
    let open = matches!(obj.shape, Shape::Quad { .. } | Shape::Disc { .. });
    let centroid = mine
        .iter()
        .map(|t| (t.positions[0] + t.positions[1] + t.positions[2]) / 3.0)
        .sum::<DVec3>()
        / mine.len() as f64;
    let is_mesh = matches!(obj.shape, Shape::Mesh(_));
    mine.iter()
        .map(|t| {
            let p = t.positions;
            let n = (p[1] - p[0]).cross(p[2] - p[0]);
            let toward = if open {
                centre - p[0]
            } else if is_mesh {
                match winding {
                    Some(side) => n * side,
                    None => p[0] - centroid,
                }
            } else {
                n
            };
            if n.dot(toward) < 0.0 {
                (
                    [p[0], p[2], p[1]],
                    [t.normals[0], t.normals[2], t.normals[1]],
                    [t.uvs[0], t.uvs[2], t.uvs[1]],
                )
            } else {
                (p, t.normals, t.uvs)
            }
        })
        .collect()
}

/// Particles alive at frame 0: camera-facing squares emitting the emitter's colour.
fn particles_xml(
    scene: &Scene,
    dir: &Path,
    view: View,
    xml: &mut String,
) -> Result<(), ExportError> {
    if let Some(e) = &scene.emitter {
        let quads = crate::tessellate::particle_quads(scene, 0);
        if !quads.is_empty() {
            let data: Vec<_> = quads
                .iter()
                .flat_map(|q| {
                    [[0usize, 1, 2], [0, 2, 3]].map(|i| {
                        (
                            i.map(|k| q[k].position),
                            i.map(|k| q[k].normal),
                            i.map(|k| q[k].uv),
                        )
                    })
                })
                .collect();
            let id = scene.objects.len();
            let p = dir.join("particles.ply");
            write_atomically(&p, &ply(&data)).map_err(io(&p))?;
            let c = e.color;
            let material = surface_xml(view, |name| {
                Ok(format!(
                    "<rgb name=\"{name}\" value=\"{}, {}, {}\"/>",
                    c.x, c.y, c.z
                ))
            })?;
            let _ = writeln!(
                xml,
                "  <shape type=\"ply\" id=\"obj_{id}_0\"><string name=\"filename\" value=\"particles.ply\"/>{material}</shape>"
            );
        }
    }
    Ok(())
}

/// The environment: a constant emitter, or the map resampled onto Mitsuba's grid.
fn environment_xml(scene: &Scene, dir: &Path, xml: &mut String) -> Result<(), ExportError> {
    match &scene.environment {
        Environment::Color(c) => {
            let _ = writeln!(xml, "  <emitter type=\"constant\"><rgb name=\"radiance\" value=\"{}, {}, {}\"/></emitter>", c.x, c.y, c.z);
        }
        Environment::Map(t) => {
            // Mitsuba's envmap (3.9) reads u = atan2(x_l, −z_l)/2π, θ = acos(y_l) in its local
            // frame and interpolates bilinearly with texel column i centred at u = (i + ½)/w (as
            // ours) but row k at θ = π k/(h − 1), poles included (ours: row j at θ = π (j + ½)/h).
            // With to_world (x_w, y_w, z_w) = (z_l, x_l, y_l) (a proper rotation) its u is 1 − ours
            // and its θ is ours. The export therefore mirrors the columns and writes 2h + 1 rows at
            // θ = π k/(2h) — our row centres (k odd) and the midpoints between them (k even), each
            // our own lookup there — so that Mitsuba's piecewise-bilinear map equals ours
            // everywhere, poles (where ours clamps) included.
            let (w, h) = (t.width, 2 * t.height + 1);
            let px: Vec<[f32; 3]> = (0..w * h)
                .map(|k| {
                    let (i, row) = (k % w, k / w);
                    let u = 1.0 - (i as f64 + 0.5) / w as f64;
                    let v = 1.0 - row as f64 / (h - 1) as f64;
                    let c = t.sample_lat_long(u, v);
                    [c.x as f32, c.y as f32, c.z as f32]
                })
                .collect();
            let p = dir.join("environment.exr");
            write_exr(&p, w, h, &px).map_err(io(&p))?;
            let _ = writeln!(xml, "  <emitter type=\"envmap\"><string name=\"filename\" value=\"environment.exr\"/><transform name=\"to_world\"><matrix value=\"0 0 1 0  1 0 0 0  0 1 0 0  0 0 0 1\"/></transform></emitter>");
        }
    }
    Ok(())
}

/// `export.json`: the object names and what the check needs to read the render.
fn write_export_meta(scene: &Scene, dir: &Path, view: View) -> Result<(), ExportError> {
    let cam = scene.camera_at(0);
    // The object names, for the check's report.
    let names: Vec<(String, u32)> = scene
        .objects
        .iter()
        .map(|o| (o.name.clone(), o.id + 1))
        .collect();
    let meta = serde_json::json!({
        "scene": scene.name,
        "objects": names,
        "mirror_mesh": if dir.join("mirror.ply").exists() { serde_json::json!({"segments": MIRROR_SEGMENTS, "rings": MIRROR_RINGS}) } else { serde_json::Value::Null },
        "curved_object_level": REFERENCE_CURVED_LEVEL,
        "view": if view == View::Lit { "lit" } else { "unlit" },
        "ambient": if scene.lights.is_empty() { 0.0 } else { crate::shade::AMBIENT },
        "lights": scene.lights.iter().map(|l| serde_json::json!({"shadows": l.shadows})).collect::<Vec<_>>(),
        "width": cam.width,
        "height": cam.height,
    });
    let p = dir.join("export.json");
    write_atomically(
        &p,
        serde_json::to_string_pretty(&meta)
            .expect("json")
            .as_bytes(),
    )
    .map_err(io(&p))?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn corridor() -> Scene {
        Scene::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/ancient_corridor.toml"))
            .expect("shipped scene")
    }

    /// A closed mesh is faced by its own winding: the torus (wound outward) is kept, the same
    /// triangles wound inward are flipped, and half of it (open) has no winding to go by. The
    /// centroid rule alone would turn the inside of the ring inward (Mitsuba rendered it black).
    #[test]
    fn a_closed_meshs_winding_says_which_side_is_out() {
        let scene = Scene::load(
            &Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/hard/torus_over_paraboloid.toml"),
        )
        .expect("shipped scene");
        let torus = scene.objects.iter().find(|o| o.name == "torus").unwrap();
        let tris = crate::tessellate::triangles_of_object(torus, 0, 1);
        assert_eq!(tris.len(), 4096);
        assert_eq!(mesh_winding(tris.iter()), Some(1.0));
        let inward: Vec<RealTriangle> = tris
            .iter()
            .map(|t| RealTriangle {
                positions: [t.positions[0], t.positions[2], t.positions[1]],
                ..*t
            })
            .collect();
        assert_eq!(mesh_winding(inward.iter()), Some(-1.0));
        // The half of the ring on one side of a plane through its centre (open).
        let c = torus.position;
        let half: Vec<&RealTriangle> = tris
            .iter()
            .filter(|t| (t.positions[0] - c).x > 0.0)
            .collect();
        assert_eq!(mesh_winding(half.into_iter()), None);
    }

    /// The lit export writes each light as Mitsuba's emitter with catoptric's own intensity and
    /// direction, two-sided diffuse surfaces with vertex normals, and the model's parameters in
    /// export.json; the unlit export has no lights and emissive surfaces.
    #[test]
    fn the_lit_view_maps_lights_and_surfaces_onto_mitsubas_plugins() {
        let scene = corridor();
        let LightKind::Directional(d) = scene.lights[0].kind else {
            panic!("the corridor's sun is directional");
        };
        let i = scene.lights[0].intensity;
        let dir = tempfile::tempdir().unwrap();
        let lit = export_mitsuba(&scene, &dir.path().join("lit"), 1, View::Lit).unwrap();
        let xml = std::fs::read_to_string(lit).unwrap();
        let sun = format!(
            "<emitter type=\"directional\" id=\"light_0\"><vector name=\"direction\" x=\"{}\" y=\"{}\" z=\"{}\"/><rgb name=\"irradiance\" value=\"{}, {}, {}\"/></emitter>",
            d.x, d.y, d.z, i.x, i.y, i.z
        );
        assert!(xml.contains(&sun), "{xml}");
        let objects = xml.matches("<shape type=\"ply\" id=\"obj_").count();
        assert!(objects >= scene.objects.len());
        // Every object, and the mirror (whose twosided pairs black diffuse with the conductor).
        assert_eq!(
            xml.matches("<boolean name=\"face_normals\" value=\"false\"/><bsdf type=\"twosided\"><bsdf type=\"diffuse\">").count(),
            objects + 1
        );
        // Only the mirror's back emits (catoptric's unlit grey).
        assert_eq!(xml.matches("<emitter type=\"area\">").count(), 1);
        let meta: serde_json::Value = serde_json::from_str(
            &std::fs::read_to_string(dir.path().join("lit/export.json")).unwrap(),
        )
        .unwrap();
        assert_eq!(meta["view"], "lit");
        assert_eq!(meta["ambient"], crate::shade::AMBIENT);
        assert_eq!(meta["lights"][0]["shadows"], scene.lights[0].shadows);

        let unlit = export_mitsuba(&scene, &dir.path().join("unlit"), 1, View::Unlit).unwrap();
        let xml = std::fs::read_to_string(unlit).unwrap();
        assert!(!xml.contains("light_"));
        // Every object emits its albedo, and the mirror's back its grey.
        assert_eq!(xml.matches("<emitter type=\"area\">").count(), objects + 1);
    }
}
