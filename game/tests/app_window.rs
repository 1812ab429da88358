//! The windowed game end to end: argument errors are clean messages (never a panic), and, where an
//! X server can be started (`Xvfb` installed; under CI it must be), the real window opens, renders frames through the
//! render thread, and closes itself with `--exit-after`, printing its frame-time measurements.

use std::path::PathBuf;
use std::process::{Command, Stdio};
use std::time::Duration;

#[path = "../../tests/src/prerequisite.rs"]
mod prerequisite;

fn game() -> Command {
    Command::new(env!("CARGO_BIN_EXE_game"))
}

fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..")
}

#[test]
fn bad_play_arguments_are_reported_without_a_panic() {
    let out = game()
        .args(["play", "--level", "no/such/level.rhai"])
        .env_remove("DISPLAY")
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("no/such/level.rhai"), "{err}");
    assert!(!err.contains("panicked"), "{err}");

    let out = game()
        .args(["play", "--scale", "7"])
        .env_remove("DISPLAY")
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("--scale"));

    let out = game()
        .args(["play", "--preset", "extreme"])
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("unknown preset"));
}

/// A running `Xvfb` and the display it serves; dropping it stops the server.
struct Xvfb {
    child: std::process::Child,
    display: String,
}

impl Drop for Xvfb {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// Start `Xvfb`, letting it choose a free display itself (`-displayfd`: it writes the number it
/// took once it accepts connections), so a display held by another server or a stale lock file
/// never stops it. Tried up to three times, as a server can lose a race for a display number
/// with another starting at the same moment. On failure, says why: not installed, or the
/// server's own last words. The 30 s wait per try only keeps a stuck server from hanging the
/// test; it starts in well under a second.
fn start_xvfb() -> Result<Xvfb, String> {
    let mut why = String::new();
    for _ in 0..3 {
        let log = std::env::temp_dir().join(format!("sdf-xvfb-{}.log", std::process::id()));
        let stderr = std::fs::File::create(&log).map_err(|e| format!("{}: {e}", log.display()))?;
        let mut child = match Command::new("Xvfb")
            .args([
                "-displayfd",
                "1",
                "-screen",
                "0",
                "1280x720x24",
                "-nolisten",
                "tcp",
            ])
            .stdout(Stdio::piped())
            .stderr(stderr)
            .spawn()
        {
            Ok(child) => child,
            Err(e) => return Err(format!("Xvfb could not be run ({e})")),
        };
        let stdout = child.stdout.take().expect("piped");
        let (send, receive) = std::sync::mpsc::channel();
        std::thread::spawn(move || {
            use std::io::BufRead;
            let mut line = String::new();
            let _ = std::io::BufReader::new(stdout).read_line(&mut line);
            let _ = send.send(line);
        });
        let number = receive
            .recv_timeout(Duration::from_secs(30))
            .ok()
            .and_then(|line| line.trim().parse::<u32>().ok());
        match number {
            Some(n) => {
                let _ = std::fs::remove_file(&log);
                return Ok(Xvfb {
                    child,
                    display: format!(":{n}"),
                });
            }
            None => {
                let _ = child.kill();
                let status = child.wait();
                let said = std::fs::read_to_string(&log).unwrap_or_default();
                let _ = std::fs::remove_file(&log);
                let tail: Vec<&str> = said.lines().rev().take(6).collect();
                why = format!(
                    "Xvfb gave no display ({status:?}); it said: {}",
                    tail.into_iter().rev().collect::<Vec<_>>().join(" | ")
                );
            }
        }
    }
    Err(why)
}

#[test]
fn the_window_opens_renders_and_closes_under_xvfb() {
    let xvfb = match start_xvfb() {
        Ok(xvfb) => xvfb,
        Err(why) => {
            prerequisite::missing(&format!("no X server: {why}"));
            return;
        }
    };
    let settings = std::env::temp_dir().join(format!("sdf-app-window-{}.json", std::process::id()));
    let recording = std::env::temp_dir().join(format!("sdf-app-rec-{}.json", std::process::id()));
    let out = game()
        .current_dir(repo())
        .args([
            "play",
            "--level",
            "levels/seed_demo.rhai",
            "--size",
            "320x180",
            "--show-stats",
            "--exit-after",
            "4",
            "--settings",
        ])
        .arg(&settings)
        .arg("--record-path")
        .arg(&recording)
        .env("DISPLAY", &xvfb.display)
        .env_remove("WAYLAND_DISPLAY")
        .output()
        .unwrap();
    drop(xvfb);
    let _ = std::fs::remove_file(&settings);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    assert!(!err.contains("panicked"), "{err}");
    let line = err
        .lines()
        .find(|l| l.starts_with("measured over"))
        .unwrap_or_else(|| panic!("no measurements printed:\n{err}"));
    // At least one frame reached the screen.
    let shown: usize = line
        .split(": ")
        .nth(1)
        .and_then(|s| s.split(' ').next())
        .and_then(|n| n.parse().ok())
        .unwrap_or(0);
    assert!(shown >= 1, "{line}");
    // `--record-path` recorded the played frames' cameras from the start and wrote them on exit.
    let rec = match game::recording::PathFile::load(&recording) {
        Ok(game::recording::PathFile::Recording(r)) => r,
        other => panic!("no recording written: {other:?}\n{err}"),
    };
    let _ = std::fs::remove_file(&recording);
    assert_eq!(rec.level, "levels/seed_demo.rhai");
    assert!(rec.samples.len() >= 2, "{} samples", rec.samples.len());
    let last = rec.samples.last().map_or(0.0, |s| s.t);
    assert!(last > 1.0 && last < 4.5, "recorded {last} s of a 4 s run");
    assert!(err.contains("Recorded "), "{err}");
}
