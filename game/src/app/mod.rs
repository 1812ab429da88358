//! The windowed game: `play` arguments, the eframe application and the loop that ties the
//! simulation, rendering, input, audio, UI and hot reload together.
//!
//! Each UI frame: read keyboard/mouse (egui) and gamepads (gilrs) into one `sim::Input`, advance the
//! simulation by the frame time (it steps at a fixed rate inside), play the sounds of its events, pick
//! up a finished frame from the render thread and swap it into the texture that fills the window,
//! submit the current view for the next frame, then draw the HUD, overlays and menus with egui on top.
//! The UI thread never waits for a frame: if rendering is slower than the display, the last finished
//! image stays up while the HUD and menus keep responding. F6 (or `--record-path`, from the start)
//! records the camera of every played frame with its time ([`crate::recording`]), for
//! `capture --path-file` to replay.
//!
//! Submodules: [`carving`] (the carving tool's buttons, burst and saved snippet), [`settings`] (persistent JSON), [`input`] (pure device → input mapping),
//! [`gamepad`] (gilrs), [`audio`] and [`synth`] (rodio, generated sounds), [`render_thread`],
//! [`args`] (the `play` command line, the level source), [`reload`] (notify), [`hud`], [`menu`] and [`stats_overlay`] (egui).

mod args;
mod audio;
mod carving;
mod freefly;
mod gamepad;
mod hud;
mod input;
mod inspect;
mod legend;
mod lighting_menu;
mod menu;
mod reload;
mod render_thread;
mod settings;
mod stats_overlay;
#[cfg(test)]
mod synth;

use crate::recording::Recorder;
use crate::sim;

use args::LevelSource;
pub use args::PlayArgs;
use eframe::egui;
use egui::{Color32, Key, TextureHandle, TextureOptions};
use engine::{RenderSettings, Scene, Stats};
use render_thread::{Job, RenderThread};
use settings::{Settings, SettingsStore};
use stats_overlay::FrameHistory;
use std::path::PathBuf;
use std::sync::Arc;
use std::time::Instant;

/// UI frames per second when no new rendered frame arrives (input, simulation, HUD); a finished
/// frame repaints at once. Under a software GL (llvmpipe) each repaint of a 1280x720 window costs
/// tens of milliseconds of CPU taken from the renderer, so the UI does not repaint faster than it
/// has something new to show.
const UI_HZ: f64 = 30.0;

/// Run `play`: the window, or the headless simulation with `--headless`.
pub fn run(args: &PlayArgs) -> Result<(), String> {
    let source = LevelSource::from_args(args)?;
    if args.headless {
        let level = match (&args.level, args.seed) {
            (None, None) => None,
            _ => Some(source.spec()),
        };
        return crate::headless::run(&crate::headless::HeadlessConfig {
            ticks: args.ticks.unwrap_or(12_000),
            random_input_seed: args.random_input.unwrap_or(1),
            report: args
                .report
                .clone()
                .unwrap_or_else(|| PathBuf::from("play-report.json")),
            level,
            record_path: args.record_path.clone(),
        });
    }
    if let Some(s) = args.scale {
        if !(settings::SCALE_RANGE.0..=settings::SCALE_RANGE.1).contains(&s) {
            return Err(format!("--scale must be between 0.25 and 1, got {s}"));
        }
    }
    let scene = source.load()?;
    let store = args
        .settings
        .as_deref()
        .map_or_else(SettingsStore::user, SettingsStore::at);
    let (w, h) = args.size.unwrap_or((1280, 720));
    let options = eframe::NativeOptions {
        viewport: egui::ViewportBuilder::default()
            .with_title(format!("SDF — {}", source.name()))
            .with_inner_size([w as f32, h as f32])
            .with_min_inner_size([320.0, 200.0]),
        renderer: eframe::Renderer::Glow,
        ..Default::default()
    };
    let args = args.clone();
    eframe::run_native(
        "sdf-game",
        options,
        Box::new(move |cc| {
            let app = GameApp::new(cc, &args, source, scene, store)?;
            Ok(Box::new(app))
        }),
    )
    .map_err(|e| format!("cannot run the game window: {e}"))
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Mode {
    Playing,
    Menu,
    Complete,
}

/// What identifies a rendered view, to skip re-rendering an unchanged one while paused.
#[derive(Clone, PartialEq)]
struct ViewKey {
    camera: engine::Camera,
    settings: RenderSettings,
    size: (u32, u32),
    scene: usize,
}

/// Numbers printed by `--exit-after`.
#[derive(Default)]
struct Measurements {
    frame_interval_ms: Vec<f64>,
    render_ms: Vec<f64>,
    present_ms: Vec<f64>,
    ui_ms: Vec<f64>,
}

fn median(v: &[f64]) -> f64 {
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    s.get(s.len() / 2).copied().unwrap_or(0.0)
}

/// The game's state between frames (plain data; egui is immediate mode).
struct GameApp {
    source: LevelSource,
    world: sim::World,
    settings: Settings,
    saved_settings: Settings,
    store: SettingsStore,
    renderer: RenderThread,
    texture: Option<TextureHandle>,
    last_stats: Option<Stats>,
    last_present_ms: f64,
    /// From the start of rendering a view to its texture being swapped in.
    last_latency_ms: f64,
    render_size: (u32, u32),
    last_view: Option<ViewKey>,
    render_error: Option<String>,
    pads: gamepad::Gamepads,
    audio: audio::Audio,
    reload: Option<reload::Reloader>,
    reload_error: Option<String>,
    notices: hud::Notices,
    carving: carving::Carving,
    mode: Mode,
    show_stats: bool,
    grabbed: bool,
    focused: Option<bool>,
    complete_time: f64,
    frames: FrameHistory,
    ui_frames: FrameHistory,
    start: Instant,
    last_update: Instant,
    last_frame_at: Option<Instant>,
    exit_after: Option<f64>,
    measure: Measurements,
    /// The camera recording under way, and the file it goes to.
    recorder: Option<(Recorder, PathBuf)>,
    /// `--record-path`: where the first recording goes (the next ones get their own names).
    record_path: Option<PathBuf>,
    /// The free-fly camera while it is on (N); the player waits where they were.
    freefly: Option<freefly::FreeFly>,
    /// The inspect overlay (I).
    inspector: inspect::Inspector,
}

/// Keys that act once per press.
#[derive(Clone, Copy, Debug, Default)]
struct Pressed {
    esc: bool,
    /// Statistics overlay.
    f3: bool,
    /// Next debug view.
    f4: bool,
    /// Start or stop recording the camera.
    f6: bool,
    /// Inspect the object under the crosshair.
    inspect: bool,
    /// Free-fly camera.
    noclip: bool,
}

impl GameApp {
    fn new(
        cc: &eframe::CreationContext<'_>,
        args: &PlayArgs,
        source: LevelSource,
        scene: Scene,
        store: SettingsStore,
    ) -> Result<GameApp, String> {
        let saved = store.load();
        let mut settings = saved.clone();
        if let Some(p) = args.preset {
            settings.preset = p;
        }
        if let Some(m) = args.method {
            settings.method = Some(m);
        }
        if let Some(s) = args.scale {
            settings.resolution_scale = Some(s);
        }
        settings.effects = args.effects.choice().or(settings.effects);
        let ctx = cc.egui_ctx.clone();
        ctx.set_visuals(egui::Visuals::dark());
        let renderer = RenderThread::start(args.threads, move || ctx.request_repaint())?;
        let reload = match &source {
            LevelSource::File(p) => Some(reload::Reloader::watch(p)),
            LevelSource::Procedural(_) => None,
        };
        let now = Instant::now();
        Ok(GameApp {
            world: sim::World::new(Arc::new(scene)),
            source,
            audio: audio::Audio::start(settings.volume),
            saved_settings: settings.clone(),
            settings,
            store,
            renderer,
            texture: None,
            last_stats: None,
            last_present_ms: 0.0,
            last_latency_ms: 0.0,
            render_size: (0, 0),
            last_view: None,
            render_error: None,
            pads: gamepad::Gamepads::new(),
            reload,
            reload_error: None,
            notices: hud::Notices::default(),
            carving: carving::Carving::default(),
            mode: if args.show_menu {
                Mode::Menu
            } else {
                Mode::Playing
            },
            show_stats: args.show_stats,
            grabbed: false,
            focused: None,
            complete_time: 0.0,
            frames: FrameHistory::new(5.0),
            ui_frames: FrameHistory::new(5.0),
            start: now,
            last_update: now,
            last_frame_at: None,
            exit_after: args.exit_after,
            measure: Measurements::default(),
            recorder: None,
            record_path: args.record_path.clone(),
            freefly: None,
            inspector: inspect::Inspector::default(),
        })
        .map(|mut app| {
            if app.record_path.is_some() {
                app.start_recording();
            }
            app
        })
    }

    /// Start recording the camera, into `--record-path` the first time and into
    /// `recording-SECONDS.json` in the working directory after that.
    fn start_recording(&mut self) {
        let path = self.record_path.take().unwrap_or_else(|| {
            let secs = std::time::SystemTime::now()
                .duration_since(std::time::UNIX_EPOCH)
                .map_or(0, |d| d.as_secs());
            PathBuf::from(format!("recording-{secs}.json"))
        });
        let camera = self.world.camera(self.settings.fov_deg);
        self.recorder = Some((Recorder::new(&self.source.spec(), camera), path));
    }

    /// Stop recording and write the file, with a notice either way.
    fn stop_recording(&mut self) {
        let Some((rec, path)) = self.recorder.take() else {
            return;
        };
        let now = self.seconds(Instant::now());
        let (n, t) = (rec.len(), rec.seconds());
        match rec.into_recording().save(&path) {
            Ok(()) => {
                let msg = format!("Recorded {n} views ({t:.1} s) to {}", path.display());
                eprintln!("{msg}");
                self.notices.push(now, msg);
            }
            Err(e) => {
                eprintln!("{e}");
                self.notices.push(now, e);
            }
        }
    }

    fn seconds(&self, t: Instant) -> f64 {
        (t - self.start).as_secs_f64()
    }

    /// The camera the frame is rendered from: the free-fly camera while it is on, else the
    /// player's eyes.
    fn camera(&self) -> engine::Camera {
        match &self.freefly {
            Some(f) => f.camera(self.settings.fov_deg),
            None => self.world.camera(self.settings.fov_deg),
        }
    }

    /// Keyboard and mouse state from egui, plus the one-shot keys.
    fn read_egui(&mut self, ctx: &egui::Context) -> (input::Keys, glam::Vec2, Pressed) {
        ctx.input(|i| {
            let down = |keys: &[Key]| keys.iter().any(|k| i.key_down(*k));
            let keys = input::Keys {
                forward: down(&[Key::W, Key::ArrowUp]),
                back: down(&[Key::S, Key::ArrowDown]),
                left: down(&[Key::A, Key::ArrowLeft]),
                right: down(&[Key::D, Key::ArrowRight]),
                sprint: i.modifiers.shift,
                jump: down(&[Key::Space]),
                crouch: i.modifiers.ctrl || down(&[Key::C]),
                tool: carving::trigger(i),
            };
            // Raw device motion when the platform gives it (unaffected by the confined cursor),
            // otherwise the pointer's movement.
            let d = i.pointer.motion().unwrap_or_else(|| i.pointer.delta());
            // Pause when the window loses focus it had (a window system without focus, such as a
            // bare X server, reports `false` from the start: that is not a loss).
            let focused = i.viewport().focused;
            if focused != self.focused {
                if self.focused == Some(true)
                    && focused == Some(false)
                    && self.mode == Mode::Playing
                {
                    self.mode = Mode::Menu;
                }
                self.focused = focused;
                // A regained focus needs the grab again.
                self.grabbed = false;
            }
            let pressed = Pressed {
                esc: i.key_pressed(Key::Escape),
                f3: i.key_pressed(Key::F3),
                f4: i.key_pressed(Key::F4),
                f6: i.key_pressed(Key::F6),
                inspect: i.key_pressed(Key::I),
                noclip: i.key_pressed(Key::N),
            };
            (keys, glam::Vec2::new(d.x, d.y), pressed)
        })
    }

    fn set_grab(&mut self, ctx: &egui::Context, grab: bool) {
        if grab == self.grabbed {
            return;
        }
        self.grabbed = grab;
        let mode = if grab {
            egui::CursorGrab::Confined
        } else {
            egui::CursorGrab::None
        };
        ctx.send_viewport_cmd(egui::ViewportCommand::CursorGrab(mode));
        ctx.send_viewport_cmd(egui::ViewportCommand::CursorVisible(!grab));
    }

    fn load_level(&mut self, source: LevelSource, ctx: &egui::Context) {
        match source.load() {
            Ok(scene) => {
                // A recording belongs to one level.
                self.stop_recording();
                self.world = sim::World::new(Arc::new(scene));
                ctx.send_viewport_cmd(egui::ViewportCommand::Title(format!(
                    "SDF — {}",
                    source.name()
                )));
                self.reload = match &source {
                    LevelSource::File(p) => Some(reload::Reloader::watch(p)),
                    LevelSource::Procedural(_) => None,
                };
                self.source = source;
                self.reload_error = None;
                self.mode = Mode::Playing;
            }
            Err(e) => {
                let now = self.seconds(Instant::now());
                self.notices
                    .push(now, format!("Cannot load the level: {e}"));
            }
        }
    }

    fn poll_reload(&mut self, now: f64) {
        let Some(r) = self.reload.as_mut() else {
            return;
        };
        match r.poll() {
            Some(Ok(scene)) => {
                self.world.set_scene(Arc::new(scene));
                self.reload_error = None;
                self.notices.push(now, "Level reloaded");
                self.last_view = None;
            }
            Some(Err(e)) => self.reload_error = Some(e),
            None => {}
        }
    }

    /// Swap in the newest finished frame, if there is one.
    fn receive_frame(&mut self, ctx: &egui::Context) {
        let Some(result) = self.renderer.take() else {
            return;
        };
        let r = match result {
            Ok(r) => r,
            Err(e) => {
                if self.render_error.as_deref() != Some(e.as_str()) {
                    eprintln!("render: {e}");
                }
                self.render_error = Some(e);
                return;
            }
        };
        self.render_error = None;
        let t0 = Instant::now();
        let options = if self.settings.smooth_upscale {
            TextureOptions::LINEAR
        } else {
            TextureOptions::NEAREST
        };
        self.render_size = (r.image.size[0] as u32, r.image.size[1] as u32);
        match &mut self.texture {
            Some(t) => t.set(r.image, options),
            None => self.texture = Some(ctx.load_texture("frame", r.image, options)),
        }
        let present = r.convert_ms + t0.elapsed().as_secs_f64() * 1e3;
        self.last_present_ms = present;
        let now = Instant::now();
        self.last_latency_ms = (now - r.started).as_secs_f64() * 1e3;
        if let Some(prev) = self.last_frame_at {
            let ms = (now - prev).as_secs_f64() * 1e3;
            self.frames.push(self.seconds(now), ms as f32);
            self.measure.frame_interval_ms.push(ms);
        }
        self.last_frame_at = Some(now);
        self.measure.render_ms.push(r.stats.total_ms);
        self.measure.present_ms.push(present);
        self.last_stats = Some(r.stats);
    }

    /// Ask for the current view (replacing a request not yet started).
    fn submit_frame(&mut self, ctx: &egui::Context) {
        let rect = ctx.content_rect();
        let ppp = ctx.pixels_per_point();
        let scale = self.settings.effective_scale();
        let w = ((rect.width() * ppp * scale).round() as u32).clamp(16, 8192);
        let h = ((rect.height() * ppp * scale).round() as u32).clamp(16, 8192);
        let scene = self.world.render_scene();
        let camera = self.camera();
        let settings = RenderSettings {
            method: self.settings.effective_method(),
            quality: self.settings.preset.apply(scene.env.quality),
            debug: self.settings.debug,
            effects: (self.settings.effects).resolve(&scene, Some(self.settings.preset)),
        };
        let key = ViewKey {
            camera,
            settings,
            size: (w, h),
            scene: Arc::as_ptr(&scene) as usize,
        };
        // While playing, a request goes in every UI frame: the render thread finds the newest view
        // waiting when it finishes one, so it never idles between frames. A paused, unchanged view is
        // rendered once.
        if self.mode != Mode::Playing && self.last_view.as_ref() == Some(&key) {
            return;
        }
        self.renderer.submit(Job {
            scene,
            camera,
            settings,
            width: w,
            height: h,
        });
        self.last_view = Some(key);
    }

    fn draw_frame(&self, ui: &mut egui::Ui) {
        let rect = ui.ctx().content_rect();
        self.draw_image(ui, rect);
        if self.mode != Mode::Playing {
            // Dim the paused game under the menu and the level-complete screen.
            ui.painter()
                .rect_filled(rect, 0.0, Color32::from_black_alpha(110));
        }
    }

    fn draw_image(&self, ui: &mut egui::Ui, rect: egui::Rect) {
        match &self.texture {
            Some(t) => {
                ui.painter().image(
                    t.id(),
                    rect,
                    egui::Rect::from_min_max(egui::pos2(0.0, 0.0), egui::pos2(1.0, 1.0)),
                    Color32::WHITE,
                );
            }
            None => {
                ui.painter().rect_filled(rect, 0.0, Color32::from_gray(20));
                ui.painter().text(
                    rect.center(),
                    egui::Align2::CENTER_CENTER,
                    "Rendering…",
                    egui::FontId::proportional(24.0),
                    Color32::from_gray(200),
                );
            }
        }
    }

    fn apply_settings_changes(&mut self) {
        if self.settings.volume != self.saved_settings.volume {
            self.audio.set_volume(self.settings.volume);
        }
    }

    fn save_settings(&mut self) {
        if self.settings != self.saved_settings {
            if let Err(e) = self.store.save(&self.settings) {
                eprintln!("{e}");
            }
            self.saved_settings = self.settings.clone();
        }
    }

    fn print_measurements(&self) {
        let m = &self.measure;
        eprintln!(
            "measured over {:.1} s: {} frames shown, median frame interval {:.2} ms ({:.1} FPS), \
             median render {:.2} ms, median present (convert + texture hand-over) {:.2} ms, \
             median UI frame {:.2} ms, render size {}x{}, method {}, {} threads",
            self.seconds(Instant::now()),
            m.render_ms.len(),
            median(&m.frame_interval_ms),
            if m.frame_interval_ms.is_empty() {
                0.0
            } else {
                1e3 / median(&m.frame_interval_ms).max(1e-9)
            },
            median(&m.render_ms),
            median(&m.present_ms),
            median(&m.ui_ms),
            self.render_size.0,
            self.render_size.1,
            self.settings.effective_method(),
            self.renderer.threads(),
        );
    }
}

impl eframe::App for GameApp {
    fn ui(&mut self, ui: &mut egui::Ui, _frame: &mut eframe::Frame) {
        let ctx = ui.ctx().clone();
        let now_i = Instant::now();
        let dt = (now_i - self.last_update).as_secs_f64().min(0.25);
        self.last_update = now_i;
        let now = self.seconds(now_i);
        self.ui_frames.push(now, (dt * 1e3) as f32);
        self.measure.ui_ms.push(dt * 1e3);

        // Devices.
        let (pad, pad_events) = self.pads.poll();
        for n in pad_events.notices {
            self.notices.push(now, n);
        }
        let (keys, mouse, pressed) = self.read_egui(&ctx);
        let esc = pressed.esc;
        if pressed.f3 {
            self.show_stats = !self.show_stats;
        }
        if pressed.f4 {
            self.settings.debug = legend::next(self.settings.debug);
            self.save_settings();
        }
        if pressed.noclip && self.mode == Mode::Playing {
            self.freefly = match self.freefly {
                Some(_) => {
                    self.notices.push(now, "Back to the player");
                    None
                }
                None => {
                    self.notices
                        .push(now, "Free-fly camera: Space rises, Ctrl sinks, N returns");
                    Some(freefly::FreeFly::from_camera(&self.camera()))
                }
            };
        }
        if pressed.inspect {
            let camera = self.camera();
            self.inspector.toggle(self.world.scene(), &camera);
        }

        if ctx.input(|i| i.key_pressed(Key::F8)) {
            let name = self.source.name();
            let msg = carving::save(&self.world, name.trim_end_matches(".rhai"));
            self.notices.push(now, msg);
        }
        if pressed.f6 {
            if self.recorder.is_some() {
                self.stop_recording();
            } else {
                self.start_recording();
                self.notices.push(now, "Recording the camera (F6 stops)");
            }
        }
        if esc || pad_events.menu {
            match self.mode {
                Mode::Playing => self.mode = Mode::Menu,
                Mode::Menu => {
                    self.mode = Mode::Playing;
                    self.save_settings();
                }
                Mode::Complete => {}
            }
        }

        // Simulation.
        if self.mode == Mode::Playing {
            let look = input::LookSettings::from(&self.settings);
            // Mouse motion only counts while the cursor is captured (not the click that focused).
            let mouse = if self.grabbed {
                mouse
            } else {
                glam::Vec2::ZERO
            };
            let mut inp = input::map(&keys, mouse, &pad, &look, dt as f32);
            inp.tool = inp.tool.filter(|_| self.grabbed && self.freefly.is_none());
            // While flying the simulation waits (the player stays put, the timer stops).
            let events = match &mut self.freefly {
                Some(f) => {
                    f.update(&inp, dt as f32);
                    Vec::new()
                }
                None => self.world.update(&inp, dt),
            };
            if let Some(m) = self.carving.events(now, &events, &self.world) {
                self.notices.push(now, m);
            }
            let camera = self.camera();
            if let Some((rec, _)) = &mut self.recorder {
                rec.advance(dt, camera);
            }
            self.audio.events(&events);
            if self.world.is_complete() {
                self.mode = Mode::Complete;
                self.complete_time = self.world.elapsed();
            }
        }
        self.poll_reload(now);

        // Frames: show the newest, ask for the next.
        self.receive_frame(&ctx);
        self.submit_frame(&ctx);

        // Drawing.
        self.draw_frame(ui);
        if self.mode != Mode::Complete {
            hud::show(
                &ctx,
                &hud::HudView {
                    collected: self.world.pickups_collected(),
                    total: self.world.pickups_total(),
                    elapsed: self.world.elapsed(),
                    level_name: &self.source.name(),
                    crosshair: self.mode == Mode::Playing,
                    recording: self.recorder.as_ref().map(|(r, _)| r.seconds()),
                    flying: self.freefly.is_some(),
                },
            );
            self.carving.draw(&ctx, now);
        }
        if self.show_stats {
            let method = self.settings.effective_method().name();
            stats_overlay::show(
                &ctx,
                &stats_overlay::StatsView {
                    frames: &self.frames,
                    ui: &self.ui_frames,
                    stats: self.last_stats.as_ref(),
                    present_ms: self.last_present_ms,
                    latency_ms: self.last_latency_ms,
                    render_size: self.render_size,
                    method,
                    preset: self.settings.preset.name(),
                    audio_live: self.audio.is_live(),
                    gamepads: self.pads.connected(),
                },
            );
        }
        legend::show(&ctx, self.settings.debug);
        if self.inspector.is_open() {
            let camera = self.camera();
            self.inspector
                .show(&ctx, self.world.scene(), self.world.collider(), &camera);
        }
        if let Some(e) = &self.reload_error {
            hud::reload_error(&ctx, e);
        } else if let Some(e) = &self.render_error {
            hud::reload_error(&ctx, &format!("render: {e}"));
        }
        self.notices.show(&ctx, now);

        match self.mode {
            Mode::Menu => {
                let level = self.source.name();
                let path = self.store.path().map(|p| p.to_path_buf());
                let effects = (self.settings.effects)
                    .resolve(&self.world.render_scene(), Some(self.settings.preset));
                let action = menu::show(
                    &ctx,
                    &mut self.settings,
                    &menu::MenuInfo {
                        level: &level,
                        procedural: matches!(self.source, LevelSource::Procedural(_)),
                        settings_path: path.as_deref(),
                        effects,
                    },
                );
                self.apply_settings_changes();
                match action {
                    Some(menu::MenuAction::Resume) => {
                        self.mode = Mode::Playing;
                        self.save_settings();
                    }
                    Some(menu::MenuAction::NextSeed) => {
                        if let LevelSource::Procedural(seed) = self.source {
                            self.load_level(LevelSource::Procedural(seed.wrapping_add(1)), &ctx);
                        }
                    }
                    Some(menu::MenuAction::Quit) => {
                        ctx.send_viewport_cmd(egui::ViewportCommand::Close)
                    }
                    None => {}
                }
            }
            Mode::Complete => {
                let label = match self.source {
                    LevelSource::Procedural(_) => "Next seed",
                    LevelSource::File(_) => "Play again",
                };
                let collected = self.world.pickups_collected();
                match hud::complete(&ctx, self.complete_time, collected, label) {
                    Some(hud::CompleteAction::Next) => {
                        let next = match &self.source {
                            LevelSource::Procedural(seed) => {
                                LevelSource::Procedural(seed.wrapping_add(1))
                            }
                            other => other.clone(),
                        };
                        self.load_level(next, &ctx);
                    }
                    Some(hud::CompleteAction::Quit) => {
                        ctx.send_viewport_cmd(egui::ViewportCommand::Close)
                    }
                    None => {}
                }
            }
            Mode::Playing => {}
        }
        let grab = self.mode == Mode::Playing && self.focused != Some(false);
        self.set_grab(&ctx, grab);

        if self.exit_after.is_some_and(|s| now >= s) {
            self.exit_after = None;
            self.stop_recording();
            self.print_measurements();
            ctx.send_viewport_cmd(egui::ViewportCommand::Close);
        }
        // Keep simulating and polling devices at UI_HZ; a finished frame wakes the UI at once (the
        // render thread calls `request_repaint`), and so does input.
        ctx.request_repaint_after(std::time::Duration::from_secs_f64(1.0 / UI_HZ));
    }

    fn on_exit(&mut self, _gl: Option<&eframe::glow::Context>) {
        self.stop_recording();
        self.save_settings();
        if let Err(e) = self.audio.stop() {
            eprintln!("audio: {e}");
        }
    }

    fn clear_color(&self, _visuals: &egui::Visuals) -> [f32; 4] {
        [0.0, 0.0, 0.0, 1.0]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn median_of_measurements() {
        assert_eq!(median(&[]), 0.0);
        assert_eq!(median(&[3.0, 1.0, 2.0]), 2.0);
    }
}
