//! The scene builder's checks of single values (finite, positive, unit, colour) and of the
//! whole document: the camera and its path, the mirror, and which side of it the camera is on.

use super::*;

impl Builder<'_> {
    pub(super) fn finite(&self, path: &[Seg], v: f64) -> Result<f64, SceneError> {
        if !v.is_finite() {
            Err(self
                .loc
                .err(path, format!("must be a finite number, got {v}")))
        } else if v.abs() > MAX_COORDINATE {
            Err(self.loc.err(
                path,
                format!("{v:e} is beyond ±{MAX_COORDINATE:e}, the largest coordinate or length a scene may use"),
            ))
        } else {
            Ok(v)
        }
    }

    /// A positive size, count or rate of at least [`MIN_POSITIVE`] (a radius of 1e-320 is
    /// positive but no length a mirror or an object can have: its figures are all rounding).
    pub(super) fn positive(&self, path: &[Seg], v: f64) -> Result<f64, SceneError> {
        let v = self.finite(path, v)?;
        if !(v > 0.0) {
            Err(self.loc.err(path, format!("must be positive, got {v}")))
        } else if v < MIN_POSITIVE {
            Err(self.loc.err(
                path,
                format!(
                    "{v:e} is below {MIN_POSITIVE:e}, the smallest length or rate a scene may use"
                ),
            ))
        } else {
            Ok(v)
        }
    }

    pub(super) fn vec3(&self, path: &[Seg], v: [f64; 3]) -> Result<DVec3, SceneError> {
        for (i, x) in v.iter().enumerate() {
            let mut p = path.to_vec();
            p.push(I(i));
            self.finite(&p, *x)?;
        }
        Ok(DVec3::from_array(v))
    }

    pub(super) fn unit(&self, path: &[Seg], v: [f64; 3]) -> Result<DVec3, SceneError> {
        let d = self.vec3(path, v)?;
        if d.length() > 1e-12 {
            Ok(d.normalize())
        } else {
            Err(self.loc.err(path, "must be a nonzero direction"))
        }
    }

    pub(super) fn color(&self, path: &[Seg], v: [f64; 3]) -> Result<DVec3, SceneError> {
        let c = self.vec3(path, v)?;
        if c.min_element() < 0.0 {
            return Err(self.loc.err(path, "colour components must be ≥ 0"));
        }
        Ok(c)
    }

    pub(super) fn texture(&mut self, path: &[Seg], rel: &str) -> Result<Arc<Texture>, SceneError> {
        let full = self.dir.join(rel);
        if let Some(t) = self.textures.get(&full) {
            return Ok(t.clone());
        }
        if rel.is_empty() {
            return Err(self
                .loc
                .err(path, "is empty: give the path of an image file"));
        }
        match std::fs::metadata(&full) {
            Ok(m) if m.is_file() => {}
            Ok(_) => {
                return Err(self
                    .loc
                    .err(path, format!("{} is not a regular file", full.display())))
            }
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
                return Err(self
                    .loc
                    .err(path, format!("file not found: {}", full.display())))
            }
            Err(e) => {
                return Err(self
                    .loc
                    .err(path, format!("cannot read {}: {e}", full.display())))
            }
        }
        let t = Texture::load(&full)
            .map_err(|m| self.loc.err(path, format!("{}: {m}", full.display())))?;
        let t = Arc::new(t);
        self.textures.insert(full, t.clone());
        Ok(t)
    }

    pub(super) fn build(mut self, d: SceneDesc, path: &Path) -> Result<Scene, SceneError> {
        let name = d.name.clone().unwrap_or_else(|| {
            path.file_stem()
                .map_or("scene".into(), |s| s.to_string_lossy().into_owned())
        });
        // The name is a folder of the output (reports/<name>/): one path component.
        let bad_name = name.is_empty()
            || name == "."
            || name == ".."
            || name.contains(['/', '\\', ':', '\0'])
            || name.chars().any(char::is_control);
        if bad_name {
            return Err(self.loc.err(
                &[K("name")],
                format!("must be a plain file name (no /, \\, :, control characters, `.` or `..`): it names the output folder, got {name:?}"),
            ));
        }
        let frames = d.frames.unwrap_or(1);
        if frames == 0 || frames > 100_000 {
            return Err(self.loc.err(
                &[K("frames")],
                format!("must be between 1 and 100000, got {frames}"),
            ));
        }
        let (camera, camera_path) = self.camera(&d.camera)?;
        let mirror = self.mirror(&d.mirror)?;
        self.check_camera_side(&camera, &camera_path, frames, &mirror)?;
        let mut objects = Vec::with_capacity(d.objects.len());
        for (i, o) in d.objects.iter().enumerate() {
            objects.push(self.object(i, o)?);
        }
        let emitter = d.particles.as_ref().map(|p| self.emitter(p)).transpose()?;
        let lights = d
            .lights
            .iter()
            .enumerate()
            .map(|(i, l)| self.light(i, l))
            .collect::<Result<Vec<_>, _>>()?;
        let environment = match &d.environment {
            None => Environment::Color(DVec3::splat(0.05)),
            Some(e) => match (&e.color, &e.map) {
                (Some(_), Some(_)) => {
                    return Err(self.loc.err(
                        &[K("environment"), K("map")],
                        "give either `color` or `map`, not both",
                    ))
                }
                (Some(c), None) => {
                    Environment::Color(self.color(&[K("environment"), K("color")], *c)?)
                }
                (None, Some(m)) => {
                    Environment::Map(self.texture(&[K("environment"), K("map")], m)?)
                }
                (None, None) => {
                    return Err(self.loc.err(&[K("environment")], "needs `color` or `map`"))
                }
            },
        };
        let t = &d.tessellation;
        let tp = [K("tessellation")];
        if t.base_level == 0 {
            return Err(self
                .loc
                .err(&[tp[0], K("base_level")], "must be at least 1"));
        }
        for (key, level) in [("base_level", t.base_level), ("max_level", t.max_level)] {
            if level > super::params::MAX_LEVEL {
                return Err(self.loc.err(
                    &[tp[0], K(key)],
                    format!("must be at most {}, got {level}", super::params::MAX_LEVEL),
                ));
            }
        }
        if t.vertex_cap == 0 || t.vertex_cap > super::params::MAX_VERTEX_CAP {
            return Err(self.loc.err(
                &[tp[0], K("vertex_cap")],
                format!(
                    "must be between 1 and {}, got {}",
                    super::params::MAX_VERTEX_CAP,
                    t.vertex_cap
                ),
            ));
        }
        if t.max_level < t.base_level {
            return Err(self.loc.err(
                &[tp[0], K("max_level")],
                format!(
                    "must be ≥ base_level ({}), got {}",
                    t.base_level, t.max_level
                ),
            ));
        }
        let tessellation = TessellationParams {
            base_level: t.base_level,
            falloff_distance: self.positive(&[tp[0], K("falloff_distance")], t.falloff_distance)?,
            max_level: t.max_level,
            vertex_cap: t.vertex_cap,
            rule: t.rule,
            target_px: {
                let v = self.positive(&[tp[0], K("target_px")], t.target_px)?;
                if v < super::params::MIN_TARGET_PX {
                    return Err(self.loc.err(
                        &[tp[0], K("target_px")],
                        format!("must be at least {}, got {v}", super::params::MIN_TARGET_PX),
                    ));
                }
                v
            },
        };
        let c = &d.cpvv;
        if c.refresh_every == 0 {
            return Err(self
                .loc
                .err(&[K("cpvv"), K("refresh_every")], "must be at least 1"));
        }
        let cpvv = CpvvParams {
            enabled: c.enabled,
            refresh_every: c.refresh_every,
            move_threshold: {
                let v = self.finite(&[K("cpvv"), K("move_threshold")], c.move_threshold)?;
                if v < 0.0 {
                    return Err(self
                        .loc
                        .err(&[K("cpvv"), K("move_threshold")], "must be ≥ 0 (0 = off)"));
                }
                v
            },
        };
        if objects.is_empty() && emitter.is_none() {
            self.warnings
                .push("the scene has no objects: the mirror will show only the environment".into());
        }
        Ok(Scene {
            name,
            path: path.to_path_buf(),
            frames,
            camera,
            camera_path,
            mirror,
            objects,
            emitter,
            lights,
            environment,
            tessellation,
            cpvv,
            expect: d.expect,
            warnings: self.warnings,
        })
    }

    pub(super) fn camera(&mut self, c: &CameraDesc) -> Result<(Camera, CameraPath), SceneError> {
        let p = |k| [K("camera"), K(k)];
        let eye = self.vec3(&p("eye"), c.eye)?;
        let target = self.vec3(&p("target"), c.target)?;
        let up = self.unit(&p("up"), c.up.unwrap_or([0.0, 0.0, 1.0]))?;
        if (target - eye).length() < 1e-12 {
            return Err(self.loc.err(&p("target"), "must differ from camera.eye"));
        }
        if (target - eye).normalize().cross(up).length() < 1e-9 {
            return Err(self
                .loc
                .err(&p("up"), "is parallel to the viewing direction"));
        }
        let fov = self.finite(&p("fov_y_deg"), c.fov_y_deg)?;
        if !(fov > 0.0 && fov < 180.0) {
            return Err(self.loc.err(
                &p("fov_y_deg"),
                format!("must be between 0 and 180 degrees (exclusive), got {fov}"),
            ));
        }
        if fov > 150.0 {
            self.warnings.push(format!(
                "camera.fov_y_deg = {fov}: a very wide pinhole view"
            ));
        }
        let [w, h] = c.resolution;
        if w == 0 || h == 0 {
            return Err(self.loc.err(
                &p("resolution"),
                format!("must be at least 1 × 1 pixels, got {w} × {h}"),
            ));
        }
        if w.saturating_mul(h) > MAX_PIXELS {
            return Err(self.loc.err(
                &p("resolution"),
                format!(
                    "{w} × {h} = {} pixels (≈ {:.0} GiB of frame and visibility buffers) exceeds the limit of {MAX_PIXELS} pixels: lower camera.resolution",
                    w.saturating_mul(h),
                    w.saturating_mul(h) as f64 * BYTES_PER_PIXEL / (1u64 << 30) as f64
                ),
            ));
        }
        let camera = Camera {
            eye,
            target,
            up,
            fov_y_deg: fov,
            width: w as u32,
            height: h as u32,
        };
        let path = match (&c.orbit, &c.keyframes) {
            (Some(_), Some(_)) => {
                return Err(self.loc.err(
                    &p("keyframes"),
                    "give either camera.orbit or camera.keyframes, not both",
                ))
            }
            (Some(o), None) => {
                let q = |k| [K("camera"), K("orbit"), K(k)];
                CameraPath::Orbit {
                    center: self.vec3(&q("center"), o.center)?,
                    radius: self.positive(&q("radius"), o.radius)?,
                    height: self.finite(&q("height"), o.height)?,
                    start_deg: self.finite(&q("start_deg"), o.start_deg.unwrap_or(0.0))?,
                    degrees_per_frame: self.finite(&q("degrees_per_frame"), o.degrees_per_frame)?,
                }
            }
            (None, Some(keys)) => {
                if keys.is_empty() {
                    return Err(self.loc.err(&p("keyframes"), "needs at least one keyframe"));
                }
                let mut out = Vec::new();
                for (i, k) in keys.iter().enumerate() {
                    let q = |f| [K("camera"), K("keyframes"), I(i), K(f)];
                    let frame = self.finite(&q("frame"), k.frame)?;
                    if let Some(&(prev, _, _)) = out.last() {
                        if !(frame > prev) {
                            return Err(self.loc.err(
                                &q("frame"),
                                format!("keyframes must be in increasing frame order ({frame} after {prev})"),
                            ));
                        }
                    }
                    out.push((
                        frame,
                        self.vec3(&q("eye"), k.eye)?,
                        self.vec3(&q("target"), k.target)?,
                    ));
                }
                CameraPath::Keyframes(out)
            }
            (None, None) => CameraPath::Static,
        };
        Ok((camera, path))
    }

    pub(super) fn mirror(&mut self, m: &MirrorDesc) -> Result<Mirror, SceneError> {
        let p = |k| [K("mirror"), K(k)];
        let given: [(&str, bool); 10] = [
            ("radius", m.radius.is_some()),
            ("along", m.along.is_some()),
            ("across", m.across.is_some()),
            ("focal_length", m.focal_length.is_some()),
            ("depth", m.depth.is_some()),
            ("a", m.a.is_some()),
            ("b", m.b.is_some()),
            ("sheet", m.sheet.is_some()),
            ("coefficients", m.coefficients.is_some()),
            ("z_range", m.z_range.is_some()),
        ];
        let (needs, optional): (&[&str], &[&str]) = match m.shape.as_str() {
            "sphere" => (&["radius"], &["z_range"]),
            "ellipsoid" => (&["along", "across"], &["z_range"]),
            "paraboloid" => (&["focal_length", "depth"], &["z_range"]),
            "hyperboloid" => (&["a", "b", "sheet", "depth"], &["z_range"]),
            "raw" => (&["coefficients", "z_range"], &[]),
            other => {
                return Err(self.loc.err(
                    &p("shape"),
                    format!("unknown mirror shape \"{other}\" (expected sphere, ellipsoid, paraboloid, hyperboloid or raw)"),
                ))
            }
        };
        for (key, present) in given {
            if present && !needs.contains(&key) && !optional.contains(&key) {
                return Err(self.loc.err(
                    &p(key),
                    format!(
                        "is not a parameter of shape \"{}\" (it takes {})",
                        m.shape,
                        needs.join(", ")
                    ),
                ));
            }
            if !present && needs.contains(&key) {
                return Err(self
                    .loc
                    .err(&p("shape"), format!("shape \"{}\" needs `{key}`", m.shape)));
            }
        }
        let num = |s: &Self, k: &'static str, v: Option<f64>| s.positive(&p(k), v.unwrap_or(0.0));
        let geometry = |e: crate::error::GeometryError| self.loc.err(&p("shape"), e.to_string());
        let mut mirror = match m.shape.as_str() {
            "sphere" => Mirror::sphere(num(self, "radius", m.radius)?).map_err(geometry)?,
            "ellipsoid" => {
                Mirror::ellipsoid(num(self, "along", m.along)?, num(self, "across", m.across)?)
                    .map_err(geometry)?
            }
            "paraboloid" => Mirror::paraboloid(
                num(self, "focal_length", m.focal_length)?,
                num(self, "depth", m.depth)?,
            )
            .map_err(geometry)?,
            "hyperboloid" => {
                let sheet = match m.sheet.as_deref() {
                    Some("upper") => Sheet::Upper,
                    Some("lower") => Sheet::Lower,
                    Some(o) => {
                        return Err(self.loc.err(
                            &p("sheet"),
                            format!("must be \"upper\" or \"lower\", got \"{o}\""),
                        ))
                    }
                    None => unreachable!("checked above"),
                };
                Mirror::hyperboloid_sheet(
                    num(self, "a", m.a)?,
                    num(self, "b", m.b)?,
                    sheet,
                    num(self, "depth", m.depth)?,
                )
                .map_err(geometry)?
            }
            _ => {
                let [a, b, c] = m.coefficients.expect("checked above");
                for (i, v) in [a, b, c].into_iter().enumerate() {
                    self.finite(&[K("mirror"), K("coefficients"), I(i)], v)?;
                }
                let [z0, z1] = m.z_range.expect("checked above");
                Mirror::raw(a, b, c, z0, z1).map_err(geometry)?
            }
        };
        if let Some([z0, z1]) = m.z_range {
            self.finite(&[K("mirror"), K("z_range"), I(0)], z0)?;
            self.finite(&[K("mirror"), K("z_range"), I(1)], z1)?;
            mirror = mirror
                .with_z_range(z0, z1)
                .map_err(|e| self.loc.err(&p("z_range"), e.to_string()))?;
        }
        if let Some(r) = m.aperture {
            let r = self.positive(&p("aperture"), r)?;
            mirror = mirror
                .with_aperture(r)
                .map_err(|e| self.loc.err(&p("aperture"), e.to_string()))?;
        }
        mirror = mirror.with_face(match m.face.as_deref() {
            None | Some("positive") => Face::Positive,
            Some("negative") => Face::Negative,
            Some(o) => {
                return Err(self.loc.err(
                    &p("face"),
                    format!("must be \"positive\" or \"negative\", got \"{o}\""),
                ))
            }
        });
        let position = self.vec3(&p("position"), m.position.unwrap_or([0.0; 3]))?;
        let axis = self.unit(&p("axis"), m.axis.unwrap_or([0.0, 0.0, 1.0]))?;
        Ok(mirror.with_pose(DAffine3::from_rotation_translation(
            DQuat::from_rotation_arc(DVec3::Z, axis),
            position,
        )))
    }

    /// The camera must see the reflective face at every frame: some point of the mirror
    /// whose reflective side faces the eye and that the eye reaches first
    /// ([`crate::quadric::Surface::reflective_face_visible_from`]).
    pub(super) fn check_camera_side(
        &self,
        cam: &Camera,
        path: &CameraPath,
        frames: u32,
        mirror: &Mirror,
    ) -> Result<(), SceneError> {
        let m = mirror.mirror_from_world();
        let surface = mirror.surface::<f64>();
        for frame in 0..frames {
            let eye = path.at(cam, frame).eye;
            let local = crate::real::V3::from_dvec3(m.transform_point3(eye));
            if !surface.reflective_face_visible_from(local) {
                let key = match path {
                    CameraPath::Static => [K("camera"), K("eye")],
                    CameraPath::Orbit { .. } => [K("camera"), K("orbit")],
                    CameraPath::Keyframes(_) => [K("camera"), K("keyframes")],
                };
                let face = match mirror.face {
                    Face::Positive => "positive",
                    Face::Negative => "negative",
                };
                return Err(self.loc.err(
                    &key,
                    format!(
                        "at frame {frame} the camera ({:.4}, {:.4}, {:.4}) sees no part of the mirror's reflective ({face}) face: it is inside the mirror, behind its reflective face, or the mirror hides that face from it",
                        eye.x, eye.y, eye.z
                    ),
                ));
            }
        }
        Ok(())
    }
}
