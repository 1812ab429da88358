//! The Rhai engine a level runs in: the standard language packages and the level API, and nothing that
//! reaches outside the process (no `import`, no `eval`, no module resolver, `print` discarded) but the
//! heightfield images of the level's own folder, with every limit from [`Limits`] applied.

use super::world::{self, SharedWorld};
use super::{shapes, terrain, Limits};
use rhai::packages::{Package, StandardPackage};
use rhai::{Dynamic, Engine};
use std::time::{Duration, Instant};

/// Deepest expression nesting at the top level and inside functions.
const MAX_EXPR_DEPTH: (usize, usize) = (128, 64);

/// How many operations pass between two looks at the clock.
const CLOCK_EVERY: u64 = 256;

/// A fresh sandboxed engine whose scene functions write into `world`.
pub fn engine(limits: &Limits, world: &SharedWorld, dir: std::path::PathBuf) -> Engine {
    let mut engine = Engine::new_raw();
    engine.register_global_module(StandardPackage::new().as_shared_module());
    for symbol in ["import", "export", "eval"] {
        engine.disable_symbol(symbol);
    }
    engine.set_strict_variables(true);
    apply_limits(&mut engine, limits);
    let rules = shapes::Rules {
        max_nodes: limits.max_nodes,
    };
    shapes::register(&mut engine, rules);
    terrain::register(&mut engine, rules, dir);
    world::register(&mut engine, world);
    engine
}

/// Rhai treats 0 as "unlimited"; here 0 means as little as possible.
fn at_least_one(n: usize) -> usize {
    n.max(1)
}

fn apply_limits(engine: &mut Engine, limits: &Limits) {
    engine.set_max_operations(limits.max_operations.max(1));
    engine.set_max_call_levels(limits.max_call_depth);
    engine.set_max_expr_depths(MAX_EXPR_DEPTH.0, MAX_EXPR_DEPTH.1);
    engine.set_max_string_size(at_least_one(limits.max_string));
    engine.set_max_array_size(at_least_one(limits.max_array));
    engine.set_max_map_size(at_least_one(limits.max_array));
    let budget = time_budget(limits.max_seconds);
    let start = Instant::now();
    engine.on_progress(move |ops| {
        let late = ops % CLOCK_EVERY == 0 && start.elapsed() > budget;
        late.then_some(Dynamic::UNIT)
    });
}

/// `seconds` as a duration (NaN and negative mean none at all).
fn time_budget(seconds: f32) -> Duration {
    if seconds.is_nan() || seconds <= 0.0 {
        Duration::ZERO
    } else {
        Duration::try_from_secs_f32(seconds).unwrap_or(Duration::MAX)
    }
}
