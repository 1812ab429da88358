//! Scenes more than one test file renders, and how their images are compared.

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

/// PSNR over RGB of two RGBA8 images (infinite for equal ones).
pub fn psnr(a: &[u8], b: &[u8]) -> f64 {
    assert_eq!(a.len(), b.len());
    let (mut se, mut n) = (0.0f64, 0usize);
    for (i, (x, y)) in a.iter().zip(b).enumerate() {
        if i % 4 != 3 {
            se += (*x as f64 - *y as f64).powi(2);
            n += 1;
        }
    }
    if se == 0.0 {
        f64::INFINITY
    } else {
        10.0 * (255.0f64.powi(2) / (se / n as f64)).log10()
    }
}
