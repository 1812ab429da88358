//! Recorded play paths: the cameras a player saw, each with the time it was shown, so a frame-time
//! capture can replay exactly the views players see rather than a designer's flythrough.
//!
//! A [`Recording`] is a JSON file (`{"format": "sdf-cpu camera recording", "version": 1, "level": ..,
//! "samples": [{"t": 0.0, "camera": {..}}, ..]}`) holding every camera whole (position, direction,
//! up, field of view) rather than keyframes to interpolate: `capture --path-file` then renders the
//! recorded cameras bit for bit (the workspace's `serde_json` parses floats exactly, with
//! `float_roundtrip`). `t` is seconds since the recording began, one sample per frame the player's
//! view advanced (the game's frames while playing, or the headless player's random frame steps), so
//! a replay has one frame per recorded frame step. The game (`play --record-path`, or its record key),
//! the headless player and `capture --save-recording` write this format; `capture` also still reads
//! a level-style keyframe path (`{"keys": [..]}`), see [`PathFile`].

use engine::{Camera, CameraPath};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// The `format` field every recording carries.
pub const FORMAT: &str = "sdf-cpu camera recording";
/// The version of the format written here.
pub const VERSION: u32 = 1;

/// One recorded view.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Sample {
    /// Seconds since the recording began.
    pub t: f64,
    pub camera: Camera,
}

/// A recorded play path.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Recording {
    pub format: String,
    pub version: u32,
    /// The LEVEL argument it was recorded in (`proc:1`, `levels/colonnade.rhai`).
    pub level: String,
    pub samples: Vec<Sample>,
}

impl Recording {
    /// An empty recording of `level`.
    pub fn new(level: &str) -> Recording {
        Recording {
            format: FORMAT.into(),
            version: VERSION,
            level: level.into(),
            samples: Vec::new(),
        }
    }

    /// A clear error if this is not a replayable recording: no samples, a time that is not finite
    /// or goes backwards, or a camera that cannot render.
    pub fn validate(&self) -> Result<(), String> {
        if self.format != FORMAT {
            return Err(format!("format is `{}`, expected `{FORMAT}`", self.format));
        }
        if self.version != VERSION {
            return Err(format!(
                "version {} is not supported (this build reads version {VERSION})",
                self.version
            ));
        }
        if self.samples.is_empty() {
            return Err("the recording has no samples".into());
        }
        let mut last = 0.0;
        for (i, s) in self.samples.iter().enumerate() {
            if !s.t.is_finite() || s.t < last {
                return Err(format!(
                    "sample {i}: time {} is not finite or earlier than the one before ({last})",
                    s.t
                ));
            }
            last = s.t;
            s.camera
                .validate()
                .map_err(|e| format!("sample {i}: {e}"))?;
        }
        Ok(())
    }

    /// The recording as JSON, one sample per line (diffable, and a third of the pretty form).
    pub fn to_json(&self) -> Result<String, String> {
        let enc = |e: serde_json::Error| format!("cannot encode the recording: {e}");
        let mut out = format!(
            "{{\"format\": {}, \"version\": {}, \"level\": {}, \"samples\": [\n",
            serde_json::to_string(&self.format).map_err(enc)?,
            self.version,
            serde_json::to_string(&self.level).map_err(enc)?
        );
        for (i, s) in self.samples.iter().enumerate() {
            out += &serde_json::to_string(s).map_err(enc)?;
            out += if i + 1 < self.samples.len() {
                ",\n"
            } else {
                "\n"
            };
        }
        out += "]}";
        Ok(out)
    }

    /// Write the recording to `path`.
    pub fn save(&self, path: &Path) -> Result<(), String> {
        std::fs::write(path, self.to_json()? + "\n")
            .map_err(|e| format!("{}: cannot write the recording: {e}", path.display()))
    }
}

/// Accumulates a recording frame by frame: the start view at time 0, then one sample per frame
/// step, each at the sum of the frame durations so far.
#[derive(Clone, Debug)]
pub struct Recorder {
    recording: Recording,
    t: f64,
}

impl Recorder {
    /// Start recording `level` from `camera` (its sample at time 0).
    pub fn new(level: &str, camera: Camera) -> Recorder {
        let mut recording = Recording::new(level);
        recording.samples.push(Sample { t: 0.0, camera });
        Recorder { recording, t: 0.0 }
    }

    /// The view after a frame step of `dt` seconds (a negative or non-finite `dt` counts as 0).
    pub fn advance(&mut self, dt: f64, camera: Camera) {
        if dt.is_finite() && dt > 0.0 {
            self.t += dt;
        }
        self.recording.samples.push(Sample { t: self.t, camera });
    }

    /// Samples so far.
    pub fn len(&self) -> usize {
        self.recording.samples.len()
    }

    /// Always false: a recorder holds its start sample.
    pub fn is_empty(&self) -> bool {
        self.recording.samples.is_empty()
    }

    /// Seconds recorded so far.
    pub fn seconds(&self) -> f64 {
        self.t
    }

    pub fn recording(&self) -> &Recording {
        &self.recording
    }

    pub fn into_recording(self) -> Recording {
        self.recording
    }
}

/// What a `--path-file` holds: a recording, or a keyframe path like a level's.
#[derive(Clone, Debug, PartialEq)]
pub enum PathFile {
    Recording(Recording),
    Keys(CameraPath),
}

impl PathFile {
    /// Parse `text` (from `name`, for messages): a recording if it has `samples`, else a keyframe
    /// path. Either must hold at least one view.
    pub fn parse(text: &str, name: &str) -> Result<PathFile, String> {
        let value: serde_json::Value =
            serde_json::from_str(text).map_err(|e| format!("{name}: not JSON: {e}"))?;
        if value.get("samples").is_some() {
            let rec: Recording = serde_json::from_value(value)
                .map_err(|e| format!("{name}: not a camera recording: {e}"))?;
            rec.validate().map_err(|e| format!("{name}: {e}"))?;
            return Ok(PathFile::Recording(rec));
        }
        let path: CameraPath = serde_json::from_value(value).map_err(|e| {
            format!(
                "{name}: neither a camera recording (`samples`) nor a camera path (`keys`): {e}"
            )
        })?;
        if path.keys.is_empty() {
            return Err(format!("{name}: the camera path has no keyframes"));
        }
        Ok(PathFile::Keys(path))
    }

    /// Read and parse the file at `path`.
    pub fn load(path: &Path) -> Result<PathFile, String> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| format!("{}: cannot read path file: {e}", path.display()))?;
        PathFile::parse(&text, &path.display().to_string())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::DVec3;

    fn cam(x: f64) -> Camera {
        Camera::look_at(DVec3::new(x, -3.1, 1.7), DVec3::new(0.3, 0.7, 1.1), 71.3)
    }

    #[test]
    fn a_recording_survives_json_bit_for_bit() {
        let mut r = Recorder::new("proc:1", cam(0.1));
        for i in 1..50 {
            r.advance(1.0 / 61.7, cam(0.1 + i as f64 / 7.0));
        }
        let rec = r.into_recording();
        let back = match PathFile::parse(&rec.to_json().unwrap(), "test").unwrap() {
            PathFile::Recording(b) => b,
            other => panic!("{other:?}"),
        };
        assert_eq!(back, rec);
        assert_eq!(back.samples.len(), 50);
        assert_eq!(back.samples[0].t, 0.0);
        assert!((back.samples[49].t - 49.0 / 61.7).abs() < 1e-12);
    }

    #[test]
    fn bad_recordings_are_refused_with_a_reason() {
        let mut rec = Recorder::new("proc:1", cam(0.0)).into_recording();
        rec.samples.push(Sample {
            t: -1.0,
            camera: cam(1.0),
        });
        let e = PathFile::parse(&rec.to_json().unwrap(), "p.json").unwrap_err();
        assert!(e.contains("p.json: sample 1"), "{e}");
        rec.samples.clear();
        let e = PathFile::parse(&rec.to_json().unwrap(), "p.json").unwrap_err();
        assert!(e.contains("no samples"), "{e}");
        let e = PathFile::parse("{\"keys\": []}", "k.json").unwrap_err();
        assert!(e.contains("no keyframes"), "{e}");
        let e = PathFile::parse("[1, 2]", "x.json").unwrap_err();
        assert!(e.contains("neither"), "{e}");
        assert!(PathFile::parse("{", "y.json")
            .unwrap_err()
            .contains("not JSON"));
    }

    #[test]
    fn a_keyframe_path_file_still_parses() {
        let text = r#"{"keys": [{"position": [0, -5, 1], "target": [0, 0, 1]}]}"#;
        match PathFile::parse(text, "k.json").unwrap() {
            PathFile::Keys(p) => assert_eq!(p.keys.len(), 1),
            other => panic!("{other:?}"),
        }
    }
}
