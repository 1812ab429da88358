//! The in-game HUD and the screens drawn over the game: crosshair, pickup counter and timer,
//! short notices (gamepad plugged in, level reloaded), the hot-reload error panel, and the
//! level-complete screen.

use eframe::egui;
use egui::{Align2, Color32, FontId, Pos2, Stroke, Vec2};

/// `mm:ss.cc`.
pub fn format_time(seconds: f64) -> String {
    let s = if seconds.is_finite() {
        seconds.max(0.0)
    } else {
        0.0
    };
    let m = (s / 60.0).floor();
    format!("{:02}:{:05.2}", m as u64, s - m * 60.0)
}

/// What the HUD shows.
pub struct HudView<'a> {
    pub collected: usize,
    pub total: usize,
    pub elapsed: f64,
    pub level_name: &'a str,
    pub crosshair: bool,
    /// Seconds recorded so far while the camera is being recorded.
    pub recording: Option<f64>,
    /// The free-fly camera is on (the player and the timer wait).
    pub flying: bool,
}

/// Crosshair in the centre, pickups and timer at the top.
pub fn show(ctx: &egui::Context, v: &HudView) {
    let rect = ctx.content_rect();
    let painter = ctx.layer_painter(egui::LayerId::new(
        egui::Order::Foreground,
        egui::Id::unique("hud"),
    ));
    if v.crosshair {
        let c = rect.center();
        let shadow = Stroke::new(3.0, Color32::from_black_alpha(140));
        let line = Stroke::new(1.5, Color32::from_white_alpha(220));
        for (stroke, gap, len) in [(shadow, 3.0, 9.0), (line, 3.0, 9.0)] {
            for d in [Vec2::X, -Vec2::X, Vec2::Y, -Vec2::Y] {
                painter.line_segment([c + d * gap, c + d * len], stroke);
            }
        }
    }
    let text = if v.total > 0 {
        format!(
            "Pickups {}/{}     {}",
            v.collected,
            v.total,
            format_time(v.elapsed)
        )
    } else {
        format_time(v.elapsed)
    };
    let pos = Pos2::new(rect.center().x, rect.top() + 14.0);
    let font = FontId::proportional(22.0);
    painter.text(
        pos + Vec2::splat(1.5),
        Align2::CENTER_TOP,
        &text,
        font.clone(),
        Color32::from_black_alpha(180),
    );
    painter.text(
        pos,
        Align2::CENTER_TOP,
        &text,
        font,
        Color32::from_rgb(255, 236, 170),
    );
    painter.text(
        Pos2::new(rect.right() - 10.0, rect.bottom() - 8.0),
        Align2::RIGHT_BOTTOM,
        format!(
            "{}   Esc menu · F3 stats · F4 debug view · F6 record path · I inspect · N fly",
            v.level_name
        ),
        FontId::proportional(13.0),
        Color32::from_white_alpha(150),
    );
    if let Some(t) = v.recording {
        painter.text(
            Pos2::new(rect.left() + 10.0, rect.top() + 8.0),
            Align2::LEFT_TOP,
            format!("● REC {t:.1} s (F6 stops)"),
            FontId::proportional(16.0),
            Color32::from_rgb(255, 80, 70),
        );
    }
    if v.flying {
        painter.text(
            Pos2::new(rect.right() - 10.0, rect.top() + 8.0),
            Align2::RIGHT_TOP,
            "FREE-FLY (N returns to the player)",
            FontId::proportional(16.0),
            Color32::from_rgb(120, 200, 255),
        );
    }
}

/// Notices that fade after a few seconds, bottom left.
#[derive(Clone, Debug, Default)]
pub struct Notices {
    items: Vec<(f64, String)>,
}

impl Notices {
    /// How long a notice stays up (s).
    pub const LIFETIME: f64 = 4.0;

    pub fn push(&mut self, now: f64, text: impl Into<String>) {
        self.items.push((now, text.into()));
        if self.items.len() > 5 {
            self.items.remove(0);
        }
    }

    /// The notices still visible at `now`, dropping expired ones.
    pub fn current(&mut self, now: f64) -> Vec<String> {
        self.items.retain(|(t, _)| now - t < Self::LIFETIME);
        self.items.iter().map(|(_, s)| s.clone()).collect()
    }

    pub fn show(&mut self, ctx: &egui::Context, now: f64) {
        let items = self.current(now);
        if items.is_empty() {
            return;
        }
        egui::Area::new(egui::Id::unique("notices"))
            .anchor(Align2::LEFT_BOTTOM, Vec2::new(10.0, -10.0))
            .interactable(false)
            .show(ctx, |ui| {
                for s in items {
                    egui::Frame::new()
                        .fill(Color32::from_black_alpha(150))
                        .corner_radius(3.0)
                        .inner_margin(6.0)
                        .show(ui, |ui| {
                            ui.label(egui::RichText::new(s).color(Color32::from_gray(230)));
                        });
                }
            });
    }
}

/// The script error of the last failed reload, while the last good level keeps running.
pub fn reload_error(ctx: &egui::Context, message: &str) {
    egui::Area::new(egui::Id::unique("reload_error"))
        .anchor(Align2::CENTER_BOTTOM, Vec2::new(0.0, -40.0))
        .interactable(false)
        .show(ctx, |ui| {
            egui::Frame::new()
                .fill(Color32::from_rgba_unmultiplied(90, 10, 10, 225))
                .stroke(Stroke::new(1.0, Color32::from_rgb(255, 110, 110)))
                .corner_radius(4.0)
                .inner_margin(10.0)
                .show(ui, |ui| {
                    ui.set_max_width(ctx.content_rect().width() * 0.8);
                    ui.label(
                        egui::RichText::new(
                            "Level script error — still running the last good version",
                        )
                        .strong()
                        .color(Color32::WHITE),
                    );
                    ui.label(
                        egui::RichText::new(message)
                            .monospace()
                            .color(Color32::from_rgb(255, 220, 220)),
                    );
                });
        });
}

/// What the player chose on the level-complete screen.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CompleteAction {
    Next,
    Quit,
}

/// The level-complete screen. `next_label` is "Next seed" for procedural levels.
pub fn complete(
    ctx: &egui::Context,
    time: f64,
    pickups: usize,
    next_label: &str,
) -> Option<CompleteAction> {
    let mut action = None;
    egui::Window::new("Level complete")
        .anchor(Align2::CENTER_CENTER, Vec2::ZERO)
        .collapsible(false)
        .resizable(false)
        .title_bar(false)
        .show(ctx, |ui| {
            ui.set_min_width(320.0);
            ui.vertical_centered(|ui| {
                ui.add_space(8.0);
                ui.label(
                    egui::RichText::new("Level complete!")
                        .size(30.0)
                        .strong()
                        .color(Color32::from_rgb(255, 220, 120)),
                );
                ui.add_space(6.0);
                ui.label(
                    egui::RichText::new(format!("Time  {}", format_time(time)))
                        .size(22.0)
                        .monospace()
                        .color(Color32::WHITE),
                );
                ui.label(format!("{pickups} pickups collected"));
                ui.add_space(12.0);
                if ui
                    .add_sized([200.0, 34.0], egui::Button::new(next_label))
                    .clicked()
                {
                    action = Some(CompleteAction::Next);
                }
                if ui
                    .add_sized([200.0, 28.0], egui::Button::new("Quit"))
                    .clicked()
                {
                    action = Some(CompleteAction::Quit);
                }
                ui.add_space(6.0);
            });
        });
    action
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn time_format() {
        assert_eq!(format_time(0.0), "00:00.00");
        assert_eq!(format_time(75.256), "01:15.26");
        assert_eq!(format_time(-3.0), "00:00.00");
        assert_eq!(format_time(f64::NAN), "00:00.00");
    }

    #[test]
    fn notices_expire() {
        let mut n = Notices::default();
        n.push(0.0, "a");
        n.push(3.0, "b");
        assert_eq!(n.current(3.5), vec!["a", "b"]);
        assert_eq!(n.current(5.0), vec!["b"]);
        assert!(n.current(10.0).is_empty());
    }
}
