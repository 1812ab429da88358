//! Pinhole cameras, the per-frame view (pixel → ray), and camera paths for captures.
//!
//! The image plane is at distance 1 in front of the camera, pixel `(x, y)` is sampled through its centre
//! `(x + 0.5, y + 0.5)`, image `y` grows downward, and the horizontal field of view sets the pixel size:
//! `pixel_size = 2 tan(hfov / 2) / width`. World +Z is up.

use crate::primitive::{Lane, V3};
use glam::{DVec3, Vec3};

/// A camera in world space.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Camera {
    pub position: DVec3,
    /// Viewing direction (unit length).
    pub forward: Vec3,
    /// Approximate up direction (need not be orthogonal to `forward`).
    pub up: Vec3,
    /// Horizontal field of view in degrees, in `(0, 180)`.
    pub hfov_deg: f32,
}

/// Smallest and largest horizontal field of view accepted.
pub const FOV_RANGE: (f32, f32) = (0.01, 179.0);

impl Default for Camera {
    fn default() -> Self {
        Camera::look_at(DVec3::new(0.0, -10.0, 2.0), DVec3::ZERO, 60.0)
    }
}

impl Camera {
    /// Camera at `position` looking at `target`, +Z up.
    pub fn look_at(position: DVec3, target: DVec3, hfov_deg: f32) -> Camera {
        let f = (target - position).as_vec3();
        Camera {
            position,
            forward: f.normalize_or(Vec3::Y),
            up: Vec3::Z,
            hfov_deg,
        }
    }

    /// Camera from yaw (degrees, around +Z, 0 = looking along +Y, positive turns left) and pitch (degrees up).
    pub fn from_yaw_pitch(position: DVec3, yaw_deg: f32, pitch_deg: f32, hfov_deg: f32) -> Camera {
        let (y, p) = (yaw_deg.to_radians(), pitch_deg.to_radians());
        Camera {
            position,
            forward: Vec3::new(-y.sin() * p.cos(), y.cos() * p.cos(), p.sin()),
            up: Vec3::Z,
            hfov_deg,
        }
    }

    /// A clear error if this camera cannot render (NaN/Inf, zero or degenerate vectors, bad FOV).
    pub fn validate(&self) -> Result<(), String> {
        if !self.position.is_finite() {
            return Err(format!("camera position is not finite: {}", self.position));
        }
        if !self.forward.is_finite() || self.forward.length() < 1e-6 {
            return Err(format!("camera direction is invalid: {}", self.forward));
        }
        if !self.up.is_finite() || self.up.length() < 1e-6 {
            return Err(format!("camera up vector is invalid: {}", self.up));
        }
        if self.forward.normalize().cross(self.up.normalize()).length() < 1e-6 {
            return Err("camera direction is parallel to its up vector".into());
        }
        if !(self.hfov_deg >= FOV_RANGE.0 && self.hfov_deg <= FOV_RANGE.1) {
            return Err(format!(
                "field of view must be between {} and {} degrees, got {}",
                FOV_RANGE.0, FOV_RANGE.1, self.hfov_deg
            ));
        }
        Ok(())
    }

    /// The orthonormal basis (forward, right, up) of this camera.
    pub fn basis(&self) -> (Vec3, Vec3, Vec3) {
        let f = self.forward.normalize();
        let r = f.cross(self.up).normalize();
        let u = r.cross(f);
        (f, r, u)
    }

    /// Per-frame ray setup for an image of `width × height` pixels.
    pub fn view(&self, width: u32, height: u32) -> View {
        let (f, r, u) = self.basis();
        let pixel_size = 2.0 * (self.hfov_deg.to_radians() * 0.5).tan() / width as f32;
        View {
            forward: f,
            right: r * pixel_size,
            down: -u * pixel_size,
            origin_px: (width as f32 * 0.5, height as f32 * 0.5),
            pixel_size,
            width,
            height,
        }
    }
}

/// What a frame needs to turn pixel coordinates into camera-relative rays.
#[derive(Clone, Copy, Debug)]
pub struct View {
    forward: Vec3,
    /// `right * pixel_size`.
    right: Vec3,
    /// `-up * pixel_size`.
    down: Vec3,
    origin_px: (f32, f32),
    /// Width of one pixel on the image plane at distance 1.
    pub pixel_size: f32,
    pub width: u32,
    pub height: u32,
}

impl View {
    /// Unit direction through image point `(x, y)` (pixel centres are at `+0.5`).
    #[inline]
    pub fn dir(&self, x: f32, y: f32) -> Vec3 {
        self.ray(x, y).normalize()
    }

    /// Unnormalised direction through image point `(x, y)`: the point on the image plane at
    /// distance 1 ([`View::dir`] is this, normalised).
    #[inline]
    pub fn ray(&self, x: f32, y: f32) -> Vec3 {
        self.forward + self.right * (x - self.origin_px.0) + self.down * (y - self.origin_px.1)
    }

    /// How [`View::ray`] changes from one pixel to the next on the right.
    #[inline]
    pub fn ray_dx(&self) -> Vec3 {
        self.right
    }

    /// The cone around the pixel rays of the quad `x0..x0+w, y0..y0+h`: its unit centre direction and
    /// slope `s = tan α` bounding the angle to every pixel-centre ray of the quad. With the centre's
    /// image-plane point `c` (`|c| ≥ 1`) and a pixel-centre offset `δ` in the plane, `tan α ≤ |δ| / (|c| − |δ|)`.
    #[inline]
    pub fn quad_cone(&self, x0: u32, y0: u32, w: u32, h: u32) -> (Vec3, f32) {
        let (cx, cy) = (x0 as f32 + w as f32 * 0.5, y0 as f32 + h as f32 * 0.5);
        let c = self.forward
            + self.right * (cx - self.origin_px.0)
            + self.down * (cy - self.origin_px.1);
        let len = c.length();
        // The same rounding as `pixel_dir`, so a 1x1 quad's axis is exactly its pixel's ray.
        let dir = self.dir(cx, cy);
        if w == 1 && h == 1 {
            return (dir, 0.0);
        }
        let (dx, dy) = ((w - 1) as f32 * 0.5, (h - 1) as f32 * 0.5);
        let delta = (dx * dx + dy * dy).sqrt() * self.pixel_size;
        let s = if len > 2.0 * delta {
            delta / (len - delta)
        } else {
            // A quad this wide (an enormous field of view): measure the corner rays directly.
            let (x1, y1) = (x0 + w - 1, y0 + h - 1);
            let cmin = [(x0, y0), (x1, y0), (x0, y1), (x1, y1)]
                .iter()
                .map(|&(x, y)| dir.dot(self.pixel_dir(x, y)))
                .fold(1.0f32, f32::min)
                .clamp(1e-6, 1.0);
            (1.0 - cmin * cmin).max(0.0).sqrt() / cmin
        };
        // Slightly enlarged to absorb rounding.
        (dir, s * 1.0001 + 1e-7)
    }

    /// Unit direction through the centre of pixel `(x, y)`.
    #[inline]
    pub fn pixel_dir(&self, x: u32, y: u32) -> Vec3 {
        self.dir(x as f32 + 0.5, y as f32 + 0.5)
    }

    /// [`View::dir`] at one image point per lane, with the same operations in the same order (so
    /// each lane is bit for bit the scalar direction).
    #[inline(always)]
    pub fn dir_lanes<L: Lane>(&self, x: L, y: L) -> V3<L> {
        let (a, b) = (
            x - L::splat(self.origin_px.0),
            y - L::splat(self.origin_px.1),
        );
        let axis = |i: usize| {
            L::splat(self.forward[i]) + L::splat(self.right[i]) * a + L::splat(self.down[i]) * b
        };
        let r = V3::new(axis(0), axis(1), axis(2));
        r * (L::splat(1.0) / r.length())
    }

    /// Unit view direction.
    pub fn forward(&self) -> Vec3 {
        self.forward
    }

    /// Image point `(x, y)` that the camera-relative point `p` projects to (the inverse of
    /// [`View::ray`]), or `None` for a point not in front of the camera (at most `near` along the
    /// view direction). For drawing over a frame, e.g. an object's box.
    pub fn project(&self, p: Vec3, near: f32) -> Option<(f32, f32)> {
        let z = p.dot(self.forward);
        if z.is_nan() || z <= near {
            return None;
        }
        let q = p / z;
        let px2 = self.pixel_size * self.pixel_size;
        Some((
            self.origin_px.0 + q.dot(self.right) / px2,
            self.origin_px.1 + q.dot(self.down) / px2,
        ))
    }

    /// Unnormalised directions through the four image corners (for frustum culling).
    pub fn corner_dirs(&self) -> [Vec3; 4] {
        let (w, h) = (self.width as f32, self.height as f32);
        [(0.0, 0.0), (w, 0.0), (0.0, h), (w, h)].map(|(x, y)| self.dir(x, y))
    }
}

/// One keyframe of a camera path.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Keyframe {
    pub position: DVec3,
    pub target: DVec3,
}

/// A named flythrough: keyframes visited at equal time intervals, Catmull–Rom interpolated.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct CameraPath {
    pub keys: Vec<Keyframe>,
}

impl CameraPath {
    /// The camera at `u ∈ [0, 1]` along the path (the first key for an empty or one-key path).
    pub fn sample(&self, u: f64, hfov_deg: f32) -> Option<Camera> {
        let n = self.keys.len();
        if n == 0 {
            return None;
        }
        if n == 1 {
            let k = self.keys[0];
            return Some(Camera::look_at(k.position, k.target, hfov_deg));
        }
        let x = u.clamp(0.0, 1.0) * (n - 1) as f64;
        let i = (x.floor() as usize).min(n - 2);
        let f = x - i as f64;
        let at = |j: isize| self.keys[j.clamp(0, n as isize - 1) as usize];
        let cr = |a: DVec3, b: DVec3, c: DVec3, d: DVec3| {
            let f2 = f * f;
            let f3 = f2 * f;
            0.5 * ((2.0 * b)
                + (-a + c) * f
                + (2.0 * a - 5.0 * b + 4.0 * c - d) * f2
                + (-a + 3.0 * b - 3.0 * c + d) * f3)
        };
        let (k0, k1, k2, k3) = (
            at(i as isize - 1),
            at(i as isize),
            at(i as isize + 1),
            at(i as isize + 2),
        );
        let pos = cr(k0.position, k1.position, k2.position, k3.position);
        let tgt = cr(k0.target, k1.target, k2.target, k3.target);
        Some(Camera::look_at(pos, tgt, hfov_deg))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_pixel_ray_projects_back_to_its_pixel_and_points_behind_do_not_project() {
        let cam = Camera::from_yaw_pitch(DVec3::new(3.0, -2.0, 1.5), 37.0, -12.0, 75.0);
        let view = cam.view(1280, 720);
        for (x, y) in [
            (0.5, 0.5),
            (640.0, 360.0),
            (1279.5, 719.5),
            (100.25, 600.75),
        ] {
            let p = view.dir(x, y) * 7.5;
            let (px, py) = view.project(p, 0.01).unwrap();
            assert!(
                (px - x).abs() < 1e-2 && (py - y).abs() < 1e-2,
                "{x},{y} -> {px},{py}"
            );
        }
        assert_eq!(view.project(-view.forward() * 2.0, 0.01), None);
        assert_eq!(view.project(view.forward() * 0.005, 0.01), None);
    }
}
