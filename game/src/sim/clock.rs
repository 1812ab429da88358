//! The fixed-timestep clock: frame times go into an accumulator that is drained in whole ticks of
//! `1 / TICK_HZ` seconds, so the simulation advances identically at any frame rate.

/// Simulation ticks per second.
pub const TICK_HZ: f64 = 120.0;

/// Length of one tick in seconds.
pub const TICK_DT: f64 = 1.0 / TICK_HZ;

/// Longest frame time taken into account: a longer stall (a breakpoint, a window drag) is clamped so the
/// simulation does not try to catch up with seconds of ticks at once.
pub const MAX_FRAME_DT: f64 = 0.25;

/// Accumulates frame time and hands out whole ticks.
#[derive(Clone, Debug, Default)]
pub struct Clock {
    acc: f64,
}

impl Clock {
    /// Add a frame's duration (clamped to `0..=MAX_FRAME_DT`; NaN counts as 0) and return how many ticks
    /// to run now.
    pub fn advance(&mut self, frame_dt: f64) -> u32 {
        let dt = if frame_dt.is_finite() {
            frame_dt.clamp(0.0, MAX_FRAME_DT)
        } else {
            0.0
        };
        self.acc += dt;
        // A little slack so that e.g. two frames of exactly half a tick give one tick.
        let n = ((self.acc + 1e-9) / TICK_DT).floor();
        self.acc = (self.acc - n * TICK_DT).max(0.0);
        n as u32
    }

    /// How far the present is between the last tick and the next one, in `0..1` (for interpolation).
    pub fn alpha(&self) -> f32 {
        (self.acc / TICK_DT).clamp(0.0, 1.0) as f32
    }
}
