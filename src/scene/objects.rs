//! The scene builder's objects, materials, particles and lights.

use super::*;

impl Builder<'_> {
    pub(super) fn object(&mut self, i: usize, o: &ObjectDesc) -> Result<Object, SceneError> {
        let p = |k| [K("objects"), I(i), K(k)];
        let allowed: &[&str] = match o.kind.as_str() {
            "quad" => &["size"],
            "box" => &["size"],
            "sphere" => &["radius"],
            "cylinder" => &["radius", "height"],
            "disc" => &["radius"],
            "mesh" => &["path"],
            other => {
                return Err(self.loc.err(
                    &p("kind"),
                    format!("unknown object kind \"{other}\" (expected quad, box, sphere, cylinder, disc or mesh)"),
                ))
            }
        };
        for (key, present) in [
            ("size", o.size.is_some()),
            ("radius", o.radius.is_some()),
            ("height", o.height.is_some()),
            ("path", o.path.is_some()),
        ] {
            if present && !allowed.contains(&key) {
                return Err(self.loc.err(
                    &p(key),
                    format!(
                        "is not a parameter of kind \"{}\" (it takes {})",
                        o.kind,
                        allowed.join(", ")
                    ),
                ));
            }
            if !present && allowed.contains(&key) {
                return Err(self
                    .loc
                    .err(&p("kind"), format!("kind \"{}\" needs `{key}`", o.kind)));
            }
        }
        let size = |s: &Self, n: usize| -> Result<Vec<f64>, SceneError> {
            let v = o.size.clone().expect("checked above");
            if v.len() != n {
                return Err(s.loc.err(
                    &p("size"),
                    format!("needs {n} numbers for kind \"{}\", got {}", o.kind, v.len()),
                ));
            }
            for (j, x) in v.iter().enumerate() {
                s.positive(&[K("objects"), I(i), K("size"), I(j)], *x)?;
            }
            Ok(v)
        };
        let material_path = [K("objects"), I(i)];
        let material = self.material(&material_path, o)?;
        let shape = match o.kind.as_str() {
            "quad" => {
                let s = size(self, 2)?;
                Shape::Quad {
                    width: s[0],
                    height: s[1],
                }
            }
            "box" => {
                let s = size(self, 3)?;
                Shape::Box {
                    size: DVec3::new(s[0], s[1], s[2]),
                }
            }
            "sphere" => Shape::Sphere {
                radius: self.positive(&p("radius"), o.radius.unwrap_or(0.0))?,
            },
            "cylinder" => Shape::Cylinder {
                radius: self.positive(&p("radius"), o.radius.unwrap_or(0.0))?,
                height: self.positive(&p("height"), o.height.unwrap_or(0.0))?,
            },
            "disc" => Shape::Disc {
                radius: self.positive(&p("radius"), o.radius.unwrap_or(0.0))?,
            },
            _ => {
                let rel = o.path.as_deref().expect("checked above");
                Shape::Mesh(Arc::new(self.mesh(&p("path"), rel, &material)?))
            }
        };
        let position = self.vec3(&p("position"), o.position.unwrap_or([0.0; 3]))?;
        let r = self.vec3(&p("rotation_deg"), o.rotation_deg.unwrap_or([0.0; 3]))?;
        let rotation = DQuat::from_rotation_z(r.z.to_radians())
            * DQuat::from_rotation_y(r.y.to_radians())
            * DQuat::from_rotation_x(r.x.to_radians());
        let scale = self.positive(&p("scale"), o.scale.unwrap_or(1.0))?;
        if let Some(t) = o.tessellation {
            if t == 0 || t > super::params::MAX_LEVEL {
                return Err(self.loc.err(
                    &p("tessellation"),
                    format!(
                        "must be between 1 and {}, got {t}",
                        super::params::MAX_LEVEL
                    ),
                ));
            }
        }
        let animation = match &o.animation {
            None => None,
            Some(a) => {
                let q = |k| [K("objects"), I(i), K("animation"), K(k)];
                Some(Animation {
                    spin_deg_per_frame: self.finite(
                        &q("spin_deg_per_frame"),
                        a.spin_deg_per_frame.unwrap_or(0.0),
                    )?,
                    axis: self.unit(&q("axis"), a.axis.unwrap_or([0.0, 0.0, 1.0]))?,
                    velocity: self.vec3(&q("velocity"), a.velocity.unwrap_or([0.0; 3]))?,
                })
            }
        };
        Ok(Object {
            name: o.name.clone().unwrap_or_else(|| format!("{}{}", o.kind, i)),
            id: i as u32,
            shape,
            position,
            rotation,
            scale,
            material,
            tessellation: o.tessellation,
            animation,
        })
    }

    pub(super) fn material(
        &mut self,
        base: &[Seg],
        o: &ObjectDesc,
    ) -> Result<Material, SceneError> {
        let p = |k| {
            let mut v = base.to_vec();
            v.push(K(k));
            v
        };
        // `color` multiplies the pattern: a plain surface defaults to 0.8 grey, a texture or a
        // checker to 1 (it shows its own colours unless `color` tints it).
        let patterned = o.texture.is_some() || o.checker.is_some();
        let default = if patterned { [1.0; 3] } else { [0.8; 3] };
        let color = self.color(&p("color"), o.color.unwrap_or(default))?;
        let pattern = match (&o.texture, &o.checker) {
            (Some(_), Some(_)) => {
                return Err(self.loc.err(
                    &p("checker"),
                    "give either `texture` or `checker`, not both",
                ))
            }
            (Some(t), None) => Pattern::Image(self.texture(&p("texture"), t)?),
            (None, Some(c)) => {
                if c.cells == 0 {
                    return Err(self.loc.err(&p("checker"), "cells must be at least 1"));
                }
                let mut cp = p("checker");
                cp.push(K("colors"));
                let mut c0 = cp.clone();
                c0.push(I(0));
                let mut c1 = cp.clone();
                c1.push(I(1));
                Pattern::Checker {
                    colors: [self.color(&c0, c.colors[0])?, self.color(&c1, c.colors[1])?],
                    cells: c.cells,
                }
            }
            (None, None) => Pattern::Plain,
        };
        let lightmap = o
            .lightmap
            .as_ref()
            .map(|l| self.texture(&p("lightmap"), l))
            .transpose()?;
        Ok(Material {
            color,
            pattern,
            lightmap,
        })
    }
}

impl Builder<'_> {
    pub(super) fn emitter(&self, e: &ParticlesDesc) -> Result<Emitter, SceneError> {
        let p = |k| [K("particles"), K(k)];
        let spread = self.finite(&p("spread_deg"), e.spread_deg)?;
        if !(0.0..=180.0).contains(&spread) {
            return Err(self.loc.err(
                &p("spread_deg"),
                format!("must be between 0 and 180, got {spread}"),
            ));
        }
        let rate = self.positive(&p("rate_per_frame"), e.rate_per_frame)?;
        let life = self.positive(&p("lifetime_frames"), e.lifetime_frames)?;
        if rate * life > 1e6 {
            return Err(self.loc.err(
                &p("rate_per_frame"),
                format!(
                    "rate × lifetime = {:.0} live particles exceeds the limit of 1000000",
                    rate * life
                ),
            ));
        }
        Ok(Emitter {
            position: self.vec3(&p("position"), e.position)?,
            direction: self.unit(&p("direction"), e.direction)?,
            spread_deg: spread,
            speed: {
                let s = self.finite(&p("speed"), e.speed)?;
                if s < 0.0 {
                    return Err(self.loc.err(&p("speed"), "must be ≥ 0"));
                }
                s
            },
            rate_per_frame: rate,
            lifetime_frames: life,
            size: self.positive(&p("size"), e.size)?,
            color: self.color(&p("color"), e.color)?,
            gravity: self.vec3(&p("gravity"), e.gravity.unwrap_or([0.0; 3]))?,
            seed: e.seed,
        })
    }

    pub(super) fn light(&self, i: usize, l: &LightDesc) -> Result<Light, SceneError> {
        let p = |k| [K("lights"), I(i), K(k)];
        let kind =
            match l.kind.as_str() {
                "point" => LightKind::Point(self.vec3(
                    &p("position"),
                    l.position.ok_or_else(|| {
                        self.loc.err(&p("kind"), "a point light needs `position`")
                    })?,
                )?),
                "directional" => LightKind::Directional(self.unit(
                    &p("direction"),
                    l.direction.ok_or_else(|| {
                        self.loc
                            .err(&p("kind"), "a directional light needs `direction`")
                    })?,
                )?),
                other => {
                    return Err(self.loc.err(
                        &p("kind"),
                        format!("unknown light kind \"{other}\" (expected point or directional)"),
                    ))
                }
            };
        let intensity = self.finite(&p("intensity"), l.intensity)?;
        if intensity < 0.0 {
            return Err(self.loc.err(&p("intensity"), "must be ≥ 0"));
        }
        let color = self.color(&p("color"), l.color.unwrap_or([1.0; 3]))?;
        Ok(Light {
            kind,
            intensity: color * intensity,
            shadows: l.shadows,
        })
    }
}
