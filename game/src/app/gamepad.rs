//! Gamepads through gilrs: hot-plug, the state [`input::map`](super::input::map) needs, and the
//! Start button as a menu toggle.
//!
//! Mapping: left stick moves, right stick looks, South (A / Cross) jumps, East (B / Circle) crouches,
//! left-stick press or LB sprints, Start opens and closes the menu. Every connected pad contributes
//! (the largest deflection wins), so unplugging one mid-game only logs a line. If gilrs cannot start
//! (no udev, sandbox), the game logs one line and plays with keyboard and mouse.

use super::input::Pad;
use gilrs::{Axis, Button, EventType, Gilrs};
use glam::Vec2;

/// What happened on the gamepads since the last poll, besides their state.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct PadEvents {
    /// Start was pressed.
    pub menu: bool,
    /// Human-readable hot-plug notices ("Connected: Xbox Controller").
    pub notices: Vec<String>,
}

/// All gamepads, or none if gilrs is unavailable.
pub struct Gamepads {
    gilrs: Option<Gilrs>,
}

impl Gamepads {
    pub fn new() -> Gamepads {
        match Gilrs::new() {
            Ok(g) => Gamepads { gilrs: Some(g) },
            Err(e) => {
                eprintln!("gamepad: not available ({e}); keyboard and mouse only");
                Gamepads { gilrs: None }
            }
        }
    }

    /// Number of connected gamepads.
    pub fn connected(&self) -> usize {
        self.gilrs.as_ref().map_or(0, |g| g.gamepads().count())
    }

    /// Drain gilrs' events (hot-plug, Start) and read the combined state of every pad.
    pub fn poll(&mut self) -> (Pad, PadEvents) {
        let mut events = PadEvents::default();
        let Some(gilrs) = self.gilrs.as_mut() else {
            return (Pad::default(), events);
        };
        while let Some(ev) = gilrs.next_event() {
            let name = gilrs.gamepad(ev.id).name().to_string();
            match ev.event {
                EventType::Connected => events.notices.push(format!("Gamepad connected: {name}")),
                EventType::Disconnected => {
                    events.notices.push(format!("Gamepad disconnected: {name}"))
                }
                EventType::ButtonPressed(Button::Start, _) => events.menu = true,
                _ => {}
            }
        }
        let mut pad = Pad::default();
        for (_, gp) in gilrs.gamepads() {
            let left = Vec2::new(gp.value(Axis::LeftStickX), gp.value(Axis::LeftStickY));
            let right = Vec2::new(gp.value(Axis::RightStickX), gp.value(Axis::RightStickY));
            if left.length() > pad.left_stick.length() {
                pad.left_stick = left;
            }
            if right.length() > pad.right_stick.length() {
                pad.right_stick = right;
            }
            pad.jump |= gp.is_pressed(Button::South);
            pad.crouch |= gp.is_pressed(Button::East);
            pad.sprint |= gp.is_pressed(Button::LeftThumb) || gp.is_pressed(Button::LeftTrigger);
        }
        (pad, events)
    }
}
