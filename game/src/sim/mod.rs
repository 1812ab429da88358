//! The game simulation: the player in a level, advanced on a fixed 120 Hz timestep, using only the
//! engine's collision queries ([`engine::query::Collider`]).
//!
//! [`World`] owns the level, the player ([`player`]), the pickups ([`pickups`]) and the clock
//! ([`clock`]); the window calls [`World::update`] once per frame with that frame's [`Input`] and
//! duration and gets back the [`Event`]s to play sounds for, then renders [`World::render_scene`] from
//! [`World::camera`]. Finding a free spot to stand lives in [`spawn`].
//!
//! The level's movers follow the simulation clock (tick `n` is at `n / 120` s): each tick first
//! moves them and the collider with them, carries a player standing on one along with it, and
//! pushes the player out of any mover that moved into the capsule; then the player moves against
//! the world as it now is, so the capsule never ends a tick inside a mover. The carving tool
//! ([`tool`]) edits the level through the engine, which rebuilds only what an edit reaches.

pub mod clock;
pub mod pickups;
pub mod player;
pub mod spawn;
pub mod tool;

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
    /// The carving tool's trigger is held, in this mode.
    pub tool: Option<tool::Mode>,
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
    /// The carving tool carved or added material at `at`.
    Edited {
        at: Vec3,
        mode: tool::Mode,
    },
    /// The carving tool could not edit (the message is in [`World::tool_message`]).
    EditRefused,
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
    /// The render scene needs rebuilding (movers moved, the level was edited).
    render_stale: bool,
    /// Simulation time until the tool may fire again (s).
    tool_cooldown: f64,
    tool_message: Option<String>,
    /// Ticks spent standing on a moving object, carves made, edit updates' durations (s).
    rides: u64,
    carves: u64,
    edit_seconds: Vec<f64>,
    /// Ticks on which a mover pushed the player out.
    pushes: u64,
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
            render_stale: false,
            tool_cooldown: 0.0,
            tool_message: None,
            rides: 0,
            carves: 0,
            edit_seconds: Vec::new(),
            pushes: 0,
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
        self.previous = self.player.position;
        self.move_world();
        let t = &self.tuning;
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
        self.tool_cooldown = (self.tool_cooldown - TICK_DT).max(0.0);
        if let Some(mode) = input.tool {
            if self.tool_cooldown <= 0.0 {
                self.tool_cooldown = tool::REPEAT;
                match self.use_tool(mode) {
                    tool::Shot::Done { at, mode } => events.push(Event::Edited { at, mode }),
                    tool::Shot::Refused(m) => {
                        self.tool_message = Some(m);
                        events.push(Event::EditRefused);
                    }
                    tool::Shot::Miss => {}
                }
            }
        }
    }

    /// Move the movers to this tick's time, the collider with them; carry a player standing on
    /// one, and push the player out of any that moved into the capsule.
    fn move_world(&mut self) {
        if self.scene.movers().is_empty() {
            return;
        }
        let t0 = self.scene.time();
        let t1 = (self.ticks + 1) as f64 * TICK_DT;
        let riding = self.standing_on_mover();
        let moved = Arc::make_mut(&mut self.scene).set_time(t1);
        if moved.is_empty() {
            return;
        }
        self.collider.update(&self.scene, &moved);
        self.render_stale = true;
        if let Some(id) = riding {
            if let Some(m) = self.scene.mover(id) {
                let feet = self.player.position.as_dvec3();
                let to = m.motion.carry(feet, t0, t1);
                self.player.position += (to - feet).as_vec3();
                self.previous += (to - feet).as_vec3();
                self.rides += 1;
            }
        }
        let (gap, _) = self.player.clearance(&self.collider, &self.tuning);
        if gap < 0.0 {
            self.pushes += 1;
            if !self.player.depenetrate(&self.collider, &self.tuning) {
                // Caught between a mover and the world: out to the nearest free floor.
                let near = self.player.position + Vec3::Z * self.tuning.height;
                let feet = spawn::free_floor_near(&self.collider, near, &self.tuning)
                    .unwrap_or(self.spawn.0);
                self.player.position = feet;
                self.player.velocity = Vec3::ZERO;
                self.previous = feet;
            }
        }
    }

    /// The mover under the player's feet, if the player stands on one.
    fn standing_on_mover(&self) -> Option<u32> {
        if !self.player.on_ground {
            return None;
        }
        let t = &self.tuning;
        let from = self.player.position + Vec3::Z * t.radius;
        let hit = self.collider.raycast(from, -Vec3::Z, t.radius + 0.2)?;
        self.scene.mover(hit.object).map(|m| m.object)
    }

    /// What the crosshair is on, within the tool's range.
    pub fn aim(&self) -> Option<engine::query::RayHit> {
        let eye = self.player.position + Vec3::Z * self.player.eye;
        let cam = Camera::from_yaw_pitch(eye.as_dvec3(), self.player.yaw, self.player.pitch, 90.0);
        self.collider.raycast(eye, cam.forward, tool::RANGE)
    }

    /// Fire the carving tool along the view.
    fn use_tool(&mut self, mode: tool::Mode) -> tool::Shot {
        let Some(hit) = self.aim() else {
            return tool::Shot::Miss;
        };
        let edit = tool::aim(mode, hit.point, hit.normal);
        let (a, b) = Player::capsule(self.player.position, self.player.height, &self.tuning);
        if tool::buries(&edit, a, b, self.tuning.radius) {
            return tool::Shot::Refused("too close: the material would bury you".into());
        }
        // The level's lowest surface (see `kill_z`) keeps a floor under everything.
        let bottom = (self.kill_z + FALL_LIMIT) as f64 + tool::KEEP_BOTTOM;
        if edit.centre.z - (edit.radius as f64) < bottom {
            return tool::Shot::Refused("too deep: the bottom of the level stays".into());
        }
        let start = std::time::Instant::now();
        let result = Arc::make_mut(&mut self.scene).apply_edit(edit);
        match result {
            Ok(report) => {
                self.collider.update(&self.scene, &report.objects);
                self.edit_seconds.push(start.elapsed().as_secs_f64());
                self.render_stale = true;
                self.carves += 1;
                self.tool_message = None;
                tool::Shot::Done {
                    at: hit.point,
                    mode,
                }
            }
            Err(e) => tool::Shot::Refused(tool::refusal(&e)),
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
        self.render_stale = false;
        self.scene = scene;
    }

    /// The level plus a glowing sphere per remaining pickup (rebuilt only when that changes, or
    /// the level's movers moved or it was edited since the last call).
    pub fn render_scene(&mut self) -> Arc<Scene> {
        if self.render_stale {
            self.render = Arc::new(self.pickups.render_scene(&self.scene));
            self.render_stale = false;
        }
        self.render.clone()
    }

    /// Ticks spent standing on a moving object.
    pub fn rides(&self) -> u64 {
        self.rides
    }

    /// Edits the carving tool made.
    pub fn carves(&self) -> u64 {
        self.carves
    }

    /// Ticks on which a mover pushed the player out of its way.
    pub fn pushes(&self) -> u64 {
        self.pushes
    }

    /// How long each of the tool's edits took to update the level and the collider (s).
    pub fn edit_seconds(&self) -> &[f64] {
        &self.edit_seconds
    }

    /// Why the tool's last shot was refused, until one succeeds.
    pub fn tool_message(&self) -> Option<&str> {
        self.tool_message.as_deref()
    }

    /// The level's edits as script lines to paste into it.
    pub fn edit_snippet(&self) -> String {
        engine::edit::snippet(self.scene.edits())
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
