//! The carving tool in the window: which buttons fire it, the burst drawn around the crosshair
//! when it carves or adds material, its messages, and saving the level's edits as a script
//! snippet.
//!
//! Left mouse button (or F) carves, right button (or G) adds material; held down, the tool keeps
//! firing at the simulation's repeat rate ([`crate::sim::tool::REPEAT`]). F8 writes every edit
//! made since the level was loaded to `<level>.edits.rhai` (in the working directory), as the
//! `carve`/`blob` calls a designer pastes into the level. The simulation makes the edits; this
//! module only shows them.

use crate::sim::tool::Mode;
use crate::sim::{Event, World};
use eframe::egui;
use egui::{Color32, Stroke};
use std::path::PathBuf;

/// How long the burst around the crosshair lasts (s).
const BURST: f64 = 0.25;

/// The tool's state in the window.
#[derive(Default)]
pub struct Carving {
    /// When the last edit was made (UI clock, s) and in which mode.
    last: Option<(f64, Mode)>,
}

/// The tool's trigger from this frame's buttons and keys.
pub fn trigger(i: &egui::InputState) -> Option<Mode> {
    if i.pointer.primary_down() || i.key_down(egui::Key::F) {
        Some(Mode::Carve)
    } else if i.pointer.secondary_down() || i.key_down(egui::Key::G) {
        Some(Mode::Add)
    } else {
        None
    }
}

impl Carving {
    /// Note this frame's events; returns a message to show, if any.
    pub fn events(&mut self, now: f64, events: &[Event], world: &World) -> Option<String> {
        let mut message = None;
        for e in events {
            match e {
                Event::Edited { mode, .. } => self.last = Some((now, *mode)),
                Event::EditRefused => message = world.tool_message().map(str::to_string),
                _ => {}
            }
        }
        message
    }

    /// The burst around the crosshair: an expanding ring, orange for carving, green for adding.
    pub fn draw(&self, ctx: &egui::Context, now: f64) {
        let Some((at, mode)) = self.last else { return };
        let age = now - at;
        if !(0.0..BURST).contains(&age) {
            return;
        }
        ctx.request_repaint();
        let f = (age / BURST) as f32;
        let c = ctx.content_rect().center();
        let painter = ctx.layer_painter(egui::LayerId::new(
            egui::Order::Foreground,
            egui::Id::unique("carving"),
        ));
        let alpha = ((1.0 - f) * 230.0) as u8;
        let colour = match mode {
            Mode::Carve => Color32::from_rgba_unmultiplied(255, 150, 60, alpha),
            Mode::Add => Color32::from_rgba_unmultiplied(120, 255, 170, alpha),
        };
        painter.circle_stroke(
            c,
            12.0 + 40.0 * f,
            Stroke::new(3.0 * (1.0 - f) + 1.0, colour),
        );
        painter.circle_filled(c, 6.0 * (1.0 - f), colour);
    }
}

/// Write the level's edits as a script snippet next to the working directory; the message to
/// show either way.
pub fn save(world: &World, level_name: &str) -> String {
    let n = world.scene().edits().len();
    if n == 0 {
        return "No edits to save yet (left mouse carves, right mouse adds)".into();
    }
    let stem: String = level_name
        .chars()
        .map(|c| if c.is_alphanumeric() { c } else { '_' })
        .collect();
    let path = PathBuf::from(format!("{stem}.edits.rhai"));
    match std::fs::write(&path, world.edit_snippet()) {
        Ok(()) => format!(
            "Saved {n} edits to {} (paste them into the level)",
            path.display()
        ),
        Err(e) => format!("Cannot save the edits to {}: {e}", path.display()),
    }
}
