//! The game simulation: the player in a level, advanced on a fixed 120 Hz timestep, using only the
//! engine's collision queries ([`engine::query::Collider`]).
//!
//! [`World`] owns the level, the player ([`player`]), the pickups ([`pickups`]) and the clock
//! ([`clock`]); the window calls [`World::update`] once per frame with that frame's [`Input`] and
//! duration and gets back the [`Event`]s to play sounds for, then renders [`World::render_scene`] from
//! [`World::camera`]. Finding a free spot to stand lives in [`spawn`].

pub mod clock;
pub mod pickups;
pub mod player;
pub mod spawn;

use clock::{Clock, TICK_DT};
use engine::query::Collider;
use engine::{Camera, Scene};
use glam::{DVec3, Vec2, Vec3};
use pickups::Pickups;
use player::{Player, Tuning};
use std::sync::Arc;

/// One frame's player input.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Input {
    /// x strafes right, y moves forward; each in `-1..=1` (longer vectors are normalised).
    pub move_axis: Vec2,
    /// Degrees this frame: x turns right, y looks up.
    pub look_delta: Vec2,
    pub jump: bool,
    pub sprint: bool,
    pub crouch: bool,
}

/// Something that happened, for sounds and the HUD.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Event {
    Footstep,
    Jump,
    /// Landed after a fall, at `speed` m/s downwards.
    Land {
        speed: f32,
    },
    Pickup,
    LevelComplete,
    /// Fell out of the level and was put back at the spawn.
    Respawn,
}

/// How far below the level's lowest finite object the player may fall before respawning (m).
pub const FALL_LIMIT: f32 = 30.0;

/// The player in a level.
pub struct World {
    scene: Arc<Scene>,
    collider: Collider,
    render: Arc<Scene>,
    tuning: Tuning,
    player: Player,
    /// Feet position at the start of the last tick (for interpolating the camera).
    previous: Vec3,
    pickups: Pickups,
    spawn: (Vec3, f32),
    kill_z: f32,
    clock: Clock,
    elapsed: f64,
    ticks: u64,
    stride_left: f32,
    max_penetration: f32,
}

impl World {
    /// Start `scene`: the player at its spawn (or on the floor below its camera), all pickups out.
    pub fn new(scene: Arc<Scene>) -> World {
        let tuning = Tuning::default();
        let collider = Collider::new(&scene);
        let spawn = spawn::spawn_point(&collider, &scene, &tuning);
        let pickups = Pickups::new(&scene.env.pickups);
        let render = Arc::new(pickups.render_scene(&scene));
        let kill_z = kill_z(&scene, spawn.0);
        World {
            player: Player::new(spawn.0, spawn.1, &tuning),
            previous: spawn.0,
            scene,
            collider,
            render,
            tuning,
            pickups,
            spawn,
            kill_z,
            clock: Clock::default(),
            elapsed: 0.0,
            ticks: 0,
            stride_left: 0.0,
            max_penetration: 0.0,
        }
    }

    /// Advance by one frame of `frame_dt` seconds (clamped to [`clock::MAX_FRAME_DT`]) with `input`;
    /// returns what happened, in order.
    pub fn update(&mut self, input: &Input, frame_dt: f64) -> Vec<Event> {
        self.player.look(input.look_delta);
        let mut events = Vec::new();
        for _ in 0..self.clock.advance(frame_dt) {
            self.tick(input, &mut events);
        }
        events
    }

    /// One fixed tick.
    fn tick(&mut self, input: &Input, events: &mut Vec<Event>) {
        let t = &self.tuning;
        self.previous = self.player.position;
        let out = self.player.tick(&self.collider, input, TICK_DT as f32, t);
        self.ticks += 1;
        self.max_penetration = self.max_penetration.max(out.penetration);
        if out.jumped {
            events.push(Event::Jump);
        }
        if let Some(speed) = out.landed.filter(|&s| s >= t.min_land_speed) {
            events.push(Event::Land { speed });
        }
        self.stride_left += out.walked;
        if self.stride_left >= t.stride {
            self.stride_left -= t.stride;
            events.push(Event::Footstep);
        }
        if !self.pickups.is_complete() {
            self.elapsed += TICK_DT;
        }
        let (a, b) = Player::capsule(self.player.position, self.player.height, t);
        let taken = self.pickups.collect(a, b, t.radius);
        if taken > 0 {
            events.extend(std::iter::repeat_n(Event::Pickup, taken));
            self.render = Arc::new(self.pickups.render_scene(&self.scene));
            if self.pickups.is_complete() {
                events.push(Event::LevelComplete);
            }
        }
        if self.player.position.z < self.kill_z || !self.player.position.is_finite() {
            self.respawn();
            events.push(Event::Respawn);
        }
    }

    fn respawn(&mut self) {
        let yaw = self.spawn.1;
        self.player = Player::new(self.spawn.0, yaw, &self.tuning);
        self.previous = self.spawn.0;
        self.stride_left = 0.0;
    }

    /// The player's eye camera (interpolated between the last two ticks), +Z up.
    pub fn camera(&self, hfov_deg: f32) -> Camera {
        let feet = self.previous.lerp(self.player.position, self.clock.alpha());
        let eye = feet + Vec3::Z * self.player.eye;
        Camera::from_yaw_pitch(eye.as_dvec3(), self.player.yaw, self.player.pitch, hfov_deg)
    }

    /// Swap in a reloaded level. The player keeps their position unless it is now inside geometry
    /// (then: the nearest free floor, else the new spawn). Pickups are kept if the level's pickup list
    /// is unchanged, otherwise they restart from the new list.
    pub fn set_scene(&mut self, scene: Arc<Scene>) {
        self.collider = Collider::new(&scene);
        self.spawn = spawn::spawn_point(&self.collider, &scene, &self.tuning);
        self.kill_z = kill_z(&scene, self.spawn.0);
        let (gap, _) = self.player.clearance(&self.collider, &self.tuning);
        if gap < 0.0 {
            let near = self.player.position + Vec3::Z * self.tuning.height;
            let feet =
                spawn::free_floor_near(&self.collider, near, &self.tuning).unwrap_or(self.spawn.0);
            self.player.position = feet;
            self.player.velocity = Vec3::ZERO;
            self.player.on_ground = false;
            self.previous = feet;
        }
        if !self.pickups.same_positions(&scene.env.pickups) {
            self.pickups = Pickups::new(&scene.env.pickups);
        }
        self.render = Arc::new(self.pickups.render_scene(&scene));
        self.scene = scene;
    }

    /// The level plus a glowing sphere per remaining pickup (rebuilt only when that changes).
    pub fn render_scene(&self) -> Arc<Scene> {
        self.render.clone()
    }

    /// The level as loaded (no pickups), for collision.
    pub fn scene(&self) -> &Arc<Scene> {
        &self.scene
    }

    pub fn collider(&self) -> &Collider {
        &self.collider
    }

    pub fn player(&self) -> &Player {
        &self.player
    }

    pub fn tuning(&self) -> &Tuning {
        &self.tuning
    }

    /// Feet position in world coordinates.
    pub fn position(&self) -> DVec3 {
        self.player.position.as_dvec3()
    }

    pub fn pickups_collected(&self) -> usize {
        self.pickups.collected()
    }

    pub fn pickups_total(&self) -> usize {
        self.pickups.total()
    }

    /// Positions of the pickups not yet collected.
    pub fn pickups_remaining(&self) -> Vec<DVec3> {
        self.pickups.remaining()
    }

    /// Simulated seconds played (stops when the level is complete).
    pub fn elapsed(&self) -> f64 {
        self.elapsed
    }

    /// Fixed ticks simulated so far.
    pub fn ticks(&self) -> u64 {
        self.ticks
    }

    /// All pickups collected (a level without pickups is never complete).
    pub fn is_complete(&self) -> bool {
        self.pickups.is_complete()
    }

    /// Deepest the capsule has been inside geometry at the end of a move, before depenetration (m).
    pub fn max_penetration(&self) -> f32 {
        self.max_penetration
    }

    /// Where the player starts (feet) and the start heading in degrees.
    pub fn spawn(&self) -> (Vec3, f32) {
        self.spawn
    }

    /// Feet height below which the player respawns.
    pub fn kill_z(&self) -> f32 {
        self.kill_z
    }

    /// Put the player at `feet` with heading `yaw_deg`, at rest (tests, debugging).
    pub fn teleport(&mut self, feet: Vec3, yaw_deg: f32) {
        self.player = Player::new(feet, yaw_deg, &self.tuning);
        self.previous = feet;
    }

    /// Replace the player's velocity (tests, debugging).
    pub fn set_velocity(&mut self, v: Vec3) {
        self.player.velocity = v;
        self.player.on_ground = false;
    }
}

fn kill_z(scene: &Scene, spawn: Vec3) -> f32 {
    let b = scene.finite_bounds();
    let low = if b.is_empty() {
        spawn.z as f64
    } else {
        b.lo.z.min(spawn.z as f64)
    };
    (low as f32) - FALL_LIMIT
}
