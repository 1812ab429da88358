//! Scenes more than one test file renders.

use engine::Scene;

/// The seed demo with its solid turned by `rotate_x(-48.7).rotate_z(-34.1)`, so its edges cross
/// the pixel grid at every angle and its faces meet the rays at steep angles from well inside its
/// box (the level's own look: linear output, no shadows or occlusion), its camera path dropped.
pub fn turned_seed_solid() -> Scene {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../levels/seed_demo.rhai");
    let src = std::fs::read_to_string(path).expect("level reads");
    let add = "add(solid.color(1.0, 0.0, 0.0));";
    assert!(
        src.contains(add),
        "the seed demo adds its solid as expected"
    );
    let src = src.replace(
        add,
        "add(solid.rotate_x(-48.7).rotate_z(-34.1).color(1.0, 0.0, 0.0));",
    );
    let src = &src[..src.find("path(").expect("the seed demo has a camera path")];
    engine::script::load_str(src, "seed_demo_turned.rhai").expect("scene loads")
}
