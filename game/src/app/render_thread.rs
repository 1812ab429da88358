//! The render thread: renders the latest requested view with `engine::render` on a rayon pool that
//! uses every core, while the UI thread keeps running.
//!
//! Hand-over is two one-slot mailboxes. The UI *submits* a [`Job`] every frame into the pending slot,
//! replacing any job not yet started (stale views are dropped, so rendering always starts from the
//! newest camera). The thread renders, converts the image to an egui [`ColorImage`] (so the UI thread
//! only swaps a texture), puts it in the done slot (replacing an unread older frame) and wakes the UI.
//! Neither side ever waits on the other except to take a lock for a pointer swap.

use eframe::egui;
use egui::ColorImage;
use engine::{Camera, Frame, RenderSettings, Scene, Stats};
use std::sync::{Arc, Condvar, Mutex, PoisonError};
use std::thread::JoinHandle;
use std::time::Instant;

/// One frame to render.
pub struct Job {
    pub scene: Arc<Scene>,
    pub camera: Camera,
    pub settings: RenderSettings,
    pub width: u32,
    pub height: u32,
}

/// A finished frame.
pub struct Rendered {
    pub image: ColorImage,
    pub stats: Stats,
    /// Time to turn the RGBA buffer into an egui image (part of "present").
    pub convert_ms: f64,
    /// When rendering of this frame started (the camera's time stamp, for latency).
    pub started: Instant,
}

#[derive(Default)]
struct Pending {
    job: Option<Job>,
    quit: bool,
}

struct Shared {
    pending: Mutex<Pending>,
    wake: Condvar,
    done: Mutex<Option<Result<Rendered, String>>>,
}

/// Handle owned by the UI; dropping it stops and joins the thread.
pub struct RenderThread {
    shared: Arc<Shared>,
    handle: Option<JoinHandle<()>>,
    threads: usize,
}

impl RenderThread {
    /// Start the thread with a pool of `threads` workers (all cores if `None`). `repaint` is called
    /// after each finished frame (the app passes `ctx.request_repaint`).
    pub fn start(
        threads: Option<usize>,
        repaint: impl Fn() + Send + 'static,
    ) -> Result<RenderThread, String> {
        let threads = threads.unwrap_or_else(|| {
            std::thread::available_parallelism()
                .map(|n| n.get())
                .unwrap_or(1)
        });
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .thread_name(|i| format!("render-{i}"))
            .build()
            .map_err(|e| format!("cannot start render workers: {e}"))?;
        let shared = Arc::new(Shared {
            pending: Mutex::new(Pending::default()),
            wake: Condvar::new(),
            done: Mutex::new(None),
        });
        let s = shared.clone();
        let handle = std::thread::Builder::new()
            .name("render".into())
            .spawn(move || worker(&s, &pool, &repaint))
            .map_err(|e| format!("cannot start the render thread: {e}"))?;
        Ok(RenderThread {
            shared,
            handle: Some(handle),
            threads,
        })
    }

    pub fn threads(&self) -> usize {
        self.threads
    }

    /// Ask for this view next, replacing any request not yet started.
    pub fn submit(&self, job: Job) {
        let mut p = self
            .shared
            .pending
            .lock()
            .unwrap_or_else(PoisonError::into_inner);
        p.job = Some(job);
        self.shared.wake.notify_one();
    }

    /// The newest finished frame since the last call, if any.
    pub fn take(&self) -> Option<Result<Rendered, String>> {
        self.shared
            .done
            .lock()
            .unwrap_or_else(PoisonError::into_inner)
            .take()
    }
}

impl Drop for RenderThread {
    fn drop(&mut self) {
        {
            let mut p = self
                .shared
                .pending
                .lock()
                .unwrap_or_else(PoisonError::into_inner);
            p.quit = true;
            p.job = None;
        }
        self.shared.wake.notify_one();
        if let Some(h) = self.handle.take() {
            let _ = h.join();
        }
    }
}

fn worker(shared: &Shared, pool: &rayon::ThreadPool, repaint: &dyn Fn()) {
    let mut frame = Frame::image_only(1, 1);
    loop {
        let job = {
            let mut p = shared
                .pending
                .lock()
                .unwrap_or_else(PoisonError::into_inner);
            loop {
                if p.quit {
                    return;
                }
                if let Some(job) = p.job.take() {
                    break job;
                }
                p = shared.wake.wait(p).unwrap_or_else(PoisonError::into_inner);
            }
        };
        let result = render_job(&job, pool, &mut frame);
        *shared.done.lock().unwrap_or_else(PoisonError::into_inner) = Some(result);
        repaint();
    }
}

/// Render one job into `frame` (reused between jobs of the same size) and convert it for egui.
fn render_job(job: &Job, pool: &rayon::ThreadPool, frame: &mut Frame) -> Result<Rendered, String> {
    let started = Instant::now();
    let (w, h) = (job.width.max(1), job.height.max(1));
    if frame.width != w || frame.height != h {
        *frame = Frame::image_only(w, h);
    }
    let rendered = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        pool.install(|| engine::render(&job.scene, &job.camera, &job.settings, frame))
    }));
    let stats = match rendered {
        Ok(Ok(stats)) => stats,
        Ok(Err(e)) => return Err(e.to_string()),
        Err(_) => return Err("the renderer failed on this frame".into()),
    };
    let c0 = Instant::now();
    let image = ColorImage::from_rgba_premultiplied([w as usize, h as usize], &frame.rgba);
    let finished = Instant::now();
    Ok(Rendered {
        image,
        stats,
        convert_ms: (finished - c0).as_secs_f64() * 1e3,
        started,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::atomic::{AtomicUsize, Ordering};
    use std::sync::mpsc::{channel, RecvTimeoutError};
    use std::time::Duration;

    /// How long a test waits for the render thread before calling it hung: far beyond any frame
    /// these tests render (milliseconds), so it only turns a hang into a failure.
    const HANG: Duration = Duration::from_secs(60);

    fn scene() -> Arc<Scene> {
        let s = engine::script::load_str(
            "add(box(4, 4, 0.5).at(0, 0, -0.5)); add(sphere(1).at(0, 0, 1));",
            "test.rhai",
        )
        .unwrap();
        Arc::new(s)
    }

    fn job(sc: &Arc<Scene>, width: u32, height: u32) -> Job {
        Job {
            camera: sc.env.camera,
            scene: sc.clone(),
            settings: RenderSettings::default(),
            width,
            height,
        }
    }

    fn wait(rt: &RenderThread) -> Result<Rendered, String> {
        let start = Instant::now();
        while start.elapsed() < HANG {
            if let Some(r) = rt.take() {
                return r;
            }
            std::thread::sleep(Duration::from_millis(10));
        }
        panic!("no frame within {HANG:?}: the render thread hangs");
    }

    #[test]
    fn renders_submitted_jobs_and_wakes_the_ui() {
        let woken = Arc::new(AtomicUsize::new(0));
        let w = woken.clone();
        let rt = RenderThread::start(Some(2), move || {
            w.fetch_add(1, Ordering::Relaxed);
        })
        .unwrap();
        let sc = scene();
        rt.submit(job(&sc, 64, 36));
        let r = wait(&rt).unwrap();
        assert_eq!(r.image.size, [64, 36]);
        assert_eq!(r.stats.pixels, 64 * 36);
        assert_eq!(r.stats.threads, 2);
        assert!(woken.load(Ordering::Relaxed) >= 1);
        // The image is the engine's render of the job (bit-identical for any thread count), and
        // the job's view is not blank: sky, floor and sphere give several colours.
        let mut frame = Frame::image_only(64, 36);
        engine::render(&sc, &sc.env.camera, &RenderSettings::default(), &mut frame).unwrap();
        let expected = ColorImage::from_rgba_premultiplied([64, 36], &frame.rgba);
        assert!(r.image.pixels == expected.pixels, "not the job's image");
        let mut colours = r.image.pixels.clone();
        colours.sort_by_key(|c| c.to_array());
        colours.dedup();
        assert!(colours.len() >= 3, "{} colours: {colours:?}", colours.len());
        // A new size is honoured.
        rt.submit(job(&sc, 32, 20));
        assert_eq!(wait(&rt).unwrap().image.size, [32, 20]);
    }

    #[test]
    fn a_bad_camera_is_an_error_not_a_panic() {
        let rt = RenderThread::start(Some(1), || {}).unwrap();
        let sc = scene();
        let mut j = job(&sc, 16, 16);
        j.camera.hfov_deg = f32::NAN;
        rt.submit(j);
        assert!(wait(&rt).is_err());
    }

    /// The thread is held in its wake-up call after each frame, so the test decides what is
    /// pending when it next looks: of three jobs submitted while it is held, the newest is the next
    /// one rendered (the two stale ones were replaced, not queued). Dropping the handle then waits for the
    /// thread (drop has not returned while the thread is still held), and once it is released the
    /// thread and everything it owned are gone by the time drop returns.
    #[test]
    fn stale_jobs_are_replaced_and_drop_joins() {
        let (held_tx, held) = channel();
        let (release, released) = channel::<()>();
        let owned = Arc::new(());
        let alive = Arc::downgrade(&owned);
        let rt = RenderThread::start(Some(1), move || {
            let _owned = &owned;
            held_tx.send(()).unwrap();
            let _ = released.recv();
        })
        .unwrap();
        // Bound after `rt`, so dropped before it when an assertion fails: the thread is released
        // and the unwinding drop's join returns, and the failure is reported instead of hanging.
        let release = release;
        let sc = scene();
        let ready = |rt: &RenderThread| {
            let r = rt
                .take()
                .expect("a frame is ready while the thread is held");
            r.unwrap().image.size
        };
        rt.submit(job(&sc, 48, 24));
        held.recv_timeout(HANG).expect("no first frame");
        assert_eq!(ready(&rt), [48, 24]);
        for size in [200u32, 150, 40] {
            rt.submit(job(&sc, size, size / 2));
        }
        release.send(()).unwrap();
        held.recv_timeout(HANG).expect("no second frame");
        assert_eq!(ready(&rt), [40, 20], "the next frame is not the newest job");

        let (dropped_tx, dropped) = channel();
        let dropper = std::thread::spawn(move || {
            drop(rt);
            dropped_tx.send(()).unwrap();
        });
        assert_eq!(
            dropped.recv_timeout(Duration::from_millis(200)),
            Err(RecvTimeoutError::Timeout),
            "drop returned while the render thread was still running"
        );
        release.send(()).unwrap();
        dropped.recv_timeout(HANG).expect("drop did not return");
        dropper.join().unwrap();
        assert!(alive.upgrade().is_none(), "the render thread outlived drop");
    }
}
