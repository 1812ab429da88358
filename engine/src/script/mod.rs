//! Level scripts: a sandboxed [Rhai](https://rhai.rs) program that builds a [`Scene`].
//!
//! A level file calls shape constructors (`sphere(1)`, `box(1, 2, 3)`, …), combines them with operators and
//! chainable methods (`(a | b).at(0, 0, 5).color(1, 0, 0)`), adds the results with `add(shape)` and sets the
//! camera, lights, fog, camera paths and quality defaults; [`load_file`] / [`load_str`] run it and return the
//! scene. The language is documented for designers in `levels/README.md`.
//!
//! Scripts are untrusted: the engine has no network or module access and reads no file but a
//! heightfield's PNG named directly in the level's own folder (see `terrain`), and [`Limits`] bounds
//! operations, wall-clock time, call depth, string/array sizes, shape nodes and objects, so a bad script
//! always ends in a [`ScriptError`] carrying `file:line:col` — never a hang, a panic or exhausted memory.
//! Each script runs on its own thread with a large stack, behind `catch_unwind`.
//!
//! Submodules: `args` converts Rhai values, `shapes` registers the shape language, `profiles` its
//! 2D profiles and their sweeps, `terrain` heightfields, `world` the scene functions and the
//! builder state, `dynamic` the moving objects and edits (`mover`, `carve`, `blob`), `sandbox`
//! assembles the engine, `errors` turns Rhai errors into
//! readable messages.

mod args;
mod dynamic;
mod errors;
mod profiles;
mod sandbox;
mod shapes;
mod terrain;
mod world;

use crate::scene::Scene;
use std::fmt;
use std::path::Path;

/// Why a level script could not be turned into a scene. `line`/`col` are 1-based, 0 when unknown.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ScriptError {
    pub file: String,
    pub line: usize,
    pub col: usize,
    pub message: String,
}

impl fmt::Display for ScriptError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{}:{}:{}: {}",
            self.file, self.line, self.col, self.message
        )
    }
}

impl std::error::Error for ScriptError {}

impl ScriptError {
    /// An error with no position in the script (I/O, internal failures, whole-scene checks).
    pub(crate) fn unplaced(file: &str, message: impl Into<String>) -> ScriptError {
        ScriptError {
            file: file.to_string(),
            line: 0,
            col: 0,
            message: message.into(),
        }
    }
}

/// Resource limits for one script run. The defaults suit hand-written levels.
#[derive(Clone, Debug, PartialEq)]
pub struct Limits {
    /// Rhai operations (roughly: expressions evaluated) before the script is stopped.
    pub max_operations: u64,
    /// Top-level objects in the scene (after unions are split).
    pub max_objects: usize,
    /// Nested script function calls.
    pub max_call_depth: usize,
    /// Characters in any string.
    pub max_string: usize,
    /// Items in any array or object map.
    pub max_array: usize,
    /// Shape nodes in any single shape, and in all added objects together.
    pub max_nodes: usize,
    /// Wall-clock time for the whole run, in seconds.
    pub max_seconds: f32,
}

impl Default for Limits {
    fn default() -> Self {
        Limits {
            max_operations: 50_000_000,
            max_objects: 20_000,
            max_call_depth: 64,
            max_string: 100_000,
            max_array: 100_000,
            max_nodes: 200_000,
            max_seconds: 2.0,
        }
    }
}

/// Deepest shape tree a script may build, in nodes from the root to a leaf (transforms included).
/// Compiling, bounding and dropping a tree recurse over its depth, so this keeps them well inside
/// any thread's stack; the evaluator's own limit on nested operators is [`crate::tape::MAX_DEPTH`].
pub const MAX_SHAPE_DEPTH: usize = 500;

/// Stack of the thread a script runs on (Rhai's evaluator recurses over the script's nesting).
const SCRIPT_STACK: usize = 64 << 20;

/// Read and run the level script at `path` with the default [`Limits`].
pub fn load_file(path: &Path) -> Result<Scene, ScriptError> {
    let name = path.display().to_string();
    let source = std::fs::read_to_string(path)
        .map_err(|e| ScriptError::unplaced(&name, format!("cannot read level file: {e}")))?;
    load_str(&source, &name)
}

/// Run the level script `source` (named `file_name` in errors) with the default [`Limits`].
pub fn load_str(source: &str, file_name: &str) -> Result<Scene, ScriptError> {
    load_str_with(source, file_name, &Limits::default())
}

/// Run the level script `source` (named `file_name` in errors) within `limits`.
pub fn load_str_with(source: &str, file_name: &str, limits: &Limits) -> Result<Scene, ScriptError> {
    let (text, name, lim) = (source.to_string(), file_name.to_string(), limits.clone());
    let spawned = std::thread::Builder::new()
        .name("level-script".into())
        .stack_size(SCRIPT_STACK)
        .spawn(move || guarded(&text, &name, &lim));
    match spawned {
        Ok(handle) => handle
            .join()
            .unwrap_or_else(|p| Err(panicked(file_name, p.as_ref()))),
        // No thread available: run here, still behind the panic guard.
        Err(_) => guarded(source, file_name, limits),
    }
}

/// [`run`] with any panic turned into an error.
fn guarded(source: &str, file_name: &str, limits: &Limits) -> Result<Scene, ScriptError> {
    std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        run(source, file_name, limits)
    }))
    .unwrap_or_else(|p| Err(panicked(file_name, p.as_ref())))
}

fn panicked(file_name: &str, payload: &(dyn std::any::Any + Send)) -> ScriptError {
    let what = payload
        .downcast_ref::<&str>()
        .map(|s| s.to_string())
        .or_else(|| payload.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "unknown cause".into());
    ScriptError::unplaced(
        file_name,
        format!("internal error while running the script: {what}"),
    )
}

/// Compile and evaluate the script, then assemble the scene.
fn run(source: &str, file_name: &str, limits: &Limits) -> Result<Scene, ScriptError> {
    let world = world::World::shared(limits);
    // Heightfield images are read from the level's own folder.
    let dir = std::path::Path::new(file_name)
        .parent()
        .map(|d| d.to_path_buf())
        .unwrap_or_default();
    let engine = sandbox::engine(limits, &world, dir);
    let ast = engine
        .compile(source)
        .map_err(|e| errors::from_parse(file_name, &e))?;
    engine
        .run_ast(&ast)
        .map_err(|e| errors::from_eval(file_name, &e, limits))?;
    let built = world.replace(world::World::new(limits));
    built.finish(file_name)
}
