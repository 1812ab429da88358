//! The F3 statistics overlay: FPS, a frame-time graph of the last seconds, milliseconds per stage
//! (cull / march / shade / present), SDF evaluations per pixel, threads and resolution.
//!
//! [`FrameHistory`] is the plain data behind the graph (timestamps of displayed frames, pruned to a
//! time window); [`show`] draws it with egui's painter.

use eframe::egui;
use egui::{Color32, Pos2, Rect, Stroke, Vec2};
use engine::Stats;
use std::collections::VecDeque;

/// Frame durations (ms) with the time they ended (s), covering the last `window` seconds.
#[derive(Clone, Debug)]
pub struct FrameHistory {
    samples: VecDeque<(f64, f32)>,
    window: f64,
}

impl FrameHistory {
    pub fn new(window_seconds: f64) -> FrameHistory {
        FrameHistory {
            samples: VecDeque::new(),
            window: window_seconds,
        }
    }

    /// Record a frame of `ms` milliseconds that ended at `now` seconds.
    pub fn push(&mut self, now: f64, ms: f32) {
        self.samples.push_back((now, ms));
        while self
            .samples
            .front()
            .is_some_and(|(t, _)| now - t > self.window)
        {
            self.samples.pop_front();
        }
    }

    /// Frames per second over the window (frames ÷ their summed durations).
    pub fn fps(&self) -> f64 {
        let total: f64 = self.samples.iter().map(|(_, ms)| *ms as f64).sum();
        if total <= 0.0 {
            0.0
        } else {
            self.samples.len() as f64 * 1e3 / total
        }
    }

    /// Median frame time (ms).
    pub fn median(&self) -> f32 {
        let mut v: Vec<f32> = self.samples.iter().map(|(_, ms)| *ms).collect();
        if v.is_empty() {
            return 0.0;
        }
        v.sort_by(f32::total_cmp);
        v[v.len() / 2]
    }

    pub fn max(&self) -> f32 {
        self.samples.iter().map(|(_, ms)| *ms).fold(0.0, f32::max)
    }

    pub fn iter(&self) -> impl Iterator<Item = (f64, f32)> + '_ {
        self.samples.iter().copied()
    }

    pub fn window(&self) -> f64 {
        self.window
    }
}

/// Everything the overlay shows.
pub struct StatsView<'a> {
    /// Interval between new rendered frames on screen.
    pub frames: &'a FrameHistory,
    /// Interval between UI repaints (window refresh).
    pub ui: &'a FrameHistory,
    pub stats: Option<&'a Stats>,
    /// Image conversion + texture hand-over, per frame (ms).
    pub present_ms: f64,
    /// From the start of rendering to the texture swap (ms).
    pub latency_ms: f64,
    pub render_size: (u32, u32),
    pub method: &'a str,
    pub preset: &'a str,
    pub audio_live: bool,
    pub gamepads: usize,
}

/// Draw the overlay in the top-left corner.
pub fn show(ctx: &egui::Context, v: &StatsView) {
    egui::Area::new(egui::Id::unique("stats_overlay"))
        .anchor(egui::Align2::LEFT_TOP, Vec2::new(8.0, 8.0))
        .interactable(false)
        .show(ctx, |ui| {
            egui::Frame::new()
                .fill(Color32::from_black_alpha(170))
                .corner_radius(4.0)
                .inner_margin(8.0)
                .show(ui, |ui| {
                    ui.style_mut().override_text_style = Some(egui::TextStyle::Monospace);
                    ui.style_mut().wrap_mode = Some(egui::TextWrapMode::Extend);
                    let white = Color32::from_gray(230);
                    let line = |ui: &mut egui::Ui, s: String| {
                        ui.label(egui::RichText::new(s).color(white));
                    };
                    line(
                        ui,
                        format!(
                            "{:5.1} FPS  (median {:.1} ms, max {:.1} ms)",
                            v.frames.fps(),
                            v.frames.median(),
                            v.frames.max()
                        ),
                    );
                    line(ui, format!("UI   {:5.1} Hz", v.ui.fps()));
                    graph(ui, v.frames);
                    if let Some(s) = v.stats {
                        line(
                            ui,
                            format!(
                                "cull {:5.2}  march {:5.2}  shade {:5.2}  present {:5.2} ms",
                                s.cull_ms, s.march_ms, s.shade_ms, v.present_ms
                            ),
                        );
                        line(
                            ui,
                            format!(
                                "render {:5.2} ms  latency {:5.1} ms  {:.1} evals/px  {:.1} steps/px",
                                s.total_ms,
                                v.latency_ms,
                                s.evals_per_pixel(),
                                s.steps_per_pixel()
                            ),
                        );
                        let share = |n: u64| 100.0 * n as f64 / s.pixels.max(1) as f64;
                        let (interp, traced) =
                            (share(s.interpolated_pixels), share(s.traced_pixels));
                        line(
                            ui,
                            format!(
                                "objects {}/{} visible   interpolated {interp:.0}%  traced {traced:.0}%",
                                s.visible_objects, s.scene_objects
                            ),
                        );
                        line(
                            ui,
                            format!(
                                "{}x{}  {}  preset {}  {} threads",
                                v.render_size.0, v.render_size.1, v.method, v.preset, s.threads
                            ),
                        );
                    }
                    line(
                        ui,
                        format!(
                            "audio {}   gamepads {}",
                            if v.audio_live { "on" } else { "off" },
                            v.gamepads
                        ),
                    );
                });
        });
}

/// Frame times of the window as a line graph, with 16.7 ms and 33.3 ms guides.
fn graph(ui: &mut egui::Ui, h: &FrameHistory) {
    let size = Vec2::new(300.0, 70.0);
    let (resp, painter) = ui.allocate_painter(size, egui::Sense::hover());
    let r = resp.rect;
    painter.rect_filled(r, 2.0, Color32::from_black_alpha(120));
    let top_ms = h.max().max(40.0);
    let y_of = |ms: f32| r.bottom() - (ms / top_ms).min(1.0) * r.height();
    for (ms, c) in [
        (16.7, Color32::from_rgb(60, 160, 60)),
        (33.3, Color32::from_rgb(170, 140, 40)),
    ] {
        let y = y_of(ms);
        painter.line_segment(
            [Pos2::new(r.left(), y), Pos2::new(r.right(), y)],
            Stroke::new(1.0, c),
        );
    }
    let Some(&(newest, _)) = h.samples.back() else {
        return;
    };
    let pts: Vec<Pos2> = h
        .iter()
        .map(|(t, ms)| {
            let x = r.right() - ((newest - t) / h.window()) as f32 * r.width();
            Pos2::new(x, y_of(ms))
        })
        .collect();
    painter.add(egui::Shape::line(
        pts,
        Stroke::new(1.5, Color32::from_rgb(120, 200, 255)),
    ));
    painter.text(
        Rect::from_min_size(r.min, Vec2::ZERO).min + Vec2::new(3.0, 1.0),
        egui::Align2::LEFT_TOP,
        format!("{top_ms:.0} ms"),
        egui::FontId::monospace(10.0),
        Color32::from_gray(180),
    );
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn history_keeps_only_the_window_and_measures_fps() {
        let mut h = FrameHistory::new(2.0);
        for i in 0..300 {
            h.push(i as f64 * 0.02, 20.0);
        }
        // 2 s of 20 ms frames (plus the boundary sample).
        let n = h.iter().count();
        assert!((100..=101).contains(&n), "{n}");
        assert!((h.fps() - 50.0).abs() < 1e-6);
        assert_eq!(h.median(), 20.0);
        h.push(6.0, 100.0);
        assert_eq!(h.max(), 100.0);
        assert_eq!(FrameHistory::new(1.0).fps(), 0.0);
    }
}
