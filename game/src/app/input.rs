//! Input mapping: keyboard, mouse and gamepad state in, one [`sim::Input`] out.
//!
//! [`map`] is a pure function so it can be tested without a window or a controller: it applies the
//! look sensitivity and Y inversion, the radial stick dead zone, and combines keyboard and gamepad
//! (both work at once) into a move vector no longer than 1. The app collects [`Keys`] from egui and
//! [`Pad`] from gilrs (see `gamepad.rs`) each frame.

use super::sim;
use glam::Vec2;

/// Keyboard state this frame (held keys).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Keys {
    pub forward: bool,
    pub back: bool,
    pub left: bool,
    pub right: bool,
    pub sprint: bool,
    pub jump: bool,
    pub crouch: bool,
    /// The carving tool's trigger (mouse buttons), in its mode.
    pub tool: Option<sim::tool::Mode>,
}

/// Gamepad state this frame. Sticks are raw, in `[-1, 1]`, `y` up (forward / look up).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Pad {
    pub left_stick: Vec2,
    pub right_stick: Vec2,
    pub jump: bool,
    pub crouch: bool,
    pub sprint: bool,
}

/// The settings the mapping depends on.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LookSettings {
    /// Degrees per pixel of mouse motion.
    pub mouse_sensitivity: f32,
    /// Degrees per second at full right-stick deflection.
    pub stick_look_speed: f32,
    /// Radial dead zone of the sticks (fraction of full deflection).
    pub dead_zone: f32,
    pub invert_y: bool,
}

impl From<&super::settings::Settings> for LookSettings {
    fn from(s: &super::settings::Settings) -> Self {
        LookSettings {
            mouse_sensitivity: s.mouse_sensitivity,
            stick_look_speed: s.stick_look_speed,
            dead_zone: s.dead_zone,
            invert_y: s.invert_y,
        }
    }
}

/// A radial dead zone: inside `dead_zone` gives zero, outside is rescaled so the response starts at
/// zero at the edge of the zone and reaches 1 at full deflection (never more).
pub fn apply_dead_zone(v: Vec2, dead_zone: f32) -> Vec2 {
    let len = v.length();
    if !len.is_finite() || len <= dead_zone || dead_zone >= 1.0 {
        return Vec2::ZERO;
    }
    let scaled = ((len - dead_zone) / (1.0 - dead_zone)).min(1.0);
    v / len * scaled
}

/// Combine this frame's devices into the simulation's input.
///
/// `mouse_delta` is in pixels with `y` down (as egui reports it); `dt` is the frame time in seconds
/// (the stick turns at a rate, the mouse by a distance).
pub fn map(keys: &Keys, mouse_delta: Vec2, pad: &Pad, s: &LookSettings, dt: f32) -> sim::Input {
    let mut kb = Vec2::ZERO;
    if keys.forward {
        kb.y += 1.0;
    }
    if keys.back {
        kb.y -= 1.0;
    }
    if keys.right {
        kb.x += 1.0;
    }
    if keys.left {
        kb.x -= 1.0;
    }
    let move_axis = (kb.normalize_or_zero() + apply_dead_zone(pad.left_stick, s.dead_zone))
        .clamp_length_max(1.0);

    let mouse = if mouse_delta.is_finite() {
        Vec2::new(mouse_delta.x, -mouse_delta.y) * s.mouse_sensitivity
    } else {
        Vec2::ZERO
    };
    let stick = apply_dead_zone(pad.right_stick, s.dead_zone) * s.stick_look_speed * dt.max(0.0);
    let mut look_delta = mouse + stick;
    if s.invert_y {
        look_delta.y = -look_delta.y;
    }

    sim::Input {
        move_axis,
        look_delta,
        jump: keys.jump || pad.jump,
        sprint: keys.sprint || pad.sprint,
        crouch: keys.crouch || pad.crouch,
        tool: keys.tool,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn look() -> LookSettings {
        LookSettings {
            mouse_sensitivity: 0.1,
            stick_look_speed: 180.0,
            dead_zone: 0.2,
            invert_y: false,
        }
    }

    fn close(a: Vec2, b: Vec2) -> bool {
        (a - b).length() < 1e-5
    }

    #[test]
    fn keyboard_moves_and_diagonals_are_unit_length() {
        let keys = Keys {
            forward: true,
            right: true,
            ..Keys::default()
        };
        let i = map(&keys, Vec2::ZERO, &Pad::default(), &look(), 0.016);
        assert!(close(i.move_axis, Vec2::new(1.0, 1.0).normalize()));
        let opposite = Keys {
            forward: true,
            back: true,
            ..Keys::default()
        };
        let i = map(&opposite, Vec2::ZERO, &Pad::default(), &look(), 0.016);
        assert_eq!(i.move_axis, Vec2::ZERO);
    }

    #[test]
    fn mouse_sensitivity_scales_and_mouse_down_pitches_down() {
        let i = map(
            &Keys::default(),
            Vec2::new(10.0, 20.0),
            &Pad::default(),
            &look(),
            0.016,
        );
        assert!(
            close(i.look_delta, Vec2::new(1.0, -2.0)),
            "{:?}",
            i.look_delta
        );
        let fast = LookSettings {
            mouse_sensitivity: 0.3,
            ..look()
        };
        let i = map(
            &Keys::default(),
            Vec2::new(10.0, 0.0),
            &Pad::default(),
            &fast,
            0.016,
        );
        assert!(close(i.look_delta, Vec2::new(3.0, 0.0)));
    }

    #[test]
    fn invert_y_flips_mouse_and_stick_pitch_only() {
        let inv = LookSettings {
            invert_y: true,
            ..look()
        };
        let pad = Pad {
            right_stick: Vec2::new(0.0, 1.0),
            ..Pad::default()
        };
        let normal = map(&Keys::default(), Vec2::new(5.0, 20.0), &pad, &look(), 0.1);
        let inverted = map(&Keys::default(), Vec2::new(5.0, 20.0), &pad, &inv, 0.1);
        assert_eq!(normal.look_delta.x, inverted.look_delta.x);
        assert_eq!(normal.look_delta.y, -inverted.look_delta.y);
        // Stick up at full deflection turns 180 °/s · 0.1 s = 18° up, mouse 20 px down = 2° down.
        assert!(
            (normal.look_delta.y - 16.0).abs() < 1e-4,
            "{:?}",
            normal.look_delta
        );
    }

    #[test]
    fn dead_zone_ignores_drift_and_rescales_beyond_it() {
        assert_eq!(apply_dead_zone(Vec2::new(0.1, 0.1), 0.2), Vec2::ZERO);
        assert_eq!(apply_dead_zone(Vec2::new(0.2, 0.0), 0.2), Vec2::ZERO);
        assert!(close(
            apply_dead_zone(Vec2::new(0.6, 0.0), 0.2),
            Vec2::new(0.5, 0.0)
        ));
        assert!(close(
            apply_dead_zone(Vec2::new(0.0, -1.0), 0.2),
            Vec2::new(0.0, -1.0)
        ));
        // Corners of a square gate (length √2) still top out at 1.
        assert!((apply_dead_zone(Vec2::ONE, 0.2).length() - 1.0).abs() < 1e-6);
        assert_eq!(apply_dead_zone(Vec2::new(f32::NAN, 0.0), 0.2), Vec2::ZERO);
        let drift = Pad {
            left_stick: Vec2::new(0.15, -0.1),
            right_stick: Vec2::new(-0.1, 0.12),
            ..Pad::default()
        };
        let i = map(&Keys::default(), Vec2::ZERO, &drift, &look(), 0.016);
        assert_eq!(i.move_axis, Vec2::ZERO);
        assert_eq!(i.look_delta, Vec2::ZERO);
    }

    #[test]
    fn keyboard_and_gamepad_combine_clamped_to_unit_length() {
        let keys = Keys {
            forward: true,
            ..Keys::default()
        };
        let pad = Pad {
            left_stick: Vec2::new(1.0, 0.0),
            jump: true,
            sprint: true,
            ..Pad::default()
        };
        let i = map(&keys, Vec2::ZERO, &pad, &look(), 0.016);
        assert!((i.move_axis.length() - 1.0).abs() < 1e-6);
        assert!(close(i.move_axis, Vec2::new(1.0, 1.0).normalize()));
        assert!(i.jump && i.sprint && !i.crouch);
        // Same direction from both devices does not exceed 1 either.
        let pad_fwd = Pad {
            left_stick: Vec2::new(0.0, 1.0),
            ..Pad::default()
        };
        let i = map(&keys, Vec2::ZERO, &pad_fwd, &look(), 0.016);
        assert!(close(i.move_axis, Vec2::new(0.0, 1.0)));
        let crouch = Keys {
            crouch: true,
            ..Keys::default()
        };
        assert!(map(&crouch, Vec2::ZERO, &Pad::default(), &look(), 0.016).crouch);
    }

    #[test]
    fn stick_look_is_a_rate_and_non_finite_mouse_is_ignored() {
        let pad = Pad {
            right_stick: Vec2::new(1.0, 0.0),
            ..Pad::default()
        };
        let a = map(&Keys::default(), Vec2::ZERO, &pad, &look(), 1.0 / 60.0);
        let b = map(&Keys::default(), Vec2::ZERO, &pad, &look(), 1.0 / 30.0);
        assert!((b.look_delta.x - 2.0 * a.look_delta.x).abs() < 1e-4);
        assert!((a.look_delta.x - 3.0).abs() < 1e-4);
        let i = map(
            &Keys::default(),
            Vec2::new(f32::INFINITY, 1.0),
            &Pad::default(),
            &look(),
            0.016,
        );
        assert_eq!(i.look_delta, Vec2::ZERO);
    }
}
