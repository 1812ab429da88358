//! The Esc menu's lighting rows: shadows, ambient occlusion and anti-aliasing, each "preset" (the
//! level's choice, else the quality preset's), on or off, as the `--shadows`, `--ao` and `--aa`
//! switches set them for a run.

use eframe::egui;
use engine::EffectChoice;

/// One row per effect in the menu's two-column grid.
pub(super) fn rows(ui: &mut egui::Ui, choice: &mut EffectChoice, effective: engine::Effects) {
    let rows: [(&str, &mut Option<bool>, bool); 3] = [
        ("Sun shadows", &mut choice.shadows, effective.shadows),
        ("Ambient occlusion", &mut choice.ao, effective.ao),
        ("Anti-aliasing", &mut choice.aa, effective.aa),
    ];
    for (label, value, now) in rows {
        ui.label(label);
        let word = |b: bool| if b { "on" } else { "off" };
        let current = match value {
            None => format!("preset ({})", word(now)),
            Some(b) => word(*b).to_string(),
        };
        egui::ComboBox::from_id_salt(label)
            .selected_text(current)
            .show_ui(ui, |ui| {
                ui.selectable_value(value, None, "preset");
                ui.selectable_value(value, Some(true), "on");
                ui.selectable_value(value, Some(false), "off");
            });
        ui.end_row();
    }
}
