//! The script functions of a world that changes: `mover(shape, #{...})` adds an object that
//! follows a motion ([`crate::motion`]), `carve(centre, radius)` and `blob(centre, radius,
//! smooth)` edit the built scene ([`crate::edit`]); the game writes its players' edits as these
//! calls, so a designer can paste them into the level. Every key is checked; a bad value fails
//! at its call with the key's name.

use super::args::{self, fail, finite, RResult};
use super::world::SharedWorld;
use crate::edit::{Edit, EditKind};
use crate::motion::{Motion, Repeat};
use glam::DVec3;
use rhai::{Dynamic, Engine, Map, NativeCallContext};

/// Keys of `mover`'s map.
const MOVER_KEYS: &[&str] = &[
    "keys", "period", "repeat", "pause", "phase", "smooth", "axis", "pivot", "turn", "spin",
];

pub fn register(engine: &mut Engine, world: &SharedWorld) {
    let w = world.clone();
    engine.register_fn(
        "mover",
        move |ctx: NativeCallContext, s: Dynamic, m: Dynamic| -> RResult<()> {
            let s = args::shape(&s, "mover", "shape")?;
            let motion = motion(&m)?;
            let mut w = w.borrow_mut();
            w.count_nodes(&s, "mover")?;
            if w.movers.len() >= MAX_MOVERS {
                return fail(format!("mover: at most {MAX_MOVERS} movers per level"));
            }
            w.movers.push((s.shape, motion, ctx.call_position()));
            Ok(())
        },
    );
    let w = world.clone();
    engine.register_fn(
        "carve",
        move |ctx: NativeCallContext, c: Dynamic, r: Dynamic| -> RResult<()> {
            let edit = Edit {
                kind: EditKind::Carve,
                centre: args::point(&c, "carve", "centre")?,
                radius: finite(&r, "carve", "radius")?,
            };
            push_edit(&w, edit, "carve", ctx)
        },
    );
    let w = world.clone();
    engine.register_fn(
        "blob",
        move |ctx: NativeCallContext, c: Dynamic, r: Dynamic, k: Dynamic| -> RResult<()> {
            let edit = Edit {
                kind: EditKind::Add {
                    smooth: finite(&k, "blob", "smooth")?,
                },
                centre: args::point(&c, "blob", "centre")?,
                radius: finite(&r, "blob", "radius")?,
            };
            push_edit(&w, edit, "blob", ctx)
        },
    );
}

/// Most movers one level may have.
pub const MAX_MOVERS: usize = 1_000;

fn push_edit(w: &SharedWorld, edit: Edit, func: &str, ctx: NativeCallContext) -> RResult<()> {
    let mut w = w.borrow_mut();
    if w.edits.len() >= crate::edit::MAX_EDITS {
        return fail(format!(
            "{func}: at most {} edits per level",
            crate::edit::MAX_EDITS
        ));
    }
    // Ranges are checked here, so the message points at the call; what the edit reaches is
    // known once the scene is built.
    let (lo, hi) = (crate::edit::MIN_RADIUS, crate::edit::MAX_RADIUS);
    if !(lo..=hi).contains(&edit.radius) {
        return fail(format!(
            "{func}: radius must be between {lo} and {hi}, got {}",
            edit.radius
        ));
    }
    if let EditKind::Add { smooth } = edit.kind {
        if !(0.0..=crate::edit::MAX_SMOOTH).contains(&smooth) {
            return fail(format!(
                "{func}: smooth must be between 0 and {}, got {smooth}",
                crate::edit::MAX_SMOOTH
            ));
        }
    }
    w.edits.push((edit, ctx.call_position()));
    Ok(())
}

/// `mover`'s map as a motion.
fn motion(m: &Dynamic) -> RResult<Motion> {
    let m: Map = args::map(m, "mover", MOVER_KEYS)?;
    let num = |k: &str| -> RResult<Option<f64>> {
        m.get(k)
            .map(|v| finite(v, "mover", k).map(|x| x as f64))
            .transpose()
    };
    let mut motion = Motion::default();
    if let Some(keys) = m.get("keys") {
        let items = args::array(keys, "mover", "keys")?;
        motion.keys = items
            .iter()
            .enumerate()
            .map(|(i, k)| args::point(k, "mover", &format!("keys[{i}]")))
            .collect::<RResult<Vec<DVec3>>>()?;
    }
    motion.turn_deg = num("turn")?.unwrap_or(0.0);
    motion.spin_deg_s = num("spin")?.unwrap_or(0.0);
    match num("period")? {
        Some(p) => motion.period = p,
        None if motion.keys.len() > 1 || motion.turn_deg != 0.0 => {
            return fail("mover: missing 'period' (seconds from the first key to the last)")
        }
        None => {}
    }
    if motion.keys.len() == 1 && motion.turn_deg != 0.0 {
        // A turn alone sweeps between the written place and the turned one.
        motion.keys.push(motion.keys[0]);
    }
    if let Some(r) = m.get("repeat") {
        motion.repeat = match args::string(r, "mover", "repeat")?.as_str() {
            "loop" => Repeat::Loop,
            "ping_pong" => Repeat::PingPong,
            "once" => Repeat::Once,
            other => {
                return fail(format!(
                    "mover: repeat must be \"loop\", \"ping_pong\" or \"once\", got \"{other}\""
                ))
            }
        };
    }
    motion.pause = num("pause")?.unwrap_or(0.0);
    motion.phase = num("phase")?.unwrap_or(0.0);
    if let Some(v) = m.get("smooth") {
        motion.smooth = args::flag(v, "mover", "smooth")?;
    }
    if let Some(v) = m.get("axis") {
        let a = args::point(v, "mover", "axis")?;
        if a.length() < 1e-9 {
            return fail("mover: axis must not be zero");
        }
        motion.axis = a.normalize();
    }
    if let Some(v) = m.get("pivot") {
        motion.pivot = args::point(v, "mover", "pivot")?;
    }
    match motion.validate() {
        Ok(()) => Ok(motion),
        Err(e) => fail(format!("mover: {e}")),
    }
}
