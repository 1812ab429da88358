//! Motions of moving objects: where a mover is at a time, as a pose (an offset and a turn about
//! an axis through a pivot), from keyframes and a few periodic patterns.
//!
//! A motion is a function of the simulation time alone, evaluated in `f64` with basic arithmetic
//! (and `sin`/`cos` only to turn an angle into a rotation), so a headless run, a capture and a
//! render at a given time place every mover identically on every machine. Keyframes are offsets
//! from where the object was written; the pose goes through them over `period` seconds, then
//! either starts over ([`Repeat::Loop`], returning from the last key to the first as one more
//! leg), comes back ([`Repeat::PingPong`]) or stays at the last key ([`Repeat::Once`]), holding
//! `pause` seconds at each key. A turn sweeps from 0 at the first key to `turn_deg` at the last
//! along the same progress (a swinging door); `spin_deg_s` adds a steady rotation (a turntable).

use glam::{DQuat, DVec3};

/// What a motion does after its last key.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Repeat {
    /// Back to the first key (one more leg, as long as the others) and round again.
    Loop,
    /// Back through the keys in reverse, and forth again.
    PingPong,
    /// Stay at the last key.
    Once,
}

/// How a mover moves.
#[derive(Clone, Debug, PartialEq)]
pub struct Motion {
    /// Offsets from the object's written place, visited in order (at least one).
    pub keys: Vec<DVec3>,
    /// Seconds from the first key to the last (one pass; a loop's return leg takes one leg more).
    pub period: f64,
    pub repeat: Repeat,
    /// Seconds held at each key.
    pub pause: f64,
    /// Seconds added to the clock before evaluating (movers of one design out of step).
    pub phase: f64,
    /// Ease in and out of each key (smoothstep) rather than move at constant speed.
    pub smooth: bool,
    /// Unit axis of the turn, and the point it passes through (world coordinates, at rest).
    pub axis: DVec3,
    pub pivot: DVec3,
    /// Angle reached at the last key, swept along the keys' progress (degrees).
    pub turn_deg: f64,
    /// Steady rotation about the axis (degrees per second).
    pub spin_deg_s: f64,
}

impl Default for Motion {
    fn default() -> Self {
        Motion {
            keys: vec![DVec3::ZERO],
            period: 1.0,
            repeat: Repeat::PingPong,
            pause: 0.0,
            phase: 0.0,
            smooth: false,
            axis: DVec3::Z,
            pivot: DVec3::ZERO,
            turn_deg: 0.0,
            spin_deg_s: 0.0,
        }
    }
}

/// Where a mover is: a point `p` of it at rest is at `pivot + offset + rotation · (p − pivot)`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pose {
    pub offset: DVec3,
    /// Rotation about the motion's axis, degrees.
    pub angle_deg: f64,
}

/// Most keys a motion may have.
pub const MAX_KEYS: usize = 256;

/// Longest period and pause (s).
pub const MAX_PERIOD: f64 = 1e5;

impl Motion {
    /// Check the motion is well formed: a message for the designer if not.
    pub fn validate(&self) -> Result<(), String> {
        if self.keys.is_empty() || self.keys.len() > MAX_KEYS {
            return Err(format!(
                "keys: needs 1 to {MAX_KEYS} offsets, got {}",
                self.keys.len()
            ));
        }
        if let Some(k) = self.keys.iter().find(|k| !k.is_finite()) {
            return Err(format!("keys: every offset must be finite, got {k}"));
        }
        if !(self.period > 0.0 && self.period <= MAX_PERIOD) {
            return Err(format!(
                "period must be above 0 and at most {MAX_PERIOD} s, got {}",
                self.period
            ));
        }
        if !(0.0..=MAX_PERIOD).contains(&self.pause) {
            return Err(format!(
                "pause must be between 0 and {MAX_PERIOD} s, got {}",
                self.pause
            ));
        }
        for (name, v) in [
            ("phase", self.phase),
            ("turn", self.turn_deg),
            ("spin", self.spin_deg_s),
        ] {
            if !v.is_finite() || v.abs() > 1e6 {
                return Err(format!("{name} must be finite and within 1e6, got {v}"));
            }
        }
        if !self.pivot.is_finite() {
            return Err(format!("pivot must be finite, got {}", self.pivot));
        }
        if !self.axis.is_finite() || (self.axis.length() - 1.0).abs() > 1e-9 {
            return Err(format!(
                "axis must be a finite unit vector, got {}",
                self.axis
            ));
        }
        Ok(())
    }

    /// Does it ever turn (else every pose is an offset alone)?
    pub fn turns(&self) -> bool {
        self.turn_deg != 0.0 || self.spin_deg_s != 0.0
    }

    /// The pose at simulation time `t` seconds.
    pub fn pose(&self, t: f64) -> Pose {
        let t = t + self.phase;
        let n = self.keys.len();
        let legs = match self.repeat {
            Repeat::Loop if n > 1 => n,
            _ => n.saturating_sub(1),
        };
        let spin = self.spin_deg_s * t;
        if legs == 0 {
            return Pose {
                offset: self.keys[0],
                angle_deg: spin,
            };
        }
        let leg_time = self.period / (n.max(2) - 1) as f64;
        let slot = leg_time + self.pause;
        // Position along the keys, in legs: 0 at the first key, `legs` at the end of a pass.
        let pass = slot * legs as f64;
        let along = match self.repeat {
            Repeat::Once => progress(t.clamp(0.0, pass), slot, leg_time, legs),
            Repeat::Loop => progress(t.rem_euclid(pass), slot, leg_time, legs),
            Repeat::PingPong => {
                let u = t.rem_euclid(2.0 * pass);
                if u < pass {
                    progress(u, slot, leg_time, legs)
                } else {
                    legs as f64 - progress(u - pass, slot, leg_time, legs)
                }
            }
        };
        let k = (along.floor() as usize).min(legs - 1);
        let mut f = along - k as f64;
        if self.smooth {
            f = f * f * (3.0 - 2.0 * f);
        }
        let a = self.keys[k % n];
        let b = self.keys[(k + 1) % n];
        let offset = a + (b - a) * f;
        // The turn follows the keys' progress: 0 at the first key, `turn` at the last (a loop's
        // return leg turns back).
        let last = (n - 1).max(1) as f64;
        let key_pos = if k + 1 >= n {
            (1.0 - f) * last
        } else {
            k as f64 + f
        };
        Pose {
            offset,
            angle_deg: self.turn_deg * key_pos / last + spin,
        }
    }

    /// The rotation of a pose.
    pub fn rotation(&self, pose: &Pose) -> DQuat {
        DQuat::from_axis_angle(self.axis, pose.angle_deg.to_radians())
    }

    /// Where the point `p` (world coordinates at rest) is at `pose`.
    pub fn place(&self, pose: &Pose, p: DVec3) -> DVec3 {
        self.pivot + pose.offset + self.rotation(pose) * (p - self.pivot)
    }

    /// Where a point that is at `p` at time `t0`, riding on the mover, is at time `t1`.
    pub fn carry(&self, p: DVec3, t0: f64, t1: f64) -> DVec3 {
        let (a, b) = (self.pose(t0), self.pose(t1));
        let rest = self.rotation(&a).inverse() * (p - self.pivot - a.offset) + self.pivot;
        self.place(&b, rest)
    }
}

/// Legs travelled after `u` seconds of a pass (each leg: `move_time` moving, then the pause).
fn progress(u: f64, slot: f64, move_time: f64, legs: usize) -> f64 {
    let k = ((u / slot).floor() as usize).min(legs - 1);
    let within = u - k as f64 * slot;
    k as f64 + (within / move_time).min(1.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn lift() -> Motion {
        Motion {
            keys: vec![DVec3::ZERO, DVec3::new(0.0, 0.0, 3.0)],
            period: 2.0,
            pause: 1.0,
            ..Motion::default()
        }
    }

    #[test]
    fn ping_pong_visits_both_ends_and_holds() {
        let m = lift();
        assert_eq!(m.pose(0.0).offset, DVec3::ZERO);
        assert!((m.pose(1.0).offset.z - 1.5).abs() < 1e-12);
        // At the top after 2 s, held for the 1 s pause.
        assert_eq!(m.pose(2.0).offset.z, 3.0);
        assert_eq!(m.pose(2.9).offset.z, 3.0);
        // Coming down, and at the bottom again after a whole cycle of 6 s.
        assert!((m.pose(4.0).offset.z - 1.5).abs() < 1e-12);
        assert!(m.pose(6.0).offset.z.abs() < 1e-12);
    }

    #[test]
    fn loop_returns_along_a_last_leg_and_once_stays() {
        let square = Motion {
            keys: vec![DVec3::ZERO, DVec3::X, DVec3::X + DVec3::Y],
            period: 2.0,
            repeat: Repeat::Loop,
            ..Motion::default()
        };
        // Three legs of 1 s: the third goes back to the first key.
        assert!((square.pose(2.5).offset - DVec3::new(0.5, 0.5, 0.0)).length() < 1e-12);
        assert!(square.pose(3.0).offset.length() < 1e-12);
        let once = Motion {
            repeat: Repeat::Once,
            ..lift()
        };
        assert_eq!(once.pose(100.0).offset.z, 3.0);
        assert_eq!(once.pose(-5.0).offset.z, 0.0);
    }

    #[test]
    fn a_rider_keeps_its_place_on_a_turning_mover() {
        let m = Motion {
            spin_deg_s: 90.0,
            pivot: DVec3::new(1.0, 0.0, 0.0),
            ..Motion::default()
        };
        let p = m.carry(DVec3::new(2.0, 0.0, 0.0), 0.0, 1.0);
        assert!((p - DVec3::new(1.0, 1.0, 0.0)).length() < 1e-12, "{p}");
        let back = m.carry(p, 1.0, 0.0);
        assert!((back - DVec3::new(2.0, 0.0, 0.0)).length() < 1e-12);
    }

    #[test]
    fn bad_motions_are_refused() {
        let bad = [
            Motion {
                keys: vec![],
                ..Motion::default()
            },
            Motion {
                period: 0.0,
                ..Motion::default()
            },
            Motion {
                axis: DVec3::new(0.0, 0.0, 2.0),
                ..Motion::default()
            },
            Motion {
                keys: vec![DVec3::new(f64::NAN, 0.0, 0.0)],
                ..Motion::default()
            },
        ];
        for m in bad {
            assert!(m.validate().is_err(), "{m:?}");
        }
        assert!(lift().validate().is_ok());
    }
}
