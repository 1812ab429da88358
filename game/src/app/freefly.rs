//! The free-fly camera (noclip, N): a level designer looks around a level without walking it,
//! through walls and from above. The player's body stays where it was and the simulation is
//! paused (no pickups collected, the timer stopped); switching back returns to the player's eyes,
//! so flying can never leave the player inside geometry.
//!
//! It takes the same [`sim::Input`] the player does (mouse, keys and gamepad already mapped):
//! move along the view (W/S), strafe (A/D), rise with jump (Space), sink with crouch (Ctrl/C),
//! and sprint (Shift) flies four times as fast.

use super::sim;
use engine::Camera;
use glam::{DVec3, Vec3};

/// Flying speed in m/s (sprint multiplies it by [`SPRINT`]).
pub const SPEED: f32 = 6.0;
pub const SPRINT: f32 = 4.0;

/// The free camera's pose.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FreeFly {
    pub position: DVec3,
    /// Degrees, as [`Camera::from_yaw_pitch`]: 0 looks along +Y, positive turns left.
    pub yaw: f32,
    pub pitch: f32,
}

impl FreeFly {
    /// Start where `camera` is, looking where it looks.
    pub fn from_camera(camera: &Camera) -> FreeFly {
        let f = camera.forward.normalize_or(Vec3::Y);
        FreeFly {
            position: camera.position,
            yaw: (-f.x).atan2(f.y).to_degrees(),
            pitch: f.z.clamp(-1.0, 1.0).asin().to_degrees(),
        }
    }

    /// Turn by the input's look and move by its axes for `dt` seconds.
    pub fn update(&mut self, input: &sim::Input, dt: f32) {
        self.yaw = (self.yaw - input.look_delta.x).rem_euclid(360.0);
        self.pitch = (self.pitch + input.look_delta.y).clamp(-89.0, 89.0);
        let cam = self.camera(90.0);
        let (forward, right, _) = cam.basis();
        let axis = input.move_axis.clamp_length_max(1.0);
        let vertical = f32::from(u8::from(input.jump)) - f32::from(u8::from(input.crouch));
        let dir = forward * axis.y + right * axis.x + Vec3::Z * vertical;
        let speed = if input.sprint { SPEED * SPRINT } else { SPEED };
        if dir.is_finite() && dt.is_finite() && dt > 0.0 {
            self.position += (dir * speed * dt).as_dvec3();
        }
    }

    pub fn camera(&self, hfov_deg: f32) -> Camera {
        Camera::from_yaw_pitch(self.position, self.yaw, self.pitch, hfov_deg)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec2;

    #[test]
    fn starts_at_the_camera_and_flies_along_the_view() {
        let cam = Camera::from_yaw_pitch(DVec3::new(1.0, 2.0, 3.0), 30.0, 20.0, 90.0);
        let mut f = FreeFly::from_camera(&cam);
        assert!(
            (f.yaw - 30.0).abs() < 1e-3 && (f.pitch - 20.0).abs() < 1e-3,
            "{f:?}"
        );
        assert!((f.camera(90.0).forward - cam.forward).length() < 1e-5);
        let forward = Input {
            move_axis: Vec2::new(0.0, 1.0),
            ..Input::default()
        };
        f.update(&forward, 0.5);
        let moved = (f.position - cam.position).as_vec3();
        assert!((moved.length() - SPEED * 0.5).abs() < 1e-4, "{moved}");
        assert!(moved.normalize().dot(cam.forward) > 0.9999, "{moved}");
        // Rising goes straight up whatever the view; sprint is faster.
        let before = f.position;
        let up = Input {
            jump: true,
            sprint: true,
            ..Input::default()
        };
        f.update(&up, 0.25);
        let d = f.position - before;
        assert!(d.x.abs() < 1e-9 && d.y.abs() < 1e-9, "{d}");
        assert!((d.z as f32 - SPEED * SPRINT * 0.25).abs() < 1e-4, "{d}");
    }

    #[test]
    fn looking_turns_and_pitch_stops_short_of_straight_up() {
        let mut f = FreeFly {
            position: DVec3::ZERO,
            yaw: 0.0,
            pitch: 0.0,
        };
        let look = Input {
            look_delta: Vec2::new(90.0, 200.0),
            ..Input::default()
        };
        f.update(&look, 0.0);
        assert_eq!(f.yaw, 270.0);
        assert_eq!(f.pitch, 89.0);
        assert!(f.camera(90.0).validate().is_ok());
    }

    use sim::Input;
}
