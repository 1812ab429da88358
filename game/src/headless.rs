//! Headless play: the simulation driven by seeded random input (walking, sprinting into walls,
//! jumping, crouching, turning, carving walls and adding material, now and then heading for the
//! nearest moving platform) at randomly varying frame rates, with a JSON report of how the
//! controller held up: deepest penetration (movers included), whether the player fell out,
//! pickups collected, carves made, ticks spent riding movers. With
//! `record_path` it also records the player's camera at every frame step ([`crate::recording`]),
//! the views a frame-time capture can replay.

use crate::procgen::rng::Rng;
use crate::recording::{Recorder, Recording};
use crate::sim::clock::TICK_DT;
use crate::sim::tool::Mode;
use crate::sim::{Event, Input, World};
use glam::Vec2;
use std::path::PathBuf;
use std::sync::Arc;

/// What to run.
#[derive(Clone, Debug)]
pub struct HeadlessConfig {
    /// Fixed simulation ticks to run (120 per simulated second).
    pub ticks: u64,
    /// Seed of the random input.
    pub random_input_seed: u64,
    /// Where to write the JSON report.
    pub report: PathBuf,
    /// Level script or `proc:SEED`; `None` plays the default procedural level.
    pub level: Option<String>,
    /// Where to write the recording of the player's camera, if anywhere.
    pub record_path: Option<PathBuf>,
}

/// What a run measured.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Report {
    pub level: String,
    pub ticks: u64,
    pub random_input_seed: u64,
    pub sim_seconds: f64,
    /// Deepest the capsule ever went into the SDF before depenetration (m).
    pub max_penetration_m: f32,
    /// Did the player ever fall out of the level (and respawn)?
    pub fell_out: bool,
    pub respawns: u32,
    pub pickups_collected: usize,
    pub pickups_total: usize,
    pub final_position: [f64; 3],
    pub max_speed_m_s: f32,
    pub jumps: u32,
    pub landings: u32,
    pub footsteps: u32,
    /// Edits the carving tool made, and how long the median and slowest took (ms).
    pub carves: u64,
    pub carve_median_ms: f64,
    pub carve_max_ms: f64,
    /// Ticks spent standing on a moving object, and ticks a mover pushed the player.
    pub rides: u64,
    pub pushes: u64,
}

/// Random input that holds each choice for a while, like a (restless) player.
struct Driver {
    rng: Rng,
    input: Input,
    /// Turn rate in degrees per second.
    turn: Vec2,
    hold: f64,
    /// Heading for the nearest mover for the rest of this hold.
    seek: bool,
}

impl Driver {
    fn next(&mut self, dt: f64, world: &World) -> Input {
        self.hold -= dt;
        if self.hold <= 0.0 {
            let r = &mut self.rng;
            self.hold = r.range(0.2, 2.0);
            self.seek = r.chance(0.25);
            // Fire the tool now and then: mostly carving, sometimes adding.
            self.input.tool = if r.chance(0.35) {
                Some(if r.chance(0.8) {
                    Mode::Carve
                } else {
                    Mode::Add
                })
            } else {
                None
            };
            let forward = if r.chance(0.8) {
                1.0
            } else {
                r.range(-1.0, 1.0)
            };
            self.input.move_axis = Vec2::new(r.range(-1.0, 1.0) as f32, forward as f32);
            if r.chance(0.1) {
                self.input.move_axis = Vec2::ZERO;
            }
            self.input.sprint = r.chance(0.5);
            self.input.crouch = r.chance(0.1);
            self.input.jump = r.chance(0.3);
            self.turn = Vec2::new(r.range(-240.0, 240.0) as f32, r.range(-30.0, 30.0) as f32);
            if r.chance(0.3) {
                self.turn.x = 0.0;
            }
        }
        let mut input = self.input.clone();
        // Jumping is pressed in short bursts; turning follows the frame time.
        input.jump = self.input.jump && self.rng.chance(0.5);
        input.look_delta = self.turn * dt as f32;
        if self.seek {
            if let Some(yaw) = heading_to_mover(world) {
                // Turn toward it (at most 360 degrees per second) and walk.
                let d = (yaw - world.player().yaw + 540.0).rem_euclid(360.0) - 180.0;
                input.look_delta = Vec2::new((-d).clamp(-360.0, 360.0) * dt as f32, 0.0);
                input.move_axis = Vec2::new(0.0, 1.0);
                input.crouch = false;
            }
        }
        // The tool only fires at walls (near-vertical surfaces) above knee height, so the bot
        // never digs itself out of the level through a floor (a carve at a wall's foot reaches
        // the carving radius below it, through the ground of the lowest rooms).
        let feet = world.player().position.z;
        if input.tool.is_some()
            && world
                .aim()
                .is_none_or(|h| h.normal.z.abs() > 0.3 || h.point.z < feet + 0.6)
        {
            input.tool = None;
        }
        input
    }
}

/// The heading (degrees, [`engine::Camera::from_yaw_pitch`] convention) from the player to the
/// nearest mover's centre, if the level has one within 40 m.
fn heading_to_mover(world: &World) -> Option<f32> {
    let p = world.position();
    let scene = world.scene();
    let (d, c) = scene
        .movers()
        .iter()
        .map(|m| scene.objects()[m.object as usize].bounds.center())
        .map(|c| ((c - p).truncate().length(), c))
        .min_by(|a, b| a.0.total_cmp(&b.0))?;
    if !(0.3..=40.0).contains(&d) {
        return None;
    }
    let v = (c - p).truncate();
    Some((-v.x).atan2(v.y).to_degrees() as f32)
}

/// Run the simulation as configured and return the report (nothing is written).
pub fn simulate(cfg: &HeadlessConfig) -> Result<Report, String> {
    simulate_recorded(cfg, false).map(|(r, _)| r)
}

/// Run the simulation; with `record`, also return the recording of the camera at every frame step
/// (at the level camera's field of view).
pub fn simulate_recorded(
    cfg: &HeadlessConfig,
    record: bool,
) -> Result<(Report, Option<Recording>), String> {
    let spec = cfg
        .level
        .clone()
        .unwrap_or_else(|| format!("proc:{}", crate::procgen::DEFAULT_SEED));
    let scene = crate::level::load(&spec)?;
    let hfov = scene.env.camera.hfov_deg;
    let mut world = World::new(Arc::new(scene));
    let mut recorder = record.then(|| Recorder::new(&spec, world.camera(hfov)));
    let mut driver = Driver {
        rng: Rng::new(cfg.random_input_seed),
        input: Input::default(),
        turn: Vec2::ZERO,
        hold: 0.0,
        seek: false,
    };
    let mut frame_rng = Rng::new(cfg.random_input_seed ^ 0x5EED);
    let mut r = Report {
        level: spec,
        ticks: 0,
        random_input_seed: cfg.random_input_seed,
        sim_seconds: 0.0,
        max_penetration_m: 0.0,
        fell_out: false,
        respawns: 0,
        pickups_collected: 0,
        pickups_total: world.pickups_total(),
        final_position: [0.0; 3],
        max_speed_m_s: 0.0,
        jumps: 0,
        landings: 0,
        footsteps: 0,
        carves: 0,
        carve_median_ms: 0.0,
        carve_max_ms: 0.0,
        rides: 0,
        pushes: 0,
    };
    while world.ticks() < cfg.ticks {
        // Frame times between 240 and 15 FPS, never more than the ticks left.
        let left = (cfg.ticks - world.ticks()) as f64 * TICK_DT;
        let dt = frame_rng.range(1.0 / 240.0, 1.0 / 15.0).min(left + 1e-6);
        let input = driver.next(dt, &world);
        let events = world.update(&input, dt);
        if let Some(rec) = &mut recorder {
            rec.advance(dt, world.camera(hfov));
        }
        for e in events {
            match e {
                Event::Respawn => {
                    r.respawns += 1;
                    r.fell_out = true;
                }
                Event::Jump => r.jumps += 1,
                Event::Land { .. } => r.landings += 1,
                Event::Footstep => r.footsteps += 1,
                Event::Pickup
                | Event::LevelComplete
                | Event::Edited { .. }
                | Event::EditRefused => {}
            }
        }
        r.max_speed_m_s = r.max_speed_m_s.max(world.player().velocity.length());
    }
    r.ticks = world.ticks();
    r.sim_seconds = r.ticks as f64 * TICK_DT;
    r.max_penetration_m = world.max_penetration();
    r.pickups_collected = world.pickups_collected();
    r.final_position = world.position().to_array();
    r.carves = world.carves();
    r.rides = world.rides();
    r.pushes = world.pushes();
    let mut times: Vec<f64> = world.edit_seconds().iter().map(|s| s * 1e3).collect();
    times.sort_by(f64::total_cmp);
    r.carve_median_ms = times.get(times.len() / 2).copied().unwrap_or(0.0);
    r.carve_max_ms = times.last().copied().unwrap_or(0.0);
    Ok((r, recorder.map(Recorder::into_recording)))
}

/// Run the simulation and write the JSON report to `cfg.report` (and the recording to
/// `cfg.record_path`); prints a one-line summary.
pub fn run(cfg: &HeadlessConfig) -> Result<(), String> {
    let (r, recording) = simulate_recorded(cfg, cfg.record_path.is_some())?;
    if let (Some(path), Some(rec)) = (&cfg.record_path, &recording) {
        rec.save(path)?;
        println!(
            "recorded {} camera samples ({:.1} s) to {}",
            rec.samples.len(),
            rec.samples.last().map_or(0.0, |s| s.t),
            path.display()
        );
    }
    let json =
        serde_json::to_string_pretty(&r).map_err(|e| format!("cannot encode report: {e}"))?;
    std::fs::write(&cfg.report, json + "\n")
        .map_err(|e| format!("{}: cannot write report: {e}", cfg.report.display()))?;
    println!(
        "{}: {} ticks ({:.1} s), max penetration {:.4} m, fell out: {}, pickups {}/{}, carves {} (median {:.3} ms), rides {}, final position ({:.2}, {:.2}, {:.2})",
        r.level,
        r.ticks,
        r.sim_seconds,
        r.max_penetration_m,
        r.fell_out,
        r.pickups_collected,
        r.pickups_total,
        r.carves,
        r.carve_median_ms,
        r.rides,
        r.final_position[0],
        r.final_position[1],
        r.final_position[2]
    );
    Ok(())
}
