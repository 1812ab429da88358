//! The first-person character controller: a vertical capsule moved by conservative sweeps against the
//! scene's distance field, with walking, sprinting, crouching, jumping, gravity, ground snapping,
//! walkable slopes, step-up of small ledges, sliding along walls and depenetration.
//!
//! The capsule's feet hover [`Tuning::ground_gap`] above the floor, so horizontal sweeps glide over it
//! without touching; every move goes through [`Collider::sweep_capsule`], which never crosses a surface,
//! so no speed the controller allows can tunnel through a wall.

use super::Input;
use engine::query::Collider;
use glam::{Vec2, Vec3};

/// The controller's constants.
#[derive(Clone, Debug, PartialEq)]
pub struct Tuning {
    /// Capsule radius (m).
    pub radius: f32,
    /// Standing and crouched capsule heights, feet to top (m).
    pub height: f32,
    pub crouch_height: f32,
    /// Eye below the top of the capsule (m): eye height 1.6 standing.
    pub eye_below_top: f32,
    /// Ground speeds (m/s).
    pub walk_speed: f32,
    pub sprint_speed: f32,
    pub crouch_speed: f32,
    /// Horizontal acceleration on the ground and in the air (m/s²).
    pub ground_accel: f32,
    pub air_accel: f32,
    /// Gravity (m/s², pointing −Z).
    pub gravity: f32,
    /// Height of a standing jump (m); the take-off speed is `sqrt(2 g h)`.
    pub jump_height: f32,
    /// Fastest fall, and fastest speed overall (m/s).
    pub terminal_velocity: f32,
    /// Steepest walkable slope (degrees).
    pub max_slope_deg: f32,
    /// Highest ledge climbed without jumping (m).
    pub step_height: f32,
    /// Gap kept between the feet and the floor while standing (m).
    pub ground_gap: f32,
    /// Distance walked on the ground per footstep (m).
    pub stride: f32,
    /// Slowest landing that is reported as [`super::Event::Land`] (m/s).
    pub min_land_speed: f32,
}

impl Default for Tuning {
    fn default() -> Self {
        Tuning {
            radius: 0.3,
            height: 1.75,
            crouch_height: 1.1,
            eye_below_top: 0.15,
            walk_speed: 4.5,
            sprint_speed: 7.5,
            crouch_speed: 2.2,
            ground_accel: 60.0,
            air_accel: 12.0,
            gravity: 9.81 * 1.5,
            jump_height: 1.0,
            terminal_velocity: 50.0,
            max_slope_deg: 45.0,
            step_height: 0.35,
            ground_gap: 0.03,
            stride: 1.6,
            min_land_speed: 1.5,
        }
    }
}

impl Tuning {
    /// Vertical speed at take-off for a jump of [`Tuning::jump_height`].
    pub fn jump_speed(&self) -> f32 {
        (2.0 * self.gravity * self.jump_height).sqrt()
    }

    /// Smallest `normal.z` of a walkable surface.
    pub fn min_ground_z(&self) -> f32 {
        self.max_slope_deg.to_radians().cos() - 1e-4
    }
}

/// What one tick did, for events and the report.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct TickOutcome {
    pub jumped: bool,
    /// Downward speed at a landing after being airborne.
    pub landed: Option<f32>,
    /// Horizontal distance moved while on the ground (m).
    pub walked: f32,
    /// Deepest the capsule was inside geometry before depenetration (m, ≤ 0 when clear).
    pub penetration: f32,
}

/// The player's body.
#[derive(Clone, Debug, PartialEq)]
pub struct Player {
    /// Feet position (bottom of the capsule), world metres, +Z up.
    pub position: Vec3,
    pub velocity: Vec3,
    pub on_ground: bool,
    /// Heading in degrees ([`engine::Camera::from_yaw_pitch`]: 0 looks along +Y, positive turns left).
    pub yaw: f32,
    /// Degrees up from the horizon, within ±89.
    pub pitch: f32,
    pub crouched: bool,
    /// Current capsule height (between the crouched and standing heights).
    pub height: f32,
    /// Eye height above the feet, smoothed when crouching.
    pub eye: f32,
    /// Normal of the floor under the player (valid when `on_ground`).
    pub ground_normal: Vec3,
    /// Height of the floor last stood on.
    pub floor_z: f32,
}

/// The result of sliding a capsule along a motion.
struct Slid {
    feet: Vec3,
    /// Effective contact normals met, in order (for projecting the velocity).
    normals: Vec<Vec3>,
    ground: Option<Vec3>,
    blocked_by_wall: bool,
}

impl Player {
    /// A player standing at `feet`, looking along `yaw_deg`.
    pub fn new(feet: Vec3, yaw_deg: f32, t: &Tuning) -> Player {
        Player {
            position: feet,
            velocity: Vec3::ZERO,
            on_ground: false,
            yaw: yaw_deg,
            pitch: 0.0,
            crouched: false,
            height: t.height,
            eye: t.height - t.eye_below_top,
            ground_normal: Vec3::Z,
            floor_z: feet.z,
        }
    }

    /// Centres of the capsule's end spheres for feet at `feet` and height `h`.
    pub fn capsule(feet: Vec3, h: f32, t: &Tuning) -> (Vec3, Vec3) {
        (
            feet + Vec3::Z * t.radius,
            feet + Vec3::Z * (h - t.radius).max(t.radius),
        )
    }

    /// Smallest clearance between the capsule and the scene (negative: inside) and the push-out normal.
    pub fn clearance(&self, col: &Collider, t: &Tuning) -> (f32, Vec3) {
        let (a, b) = Self::capsule(self.position, self.height, t);
        col.capsule_clearance(a, b, t.radius)
    }

    /// Unit horizontal forward and right vectors for the current yaw.
    pub fn basis(&self) -> (Vec3, Vec3) {
        let y = self.yaw.to_radians();
        let f = Vec3::new(-y.sin(), y.cos(), 0.0);
        (f, Vec3::new(y.cos(), y.sin(), 0.0))
    }

    /// Apply a look delta (degrees: x turns right, y looks up).
    pub fn look(&mut self, delta: Vec2) {
        let d = if delta.is_finite() { delta } else { Vec2::ZERO };
        self.yaw = (self.yaw - d.x).rem_euclid(360.0);
        self.pitch = (self.pitch + d.y).clamp(-89.0, 89.0);
    }

    fn sweep(&self, col: &Collider, feet: Vec3, motion: Vec3, t: &Tuning) -> engine::query::Sweep {
        let (a, b) = Self::capsule(feet, self.height, t);
        col.sweep_capsule(a, b, t.radius, motion)
    }

    /// Slide from `feet` along `motion`: sweep, stop at contacts, remove the motion into each contact
    /// normal, up to four contacts. On the ground, steep contacts are treated as vertical walls so that
    /// walking into them never lifts the player.
    fn slide(&self, col: &Collider, feet: Vec3, motion: Vec3, grounded: bool, t: &Tuning) -> Slid {
        let mut out = Slid {
            feet,
            normals: Vec::new(),
            ground: None,
            blocked_by_wall: false,
        };
        let mut remaining = motion;
        for _ in 0..4 {
            if remaining.length_squared() < 1e-12 {
                break;
            }
            let sw = self.sweep(col, out.feet, remaining, t);
            out.feet += remaining * sw.fraction;
            let Some(n) = sw.normal else { break };
            remaining *= 1.0 - sw.fraction;
            let mut n_eff = n;
            if n.z >= t.min_ground_z() {
                out.ground = Some(n);
            } else {
                out.blocked_by_wall = true;
                let h = Vec3::new(n.x, n.y, 0.0);
                if grounded && n.z > -0.3 && h.length_squared() > 1e-6 {
                    n_eff = h.normalize();
                }
            }
            // In a crease between two contacts, slide along their common edge.
            if let Some(&prev) = out.normals.last() {
                let crease = prev.cross(n_eff);
                if remaining.dot(prev) < 0.0 && crease.length_squared() > 1e-6 {
                    let c = crease.normalize();
                    remaining = c * remaining.dot(c);
                    out.normals.push(n_eff);
                    continue;
                }
            }
            remaining -= n_eff * remaining.dot(n_eff).min(0.0);
            out.normals.push(n_eff);
        }
        out
    }

    /// Remove from the velocity the parts going into the contacts met.
    fn project_velocity(&mut self, normals: &[Vec3]) {
        for &n in normals {
            self.velocity -= n * self.velocity.dot(n).min(0.0);
        }
    }

    /// Distance down to a walkable floor within `max_drop`, its normal and the floor's height.
    fn probe_ground(
        &self,
        col: &Collider,
        feet: Vec3,
        max_drop: f32,
        t: &Tuning,
    ) -> Option<(f32, Vec3, f32)> {
        let sw = self.sweep(col, feet, Vec3::new(0.0, 0.0, -max_drop), t);
        let n = sw.normal?;
        let drop = sw.fraction * max_drop;
        let centre = feet + Vec3::Z * (t.radius - drop);
        let contact = centre - n * t.radius;
        if n.z >= t.min_ground_z() {
            return Some((drop, n, contact.z));
        }
        // Resting on an edge (a stair nosing): ground if the surface just inside the edge is walkable.
        let h = Vec3::new(n.x, n.y, 0.0);
        if n.z > 0.05 && h.length_squared() > 1e-6 {
            let probe = contact - h.normalize() * 0.03 + Vec3::Z * 0.05;
            let hit = col.raycast(probe, -Vec3::Z, 0.12)?;
            if hit.normal.z >= t.min_ground_z() {
                return Some((drop, hit.normal, hit.point.z));
            }
        }
        None
    }

    /// Where a standing capsule dropped from `from` (feet) comes to rest on a walkable floor within
    /// `max_drop` (feet `ground_gap` above it); `None` if `from` is not free or there is no such floor.
    pub fn rest_on_floor(col: &Collider, from: Vec3, max_drop: f32, t: &Tuning) -> Option<Vec3> {
        let probe = Player::new(from, 0.0, t);
        if probe.clearance(col, t).0 < 0.0 {
            return None;
        }
        let (drop, _, _) = probe.probe_ground(col, from, max_drop, t)?;
        Some(from - Vec3::Z * (drop - t.ground_gap))
    }

    /// Put the feet `ground_gap` above a floor that is `drop` below them (moving down, or up by a
    /// conservative sweep); changes under 5 mm are ignored so standing still never jitters.
    fn settle(&mut self, col: &Collider, drop: f32, t: &Tuning) {
        let delta = drop - t.ground_gap;
        if delta.abs() < 0.005 {
            return;
        }
        if delta > 0.0 {
            self.position.z -= delta;
        } else {
            let up = Vec3::new(0.0, 0.0, -delta);
            let sw = self.sweep(col, self.position, up, t);
            self.position += up * sw.fraction;
        }
    }

    /// Can the capsule grow to full height here?
    fn can_stand(&self, col: &Collider, t: &Tuning) -> bool {
        let grow = t.height - self.height;
        if grow <= 0.0 {
            return true;
        }
        let top = self.position + Vec3::Z * (self.height - t.radius);
        col.sweep_sphere(top, t.radius, Vec3::Z * grow).fraction >= 1.0
    }

    /// Advance one tick of `dt` seconds.
    pub fn tick(&mut self, col: &Collider, input: &Input, dt: f32, t: &Tuning) -> TickOutcome {
        let mut out = TickOutcome::default();
        // Crouch: shrink at once, stand up only where there is head room.
        if input.crouch {
            self.crouched = true;
            self.height = t.crouch_height;
        } else if self.crouched && self.can_stand(col, t) {
            self.crouched = false;
            self.height = t.height;
        }
        let eye_target = self.height - t.eye_below_top;
        let eye_step = 4.0 * dt;
        self.eye += (eye_target - self.eye).clamp(-eye_step, eye_step);

        // Wanted horizontal velocity.
        let axis = if input.move_axis.is_finite() {
            input.move_axis.clamp(Vec2::splat(-1.0), Vec2::ONE)
        } else {
            Vec2::ZERO
        };
        let axis = if axis.length() > 1.0 {
            axis.normalize()
        } else {
            axis
        };
        let speed = if self.crouched {
            t.crouch_speed
        } else if input.sprint {
            t.sprint_speed
        } else {
            t.walk_speed
        };
        let (fwd, right) = self.basis();
        let wish = (right * axis.x + fwd * axis.y) * speed;
        let accel = if self.on_ground {
            t.ground_accel
        } else {
            t.air_accel
        };
        let vh = Vec2::new(self.velocity.x, self.velocity.y);
        let target = Vec2::new(wish.x, wish.y);
        let diff = target - vh;
        let max = accel * dt;
        let vh = if diff.length() <= max {
            target
        } else {
            vh + diff.normalize() * max
        };
        self.velocity.x = vh.x;
        self.velocity.y = vh.y;

        if self.on_ground {
            self.velocity.z = 0.0;
            if input.jump {
                self.velocity.z = t.jump_speed();
                self.on_ground = false;
                out.jumped = true;
            }
        }
        if !self.on_ground {
            self.velocity.z = (self.velocity.z - t.gravity * dt).max(-t.terminal_velocity);
        }
        if self.velocity.length() > t.terminal_velocity {
            self.velocity = self.velocity.normalize() * t.terminal_velocity;
        }

        let start = self.position;
        let motion = self.velocity * dt;
        if self.on_ground {
            self.move_on_ground(col, motion, t);
        } else {
            let falling = self.velocity.z;
            let slid = self.slide(col, self.position, motion, false, t);
            self.position = slid.feet;
            self.project_velocity(&slid.normals);
            if let Some(n) = slid.ground.filter(|_| falling <= 0.0) {
                self.land(n, falling, &mut out);
            }
        }

        // Ground: snap down while walking (slopes, stairs down), detect landings while falling.
        if self.on_ground {
            let horiz = Vec2::new(motion.x, motion.y).length();
            match self.probe_ground(col, self.position, t.step_height + horiz + t.ground_gap, t) {
                Some((drop, n, floor)) => {
                    self.ground_normal = n;
                    self.floor_z = floor;
                    self.settle(col, drop, t);
                }
                None => self.on_ground = false,
            }
        } else if self.velocity.z <= 0.0 {
            if let Some((drop, n, floor)) =
                self.probe_ground(col, self.position, 2.0 * t.ground_gap, t)
            {
                let falling = self.velocity.z;
                self.floor_z = floor;
                self.land(n, falling, &mut out);
                self.settle(col, drop, t);
            }
        }

        // Depenetrate along the field's gradient.
        let (gap, _) = self.clearance(col, t);
        out.penetration = -gap;
        if gap < 0.0 {
            self.depenetrate(col, t);
        }
        if self.on_ground {
            let d = self.position - start;
            out.walked = Vec2::new(d.x, d.y).length();
        }
        out
    }

    /// Step out of geometry along the field's gradient (a few steps); is the capsule clear?
    pub fn depenetrate(&mut self, col: &Collider, t: &Tuning) -> bool {
        for _ in 0..8 {
            let (gap, n) = self.clearance(col, t);
            if gap >= 0.0 {
                return true;
            }
            self.position += n * (-gap + 1e-3);
        }
        self.clearance(col, t).0 >= 0.0
    }

    fn land(&mut self, n: Vec3, vz: f32, out: &mut TickOutcome) {
        let was_airborne = !self.on_ground;
        self.on_ground = true;
        self.ground_normal = n;
        self.velocity.z = 0.0;
        if was_airborne {
            out.landed = Some(-vz.min(0.0));
        }
    }

    /// Horizontal motion on the ground, climbing a ledge up to `step_height` when a wall blocks it.
    fn move_on_ground(&mut self, col: &Collider, motion: Vec3, t: &Tuning) {
        let motion = Vec3::new(motion.x, motion.y, 0.0);
        let slid = self.slide(col, self.position, motion, true, t);
        let flat_progress = horizontal(slid.feet - self.position);
        let wanted = horizontal(motion);
        if slid.blocked_by_wall && wanted - flat_progress > 1e-4 {
            if let Some(feet) = self.step_up(col, motion, t) {
                if horizontal(feet - self.position) > flat_progress + 1e-4 {
                    self.position = feet;
                    return;
                }
            }
        }
        self.position = slid.feet;
        self.project_velocity(&slid.normals);
        self.velocity.z = 0.0;
    }

    /// Up by the step height, across, and back down onto a walkable floor; `None` if that fails.
    fn step_up(&self, col: &Collider, motion: Vec3, t: &Tuning) -> Option<Vec3> {
        let up = Vec3::Z * t.step_height;
        let sw = self.sweep(col, self.position, up, t);
        let lifted = sw.fraction * t.step_height;
        if lifted < 0.05 {
            return None;
        }
        let high = self.position + Vec3::Z * lifted;
        let across = self.slide(col, high, motion, true, t);
        let (drop, _, floor) = self.probe_ground(col, across.feet, lifted + t.ground_gap, t)?;
        if floor > self.floor_z + t.step_height + 0.01 {
            return None;
        }
        Some(across.feet - Vec3::Z * (drop - t.ground_gap).max(0.0))
    }
}

fn horizontal(v: Vec3) -> f32 {
    Vec2::new(v.x, v.y).length()
}
