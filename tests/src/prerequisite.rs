//! What a test does when something it needs from outside the workspace is missing (a reference
//! image, an X server, the built `game` binary): on a developer's machine it says so and skips; under
//! CI (`CI` set to anything but `false` or `0`), where `.ci/run` provides every such thing, it fails.
//!
//! Compiled into the test files that need it from this one source file (`#[path]`), like the tool
//! cores in this crate's `lib.rs`.

/// Whether this run is CI's.
pub fn in_ci() -> bool {
    std::env::var_os("CI").is_some_and(|v| !v.is_empty() && v != "false" && v != "0")
}

/// Report that `what` is missing: skip (log one line) on a developer's machine, panic under CI.
pub fn missing(what: &str) {
    assert!(
        !in_ci(),
        "{what}, and CI is set: `.ci/run` must provide it, so this test fails instead of skipping"
    );
    eprintln!("skipping: {what} (set CI=1 to make this a failure)");
}
