//! The inspect overlay (I): which object is under the crosshair, the script line that made it,
//! its box drawn over the frame, its node count and what it costs the current view, for a level
//! designer hunting the object that makes a hall slow while the game is open.
//!
//! The object is found by a ray cast from the camera through the crosshair on the level's
//! collision field (the same objects the renderer draws, pickups aside). The cost is
//! [`engine::cost`]'s estimate for the view at the moment the overlay was opened, one ray per
//! pixel at 160x90, measured on a thread of its own so the game never waits for it (tens of
//! milliseconds on the procedural level); pressing I twice measures the new view. Movers and
//! edits make a new scene every tick; the estimate is kept while the objects are the same.

use eframe::egui;
use egui::{Color32, FontId, Pos2, Stroke};
use engine::cost::{CostConfig, ViewCost};
use engine::{Camera, Scene};
use glam::{DVec3, Vec3};
use std::sync::mpsc::{channel, Receiver};
use std::sync::Arc;

/// How far the crosshair ray looks (m).
const REACH: f32 = 500.0;

/// Size of the cost estimate's image (small: it is for proportions, see [`engine::cost`]).
const COST_SIZE: (u32, u32) = (160, 90);

/// The cost estimate of one scene's view: under way, or done.
enum Cost {
    Measuring(Receiver<ViewCost>),
    Ready(ViewCost),
}

/// The overlay's state.
#[derive(Default)]
pub struct Inspector {
    /// Open, with the cost of the view it opened on.
    open: Option<Cost>,
}

impl Inspector {
    pub fn is_open(&self) -> bool {
        self.open.is_some()
    }

    /// Open (measuring the cost of `camera`'s view of `scene`) or close.
    pub fn toggle(&mut self, scene: &Arc<Scene>, camera: &Camera) {
        if self.open.take().is_some() {
            return;
        }
        let (tx, rx) = channel();
        let (s, cam) = (scene.clone(), *camera);
        std::thread::spawn(move || {
            let config = CostConfig {
                width: COST_SIZE.0,
                height: COST_SIZE.1,
                max_distance: None,
            };
            let _ = tx.send(engine::cost::run(&s, &cam, &config));
        });
        self.open = Some(Cost::Measuring(rx));
    }

    /// Draw the overlay for `camera` in the level `scene` whose collision field is `collider`.
    pub fn show(
        &mut self,
        ctx: &egui::Context,
        scene: &Arc<Scene>,
        collider: &engine::query::Collider,
        camera: &Camera,
    ) {
        let Some(cost) = &mut self.open else {
            return;
        };
        if let Cost::Measuring(rx) = cost {
            if let Ok(c) = rx.try_recv() {
                *cost = Cost::Ready(c);
            }
        }
        // (The scene is a new one whenever a mover moves or an edit lands; the estimate stays
        // that of the view when the overlay opened, while the objects are the same ones.)
        let cost = match cost {
            Cost::Ready(c) if c.objects.len() == scene.objects().len() => Ok(&*c),
            Cost::Ready(_) => Err("the level changed since: I twice measures again"),
            Cost::Measuring(_) => Err("measuring…"),
        };
        let eye = camera.position.as_vec3();
        let hit = collider.raycast(eye, camera.forward, REACH);
        let rect = ctx.content_rect();
        let painter = ctx.layer_painter(egui::LayerId::new(
            egui::Order::Foreground,
            egui::Id::unique("inspect"),
        ));
        let lines = match hit {
            Some(h) => {
                let o = &scene.objects()[h.object as usize];
                if o.bounds.is_finite() {
                    draw_box(&painter, rect, camera, o.bounds.lo, o.bounds.hi);
                }
                facts(scene, h.object as usize, h.point, h.t, cost)
            }
            None => vec!["nothing under the crosshair".to_string()],
        };
        let mut text = String::from("Inspect (I closes)\n");
        for l in lines {
            text.push_str(&l);
            text.push('\n');
        }
        let pos = Pos2::new(rect.left() + 12.0, rect.top() + 48.0);
        let font = FontId::monospace(13.0);
        let galley = painter.layout_no_wrap(text, font, Color32::from_rgb(235, 235, 220));
        let frame = egui::Rect::from_min_size(pos, galley.size()).expand(8.0);
        painter.rect_filled(frame, 4.0, Color32::from_black_alpha(170));
        painter.galley(pos, galley, Color32::WHITE);
    }
}

/// The lines of facts about object `i`, hit at `point`, `t` metres away.
fn facts(
    scene: &Scene,
    i: usize,
    point: Vec3,
    t: f32,
    cost: Result<&ViewCost, &str>,
) -> Vec<String> {
    let o = &scene.objects()[i];
    let b = o.bounds;
    let mut out = vec![
        format!("object    #{i} of {}", scene.objects().len()),
        format!(
            "made by   {}",
            o.source
                .as_ref()
                .map_or_else(|| "(built in code)".to_string(), |s| s.to_string())
        ),
        format!(
            "nodes     {}{}",
            o.shape.node_count(),
            if o.cells.is_some() {
                ", pruned per cell"
            } else {
                ""
            }
        ),
    ];
    if b.is_finite() {
        let s = b.hi - b.lo;
        out.push(format!(
            "box       ({:.2}, {:.2}, {:.2})..({:.2}, {:.2}, {:.2}), {:.2} x {:.2} x {:.2} m",
            b.lo.x, b.lo.y, b.lo.z, b.hi.x, b.hi.y, b.hi.z, s.x, s.y, s.z
        ));
    } else {
        out.push("box       unbounded".to_string());
    }
    let c = o.material.color;
    out.push(format!(
        "material  colour ({:.2}, {:.2}, {:.2}){}",
        c.x,
        c.y,
        c.z,
        if o.material.emissive > 0.0 {
            format!(", glow {:.2}", o.material.emissive)
        } else {
            String::new()
        }
    ));
    out.push(format!(
        "hit       ({:.2}, {:.2}, {:.2}), {:.1} m away",
        point.x, point.y, point.z, t
    ));
    out.push(match cost {
        Ok(v) => {
            let oc = v.objects[i];
            format!(
                "cost      {:.2} tape runs per pixel, {:.1} % of the nodes evaluated\n          \
                 in the view when opened ({} objects in view)",
                oc.evals_per_pixel,
                oc.share * 100.0,
                v.visible
            )
        }
        Err(why) => format!("cost      {why}"),
    });
    out
}

/// Draw the box `lo..hi` over the frame in `rect` as seen by `camera` (edges crossing the near
/// plane are cut there).
fn draw_box(painter: &egui::Painter, rect: egui::Rect, camera: &Camera, lo: DVec3, hi: DVec3) {
    let view = camera.view(rect.width().max(1.0) as u32, rect.height().max(1.0) as u32);
    let near = 0.05;
    let corner = |k: usize| {
        let p = DVec3::new(
            if k & 1 == 0 { lo.x } else { hi.x },
            if k & 2 == 0 { lo.y } else { hi.y },
            if k & 4 == 0 { lo.z } else { hi.z },
        );
        (p - camera.position).as_vec3()
    };
    let f = view.forward();
    let stroke = Stroke::new(2.0, Color32::from_rgb(255, 200, 40));
    for a in 0..8usize {
        for bit in [1, 2, 4] {
            if a & bit != 0 {
                continue;
            }
            let (mut p, mut q) = (corner(a), corner(a | bit));
            let (zp, zq) = (p.dot(f), q.dot(f));
            if zp <= near && zq <= near {
                continue;
            }
            // Cut the edge at the near plane.
            let cut = |from: Vec3, to: Vec3, zf: f32, zt: f32| {
                from + (to - from) * ((near - zf) / (zt - zf))
            };
            if zp <= near {
                p = cut(p, q, zp, zq) + f * 1e-4;
            } else if zq <= near {
                q = cut(q, p, zq, zp) + f * 1e-4;
            }
            if let (Some(a), Some(b)) = (view.project(p, near * 0.5), view.project(q, near * 0.5)) {
                let to = |(x, y): (f32, f32)| Pos2::new(rect.left() + x, rect.top() + y);
                painter.line_segment([to(a), to(b)], stroke);
            }
        }
    }
}
