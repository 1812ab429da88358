//! Frame-level culling: the view frustum (four side planes through the camera and a far distance)
//! against camera-relative object boxes.

use crate::bounds::Aabb32;
use crate::camera::View;
use crate::scene::Scene;
use glam::{DVec3, Vec3};

/// The ids of the objects of `scene` whose boxes, relative to `origin`, `frustum` touches (the
/// frame's cull, and the objects [`crate::cost`] estimates over).
pub fn visible(scene: &Scene, origin: DVec3, frustum: &Frustum) -> Vec<u32> {
    let mut ids = Vec::new();
    scene
        .bvh()
        .query(|b| frustum.touches(&b.relative_to(origin)), &mut ids);
    ids
}

/// The view frustum in camera-relative coordinates.
#[derive(Clone, Copy, Debug)]
pub struct Frustum {
    /// Inward normals of the side planes (all planes pass through the camera).
    planes: [Vec3; 4],
    far: f32,
}

impl Frustum {
    pub fn new(view: &View, far: f32) -> Frustum {
        let [tl, tr, bl, br] = view.corner_dirs();
        let f = view.forward();
        let inward = |a: Vec3, b: Vec3| {
            let n = a.cross(b);
            if n.dot(f) < 0.0 {
                -n
            } else {
                n
            }
        };
        Frustum {
            planes: [
                inward(tl, bl),
                inward(tr, br),
                inward(tl, tr),
                inward(bl, br),
            ],
            far,
        }
    }

    /// Can anything in the box be seen?
    pub fn touches(&self, b: &Aabb32) -> bool {
        if b.distance(Vec3::ZERO) > self.far {
            return false;
        }
        self.planes.iter().all(|n| {
            // The box corner farthest along n; skip zero components (0 · inf would be NaN).
            let mut s = 0.0;
            for i in 0..3 {
                if n[i] > 0.0 {
                    s += n[i] * b.hi[i];
                } else if n[i] < 0.0 {
                    s += n[i] * b.lo[i];
                }
            }
            s >= -1e-4 * n.length()
        })
    }
}
