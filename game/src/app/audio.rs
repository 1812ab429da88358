//! Sound through rodio: one-shot effects for the simulation's events and a quiet ambient loop.
//!
//! rodio's output stream lives on its own thread (it is not `Send` on every platform); the game sends
//! it [`Cmd`]s over a channel, so playing a sound never blocks a frame. If no audio device can be
//! opened the thread logs one line and ends, and every later call is a silent no-op — the game never
//! panics for lack of sound. [`Audio::stop`] closes the channel, joins the thread and says how it
//! ended ([`Ended`]) or what it panicked with. The sounds are the WAVs in `assets/` (made by
//! `synth.rs`), embedded.

use super::sim::Event;
use rodio::mixer::Mixer;
use rodio::{Decoder, OutputStreamBuilder, Sink, Source};
use std::io::Cursor;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{channel, Receiver, Sender};
use std::sync::Arc;
use std::thread::JoinHandle;

const FOOTSTEP: &[u8] = include_bytes!("../../../assets/footstep.wav");
const JUMP: &[u8] = include_bytes!("../../../assets/jump.wav");
const LAND: &[u8] = include_bytes!("../../../assets/land.wav");
const PICKUP: &[u8] = include_bytes!("../../../assets/pickup.wav");
const COMPLETE: &[u8] = include_bytes!("../../../assets/complete.wav");
const AMBIENT: &[u8] = include_bytes!("../../../assets/ambient.wav");
const CARVE: &[u8] = include_bytes!("../../../assets/carve.wav");
const ADD: &[u8] = include_bytes!("../../../assets/add.wav");

/// Relative loudness of the ambient loop under the master volume.
const AMBIENT_GAIN: f32 = 0.35;

/// A one-shot sound effect.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Sound {
    Footstep,
    Jump,
    Land,
    Pickup,
    Complete,
    Carve,
    Add,
}

impl Sound {
    fn bytes(self) -> &'static [u8] {
        match self {
            Sound::Footstep => FOOTSTEP,
            Sound::Jump => JUMP,
            Sound::Land => LAND,
            Sound::Pickup => PICKUP,
            Sound::Complete => COMPLETE,
            Sound::Carve => CARVE,
            Sound::Add => ADD,
        }
    }
}

/// What the audio thread is asked to do.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Cmd {
    /// Play a sound at a gain (before the master volume) and playback speed (pitch).
    Play { sound: Sound, gain: f32, speed: f32 },
    /// Set the master volume, 0 to 1.
    Volume(f32),
}

/// The sound (gain, speed) for a simulation event, if it makes one. `step` alternates footsteps.
pub fn sound_for(event: &Event, step: u32) -> Option<(Sound, f32, f32)> {
    match event {
        Event::Footstep => Some((
            Sound::Footstep,
            0.8,
            if step.is_multiple_of(2) { 1.0 } else { 0.92 },
        )),
        Event::Jump => Some((Sound::Jump, 0.8, 1.0)),
        Event::Land { speed } => {
            let s = if speed.is_finite() { *speed } else { 0.0 };
            Some((Sound::Land, (0.3 + s / 12.0).clamp(0.3, 1.0), 1.0))
        }
        Event::Pickup => Some((Sound::Pickup, 0.9, 1.0)),
        Event::LevelComplete => Some((Sound::Complete, 1.0, 1.0)),
        Event::Respawn => Some((Sound::Land, 0.6, 0.8)),
        Event::Edited {
            mode: crate::sim::tool::Mode::Carve,
            ..
        } => Some((Sound::Carve, 0.8, 1.0)),
        Event::Edited {
            mode: crate::sim::tool::Mode::Add,
            ..
        } => Some((Sound::Add, 0.8, 1.0)),
        // A dull low knock: the tool did nothing.
        Event::EditRefused => Some((Sound::Land, 0.5, 1.6)),
    }
}

/// How the audio thread ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Ended {
    /// It never started, or found no output device and served nothing.
    Silent,
    /// It played through a device until the game's handle closed the channel, after serving this
    /// many commands.
    Served { commands: usize },
}

/// The game's handle to the audio thread.
pub struct Audio {
    /// `None` once [`Audio::stop`] has closed the channel.
    tx: Option<Sender<Cmd>>,
    live: Arc<AtomicBool>,
    thread: Option<JoinHandle<Ended>>,
    footsteps: u32,
}

impl Audio {
    /// Start the audio thread on the default output device at `volume`.
    pub fn start(volume: f32) -> Audio {
        let (tx, rx) = channel();
        let live = Arc::new(AtomicBool::new(false));
        let flag = live.clone();
        let spawned = std::thread::Builder::new()
            .name("audio".into())
            .spawn(move || run(rx, volume, &flag));
        let thread = match spawned {
            Ok(handle) => Some(handle),
            Err(e) => {
                eprintln!("audio: cannot start the audio thread ({e}); sound is off");
                None
            }
        };
        Audio {
            tx: Some(tx),
            live,
            thread,
            footsteps: 0,
        }
    }

    /// Close the channel and wait for the audio thread to end: how it ended, or the message it
    /// panicked with. Later calls, and every later command, do nothing.
    pub fn stop(&mut self) -> Result<Ended, String> {
        self.tx = None;
        let Some(thread) = self.thread.take() else {
            return Ok(Ended::Silent);
        };
        thread.join().map_err(|panic| {
            let text = panic
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| panic.downcast_ref::<String>().cloned());
            format!(
                "the audio thread panicked: {}",
                text.as_deref().unwrap_or("(no message)")
            )
        })
    }

    /// Whether an output device is open (false until the thread has opened it, and if it failed).
    pub fn is_live(&self) -> bool {
        self.live.load(Ordering::Relaxed)
    }

    pub fn set_volume(&self, volume: f32) {
        self.send(Cmd::Volume(volume));
    }

    pub fn play(&self, sound: Sound, gain: f32, speed: f32) {
        self.send(Cmd::Play { sound, gain, speed });
    }

    /// A closed channel (no device, or stopped) drops the command: [`Audio::stop`] reports why.
    fn send(&self, cmd: Cmd) {
        if let Some(tx) = &self.tx {
            let _ = tx.send(cmd);
        }
    }

    /// Play whatever sounds these simulation events make.
    pub fn events(&mut self, events: &[Event]) {
        for e in events {
            if let Some((sound, gain, speed)) = sound_for(e, self.footsteps) {
                if sound == Sound::Footstep {
                    self.footsteps = self.footsteps.wrapping_add(1);
                }
                self.play(sound, gain, speed);
            }
        }
    }
}

/// The audio thread: open the device, then serve commands until the game's handle closes the channel.
fn run(rx: Receiver<Cmd>, volume: f32, live: &AtomicBool) -> Ended {
    if no_device_visible() {
        eprintln!("audio: no sound card or sound server found; the game stays silent");
        return Ended::Silent;
    }
    let mut stream = match OutputStreamBuilder::open_default_stream() {
        Ok(s) => s,
        Err(e) => {
            eprintln!("audio: no output device ({e}); the game stays silent");
            return Ended::Silent;
        }
    };
    stream.log_on_drop(false);
    let commands = serve(rx, volume, stream.mixer(), || {
        live.store(true, Ordering::Relaxed)
    });
    Ended::Served { commands }
}

/// Start the ambient loop on `mixer` (then call `started`), and mix every commanded sound into it
/// until the channel closes. Returns how many commands it served.
fn serve(rx: Receiver<Cmd>, volume: f32, mixer: &Mixer, started: impl FnOnce()) -> usize {
    let mut volume = volume.clamp(0.0, 1.0);
    let ambient = Sink::connect_new(mixer);
    match Decoder::new_looped(Cursor::new(AMBIENT)) {
        Ok(src) => ambient.append(src),
        Err(e) => eprintln!("audio: cannot decode the ambient loop ({e})"),
    }
    ambient.set_volume(volume * AMBIENT_GAIN);
    started();
    let mut commands = 0;
    for cmd in rx {
        commands += 1;
        match cmd {
            Cmd::Volume(v) => {
                volume = if v.is_finite() {
                    v.clamp(0.0, 1.0)
                } else {
                    volume
                };
                ambient.set_volume(volume * AMBIENT_GAIN);
            }
            Cmd::Play { sound, gain, speed } => {
                if volume <= 0.0 {
                    continue;
                }
                if let Ok(src) = Decoder::new(Cursor::new(sound.bytes())) {
                    mixer.add(src.speed(speed.clamp(0.25, 4.0)).amplify(gain * volume));
                }
            }
        }
    }
    commands
}

/// Whether this machine visibly has no way to play sound (Linux: no ALSA card, no PulseAudio or
/// PipeWire socket, no ALSA configuration of its own). Opening the default device there would only
/// print a page of ALSA's own errors before failing, so the game skips it and logs one line.
#[cfg(target_os = "linux")]
fn no_device_visible() -> bool {
    use std::path::{Path, PathBuf};
    let env = |k: &str| std::env::var_os(k).is_some();
    if env("ALSA_CONFIG_PATH") || env("PULSE_SERVER") || env("PIPEWIRE_REMOTE") {
        return false;
    }
    let cards = std::fs::read_to_string("/proc/asound/cards").unwrap_or_default();
    let has_card = cards
        .lines()
        .any(|l| l.trim_start().starts_with(|c: char| c.is_ascii_digit()));
    let home_rc = std::env::var_os("HOME").map(|h| PathBuf::from(h).join(".asoundrc"));
    let configured = Path::new("/etc/asound.conf").exists() || home_rc.is_some_and(|p| p.exists());
    let runtime = std::env::var_os("XDG_RUNTIME_DIR").map(PathBuf::from);
    let server =
        runtime.is_some_and(|r| r.join("pulse/native").exists() || r.join("pipewire-0").exists());
    !(has_card || configured || server)
}

#[cfg(not(target_os = "linux"))]
fn no_device_visible() -> bool {
    false
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_event_has_a_sound_and_landing_gain_grows_with_speed() {
        let events = [
            Event::Footstep,
            Event::Jump,
            Event::Land { speed: 3.0 },
            Event::Pickup,
            Event::LevelComplete,
            Event::Respawn,
            Event::Edited {
                at: glam::Vec3::ZERO,
                mode: crate::sim::tool::Mode::Carve,
            },
            Event::Edited {
                at: glam::Vec3::ZERO,
                mode: crate::sim::tool::Mode::Add,
            },
            Event::EditRefused,
        ];
        for e in &events {
            assert!(sound_for(e, 0).is_some(), "{e:?}");
        }
        let soft = sound_for(&Event::Land { speed: 1.0 }, 0).unwrap().1;
        let hard = sound_for(&Event::Land { speed: 20.0 }, 0).unwrap().1;
        assert!(soft < hard && hard <= 1.0);
        assert_eq!(
            sound_for(&Event::Land { speed: f32::NAN }, 0).unwrap().1,
            0.3
        );
        assert_ne!(
            sound_for(&Event::Footstep, 0).unwrap().2,
            sound_for(&Event::Footstep, 1).unwrap().2
        );
    }

    #[test]
    fn embedded_sounds_decode() {
        for bytes in [FOOTSTEP, JUMP, LAND, PICKUP, COMPLETE, AMBIENT] {
            let dec = Decoder::new(Cursor::new(bytes)).unwrap();
            assert!(dec.count() > 100);
        }
    }

    /// Plays every event through the real output path, then stops the thread and asks how it
    /// ended. Without a device it served nothing and was never live; with one (e.g.
    /// `ALSA_CONFIG_PATH` → `pcm.!default { type null }`) it was live and served every command. A
    /// panic on the thread fails here through the join.
    #[test]
    fn playing_without_or_with_a_device_ends_the_thread_cleanly() {
        let mut audio = Audio::start(0.5);
        audio.events(&[Event::Footstep, Event::Jump, Event::Pickup]);
        audio.set_volume(0.0);
        audio.play(Sound::Land, 1.0, 1.0);
        audio.set_volume(f32::NAN);
        let ended = audio.stop().unwrap_or_else(|e| panic!("{e}"));
        eprintln!("audio ended: {ended:?}");
        match ended {
            Ended::Silent => assert!(!audio.is_live()),
            Ended::Served { commands } => {
                assert!(audio.is_live());
                assert_eq!(commands, 6);
            }
        }
    }

    /// The command loop with a mixer of its own standing in for the device's: every command is
    /// served, and the first tenth of a second of the mixed output is read back.
    #[test]
    fn commands_are_served_and_mixed_at_the_master_volume() {
        let mix = |volume: f32, cmds: &[Cmd]| -> f32 {
            let (mixer, output) = rodio::mixer::mixer(1, super::super::synth::RATE);
            let (tx, rx) = channel();
            for c in cmds {
                tx.send(*c).unwrap();
            }
            drop(tx);
            let mut started = false;
            assert_eq!(serve(rx, volume, &mixer, || started = true), cmds.len());
            assert!(started, "the ambient loop was not started");
            let samples = super::super::synth::RATE as usize / 10;
            output.take(samples).fold(0.0f32, |m, s| m.max(s.abs()))
        };
        let jump = Cmd::Play {
            sound: Sound::Jump,
            gain: 1.0,
            speed: 1.0,
        };
        let loud = mix(0.5, &[jump]);
        assert!(loud > 0.05, "a jump at half volume peaks at {loud}");
        assert_eq!(mix(0.0, &[jump]), 0.0, "silent at volume 0");
        assert_eq!(mix(0.5, &[Cmd::Volume(0.0), jump]), 0.0, "muted later");
        let kept = mix(0.5, &[Cmd::Volume(f32::NAN), jump]);
        assert_eq!(kept, loud, "a NaN volume keeps the last one");
    }
}
