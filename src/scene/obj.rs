//! OBJ meshes and the asset files' size caps: OBJ and MTL text read under a cap, every index,
//! coordinate and face checked with the OBJ's own line in the message.

use super::*;

/// The OBJ's materials as tobj read them (an error where its library could not be read).
type MtlResult = Result<Vec<tobj::Material>, tobj::LoadError>;

impl Builder<'_> {
    /// Loads an OBJ (with its MTL, if any): faces fan-triangulated, every index, coordinate and
    /// face area checked, errors naming the OBJ file and line.
    pub(super) fn mesh(
        &mut self,
        key: &[Seg],
        rel: &str,
        fallback: &Material,
    ) -> Result<TriangleMesh, SceneError> {
        let full = self.dir.join(rel);
        let file = full.display().to_string();
        let text = read_asset_text(&full, MAX_OBJ_BYTES)
            .map_err(|e| self.loc.err(key, format!("cannot read {file}: {e}")))?;
        // The line of every face statement, for messages.
        let face_lines: Vec<usize> = text
            .lines()
            .enumerate()
            .filter(|(_, l)| l.trim_start().starts_with("f "))
            .map(|(n, _)| n + 1)
            .collect();
        if let Err((line, msg)) = check_obj_indices(&text) {
            return Err(SceneError::File {
                file: format!("{file}:{line}"),
                message: msg,
            }
            .with_key(self, key));
        }
        let obj_dir = full.parent().unwrap_or(Path::new(".")).to_path_buf();
        let (models, mats) = self.parse_obj(key, &file, &text, &obj_dir)?;
        let materials = self.obj_materials(key, (&file, &text, &obj_dir), mats, fallback)?;
        let mut out = TriangleMesh {
            materials,
            ..Default::default()
        };
        let (mut face_index, mut warned_uv) = (0usize, false);
        for model in &models {
            let at = (file.as_str(), &face_lines[..]);
            self.add_model(key, at, model, &mut out, (&mut face_index, &mut warned_uv))?;
        }
        if out.positions.is_empty() {
            return Err(self.loc.err(key, format!("{file} has no faces")));
        }
        Ok(out)
    }

    /// The OBJ parsed from the text already read (capped); its material libraries are read with
    /// the same cap, relative to the OBJ's folder.
    fn parse_obj(
        &self,
        key: &[Seg],
        file: &str,
        text: &str,
        obj_dir: &Path,
    ) -> Result<(Vec<tobj::Model>, MtlResult), SceneError> {
        let opts = tobj::LoadOptions {
            triangulate: false,
            single_index: true,
            ..Default::default()
        };
        tobj::load_obj_buf(&mut text.as_bytes(), &opts, |mtl| {
            let mtl_text = read_asset_text(&obj_dir.join(mtl), MAX_OBJ_BYTES)
                .map_err(|_| tobj::LoadError::OpenFileFailed)?;
            tobj::load_mtl_buf(&mut mtl_text.as_bytes())
        })
        .map_err(|e| {
            SceneError::File {
                file: file.to_string(),
                message: format!("invalid OBJ: {e}"),
            }
            .with_key(self, key)
        })
    }

    /// The mesh's materials: the object's own first, then the MTL's (diffuse colour and
    /// texture); an unreadable library is a warning and leaves the object's own.
    fn obj_materials(
        &mut self,
        key: &[Seg],
        (file, text, obj_dir): (&str, &str, &Path),
        mats: MtlResult,
        fallback: &Material,
    ) -> Result<Vec<Material>, SceneError> {
        let mut materials = vec![fallback.clone()];
        if let Err(e) = &mats {
            if text.lines().any(|l| l.trim_start().starts_with("mtllib")) {
                self.warnings.push(format!(
                    "{file}: its material library could not be read ({e}); the object's own material is used"
                ));
            }
        }
        if let Ok(mats) = mats {
            for m in mats {
                let color = m.diffuse.map_or(fallback.color, |d| {
                    DVec3::new(d[0] as f64, d[1] as f64, d[2] as f64)
                });
                let pattern = match &m.diffuse_texture {
                    Some(t) => {
                        let tp = obj_dir.join(t);
                        let rel = tp
                            .strip_prefix(&self.dir)
                            .unwrap_or(&tp)
                            .to_string_lossy()
                            .into_owned();
                        Pattern::Image(self.texture(key, &rel)?)
                    }
                    None => Pattern::Plain,
                };
                materials.push(Material {
                    color,
                    pattern,
                    lightmap: None,
                });
            }
        }
        Ok(materials)
    }

    /// One OBJ model's faces fan-triangulated into `out`, each checked (arity, indices, finite
    /// coordinates, area) with the face's line in the message; `face_index` counts faces across
    /// models, `warned_uv` says the missing-uv warning was given.
    fn add_model(
        &mut self,
        key: &[Seg],
        (file, face_lines): (&str, &[usize]),
        model: &tobj::Model,
        out: &mut TriangleMesh,
        (face_index, warned_uv): (&mut usize, &mut bool),
    ) -> Result<(), SceneError> {
        let mesh = &model.mesh;
        let nv = mesh.positions.len() / 3;
        let at = |s: &Self, face: usize, msg: String| {
            SceneError::File {
                file: format!("{file}:{}", face_lines.get(face).copied().unwrap_or(0)),
                message: msg,
            }
            .with_key(s, key)
        };
        let vert = |k: usize| {
            DVec3::new(
                mesh.positions[3 * k] as f64,
                mesh.positions[3 * k + 1] as f64,
                mesh.positions[3 * k + 2] as f64,
            )
        };
        let uv = |k: usize| {
            if mesh.texcoords.len() >= 2 * (k + 1) {
                [
                    mesh.texcoords[2 * k] as f64,
                    mesh.texcoords[2 * k + 1] as f64,
                ]
            } else {
                [0.0, 0.0]
            }
        };
        let arities: Vec<u32> = if mesh.face_arities.is_empty() {
            vec![3; mesh.indices.len() / 3]
        } else {
            mesh.face_arities.clone()
        };
        let mat = mesh.material_id.map_or(0, |m| m as u32 + 1);
        if mesh.texcoords.is_empty() && out.materials[mat as usize].is_textured() && !*warned_uv {
            self.warnings
                .push(format!("{file}: a textured material on faces without uv"));
            *warned_uv = true;
        }
        let mut start = 0usize;
        for &n in &arities {
            let idx = &mesh.indices[start..start + n as usize];
            start += n as usize;
            if n < 3 {
                return Err(at(
                    self,
                    *face_index,
                    format!(
                        "face {} has {n} vertices (needs 3 or more)",
                        *face_index + 1
                    ),
                ));
            }
            for &k in idx {
                if k as usize >= nv {
                    return Err(at(
                        self,
                        *face_index,
                        format!(
                            "face {} uses vertex {} but the file has {nv}",
                            *face_index + 1,
                            k + 1
                        ),
                    ));
                }
                if !vert(k as usize).is_finite() {
                    return Err(at(
                        self,
                        *face_index,
                        format!(
                            "face {} uses vertex {} with a non-finite coordinate",
                            *face_index + 1,
                            k + 1
                        ),
                    ));
                }
            }
            for j in 1..idx.len() - 1 {
                let (a, b, c) = (idx[0] as usize, idx[j] as usize, idx[j + 1] as usize);
                let tri = [vert(a), vert(b), vert(c)];
                let area = 0.5 * (tri[1] - tri[0]).cross(tri[2] - tri[0]).length();
                let extent = (tri[1] - tri[0]).length().max((tri[2] - tri[0]).length());
                if !(area > 1e-12 * extent * extent) {
                    return Err(at(
                        self,
                        *face_index,
                        format!("face {} has zero area", *face_index + 1),
                    ));
                }
                out.positions.push(tri);
                out.uvs.push([uv(a), uv(b), uv(c)]);
                out.material.push(mat);
            }
            *face_index += 1;
        }
        Ok(())
    }
}

impl SceneError {
    /// Prefixes the scene key that referenced a failing asset.
    pub(super) fn with_key(self, b: &Builder, key: &[Seg]) -> Self {
        match self {
            SceneError::File { file, message } => {
                let SceneError::At {
                    file: scene,
                    line,
                    column,
                    key,
                    ..
                } = b.loc.err(key, "")
                else {
                    unreachable!()
                };
                SceneError::File {
                    file,
                    message: format!("{message} (referenced by {key} at {scene}:{line}:{column})"),
                }
            }
            other => other,
        }
    }
}

/// Checks every vertex statement's numbers and every face index of an OBJ against the vertices
/// declared before it (1-based, negative = relative), so that a bad number or index is reported
/// with its line: `(line, message)`.
pub(super) fn check_obj_indices(text: &str) -> Result<(), (usize, String)> {
    let (mut nv, mut nvt, mut nvn) = (0i64, 0i64, 0i64);
    let mut faces = 0usize;
    for (n, line) in text.lines().enumerate() {
        // A comment runs to the end of the line.
        let line = line.split('#').next().unwrap_or_default();
        let mut words = line.split_whitespace();
        let statement = words.next();
        let numbers = |what: &str, k: i64, least: usize| -> Result<(), (usize, String)> {
            let values: Vec<&str> = line.split_whitespace().skip(1).collect();
            if let Some(w) = values.iter().find(|w| w.parse::<f64>().is_err()) {
                return Err((n + 1, format!("{what} {k}: \"{w}\" is not a number")));
            }
            if values.len() < least {
                let got = values.len();
                return Err((n + 1, format!("{what} {k} has {got} numbers; give {least}")));
            }
            Ok(())
        };
        match statement {
            Some("v") => {
                nv += 1;
                numbers("vertex", nv, 3)?;
            }
            Some("vt") => {
                nvt += 1;
                numbers("texture coordinate", nvt, 1)?;
            }
            Some("vn") => {
                nvn += 1;
                numbers("normal", nvn, 3)?;
            }
            Some("f") => {
                faces += 1;
                for w in words {
                    for (slot, part) in w.split('/').enumerate() {
                        if part.is_empty() {
                            continue;
                        }
                        let (count, what) = match slot {
                            0 => (nv, "vertex"),
                            1 => (nvt, "texture coordinate"),
                            _ => (nvn, "normal"),
                        };
                        let k: i64 = part.parse().map_err(|_| {
                            (n + 1, format!("face {faces}: \"{w}\" is not a valid index"))
                        })?;
                        let resolved = if k < 0 { count + k + 1 } else { k };
                        if resolved < 1 || resolved > count {
                            return Err((
                                n + 1,
                                format!("face {faces} uses {what} {k} but the file has {count}"),
                            ));
                        }
                    }
                }
            }
            _ => {}
        }
    }
    Ok(())
}

/// The most bytes a scene file may have (the shipped ones are under 3 kB; the TOML parser holds
/// several times its input).
pub const MAX_SCENE_BYTES: u64 = 4 << 20;

/// The most bytes an OBJ or MTL file may have: 64 MiB of OBJ text is about 1.7 M triangles,
/// which load into about 0.7 GiB (the memory budget then counts them).
pub const MAX_OBJ_BYTES: u64 = 64 << 20;

/// A text file's contents: a regular file of at most `limit` bytes (a device such as
/// `/dev/zero`, a directory or a larger file is refused before it is read).
pub(super) fn read_asset_text(path: &Path, limit: u64) -> std::io::Result<String> {
    use std::io::Read;
    let meta = std::fs::metadata(path)?;
    if !meta.is_file() {
        return Err(std::io::Error::other("not a regular file"));
    }
    if meta.len() > limit {
        return Err(std::io::Error::other(format!(
            "{} bytes, above the limit of {limit}",
            meta.len()
        )));
    }
    let mut text = String::new();
    std::fs::File::open(path)?
        .take(limit + 1)
        .read_to_string(&mut text)?;
    if text.len() as u64 > limit {
        return Err(std::io::Error::other(format!(
            "it grew past the limit of {limit} bytes while being read"
        )));
    }
    Ok(text)
}
