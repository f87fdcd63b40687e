//! The pinhole camera and its path over the frames of an animation.
//!
//! Camera frame: forward `f = (target − eye)/|·|`, right `r = f × up / |·|`, up `u = r × f`.
//! Pixel coordinates `(px, py)` run from the top-left corner of the image, pixel `(i, j)` covers
//! `[i, i+1) × [j, j+1)` and its centre is `(i + ½, j + ½)`:
//!
//! ```text
//! x = (2 px / W − 1) tan(fov_y/2) W/H,   y = (1 − 2 py / H) tan(fov_y/2),   d = f + x r + y u
//! ```

use glam::DVec3;

/// A pinhole camera (world units, degrees, pixels).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Camera {
    pub eye: DVec3,
    pub target: DVec3,
    pub up: DVec3,
    pub fov_y_deg: f64,
    pub width: u32,
    pub height: u32,
}

impl Camera {
    /// The camera a `frame.json` records (`render`'s, the viewer's F12), checked as a scene's
    /// camera is: finite, the target away from the eye, `up` not along the view, the field of
    /// view in (0°, 180°), 1 to [`super::MAX_PIXELS`] pixels. The error names the field.
    pub fn from_frame_json(text: &str) -> Result<Camera, String> {
        let v: serde_json::Value =
            serde_json::from_str(text).map_err(|e| format!("not JSON: {e}"))?;
        let c = v
            .get("camera")
            .ok_or("no `camera` (frames written before the camera was recorded have none)")?;
        let cam: Camera = serde_json::from_value(c.clone()).map_err(|e| format!("camera: {e}"))?;
        cam.checked()
    }

    /// This camera checked as a scene's camera is: finite, the target away from the eye, `up`
    /// not along the view, the field of view in (0°, 180°), 1 to [`super::MAX_PIXELS`] pixels;
    /// `up` normalised. The error names the field (`camera.fov_y_deg …`).
    pub fn checked(self) -> Result<Camera, String> {
        let cam = self;
        let finite = |name: &str, x: DVec3| {
            x.is_finite()
                .then_some(())
                .ok_or(format!("camera.{name} must be finite, got {x}"))
        };
        finite("eye", cam.eye)?;
        finite("target", cam.target)?;
        finite("up", cam.up)?;
        if (cam.target - cam.eye).length() < 1e-12 {
            return Err("camera.target must differ from camera.eye".into());
        }
        if cam.up.length() < 1e-12
            || (cam.target - cam.eye)
                .normalize()
                .cross(cam.up.normalize())
                .length()
                < 1e-9
        {
            return Err("camera.up is zero or parallel to the viewing direction".into());
        }
        if !(cam.fov_y_deg > 0.0 && cam.fov_y_deg < 180.0) {
            return Err(format!(
                "camera.fov_y_deg must be between 0 and 180 degrees (exclusive), got {}",
                cam.fov_y_deg
            ));
        }
        let px = cam.width as u64 * cam.height as u64;
        if px == 0 || px > super::MAX_PIXELS {
            return Err(format!(
                "camera.width × camera.height must be 1 to {} pixels, got {} × {}",
                super::MAX_PIXELS,
                cam.width,
                cam.height
            ));
        }
        Ok(Camera {
            up: cam.up.normalize(),
            ..cam
        })
    }

    /// `(forward, right, up)` unit vectors of the camera frame.
    pub fn basis(&self) -> (DVec3, DVec3, DVec3) {
        let f = (self.target - self.eye).normalize();
        let r = f.cross(self.up).normalize();
        (f, r, r.cross(f))
    }

    fn tan_half(&self) -> f64 {
        (0.5 * self.fov_y_deg.to_radians()).tan()
    }

    /// The focal length in pixels, `(height / 2) / tan(fov_y / 2)`: image distances (px) per unit
    /// of tangent, so that a small angle θ (rad) at the image centre spans `θ · focal_px` pixels.
    pub fn focal_px(&self) -> f64 {
        0.5 * self.height as f64 / self.tan_half()
    }

    pub fn aspect(&self) -> f64 {
        self.width as f64 / self.height as f64
    }

    /// The unit direction of the ray through the image point `(px, py)`.
    pub fn ray_direction(&self, px: f64, py: f64) -> DVec3 {
        self.rays().direction(px, py)
    }

    /// The camera frame precomputed for generating many rays.
    pub fn rays(&self) -> RayGenerator {
        let (f, r, u) = self.basis();
        let t = self.tan_half();
        RayGenerator {
            forward: f,
            right: r * (2.0 * t * self.aspect() / self.width as f64),
            down: u * (-2.0 * t / self.height as f64),
            origin: f - r * (t * self.aspect()) + u * t,
        }
    }

    /// The image point `(px, py)` and depth along the forward axis of a world point, or `None`
    /// when it is not in front of the camera.
    pub fn project(&self, p: DVec3) -> Option<(f64, f64, f64)> {
        self.projector().project(p)
    }

    /// The camera frame precomputed for projecting many points.
    pub fn projector(&self) -> Projector {
        let (f, r, u) = self.basis();
        let t = self.tan_half();
        Projector {
            eye: self.eye,
            forward: f,
            right: r * (0.5 * self.width as f64 / (t * self.aspect())),
            up: u * (0.5 * self.height as f64 / t),
            centre: (0.5 * self.width as f64, 0.5 * self.height as f64),
        }
    }
}

/// Pixel rays of one camera: `d(px, py) = normalize(o + px·right + py·down)` (the formula of the
/// module docs, expanded).
#[derive(Clone, Copy, Debug)]
pub struct RayGenerator {
    pub forward: DVec3,
    right: DVec3,
    down: DVec3,
    origin: DVec3,
}

impl RayGenerator {
    #[inline]
    pub fn direction(&self, px: f64, py: f64) -> DVec3 {
        self.unnormalised(px, py).normalize()
    }

    /// `o + px·right + py·down`: the ray direction before normalisation, affine in `(px, py)`.
    #[inline]
    pub fn unnormalised(&self, px: f64, py: f64) -> DVec3 {
        self.origin + self.right * px + self.down * py
    }
}

/// Pinhole projection of one camera: `px = W/2 (1 + x)`, `py = H/2 (1 − y)` with `x`, `y` the
/// normalised image coordinates of the module docs.
#[derive(Clone, Copy, Debug)]
pub struct Projector {
    eye: DVec3,
    forward: DVec3,
    right: DVec3,
    up: DVec3,
    centre: (f64, f64),
}

impl Projector {
    /// The planes bounding the part of space whose image lies in the pixel rectangle
    /// `[x0, x1] × [y0, y1]` in front of the camera, as `(n, d)` with `n·p + d ≥ 0` inside
    /// (world frame): `px ≥ x0 ⟺ (p − c)·(right + (cx − x0) f) ≥ 0`, and likewise for the
    /// others (`px = cx + (p − c)·right / z`, `z = (p − c)·f`), then `z ≥ near`. Affine in `p`,
    /// so a triangle is clipped by them exactly in the world, attributes and all.
    pub fn clip_planes(
        &self,
        (x0, x1): (f64, f64),
        (y0, y1): (f64, f64),
        near: f64,
    ) -> [(DVec3, f64); 5] {
        let (cx, cy) = self.centre;
        let f = self.forward;
        let plane = |n: DVec3| (n, -n.dot(self.eye));
        [
            plane(self.right + f * (cx - x0)),
            plane(-self.right + f * (x1 - cx)),
            // py = cy − (p − c)·up / z.
            plane(-self.up + f * (cy - y0)),
            plane(self.up + f * (y1 - cy)),
            (f, -f.dot(self.eye) - near),
        ]
    }

    #[inline]
    pub fn project(&self, p: DVec3) -> Option<(f64, f64, f64)> {
        let v = p - self.eye;
        let z = v.dot(self.forward);
        if !(z > 0.0) {
            return None;
        }
        let inv = 1.0 / z;
        Some((
            self.centre.0 + v.dot(self.right) * inv,
            self.centre.1 - v.dot(self.up) * inv,
            z,
        ))
    }
}

/// How the camera moves over the frames.
#[derive(Clone, Debug, PartialEq)]
pub enum CameraPath {
    Static,
    /// Around `center` at `radius`, `height` above it, starting at `start_deg` (from +x, about +z).
    Orbit {
        center: DVec3,
        radius: f64,
        height: f64,
        start_deg: f64,
        degrees_per_frame: f64,
    },
    /// Linear interpolation of eye and target between keyframes (sorted by frame).
    Keyframes(Vec<(f64, DVec3, DVec3)>),
}

impl CameraPath {
    /// The camera at `frame`, from the base camera (whose eye/target a path replaces).
    pub fn at(&self, base: &Camera, frame: u32) -> Camera {
        let f = frame as f64;
        let mut cam = *base;
        match self {
            Self::Static => {}
            Self::Orbit {
                center,
                radius,
                height,
                start_deg,
                degrees_per_frame,
            } => {
                let a = (start_deg + degrees_per_frame * f).to_radians();
                cam.eye = *center + DVec3::new(radius * a.cos(), radius * a.sin(), *height);
                cam.target = *center;
            }
            Self::Keyframes(keys) => {
                let i = keys.partition_point(|k| k.0 <= f);
                let (eye, target) = if i == 0 {
                    (keys[0].1, keys[0].2)
                } else if i == keys.len() {
                    (keys[i - 1].1, keys[i - 1].2)
                } else {
                    let (a, b) = (&keys[i - 1], &keys[i]);
                    let t = (f - a.0) / (b.0 - a.0);
                    (a.1.lerp(b.1, t), a.2.lerp(b.2, t))
                };
                cam.eye = eye;
                cam.target = target;
            }
        }
        cam
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn projection_inverts_the_pixel_ray() {
        let cam = Camera {
            eye: DVec3::new(1.0, -4.0, 2.0),
            target: DVec3::new(0.0, 0.0, 0.5),
            up: DVec3::Z,
            fov_y_deg: 50.0,
            width: 64,
            height: 48,
        };
        for (px, py) in [(0.5, 0.5), (31.25, 20.0), (63.5, 47.5)] {
            let p = cam.eye + cam.ray_direction(px, py) * 3.7;
            let (x, y, z) = cam.project(p).unwrap();
            assert!((x - px).abs() < 1e-10 && (y - py).abs() < 1e-10 && z > 0.0);
        }
        assert!(cam.project(cam.eye - (cam.target - cam.eye)).is_none());
    }
}
