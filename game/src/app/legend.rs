//! The legend of the debug view on screen (F4 cycles the views, the Esc menu picks one): what
//! the colours of the steps, objects, patches and normals views mean, drawn in the corner so a
//! screenshot of a debug view explains itself. The meanings and scales come from the engine
//! ([`engine::DebugView::legend`]), the same constants the views are drawn with.

use eframe::egui;
use egui::{Align2, Color32, FontId, Pos2, Rect, Stroke, Vec2};
use engine::render::Legend;
use engine::DebugView;

use super::menu::DEBUG_VIEWS;

/// The view after `v` in the menu's list ([`DEBUG_VIEWS`]), wrapping round.
pub fn next(v: DebugView) -> DebugView {
    let i = DEBUG_VIEWS.iter().position(|&(d, _)| d == v).unwrap_or(0);
    DEBUG_VIEWS[(i + 1) % DEBUG_VIEWS.len()].0
}

/// The view's name as the menu spells it.
pub fn name(v: DebugView) -> &'static str {
    DEBUG_VIEWS
        .iter()
        .find(|&&(d, _)| d == v)
        .map_or("Shaded", |&(_, n)| n)
}

/// Draw the legend of `view` at the bottom left of the window (nothing for the shaded view).
pub fn show(ctx: &egui::Context, view: DebugView) {
    let Some(legend) = view.legend() else {
        return;
    };
    let rect = ctx.content_rect();
    let painter = ctx.layer_painter(egui::LayerId::new(
        egui::Order::Foreground,
        egui::Id::unique("legend"),
    ));
    let font = FontId::proportional(14.0);
    let text = Color32::from_rgb(235, 235, 225);
    let width = 300.0;
    let rows = match legend {
        Legend::Heat { .. } => 3.0,
        Legend::Swatches(s) => s.len() as f32 + 1.0,
    };
    let height = 12.0 + rows * 20.0;
    let frame = Rect::from_min_size(
        Pos2::new(rect.left() + 12.0, rect.bottom() - 30.0 - height),
        Vec2::new(width, height),
    );
    painter.rect_filled(frame, 4.0, Color32::from_black_alpha(180));
    let left = frame.left() + 10.0;
    let mut y = frame.top() + 8.0;
    painter.text(
        Pos2::new(left, y),
        Align2::LEFT_TOP,
        format!("{} (F4 next view)", name(view)),
        font.clone(),
        text,
    );
    y += 22.0;
    match legend {
        Legend::Heat { what, full } => {
            let bar = Rect::from_min_size(Pos2::new(left, y), Vec2::new(width - 20.0, 12.0));
            let steps = 64;
            for k in 0..steps {
                let x0 = bar.left() + bar.width() * k as f32 / steps as f32;
                let x1 = bar.left() + bar.width() * (k + 1) as f32 / steps as f32;
                let c = engine::render::heat_color((k as f32 + 0.5) / steps as f32);
                let c = Color32::from_rgb(
                    (c.x * 255.0) as u8,
                    (c.y * 255.0) as u8,
                    (c.z * 255.0) as u8,
                );
                painter.rect_filled(
                    Rect::from_min_max(Pos2::new(x0, bar.top()), Pos2::new(x1 + 0.5, bar.bottom())),
                    0.0,
                    c,
                );
            }
            painter.rect_stroke(
                bar,
                0.0,
                Stroke::new(1.0, Color32::from_white_alpha(120)),
                egui::StrokeKind::Outside,
            );
            let small = FontId::proportional(12.0);
            for (f, align) in [
                (0.0, Align2::LEFT_TOP),
                (0.5, Align2::CENTER_TOP),
                (1.0, Align2::RIGHT_TOP),
            ] {
                let label = if f == 1.0 {
                    format!("≥ {}", full)
                } else {
                    format!("{}", full * f)
                };
                painter.text(
                    Pos2::new(bar.left() + bar.width() * f, bar.bottom() + 2.0),
                    align,
                    label,
                    small.clone(),
                    text,
                );
            }
            painter.text(
                Pos2::new(left, bar.bottom() + 18.0),
                Align2::LEFT_TOP,
                what,
                font,
                text,
            );
        }
        Legend::Swatches(items) => {
            for (label, [r, g, b]) in items {
                let sw = Rect::from_min_size(Pos2::new(left, y + 2.0), Vec2::splat(12.0));
                painter.rect_filled(sw, 2.0, Color32::from_rgb(*r, *g, *b));
                painter.text(
                    Pos2::new(left + 20.0, y),
                    Align2::LEFT_TOP,
                    *label,
                    font.clone(),
                    text,
                );
                y += 20.0;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn f4_visits_every_view_once_and_every_debug_view_has_a_legend() {
        let mut v = DebugView::Shaded;
        let mut seen = Vec::new();
        for _ in 0..DEBUG_VIEWS.len() {
            v = next(v);
            assert!(!seen.contains(&v), "{v:?} twice");
            seen.push(v);
        }
        assert_eq!(v, DebugView::Shaded);
        for (v, _) in DEBUG_VIEWS {
            assert_eq!(v.legend().is_none(), v == DebugView::Shaded, "{v:?}");
        }
    }
}
