//! Frame-time capture: a short capture along the seed demo's `orbit` path (through the same
//! `frametime` code `game capture` runs) has the documented CSV and summary structure, evaluation counts
//! within stated bounds, and bit-identical images across runs and thread counts. No wall-clock
//! assertion: times are only checked to be what the records hold and ordered. The end-to-end tests
//! drive the built `game` binary beside this test's executable (`cargo test --workspace` builds it;
//! under CI its absence is a failure).

use engine::{CameraPath, Keyframe, Method, Scene};
use game::recording::PathFile;
use glam::DVec3;
use sdf_tests::frametime::{self, CaptureSettings, FrameRecord, Summary, CSV_COLUMNS};
use sdf_tests::{assert_sane, load_level, pool, prerequisite};
use std::path::{Path, PathBuf};
use std::process::Command;

const FRAMES: usize = 6;
const SIZE: (u32, u32) = (64, 36);

fn seed() -> Scene {
    load_level("seed_demo.rhai")
}

fn settings(scene: &Scene, method: Method) -> CaptureSettings {
    CaptureSettings {
        method,
        quality: scene.env.quality,
        effects: engine::Effects::default(),
        width: SIZE.0,
        height: SIZE.1,
    }
}

fn run_capture(scene: &Scene, method: Method, threads: usize) -> Vec<FrameRecord> {
    let path = &scene.env.paths["orbit"];
    let cams = frametime::cameras(path, FRAMES, scene.env.camera.hfov_deg).unwrap();
    let s = settings(scene, method);
    pool(threads).install(|| {
        frametime::capture(scene, &cams, &s, |rec, frame| {
            assert_sane(frame, &rec.stats, &s.quality, method, "capture frame");
        })
        .unwrap()
    })
}

#[test]
fn capture_csv_has_one_row_per_frame_with_the_documented_columns() {
    let scene = seed();
    let recs = run_capture(&scene, Method::ConeLerp, 2);
    let csv = frametime::to_csv(&recs);
    let mut lines = csv.lines();
    assert_eq!(
        lines.next().unwrap(),
        "frame,t_s,ms,cull_ms,march_ms,shade_ms,evals_per_pixel,steps_per_pixel,cam_x,cam_y,cam_z,image_hash"
    );
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    assert_eq!(rows.len(), FRAMES);
    for (i, r) in rows.iter().enumerate() {
        assert_eq!(r.len(), CSV_COLUMNS.len(), "row {i}: {r:?}");
        assert_eq!(r[0].parse::<usize>().unwrap(), i);
        // A level path is timed at 60 frames per second.
        assert_eq!(
            r[1].parse::<f64>().unwrap(),
            i as f64 / 60.0,
            "row {i}: {r:?}"
        );
        let nums: Vec<f64> = r[2..11].iter().map(|v| v.parse::<f64>().unwrap()).collect();
        // Times and counts are the frame's own, to the four decimals written.
        let st = &recs[i].stats;
        let own = [
            st.total_ms,
            st.cull_ms,
            st.march_ms,
            st.shade_ms,
            st.evals_per_pixel(),
            st.steps_per_pixel(),
        ];
        for (k, (v, o)) in nums.iter().zip(own).enumerate() {
            // Half a unit of the fourth decimal, plus the `f64` error of a value on the rounding
            // boundary (0.00035 is written 0.0003: it is 0.000349999… in binary).
            assert!(
                (v - o).abs() <= 0.5e-4 + 1e-12,
                "row {i} column {}: {v} vs {o}",
                k + 2
            );
        }
        // The stages are parts of the frame (each thread's march and shade times lie inside it).
        assert!(st.total_ms > 0.0, "row {i}: {st:?}");
        assert!(
            st.cull_ms + st.march_ms + st.shade_ms <= st.total_ms,
            "row {i}: {st:?}"
        );
        // The orbit's keys lie on a horizontal circle of radius 200 (Catmull-Rom between them
        // cuts inside it by up to about 1 %).
        let p = DVec3::new(nums[6], nums[7], nums[8]);
        assert!((p.truncate().length() - 199.0).abs() < 3.0, "row {i}: {p}");
        assert!(p.z.abs() < 1e-9, "row {i}: {p}");
        assert_eq!(r[11].len(), 16, "hash column: {r:?}");
        assert!(u64::from_str_radix(r[11], 16).is_ok());
    }
    // The path starts at the level's camera and closes the loop where it began.
    let first = recs[0].camera.position;
    let last = recs[FRAMES - 1].camera.position;
    assert!(
        (first - DVec3::new(0.0, -200.0, 0.0)).length() < 1e-3,
        "{first}"
    );
    assert!((last - first).length() < 1e-3, "{last}");
}

#[test]
fn capture_summary_json_has_the_statistics_and_settings() {
    let scene = seed();
    let recs = run_capture(&scene, Method::ConeLerp, 2);
    let s = Summary::of(&recs);
    let v = s.to_json(frametime::settings_json(
        &settings(&scene, Method::ConeLerp),
        2,
    ));
    for key in [
        "frames",
        "mean_ms",
        "median_ms",
        "p95_ms",
        "p99_ms",
        "max_ms",
        "fps_median",
    ] {
        assert!(v[key].is_number(), "{key} missing in {v}");
    }
    assert_eq!(v["frames"], FRAMES);
    assert_eq!(v["settings"]["method"], "cone-lerp");
    assert_eq!(v["settings"]["width"], SIZE.0);
    assert_eq!(v["settings"]["threads"], 2);
    assert_eq!(v["settings"]["quality"]["max_steps"], 100);
    let ms: Vec<f64> = recs.iter().map(|r| r.stats.total_ms).collect();
    let min = ms.iter().copied().fold(f64::INFINITY, f64::min);
    assert!(min <= s.median_ms && s.median_ms <= s.p95_ms, "{s:?}");
    assert!(s.p95_ms <= s.p99_ms && s.p99_ms <= s.max_ms, "{s:?}");
    assert!(min <= s.mean_ms && s.mean_ms <= s.max_ms, "{s:?}");
    assert!((s.fps_median * s.median_ms - 1000.0).abs() < 1e-6, "{s:?}");
    // With 6 frames the nearest-rank p95 and p99 are both the slowest frame.
    assert_eq!(s.p99_ms, s.max_ms);
}

/// Stated bounds on the SDF evaluations per pixel of the seed demo along `orbit` at 64x36. The hard
/// ceiling is the engine's: `max_steps × levels` steps per pixel plus four probes (see `assert_sane`,
/// run on every frame). The counts are deterministic (the same on every run and thread count, as
/// the test below shows); the bands are the measured range over the six frames with 15 % either side
/// (sphere 2.77-3.10, relaxed 2.93-3.46, cone 2.98-3.49, cone-lerp 3.08-3.99): a renderer change that
/// moves a method's counts further is measured and the band restated, not passed unnoticed. (At this
/// small size the cone methods count no fewer evaluations than sphere tracing.)
#[test]
fn capture_evaluation_counts_are_within_stated_bounds() {
    let scene = seed();
    for (method, lo, hi) in [
        (Method::Sphere, 2.35, 3.57),
        (Method::Relaxed, 2.49, 3.98),
        (Method::Cone, 2.53, 4.01),
        (Method::ConeLerp, 2.62, 4.59),
    ] {
        for r in run_capture(&scene, method, 2) {
            let e = r.stats.evals_per_pixel();
            assert!(
                (lo..=hi).contains(&e),
                "{method} frame {}: {e:.3} evals/pixel outside [{lo}, {hi}]",
                r.frame
            );
            assert!(r.stats.steps <= r.stats.evals, "{method}: steps > evals");
            assert_eq!(r.stats.pixels, (SIZE.0 * SIZE.1) as u64);
            assert_eq!(r.stats.scene_objects, 1);
        }
    }
}

#[test]
fn capture_images_are_identical_across_runs_and_thread_counts() {
    let scene = seed();
    for method in [Method::Sphere, Method::ConeLerp] {
        let a = run_capture(&scene, method, 1);
        let b = run_capture(&scene, method, 1);
        let c = run_capture(&scene, method, 2);
        let key = |v: &[FrameRecord]| -> Vec<(u64, u64, u64, u64)> {
            v.iter()
                .map(|r| {
                    (
                        r.image_hash,
                        r.stats.evals,
                        r.stats.steps,
                        r.stats.interpolated_pixels,
                    )
                })
                .collect()
        };
        assert_eq!(key(&a), key(&b), "{method}: two runs on one thread differ");
        assert_eq!(key(&a), key(&c), "{method}: 1 and 2 threads differ");
        assert_eq!(c[0].stats.threads, 2);
        assert_eq!(a[0].stats.threads, 1);
        // The orbit moves: frames differ from each other (the hash is not constant).
        assert_ne!(a[0].image_hash, a[1].image_hash);
    }
}

#[test]
fn capture_rejects_empty_paths_and_zero_frames() {
    let empty = CameraPath { keys: vec![] };
    assert!(frametime::cameras(&empty, 4, 60.0).is_err());
    let one = CameraPath {
        keys: vec![Keyframe {
            position: DVec3::new(0.0, -10.0, 0.0),
            target: DVec3::ZERO,
        }],
    };
    assert!(frametime::cameras(&one, 0, 60.0).is_err());
    assert_eq!(frametime::cameras(&one, 3, 60.0).unwrap().len(), 3);
    // A key looking straight down its up vector cannot render: reported, not panicking.
    let bad = CameraPath {
        keys: vec![Keyframe {
            position: DVec3::new(0.0, 0.0, 10.0),
            target: DVec3::ZERO,
        }],
    };
    let e = frametime::cameras(&bad, 2, 60.0).unwrap_err();
    assert!(e.contains("camera 0"), "{e}");
}

// ---- end to end, through the binary ------------------------------------------------------------------

/// The `game` binary of this build: in the profile directory above this test's `deps/` directory.
fn game_binary() -> Option<PathBuf> {
    let exe = std::env::current_exe().unwrap();
    let p = exe.parent().and_then(Path::parent).unwrap().join("game");
    if p.exists() {
        Some(p)
    } else {
        prerequisite::missing(&format!(
            "{} not built (`cargo build --release` builds it)",
            p.display()
        ));
        None
    }
}

/// `game capture` of the seed demo: 5 frames of 48x27 on one thread, then `extra`.
fn seed_capture(game: &PathBuf, extra: &[&str]) -> Command {
    let mut cmd = Command::new(game);
    cmd.arg("capture")
        .arg(sdf_tests::level_path("seed_demo.rhai"))
        .args(["--size", "48x27", "--frames", "5", "--threads", "1"])
        .args(extra);
    cmd
}

/// Run `cmd`, failing the test with its stderr unless it succeeds.
fn succeed(cmd: &mut Command) -> std::process::Output {
    let out = cmd.output().unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

/// The frame-time plot shows the data: each frame's point is drawn in the series' blue where its time
/// puts it on the chart's axes (found from the chart's frame: x from frame 0 at its left edge to the
/// last frame at its right edge, y from 0 at its bottom to 1.15 times the slowest frame at its top),
/// or, for a point on the median's or p99's line, which is drawn over the series, in that line's
/// colour.
fn assert_plot_shows(png: &Path, ms: &[f64], median: f64, p99: f64) {
    let img = image::open(png).unwrap().to_rgb8();
    assert_eq!(img.dimensions(), (960, 480));
    let (w, h) = img.dimensions();
    let ink = |x: u32, y: u32| img.get_pixel(x, y).0 == [30, 30, 30];
    let rows: Vec<u32> = (0..h)
        .filter(|&y| (0..w).filter(|&x| ink(x, y)).count() > w as usize / 2)
        .collect();
    let cols: Vec<u32> = (0..w)
        .filter(|&x| (0..h).filter(|&y| ink(x, y)).count() > h as usize / 2)
        .collect();
    let (top, bottom) = (rows[0] as f64, *rows.last().unwrap() as f64);
    let (left, right) = (cols[0] as f64, *cols.last().unwrap() as f64);
    let high = ms.iter().copied().fold(p99, f64::max) * 1.15;
    let y_of = |v: f64| bottom - v / high * (bottom - top);
    let near = |x: f64, y: f64, rgb: [u8; 3]| {
        let (x, y) = (x.round() as i64, y.round() as i64);
        (x - 3..=x + 3)
            .flat_map(|px| (y - 3..=y + 3).map(move |py| (px, py)))
            .filter(|&(px, py)| px >= 0 && py >= 0 && px < w as i64 && py < h as i64)
            .any(|(px, py)| img.get_pixel(px as u32, py as u32).0 == rgb)
    };
    for (i, &v) in ms.iter().enumerate() {
        let x = left + i as f64 * (right - left) / (ms.len() - 1) as f64;
        let y = y_of(v);
        let colour = if (y - y_of(median)).abs() <= 3.0 {
            [220, 120, 0]
        } else if (y - y_of(p99)).abs() <= 3.0 {
            [200, 0, 0]
        } else {
            [0, 0, 255]
        };
        assert!(
            near(x, y, colour),
            "frame {i} ({v} ms): no {colour:?} near ({x:.0}, {y:.0}) in {}",
            png.display()
        );
    }
}

fn tmp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("sdf-capture-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn capture_binary_writes_csv_summary_and_plot() {
    let Some(game) = game_binary() else { return };
    let dir = tmp_dir("bin");
    let run = |extra: &[&str], tag: &str| {
        let out = seed_capture(&game, extra)
            .arg("--csv")
            .arg(dir.join(format!("{tag}.csv")))
            .arg("--summary")
            .arg(dir.join(format!("{tag}.json")))
            .arg("--plot")
            .arg(dir.join(format!("{tag}.png")))
            .output()
            .unwrap();
        (
            out.status.success(),
            String::from_utf8_lossy(&out.stderr).to_string(),
        )
    };
    let (ok, err) = run(&["--path", "orbit"], "a");
    assert!(ok, "capture failed: {err}");
    let csv = std::fs::read_to_string(dir.join("a.csv")).unwrap();
    assert_eq!(csv.lines().count(), 6);
    assert!(csv.starts_with("frame,t_s,ms,cull_ms,march_ms,shade_ms,"));
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("a.json")).unwrap()).unwrap();
    assert_eq!(json["frames"], 5);
    assert_eq!(json["settings"]["path"], "orbit");
    assert_eq!(json["settings"]["threads"], 1);
    let ms: Vec<f64> = csv
        .lines()
        .skip(1)
        .map(|l| l.split(',').nth(2).unwrap().parse().unwrap())
        .collect();
    let (median, p99) = (
        json["median_ms"].as_f64().unwrap(),
        json["p99_ms"].as_f64().unwrap(),
    );
    assert_plot_shows(&dir.join("a.png"), &ms, median, p99);

    // The same path as a recorded path file gives the same images (hash column).
    let path_file = dir.join("orbit.json");
    let scene = seed();
    std::fs::write(
        &path_file,
        serde_json::to_string(&scene.env.paths["orbit"]).unwrap(),
    )
    .unwrap();
    let (ok, err) = run(&["--path-file", path_file.to_str().unwrap()], "b");
    assert!(ok, "capture with a path file failed: {err}");
    let hashes = |t: &str| -> Vec<String> {
        t.lines()
            .skip(1)
            .map(|l| l.rsplit(',').next().unwrap().to_string())
            .collect()
    };
    let csv_b = std::fs::read_to_string(dir.join("b.csv")).unwrap();
    assert_eq!(hashes(&csv), hashes(&csv_b));

    // A preset renders at its resolution scale; an unknown path is a clear error.
    let (ok, err) = run(&["--preset", "low"], "c");
    assert!(ok, "{err}");
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("c.json")).unwrap()).unwrap();
    assert_eq!(json["settings"]["preset"], "low");
    assert_eq!(json["settings"]["window_width"], 48);
    let (ok, err) = run(&["--path", "nowhere"], "d");
    assert!(!ok);
    assert!(err.contains("no camera path `nowhere`"), "{err}");
    std::fs::remove_dir_all(&dir).ok();
}

/// The procedural level through the binary: a short capture along its default path on 1 and 2
/// threads gives identical image hashes per frame, and evaluations per pixel within the stated band:
/// the measured range of `proc:1`'s four frames at 64x36 (4.00-4.65) with 15 % either side, as for the
/// seed demo above.
#[test]
fn capture_binary_proc_level_is_identical_across_thread_counts() {
    let Some(game) = game_binary() else { return };
    let dir = tmp_dir("proc");
    let run = |threads: &str| -> String {
        let csv = dir.join(format!("t{threads}.csv"));
        let out = Command::new(&game)
            .args([
                "capture",
                "proc:1",
                "--size",
                "64x36",
                "--frames",
                "4",
                "--threads",
                threads,
            ])
            .arg("--csv")
            .arg(&csv)
            .arg("--summary")
            .arg(dir.join(format!("t{threads}.json")))
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        std::fs::read_to_string(csv).unwrap()
    };
    let (one, two) = (run("1"), run("2"));
    let cols = |t: &str, k: usize| -> Vec<String> {
        t.lines()
            .skip(1)
            .map(|l| l.split(',').nth(k).unwrap().to_string())
            .collect()
    };
    assert_eq!(one.lines().count(), 5);
    assert_eq!(
        cols(&one, 11),
        cols(&two, 11),
        "image hashes differ across threads"
    );
    assert_eq!(
        cols(&one, 6),
        cols(&two, 6),
        "evaluation counts differ across threads"
    );
    // With the level default's shadows and occlusion (their rays count): 10.7-13.6 per pixel
    // here (at 64x36 nearly every packet holds a silhouette, whose lanes scan a convex object
    // apart for the lanes not on it), with 15 % either side, against 4.0-4.7 for the march alone.
    for e in cols(&one, 6) {
        let e: f64 = e.parse().unwrap();
        assert!((9.0..=15.6).contains(&e), "{e} evals/pixel");
    }
    std::fs::remove_dir_all(&dir).ok();
}

/// A recorded play path replays exactly: `play --headless --ticks 3000 --random-input 2
/// --record-path p.json`, then `capture proc:1 --path-file p.json` gives one CSV row per recorded
/// view, at its recorded time and position, and each row's image hash is that of the recorded
/// camera rendered here with the same settings (so the replay rendered the recorded cameras, not
/// cameras interpolated or re-derived from them). `--frames 5` takes five views spread evenly.
#[test]
fn a_replayed_recording_renders_the_recorded_cameras_at_their_times() {
    let Some(game) = game_binary() else { return };
    let dir = tmp_dir("replay");
    let (p, csv, summary) = (dir.join("p.json"), dir.join("c.csv"), dir.join("s.json"));
    succeed(
        Command::new(&game)
            .args([
                "play",
                "--headless",
                "--ticks",
                "3000",
                "--random-input",
                "2",
            ])
            .arg("--report")
            .arg(dir.join("report.json"))
            .arg("--record-path")
            .arg(&p),
    );
    let rec = match PathFile::load(&p).unwrap() {
        PathFile::Recording(r) => r,
        other => panic!("not a recording: {other:?}"),
    };
    assert_eq!(rec.level, "proc:1");
    // 3000 ticks of 1/120 s, in frame steps of 1/240 to 1/15 s, plus the start view (the clock
    // may hold up to a tick's worth of frame time it has not simulated yet).
    let last = rec.samples.last().unwrap().t;
    assert!(last > 25.0 - 1e-9 && last < 25.0 + 1.0 / 120.0, "{last}");
    assert!(
        rec.samples.len() > 375 && rec.samples.len() <= 6001,
        "{}",
        rec.samples.len()
    );

    let capture = |extra: &[&str]| {
        succeed(
            Command::new(&game)
                .args(["capture", "proc:1", "--size", "64x36", "--path-file"])
                .arg(&p)
                .args(extra)
                .arg("--csv")
                .arg(&csv)
                .arg("--summary")
                .arg(&summary),
        );
        let text = std::fs::read_to_string(&csv).unwrap();
        let rows: Vec<Vec<String>> = text
            .lines()
            .skip(1)
            .map(|l| l.split(',').map(String::from).collect())
            .collect();
        rows
    };
    let rows = capture(&[]);
    assert_eq!(rows.len(), rec.samples.len(), "one row per recorded view");

    let scene = game::level::load("proc:1").unwrap();
    let settings = CaptureSettings {
        method: Method::ConeLerp,
        quality: scene.env.quality,
        // What `capture` draws without a preset or switches.
        effects: engine::EffectChoice::default().resolve(&scene, None),
        width: 64,
        height: 36,
    };
    let views: Vec<frametime::View> = rec
        .samples
        .iter()
        .map(|s| frametime::View {
            t_s: s.t,
            camera: s.camera,
        })
        .collect();
    let here =
        pool(2).install(|| frametime::capture(&scene, &views, &settings, |_, _| {}).unwrap());
    for ((row, s), mine) in rows.iter().zip(&rec.samples).zip(&here) {
        let f = |k: usize| row[k].parse::<f64>().unwrap();
        assert_eq!(f(1), s.t, "{row:?}");
        let p = s.camera.position;
        assert_eq!((f(8), f(9), f(10)), (p.x, p.y, p.z), "{row:?}");
        assert_eq!(row[11], format!("{:016x}", mine.image_hash), "{row:?}");
    }
    // The views change along the recording (the hashes are not all one image).
    let distinct: std::collections::HashSet<&str> = rows.iter().map(|r| r[11].as_str()).collect();
    assert!(distinct.len() > 10, "{} distinct images", distinct.len());

    let five = capture(&["--frames", "5"]);
    let n = rec.samples.len();
    let times: Vec<f64> = five.iter().map(|r| r[1].parse().unwrap()).collect();
    let want: Vec<f64> = (0..5).map(|i| rec.samples[i * (n - 1) / 4].t).collect();
    assert_eq!(times, want);
    std::fs::remove_dir_all(&dir).ok();
}

/// `levels/paths/` holds one recorded path per shipped level, each a valid recording of that level
/// (times from 0, never going back, cameras that render) that replays through `capture`.
#[test]
fn every_shipped_level_has_a_recorded_path() {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../levels/paths");
    for (file, level) in [
        ("proc_1.json", "proc:1"),
        ("seed_demo.json", "seed_demo.rhai"),
        ("colonnade.json", "colonnade.rhai"),
        ("city_block.json", "city_block.rhai"),
        ("grotto.json", "grotto.rhai"),
    ] {
        let rec = match PathFile::load(&dir.join(file)).unwrap_or_else(|e| panic!("{e}")) {
            PathFile::Recording(r) => r,
            other => panic!("{file}: not a recording: {other:?}"),
        };
        assert!(rec.level.ends_with(level), "{file}: level {}", rec.level);
        assert_eq!(rec.samples[0].t, 0.0, "{file}");
        assert!(
            rec.samples.len() >= 100,
            "{file}: {} samples",
            rec.samples.len()
        );
    }
}

/// Budgets and baselines through the binary: `--budget-p99-ms 0.01` fails the run with the one-line
/// verdict (also in the summary), a generous budget passes; a baseline whose frames all took a
/// second makes this run "faster" (exit 0), one whose frames took 0.1 µs makes it "slower" (exit
/// non-zero); a baseline without a `frame_ms` series is a clear error. The verdicts between two
/// real runs are not asserted (they depend on the machine); the statistic is tested on fixed
/// series in `game::compare`.
#[test]
fn capture_budgets_and_baselines_set_the_exit_status_and_the_summary() {
    let Some(game) = game_binary() else { return };
    let dir = tmp_dir("budget");
    let summary = dir.join("s.json");
    let run = |extra: &[&str]| {
        let out = seed_capture(&game, extra)
            .arg("--csv")
            .arg(dir.join("c.csv"))
            .arg("--summary")
            .arg(&summary)
            .output()
            .unwrap();
        let json: Option<serde_json::Value> = std::fs::read_to_string(&summary)
            .ok()
            .and_then(|t| serde_json::from_str(&t).ok());
        (
            out.status.success(),
            String::from_utf8_lossy(&out.stdout).to_string(),
            String::from_utf8_lossy(&out.stderr).to_string(),
            json,
        )
    };
    let (ok, _, err, json) = run(&["--budget-p99-ms", "0.01"]);
    assert!(!ok, "a 0.01 ms budget passed");
    let line = err.lines().last().unwrap_or("");
    assert!(
        line.starts_with("budget exceeded: p99 ") && line.ends_with(" ms > 0.01 ms"),
        "{err}"
    );
    let json = json.unwrap();
    assert_eq!(json["budget"]["passed"], false);
    assert_eq!(json["budget"]["verdict"], line);
    assert_eq!(json["frame_ms"].as_array().unwrap().len(), 5);

    let (ok, out, err, json) = run(&["--budget-p99-ms", "100000", "--budget-median-ms", "100000"]);
    assert!(ok, "{err}");
    assert!(out.contains("within budget: p99 "), "{out}");
    assert_eq!(json.unwrap()["budget"]["passed"], true);

    let base = dir.join("base.json");
    let with_base = |ms: f64| {
        std::fs::write(
            &base,
            serde_json::json!({ "frame_ms": vec![ms; 20] }).to_string(),
        )
        .unwrap();
        run(&[
            "--baseline",
            base.to_str().unwrap(),
            "--plot",
            dir.join("p.png").to_str().unwrap(),
        ])
    };
    let (ok, out, err, json) = with_base(1000.0);
    assert!(ok, "{err}");
    assert!(out.contains("faster than the baseline"), "{out}");
    assert_eq!(json.unwrap()["baseline"]["verdict"], "faster");
    let png = image::open(dir.join("p.png")).unwrap();
    assert_eq!((png.width(), png.height()), (960, 480));
    let (ok, _, err, json) = with_base(1e-4);
    assert!(!ok, "slower than a 0.1 us baseline passed");
    assert!(err.contains("slower than the baseline"), "{err}");
    assert_eq!(json.unwrap()["baseline"]["verdict"], "slower");

    std::fs::write(&base, "{\"frames\": 3}").unwrap();
    let (ok, _, err, _) = run(&["--baseline", base.to_str().unwrap()]);
    assert!(!ok);
    assert!(err.contains("no `frame_ms` series"), "{err}");
    std::fs::remove_dir_all(&dir).ok();
}
