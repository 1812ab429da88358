//! The Esc menu: resume, render method, quality preset, lighting effects, resolution scale, field of view, mouse
//! sensitivity, invert Y, volume, debug views, a new procedural level, and quit.
//!
//! [`show`] edits a [`Settings`] in place and returns what the player asked for; the app compares the
//! settings before and after to apply and save changes.

use super::settings::{Settings, FOV_RANGE, SCALE_RANGE};
use eframe::egui;
use egui::{Align2, Vec2};
use engine::{DebugView, Method, Preset};

/// What the player chose besides changing settings.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MenuAction {
    Resume,
    /// Generate the procedural level with the next seed.
    NextSeed,
    Quit,
}

/// Context the menu shows but does not edit.
pub struct MenuInfo<'a> {
    pub level: &'a str,
    pub procedural: bool,
    pub settings_path: Option<&'a std::path::Path>,
    /// The effects frames are drawn with now.
    pub effects: engine::Effects,
}

/// The debug views with their names, in the order the menu lists them and F4 steps through them.
pub const DEBUG_VIEWS: [(DebugView, &str); 5] = [
    (DebugView::Shaded, "Shaded"),
    (DebugView::Steps, "Step-count heat map"),
    (DebugView::Patches, "Interpolated patches"),
    (DebugView::Normals, "Normals"),
    (DebugView::Objects, "Objects per pixel (culling)"),
];

pub fn show(ctx: &egui::Context, s: &mut Settings, info: &MenuInfo) -> Option<MenuAction> {
    let mut action = None;
    egui::Window::new("Paused")
        .anchor(Align2::CENTER_CENTER, Vec2::ZERO)
        .collapsible(false)
        .resizable(false)
        .show(ctx, |ui| {
            ui.set_min_width(380.0);
            ui.vertical_centered_justified(|ui| {
                if ui
                    .add_sized([0.0, 32.0], egui::Button::new("Resume (Esc)"))
                    .clicked()
                {
                    action = Some(MenuAction::Resume);
                }
            });
            ui.add_space(6.0);
            egui::Grid::new("menu_grid")
                .num_columns(2)
                .spacing([16.0, 8.0])
                .show(ui, |ui| {
                    ui.label("Quality preset");
                    egui::ComboBox::from_id_salt("preset")
                        .selected_text(s.preset.name())
                        .show_ui(ui, |ui| {
                            for p in Preset::ALL {
                                ui.selectable_value(&mut s.preset, p, p.name());
                            }
                        });
                    ui.end_row();

                    ui.label("Render method");
                    let current = match s.method {
                        None => format!("preset ({})", s.preset.method().name()),
                        Some(m) => m.name().to_string(),
                    };
                    egui::ComboBox::from_id_salt("method")
                        .selected_text(current)
                        .show_ui(ui, |ui| {
                            ui.selectable_value(&mut s.method, None, "preset");
                            for m in Method::ALL {
                                ui.selectable_value(&mut s.method, Some(m), m.name());
                            }
                        });
                    ui.end_row();

                    super::lighting_menu::rows(ui, &mut s.effects, info.effects);

                    ui.label("Resolution scale");
                    ui.horizontal(|ui| {
                        let mut scale = s.effective_scale();
                        let slider = egui::Slider::new(&mut scale, SCALE_RANGE.0..=SCALE_RANGE.1)
                            .fixed_decimals(2);
                        if ui.add(slider).changed() {
                            s.resolution_scale = Some(scale);
                        }
                        if s.resolution_scale.is_some() && ui.small_button("preset").clicked() {
                            s.resolution_scale = None;
                        }
                    });
                    ui.end_row();

                    ui.label("Field of view");
                    ui.add(
                        egui::Slider::new(&mut s.fov_deg, FOV_RANGE.0..=FOV_RANGE.1)
                            .suffix("°")
                            .fixed_decimals(0),
                    );
                    ui.end_row();

                    ui.label("Mouse sensitivity");
                    ui.add(
                        egui::Slider::new(&mut s.mouse_sensitivity, 0.02..=0.5)
                            .logarithmic(true)
                            .fixed_decimals(2),
                    );
                    ui.end_row();

                    ui.label("Stick look speed");
                    ui.add(
                        egui::Slider::new(&mut s.stick_look_speed, 30.0..=720.0)
                            .suffix("°/s")
                            .fixed_decimals(0),
                    );
                    ui.end_row();

                    ui.label("Invert Y");
                    ui.checkbox(&mut s.invert_y, "");
                    ui.end_row();

                    ui.label("Volume");
                    ui.add(egui::Slider::new(&mut s.volume, 0.0..=1.0).fixed_decimals(2));
                    ui.end_row();

                    ui.label("Smooth upscaling");
                    ui.checkbox(&mut s.smooth_upscale, "");
                    ui.end_row();

                    ui.label("Debug view");
                    let name = DEBUG_VIEWS
                        .iter()
                        .find(|(d, _)| *d == s.debug)
                        .map_or("Shaded", |(_, n)| n);
                    egui::ComboBox::from_id_salt("debug")
                        .selected_text(name)
                        .show_ui(ui, |ui| {
                            for (d, n) in DEBUG_VIEWS {
                                ui.selectable_value(&mut s.debug, d, n);
                            }
                        });
                    ui.end_row();
                });
            ui.add_space(8.0);
            ui.horizontal(|ui| {
                if info.procedural && ui.button("New level (next seed)").clicked() {
                    action = Some(MenuAction::NextSeed);
                }
                if ui.button("Reset settings").clicked() {
                    *s = Settings::default();
                }
                if ui.button("Quit").clicked() {
                    action = Some(MenuAction::Quit);
                }
            });
            ui.add_space(4.0);
            ui.label(
                egui::RichText::new(format!("Level: {}", info.level))
                    .small()
                    .weak(),
            );
            if let Some(p) = info.settings_path {
                ui.label(
                    egui::RichText::new(format!("Settings: {}", p.display()))
                        .small()
                        .weak(),
                );
            }
            ui.label(
                egui::RichText::new(
                    "WASD/arrows move · mouse look · Shift sprint · Space jump · Ctrl/C crouch · F3 stats · F6 record path",
                )
                .small()
                .weak(),
            );
        });
    action
}
