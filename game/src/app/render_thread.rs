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
    use std::time::Duration;

    fn scene() -> Arc<Scene> {
        let s = engine::script::load_str(
            "add(box(4, 4, 0.5).at(0, 0, -0.5)); add(sphere(1).at(0, 0, 1));",
            "test.rhai",
        )
        .unwrap();
        Arc::new(s)
    }

    fn wait(rt: &RenderThread) -> Result<Rendered, String> {
        for _ in 0..500 {
            if let Some(r) = rt.take() {
                return r;
            }
            std::thread::sleep(Duration::from_millis(10));
        }
        panic!("no frame within 5 s");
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
        rt.submit(Job {
            camera: sc.env.camera,
            scene: sc.clone(),
            settings: RenderSettings::default(),
            width: 64,
            height: 36,
        });
        let r = wait(&rt).unwrap();
        assert_eq!(r.image.size, [64, 36]);
        assert_eq!(r.stats.pixels, 64 * 36);
        assert_eq!(r.stats.threads, 2);
        assert!(woken.load(Ordering::Relaxed) >= 1);
        // A new size is honoured.
        rt.submit(Job {
            camera: sc.env.camera,
            scene: sc,
            settings: RenderSettings::default(),
            width: 32,
            height: 20,
        });
        assert_eq!(wait(&rt).unwrap().image.size, [32, 20]);
    }

    #[test]
    fn a_bad_camera_is_an_error_not_a_panic() {
        let rt = RenderThread::start(Some(1), || {}).unwrap();
        let sc = scene();
        let mut camera = sc.env.camera;
        camera.hfov_deg = f32::NAN;
        rt.submit(Job {
            camera,
            scene: sc,
            settings: RenderSettings::default(),
            width: 16,
            height: 16,
        });
        assert!(wait(&rt).is_err());
    }

    #[test]
    fn stale_jobs_are_replaced_and_drop_joins() {
        let rt = RenderThread::start(Some(1), || {}).unwrap();
        let sc = scene();
        for size in [200u32, 150, 40] {
            rt.submit(Job {
                camera: sc.env.camera,
                scene: sc.clone(),
                settings: RenderSettings::default(),
                width: size,
                height: size / 2,
            });
        }
        // Whatever got started first, the last request is rendered eventually and nothing after it.
        let mut last = None;
        for _ in 0..300 {
            if let Some(r) = rt.take() {
                last = Some(r.unwrap().image.size);
                if last == Some([40, 20]) {
                    break;
                }
            }
            std::thread::sleep(Duration::from_millis(10));
        }
        assert_eq!(last, Some([40, 20]));
        drop(rt);
    }
}
