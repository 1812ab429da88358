//! Resolving a LEVEL argument: a path to a `.rhai` script, or `proc:SEED` for the procedural level.

use engine::Scene;
use std::path::Path;

/// Load the scene a LEVEL argument names. Errors are ready to print (`file:line:col: message`).
pub fn load(spec: &str) -> Result<Scene, String> {
    if let Some(seed) = spec.strip_prefix("proc:") {
        let seed: u64 = seed
            .parse()
            .map_err(|_| format!("{spec}: the seed after `proc:` must be a whole number"))?;
        return crate::procgen::generate(seed);
    }
    engine::script::load_file(Path::new(spec)).map_err(|e| e.to_string())
}
