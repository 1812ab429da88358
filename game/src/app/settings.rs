//! Player settings that persist between runs: render method and quality preset, lighting effects, resolution scale,
//! field of view, mouse and stick sensitivity, invert Y, volume and the debug view.
//!
//! They are stored as JSON in the user's config directory (`directories::ProjectDirs`). Loading never
//! fails: a missing file gives the defaults silently, a broken one gives the defaults and one log line.
//! Every value is clamped into its valid range after loading, so a hand-edited file cannot break the game.

use engine::{DebugView, Method, Preset};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// Everything the Esc menu can change.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct Settings {
    pub preset: Preset,
    /// `None` renders with the preset's method.
    pub method: Option<Method>,
    /// `None` renders at the preset's resolution scale.
    pub resolution_scale: Option<f32>,
    /// Shadows, occlusion and anti-aliasing: each `None` follows the level, else the preset.
    pub effects: engine::EffectChoice,
    /// Horizontal field of view, degrees.
    pub fov_deg: f32,
    /// Degrees of turn per pixel of mouse motion.
    pub mouse_sensitivity: f32,
    /// Degrees per second of turn at full right-stick deflection.
    pub stick_look_speed: f32,
    /// Radial dead zone of both sticks, as a fraction of full deflection.
    pub dead_zone: f32,
    pub invert_y: bool,
    /// Master volume, 0 to 1.
    pub volume: f32,
    #[serde(skip)]
    pub debug: DebugView,
    /// Linear (smooth) instead of nearest-neighbour upscaling of the rendered image.
    pub smooth_upscale: bool,
}

impl Default for Settings {
    fn default() -> Self {
        Settings {
            preset: Preset::default(),
            method: None,
            resolution_scale: None,
            effects: engine::EffectChoice::default(),
            fov_deg: 90.0,
            mouse_sensitivity: 0.12,
            stick_look_speed: 180.0,
            dead_zone: 0.15,
            invert_y: false,
            volume: 0.7,
            debug: DebugView::Shaded,
            smooth_upscale: true,
        }
    }
}

/// Range of the resolution scale slider.
pub const SCALE_RANGE: (f32, f32) = (0.25, 1.0);
/// Range of the field of view slider.
pub const FOV_RANGE: (f32, f32) = (60.0, 120.0);

impl Settings {
    /// The same settings with every number clamped into its range (NaN becomes the default).
    pub fn sanitized(mut self) -> Settings {
        let d = Settings::default();
        let f =
            |v: f32, lo: f32, hi: f32, def: f32| if v.is_finite() { v.clamp(lo, hi) } else { def };
        self.resolution_scale = self
            .resolution_scale
            .filter(|s| s.is_finite())
            .map(|s| s.clamp(SCALE_RANGE.0, SCALE_RANGE.1));
        self.fov_deg = f(self.fov_deg, FOV_RANGE.0, FOV_RANGE.1, d.fov_deg);
        self.mouse_sensitivity = f(self.mouse_sensitivity, 0.01, 1.0, d.mouse_sensitivity);
        self.stick_look_speed = f(self.stick_look_speed, 30.0, 720.0, d.stick_look_speed);
        self.dead_zone = f(self.dead_zone, 0.0, 0.9, d.dead_zone);
        self.volume = f(self.volume, 0.0, 1.0, d.volume);
        self
    }

    /// The method frames are rendered with.
    pub fn effective_method(&self) -> Method {
        self.method.unwrap_or_else(|| self.preset.method())
    }

    /// The fraction of the window's pixels that is rendered.
    pub fn effective_scale(&self) -> f32 {
        self.resolution_scale
            .unwrap_or_else(|| self.preset.resolution_scale())
    }
}

/// Where settings live on disk.
#[derive(Clone, Debug)]
pub struct SettingsStore {
    path: Option<PathBuf>,
}

impl SettingsStore {
    /// The store in the user's config directory (none if the platform has no home directory).
    pub fn user() -> SettingsStore {
        let path = directories::ProjectDirs::from("org", "sdf-game", "sdf-game")
            .map(|d| d.config_dir().join("settings.json"));
        SettingsStore { path }
    }

    /// A store at an explicit path (tests, `--settings`).
    pub fn at(path: &Path) -> SettingsStore {
        SettingsStore {
            path: Some(path.to_path_buf()),
        }
    }

    pub fn path(&self) -> Option<&Path> {
        self.path.as_deref()
    }

    /// The stored settings, or the defaults (with one log line if the file exists but is broken).
    pub fn load(&self) -> Settings {
        let Some(path) = &self.path else {
            return Settings::default();
        };
        let text = match std::fs::read_to_string(path) {
            Ok(t) => t,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Settings::default(),
            Err(e) => {
                eprintln!(
                    "settings: cannot read {}: {e}; using defaults",
                    path.display()
                );
                return Settings::default();
            }
        };
        match serde_json::from_str::<Settings>(&text) {
            Ok(s) => s.sanitized(),
            Err(e) => {
                eprintln!(
                    "settings: {} is not valid ({e}); using defaults",
                    path.display()
                );
                Settings::default()
            }
        }
    }

    /// Write the settings (creating the directory). Errors are returned for the caller to log.
    pub fn save(&self, settings: &Settings) -> Result<(), String> {
        let Some(path) = &self.path else {
            return Ok(());
        };
        if let Some(dir) = path.parent() {
            std::fs::create_dir_all(dir)
                .map_err(|e| format!("settings: cannot create {}: {e}", dir.display()))?;
        }
        let json = serde_json::to_string_pretty(settings)
            .map_err(|e| format!("settings: cannot serialize: {e}"))?;
        // Write then rename, so a crash mid-write never leaves a truncated file behind.
        let tmp = path.with_extension("json.tmp");
        std::fs::write(&tmp, json)
            .and_then(|()| std::fs::rename(&tmp, path))
            .map_err(|e| format!("settings: cannot write {}: {e}", path.display()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn temp_dir(name: &str) -> PathBuf {
        let dir =
            std::env::temp_dir().join(format!("sdf-game-settings-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        dir
    }

    #[test]
    fn round_trip_through_a_file() {
        let dir = temp_dir("roundtrip");
        let store = SettingsStore::at(&dir.join("nested/settings.json"));
        assert_eq!(
            store.load(),
            Settings::default(),
            "missing file gives defaults"
        );
        let s = Settings {
            preset: Preset::High,
            method: Some(Method::Sphere),
            resolution_scale: Some(0.5),
            fov_deg: 100.0,
            invert_y: true,
            volume: 0.25,
            ..Settings::default()
        };
        store.save(&s).unwrap();
        assert_eq!(store.load(), s);
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn broken_file_falls_back_to_defaults() {
        let dir = temp_dir("broken");
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("settings.json");
        std::fs::write(&path, "{ this is not json").unwrap();
        assert_eq!(SettingsStore::at(&path).load(), Settings::default());
        std::fs::write(&path, r#"{"preset": "nonsense"}"#).unwrap();
        assert_eq!(SettingsStore::at(&path).load(), Settings::default());
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn out_of_range_values_are_clamped_and_missing_ones_defaulted() {
        let dir = temp_dir("clamp");
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("settings.json");
        std::fs::write(
            &path,
            r#"{"fov_deg": 500, "volume": -3, "resolution_scale": 9}"#,
        )
        .unwrap();
        let s = SettingsStore::at(&path).load();
        assert_eq!(s.fov_deg, FOV_RANGE.1);
        assert_eq!(s.volume, 0.0);
        assert_eq!(s.resolution_scale, Some(SCALE_RANGE.1));
        assert_eq!(s.mouse_sensitivity, Settings::default().mouse_sensitivity);
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn preset_supplies_method_and_scale_unless_overridden() {
        let mut s = Settings {
            preset: Preset::Low,
            ..Settings::default()
        };
        assert_eq!(s.effective_method(), Preset::Low.method());
        assert_eq!(s.effective_scale(), Preset::Low.resolution_scale());
        s.method = Some(Method::Relaxed);
        s.resolution_scale = Some(0.9);
        assert_eq!(s.effective_method(), Method::Relaxed);
        assert_eq!(s.effective_scale(), 0.9);
    }
}
