//! The windowed game end to end: argument errors are clean messages (never a panic), and, where an
//! X server can be started (`Xvfb` installed; under CI it must be), the real window opens, renders frames through the
//! render thread, and closes itself with `--exit-after`, printing its frame-time measurements.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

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

/// Start `Xvfb` on a free display number; `None` if it is not installed, exits, or has not made its
/// socket within 30 s (it takes well under a second; the wait only keeps a stuck server from
/// hanging the test).
fn start_xvfb() -> Option<(std::process::Child, String)> {
    let n = (140..160).find(|n| !Path::new(&format!("/tmp/.X11-unix/X{n}")).exists())?;
    let display = format!(":{n}");
    let mut child = Command::new("Xvfb")
        .args([display.as_str(), "-screen", "0", "1280x720x24"])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .ok()?;
    let start = Instant::now();
    while start.elapsed() < Duration::from_secs(30) {
        if Path::new(&format!("/tmp/.X11-unix/X{n}")).exists() {
            return Some((child, display));
        }
        if !matches!(child.try_wait(), Ok(None)) {
            return None;
        }
        std::thread::sleep(Duration::from_millis(100));
    }
    let _ = child.kill();
    let _ = child.wait();
    None
}

#[test]
fn the_window_opens_renders_and_closes_under_xvfb() {
    let Some((mut xvfb, display)) = start_xvfb() else {
        prerequisite::missing("no X server: Xvfb is not installed or did not start");
        return;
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
        .env("DISPLAY", &display)
        .env_remove("WAYLAND_DISPLAY")
        .output()
        .unwrap();
    let _ = xvfb.kill();
    let _ = xvfb.wait();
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
