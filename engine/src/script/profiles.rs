//! The 2D half of the shape language: profiles (`circle`, `rect`, `round_rect`, `polygon`,
//! `arc`) as script values of their own type, and the sweeps that make shapes of them
//! (`extrude`, `revolve`). A profile is not a shape until swept, so adding one, or blending it
//! with a shape, is a type error the designer sees at the call.

use super::args::{self, fail, finite, num, RResult};
use super::shapes::Rules;
use crate::shape::{Profile, Shape, Sweep};
use glam::Vec2;
use rhai::{Dynamic, Engine};

/// A 2D profile as a script value (registered under the type name `Profile`).
#[derive(Clone, Debug)]
pub struct ScriptProfile(pub Profile);

/// The profile `func` was called on.
fn profile(v: &Dynamic, func: &str) -> RResult<Profile> {
    match v.read_lock::<ScriptProfile>() {
        Some(p) => Ok(p.0.clone()),
        None => fail(format!(
            "{func}: the receiver must be a Profile (circle, rect, round_rect, polygon or arc), got {}",
            args::kind(v)
        )),
    }
}

/// A profile with its numbers checked.
fn checked(p: Profile) -> RResult<ScriptProfile> {
    p.validated()
        .map(ScriptProfile)
        .or_else(|e| fail(e.to_string()))
}

pub fn register(engine: &mut Engine, rules: Rules) {
    engine.register_type_with_name::<ScriptProfile>("Profile");
    engine.register_fn("circle", |r: Dynamic| {
        checked(Profile::Circle(num(&r, "circle", "radius")?))
    });
    engine.register_fn("rect", |x: Dynamic, y: Dynamic| {
        let half = Vec2::new(
            num(&x, "rect", "half-width")?,
            num(&y, "rect", "half-height")?,
        );
        checked(Profile::Rect { half, r: 0.0 })
    });
    engine.register_fn("round_rect", |x: Dynamic, y: Dynamic, r: Dynamic| {
        let half = Vec2::new(
            num(&x, "round_rect", "half-width")?,
            num(&y, "round_rect", "half-height")?,
        );
        let r = num(&r, "round_rect", "corner radius")?;
        checked(Profile::Rect { half, r })
    });
    engine.register_fn("polygon", |points: Dynamic| {
        let items = args::array(&points, "polygon", "argument")?;
        let pts = items
            .iter()
            .enumerate()
            .map(|(i, v)| {
                let what = format!("point {i}");
                let xy = args::array(v, "polygon", &what)?;
                if xy.len() != 2 {
                    return fail(format!(
                        "polygon: {what} must be [x, y], got {} items",
                        xy.len()
                    ));
                }
                Ok(Vec2::new(
                    finite(&xy[0], "polygon", &format!("{what} x"))?,
                    finite(&xy[1], "polygon", &format!("{what} y"))?,
                ))
            })
            .collect::<RResult<Vec<_>>>()?;
        checked(Profile::Polygon(pts))
    });
    engine.register_fn(
        "arc",
        |radius: Dynamic, thickness: Dynamic, aperture: Dynamic| {
            let radius = num(&radius, "arc", "radius")?;
            let thickness = num(&thickness, "arc", "thickness")?;
            let aperture = finite(&aperture, "arc", "aperture")?;
            checked(Profile::Arc {
                radius,
                thickness: thickness * 0.5,
                aperture: aperture.to_radians(),
            })
        },
    );
    engine.register_fn("extrude", move |p: Dynamic, h: Dynamic| {
        let p = profile(&p, "extrude")?;
        let h = num(&h, "extrude", "half-height")?;
        rules.leaf("extrude", Shape::sweep(p, Sweep::Extrude(h)))
    });
    engine.register_fn("revolve", move |p: Dynamic, o: Dynamic| {
        let p = profile(&p, "revolve")?;
        let o = finite(&o, "revolve", "offset")?;
        rules.leaf("revolve", Shape::sweep(p, Sweep::Revolve(o)))
    });
}
