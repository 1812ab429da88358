//! Hot reload of a `.rhai` level: the designers' loop.
//!
//! [`Reloader`] watches the level's directory with `notify` (directory, not file, so editors that save
//! by writing a temporary file and renaming it are seen too) and, as a fallback where file events are
//! unavailable, compares the file's modification time twice a second. After a change has been quiet
//! for [`SETTLE`], the script is run on a background thread with `engine::script::load_file`, and
//! [`Reloader::poll`] hands back the new scene or the `file:line:col: message` of its error. The game
//! keeps running the last good level meanwhile; a save during a load triggers another load after it.

use engine::Scene;
use notify::{RecursiveMode, Watcher};
use std::path::{Path, PathBuf};
use std::sync::mpsc::{channel, Receiver, TryRecvError};
use std::time::{Duration, Instant, SystemTime};

/// How long a change must be quiet before the file is read (editors write in several steps).
pub const SETTLE: Duration = Duration::from_millis(120);
/// How often the modification time is compared when file events are missing.
const POLL_EVERY: Duration = Duration::from_millis(500);

/// Watches one level file and reloads it on change.
pub struct Reloader {
    path: PathBuf,
    _watcher: Option<notify::RecommendedWatcher>,
    events: Option<Receiver<notify::Result<notify::Event>>>,
    stamp: Option<(SystemTime, u64)>,
    last_poll: Instant,
    dirty_since: Option<Instant>,
    loading: Option<Receiver<Result<Scene, String>>>,
}

fn stamp(path: &Path) -> Option<(SystemTime, u64)> {
    let m = std::fs::metadata(path).ok()?;
    Some((m.modified().ok()?, m.len()))
}

impl Reloader {
    /// Start watching `path`. A watcher that cannot start only logs one line (mtime polling remains).
    pub fn watch(path: &Path) -> Reloader {
        let dir = match path.parent() {
            Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
            _ => PathBuf::from("."),
        };
        let (tx, rx) = channel();
        let watcher = notify::recommended_watcher(tx).and_then(|mut w| {
            w.watch(&dir, RecursiveMode::NonRecursive)?;
            Ok(w)
        });
        let (watcher, events) = match watcher {
            Ok(w) => (Some(w), Some(rx)),
            Err(e) => {
                eprintln!(
                    "reload: cannot watch {} ({e}); checking the file twice a second instead",
                    dir.display()
                );
                (None, None)
            }
        };
        Reloader {
            path: path.to_path_buf(),
            _watcher: watcher,
            events,
            stamp: stamp(path),
            last_poll: Instant::now(),
            dirty_since: None,
            loading: None,
        }
    }

    fn concerns_our_file(&self, event: &notify::Event) -> bool {
        let name = self.path.file_name();
        event.paths.iter().any(|p| p.file_name() == name)
    }

    /// Call every frame: the result of a finished reload, if one finished since the last call.
    pub fn poll(&mut self) -> Option<Result<Scene, String>> {
        self.poll_at(Instant::now())
    }

    /// [`Reloader::poll`] at the time `now` (never earlier than the last call's).
    fn poll_at(&mut self, now: Instant) -> Option<Result<Scene, String>> {
        let mut changed = false;
        if let Some(rx) = &self.events {
            loop {
                match rx.try_recv() {
                    Ok(Ok(ev)) => {
                        if !ev.kind.is_access() && self.concerns_our_file(&ev) {
                            changed = true;
                        }
                    }
                    Ok(Err(_)) => {}
                    Err(TryRecvError::Empty) | Err(TryRecvError::Disconnected) => break,
                }
            }
        }
        if now - self.last_poll >= POLL_EVERY {
            self.last_poll = now;
            let s = stamp(&self.path);
            if s != self.stamp {
                self.stamp = s;
                changed = true;
            }
        }
        if changed {
            self.dirty_since = Some(now);
        }

        if let Some(rx) = &self.loading {
            match rx.try_recv() {
                Ok(result) => {
                    self.loading = None;
                    return Some(result);
                }
                Err(TryRecvError::Empty) => return None,
                Err(TryRecvError::Disconnected) => {
                    self.loading = None;
                    return Some(Err(format!(
                        "{}: the level loader stopped unexpectedly",
                        self.path.display()
                    )));
                }
            }
        }
        if self.dirty_since.is_some_and(|t| now - t >= SETTLE) {
            self.dirty_since = None;
            self.stamp = stamp(&self.path);
            let (tx, rx) = channel();
            let path = self.path.clone();
            let spawned = std::thread::Builder::new()
                .name("reload".into())
                .spawn(move || {
                    let r = engine::script::load_file(&path).map_err(|e| e.to_string());
                    let _ = tx.send(r);
                });
            match spawned {
                Ok(_) => self.loading = Some(rx),
                Err(e) => return Some(Err(format!("cannot start the level loader: {e}"))),
            }
        }
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// How long a test waits for a file event or a load before calling it hung: far beyond the
    /// milliseconds they take, so it only turns a hang into a failure. The reloader's own timing
    /// ([`SETTLE`], [`POLL_EVERY`]) runs on the test's clock, passed to [`Reloader::poll_at`].
    const HANG: Duration = Duration::from_secs(60);
    const MS: Duration = Duration::from_millis(1);

    /// A fresh directory holding `level.rhai` with one sphere.
    fn level(name: &str) -> (PathBuf, PathBuf) {
        let dir = std::env::temp_dir().join(format!("sdf-reload-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("level.rhai");
        std::fs::write(&path, "add(sphere(1));\n").unwrap();
        (dir, path)
    }

    /// A reloader watching a fresh level, with file events, and its start time.
    fn watched(name: &str) -> (PathBuf, PathBuf, Reloader, Instant) {
        let (dir, path) = level(name);
        let r = Reloader::watch(&path);
        assert!(r.events.is_some(), "the file watcher did not start");
        let t0 = r.last_poll;
        (dir, path, r, t0)
    }

    /// The load of a change marked at `t`: not started just before `SETTLE` has passed, started
    /// and finished at `t + SETTLE`.
    fn settled(r: &mut Reloader, t: Instant) -> Result<Scene, String> {
        assert!(r.poll_at(t + SETTLE - MS).is_none());
        assert!(
            r.loading.is_none(),
            "loaded before the change was quiet for SETTLE"
        );
        loaded(r, t + SETTLE)
    }

    /// Poll at `now` until a file event has marked the level changed; when it was marked.
    fn event_seen(r: &mut Reloader, now: Instant) -> Instant {
        let start = Instant::now();
        while start.elapsed() < HANG {
            assert!(r.poll_at(now).is_none());
            if let Some(t) = r.dirty_since {
                return t;
            }
            std::thread::sleep(Duration::from_millis(10));
        }
        panic!("no file event within {HANG:?}");
    }

    /// Poll at `now` until the load it starts (or has started) finishes.
    fn loaded(r: &mut Reloader, now: Instant) -> Result<Scene, String> {
        let start = Instant::now();
        while start.elapsed() < HANG {
            if let Some(res) = r.poll_at(now) {
                return res;
            }
            std::thread::sleep(Duration::from_millis(10));
        }
        panic!("no reload within {HANG:?}: the loader hangs");
    }

    /// Without file events (as where the watcher cannot start), the time stamp is compared every
    /// `POLL_EVERY`, and a change is loaded once it has been quiet for `SETTLE`; an unchanged file
    /// is never reloaded.
    #[test]
    fn without_file_events_a_change_is_seen_by_its_time_stamp_and_loaded_once_settled() {
        let (dir, path) = level("stamp");
        let mut r = Reloader::watch(&path);
        (r._watcher, r.events) = (None, None);
        let t0 = r.last_poll;
        assert!(r.poll_at(t0 + POLL_EVERY).is_none());
        assert!(r.poll_at(t0 + POLL_EVERY + SETTLE).is_none());
        assert!(r.dirty_since.is_none() && r.loading.is_none(), "unchanged");

        std::fs::write(&path, "add(sphere(1));\nadd(box(1, 1, 1).at(3, 0, 0));\n").unwrap();
        let t1 = t0 + POLL_EVERY * 2;
        assert!(r.poll_at(t1 - MS).is_none());
        assert!(r.dirty_since.is_none(), "compared sooner than POLL_EVERY");
        assert!(r.poll_at(t1).is_none());
        assert_eq!(r.dirty_since, Some(t1), "the new time stamp was not seen");
        assert_eq!(settled(&mut r, t1).unwrap().objects().len(), 2);
        let _ = std::fs::remove_dir_all(&dir);
    }

    /// A save is seen through file events alone (the test's clock stays short of `POLL_EVERY`, so
    /// the time stamp is never compared), loaded after `SETTLE`, and a script error comes back as
    /// `file:line:col: message`.
    #[test]
    fn file_events_bring_a_script_error_with_its_position() {
        let (dir, path, mut r, t0) = watched("error");
        std::fs::write(&path, "add(sphere(1));\nadd(sphere(\n").unwrap();
        let t1 = event_seen(&mut r, t0 + MS);
        let err = settled(&mut r, t1).unwrap_err();
        assert!(err.contains("level.rhai:"), "{err}");
        let pos: Vec<&str> = err.splitn(4, ':').collect();
        assert!(
            pos.len() == 4 && pos[1].trim().parse::<usize>().is_ok(),
            "{err}"
        );
        let _ = std::fs::remove_dir_all(&dir);
    }

    /// Saving by writing a temporary file and renaming it over the level (how many editors save)
    /// is seen through file events too.
    #[test]
    fn file_events_bring_a_save_by_rename() {
        let (dir, path, mut r, t0) = watched("rename");
        let tmp = dir.join(".level.rhai.swp");
        std::fs::write(&tmp, "add(box(2, 2, 2));\nadd(sphere(1).at(5, 0, 0));\n").unwrap();
        std::fs::rename(&tmp, &path).unwrap();
        let t1 = event_seen(&mut r, t0 + MS);
        assert_eq!(settled(&mut r, t1).unwrap().objects().len(), 2);
        let _ = std::fs::remove_dir_all(&dir);
    }
}
