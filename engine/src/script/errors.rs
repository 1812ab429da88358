//! Turning Rhai's parse and runtime errors into [`ScriptError`]s a designer can act on: the position of
//! the innermost failing call, Rhai's type names replaced by the script's (`int`, `float`, `string`), and
//! for a mistyped or misused level function, how it is called.

use super::{Limits, ScriptError};
use rhai::{EvalAltResult, ParseError, Position};

/// An error at `pos` (line/column 0 when unknown).
pub fn placed(file: &str, pos: Position, message: impl Into<String>) -> ScriptError {
    ScriptError {
        file: file.to_string(),
        line: pos.line().unwrap_or(0),
        col: pos.position().unwrap_or(0),
        message: message.into(),
    }
}

/// A syntax error.
pub fn from_parse(file: &str, e: &ParseError) -> ScriptError {
    placed(file, e.1, format!("syntax error: {}", e.0))
}

/// A runtime error, reported where it happened (inside script functions, with the call chain).
pub fn from_eval(file: &str, e: &EvalAltResult, limits: &Limits) -> ScriptError {
    let mut inner = e;
    let mut pos = e.position();
    let mut chain = Vec::new();
    while let EvalAltResult::ErrorInFunctionCall(name, _, next, _) = inner {
        chain.push(name.as_str());
        inner = next;
        if !inner.position().is_none() {
            pos = inner.position();
        }
    }
    let mut message = describe(inner, limits);
    if !chain.is_empty() {
        message.push_str(&format!(" (in function {})", chain.join(" -> ")));
    }
    placed(file, pos, message)
}

/// The message for one (innermost) runtime error.
fn describe(e: &EvalAltResult, limits: &Limits) -> String {
    use EvalAltResult as E;
    match e {
        E::ErrorFunctionNotFound(signature, _) => not_found(signature),
        E::ErrorVariableNotFound(name, _) => format!("unknown variable: {name}"),
        E::ErrorTooManyOperations(_) => format!(
            "script ran too long: more than {} operations (an endless loop?)",
            limits.max_operations
        ),
        E::ErrorTerminated(..) => format!(
            "script ran for more than {} s and was stopped (an endless loop?)",
            limits.max_seconds
        ),
        E::ErrorStackOverflow(_) => format!(
            "function calls nested too deeply (at most {} levels; endless recursion?)",
            limits.max_call_depth
        ),
        E::ErrorDataTooLarge(what, _) => too_large(what, limits),
        E::ErrorRuntime(value, _) => value.to_string(),
        other => without_position(other),
    }
}

/// Which size limit a value broke ("Length of string", "Size of array/BLOB", "Size of object map").
fn too_large(what: &str, limits: &Limits) -> String {
    let what = what.to_lowercase();
    if what.contains("string") {
        format!("string too long (at most {} characters)", limits.max_string)
    } else if what.contains("map") {
        format!(
            "object map too large (at most {} entries)",
            limits.max_array
        )
    } else {
        format!("array too large (at most {} items)", limits.max_array)
    }
}

/// Rhai's own message with its trailing ` (line L, position C)` removed (we report it separately).
fn without_position(e: &EvalAltResult) -> String {
    let text = e.to_string();
    let suffix = format!(" ({})", e.position());
    match text.strip_suffix(&suffix) {
        Some(t) if !e.position().is_none() => t.to_string(),
        _ => text,
    }
}

/// `box (&str | ImmutableString | String, i32)` → a readable message, with usage for level functions.
fn not_found(signature: &str) -> String {
    let (name, types) = match signature.split_once(" (") {
        Some((n, rest)) => (n.trim(), rest.strip_suffix(')').unwrap_or(rest)),
        None => (signature.trim(), ""),
    };
    let types = types
        .split(", ")
        .filter(|t| !t.is_empty())
        .map(script_type)
        .collect::<Vec<_>>()
        .join(", ");
    if !name.chars().any(|c| c.is_alphanumeric() || c == '_') {
        return format!("operator {name} cannot be applied to ({types})");
    }
    let mut msg = format!("unknown function or wrong argument types: {name}({types})");
    if let Some(usage) = usage(name) {
        msg.push_str(&format!("; use {usage}"));
    }
    msg
}

/// A Rhai type name as the script language calls it.
fn script_type(t: &str) -> &str {
    match t {
        "&str | ImmutableString | String" | "string" => "string",
        "i32" => "int",
        "f32" => "float",
        "rhai::Array" | "array" => "array",
        "rhai::Map" | "map" => "map",
        other => other,
    }
}

/// How each level function is called.
const USAGE: &[&str] = &[
    "sphere(r)",
    "box(hx, hy, hz)",
    "round_box(hx, hy, hz, r)",
    "plane(nx, ny, nz, offset)",
    "capsule(ax, ay, az, bx, by, bz, r)",
    "cylinder(r, half_h)",
    "cylinder_x(r)",
    "cylinder_y(r)",
    "cylinder_z(r)",
    "torus(major, minor)",
    "cone(half_h, r_bottom, r_top)",
    "union(a, b)",
    "intersect(a, b)",
    "subtract(a, b)",
    "smooth_union(a, b, k)",
    "smooth_intersect(a, b, k)",
    "smooth_subtract(a, b, k)",
    "union_all([shapes])",
    "smooth_union_all([shapes], k)",
    "intersect_all([shapes])",
    "shape.at(x, y, z)",
    "shape.translate(x, y, z)",
    "shape.rotate(ax, ay, az, degrees)",
    "shape.rotate_x(degrees)",
    "shape.rotate_y(degrees)",
    "shape.rotate_z(degrees)",
    "shape.scale(k)",
    "shape.scale_xyz(kx, ky, kz)",
    "shape.repeat(sx, sy, sz, nx, ny, nz)",
    "shape.mirror(x, y, z)",
    "shape.offset(r)",
    "shape.round(r)",
    "shape.shell(thickness)",
    "shape.elongate(hx, hy, hz)",
    "shape.repeat_polar(n)",
    "shape.twist(deg_per_unit)",
    "shape.bend(deg_per_unit)",
    "shape.displace_noise(amplitude, scale, seed)",
    "circle(r)",
    "rect(hx, hy)",
    "round_rect(hx, hy, r)",
    "polygon([[x, y], [x, y], ...])",
    "arc(radius, thickness, aperture_deg)",
    "profile.extrude(h)",
    "profile.revolve(offset)",
    "heightfield(#{ half: [hx, hy], height: h, seed: n })",
    "shape.color(r, g, b)",
    "shape.glow(r, g, b)",
    "shape.color_hex(\"#rrggbb\")",
    "add(shape)",
    "camera(#{ pos: [x, y, z], look_at: [x, y, z], fov: degrees })",
    "sun(x, y, z)",
    "ambient(a)",
    "diffuse(d)",
    "background(r, g, b)",
    "fog(r, g, b, density)",
    "lighting(#{ shadows: bool, ao: bool, aa: bool, softness: s, shadow_distance: d, ao_distance: d, ao_strength: a, srgb: bool })",
    "path(name, [#{ pos: [x, y, z], look_at: [x, y, z] }, ...])",
    "quality(#{ max_distance: d, eps_min: e, max_steps: n, eps_scale: s })",
];

/// The usage line of the level function `name`, if it is one.
fn usage(name: &str) -> Option<&'static str> {
    USAGE.iter().copied().find(|u| {
        let call = u
            .strip_prefix("shape.")
            .or_else(|| u.strip_prefix("profile."))
            .unwrap_or(u);
        call.split('(').next() == Some(name)
    })
}
