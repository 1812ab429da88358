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
        let now = Instant::now();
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

    fn wait_for(r: &mut Reloader, limit: Duration) -> Option<(Result<Scene, String>, Duration)> {
        let start = Instant::now();
        while start.elapsed() < limit {
            if let Some(res) = r.poll() {
                return Some((res, start.elapsed()));
            }
            std::thread::sleep(Duration::from_millis(10));
        }
        None
    }

    #[test]
    fn reloads_within_a_second_and_reports_errors_with_position() {
        let dir = std::env::temp_dir().join(format!("sdf-game-reload-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("level.rhai");
        std::fs::write(&path, "add(sphere(1));\n").unwrap();
        let mut r = Reloader::watch(&path);
        assert!(r.poll().is_none(), "no reload without a change");

        std::thread::sleep(Duration::from_millis(50));
        std::fs::write(&path, "add(sphere(1));\nadd(box(1, 1, 1).at(3, 0, 0));\n").unwrap();
        let (res, took) = wait_for(&mut r, Duration::from_secs(3)).expect("no reload");
        assert_eq!(res.unwrap().objects().len(), 2);
        assert!(took < Duration::from_secs(1), "reload took {took:?}");

        // A script error: file:line:col: message.
        std::fs::write(&path, "add(sphere(1));\nadd(sphere(\n").unwrap();
        let (res, _) = wait_for(&mut r, Duration::from_secs(3)).expect("no reload");
        let err = res.unwrap_err();
        assert!(err.contains("level.rhai:"), "{err}");
        let pos: Vec<&str> = err.splitn(4, ':').collect();
        assert!(
            pos.len() == 4 && pos[1].trim().parse::<usize>().is_ok(),
            "{err}"
        );

        // Save by rename (how many editors write), then fix the error.
        let tmp = dir.join(".level.rhai.swp");
        std::fs::write(&tmp, "add(box(2, 2, 2));\n").unwrap();
        std::fs::rename(&tmp, &path).unwrap();
        let (res, took) = wait_for(&mut r, Duration::from_secs(3)).expect("no reload");
        assert_eq!(res.unwrap().objects().len(), 1);
        assert!(took < Duration::from_secs(1), "reload took {took:?}");
        let _ = std::fs::remove_dir_all(&dir);
    }
}
