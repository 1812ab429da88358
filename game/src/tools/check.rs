//! `check LEVEL`: load a level and print a one-line summary, or the script error.

use clap::Args;

#[derive(Args, Debug)]
pub struct CheckArgs {
    /// Level script (`levels/*.rhai`) or `proc:SEED`.
    pub level: String,
}

pub fn run(args: &CheckArgs) -> Result<(), String> {
    let scene = crate::level::load(&args.level)?;
    let b = scene.finite_bounds();
    let unbounded = scene
        .objects()
        .iter()
        .filter(|o| !o.bounds.is_finite())
        .count();
    let nodes: usize = scene.objects().iter().map(|o| o.shape.node_count()).sum();
    let bounds = if b.is_empty() {
        "none".to_string()
    } else {
        format!(
            "({:.3}, {:.3}, {:.3})..({:.3}, {:.3}, {:.3})",
            b.lo.x, b.lo.y, b.lo.z, b.hi.x, b.hi.y, b.hi.z
        )
    };
    println!(
        "{}: ok: {} objects ({} unbounded), {} nodes, bounds {}, {} camera paths",
        args.level,
        scene.objects().len(),
        unbounded,
        nodes,
        bounds,
        scene.env.paths.len()
    );
    Ok(())
}
