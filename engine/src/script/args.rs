//! Converting Rhai values into the numbers, vectors and flags the scene functions take, with messages
//! that name the function and the argument ("box: hx must be a number, got string").

use super::shapes::ScriptShape;
use glam::{DVec3, Vec3};
use rhai::{Array, Dynamic, EvalAltResult, Map, Position};

/// Result of a function callable from a script.
pub type RResult<T> = Result<T, Box<EvalAltResult>>;

/// A runtime error; Rhai fills in the position of the call that raised it.
pub fn fail<T>(message: impl Into<String>) -> RResult<T> {
    Err(Box::new(EvalAltResult::ErrorRuntime(
        message.into().into(),
        Position::NONE,
    )))
}

/// The designer-facing name of a value's type.
pub fn kind(v: &Dynamic) -> &'static str {
    if v.is_int() {
        "int"
    } else if v.is_float() {
        "float"
    } else if v.is_string() {
        "string"
    } else if v.is_bool() {
        "bool"
    } else if v.is_array() {
        "array"
    } else if v.is_map() {
        "map"
    } else if v.is_unit() {
        "()"
    } else if v.is::<ScriptShape>() {
        "Shape"
    } else if v.is::<super::profiles::ScriptProfile>() {
        "Profile"
    } else {
        "value"
    }
}

/// A number (int or float) as `f32`.
pub fn num(v: &Dynamic, func: &str, what: &str) -> RResult<f32> {
    if let Ok(i) = v.as_int() {
        Ok(i as f32)
    } else if let Ok(f) = v.as_float() {
        Ok(f)
    } else {
        fail(format!("{func}: {what} must be a number, got {}", kind(v)))
    }
}

/// A finite number.
pub fn finite(v: &Dynamic, func: &str, what: &str) -> RResult<f32> {
    let x = num(v, func, what)?;
    if x.is_finite() {
        Ok(x)
    } else {
        fail(format!("{func}: {what} must be a finite number, got {x}"))
    }
}

/// A whole number `>= 1` (an int, or a float with no fractional part).
pub fn count(v: &Dynamic, func: &str, what: &str) -> RResult<u32> {
    let x = num(v, func, what)?;
    if x.fract() != 0.0 || !(1.0..=u32::MAX as f32).contains(&x) {
        return fail(format!(
            "{func}: {what} must be a whole number of at least 1, got {x}"
        ));
    }
    Ok(x as u32)
}

/// A noise seed: a whole number from 0 to 2³¹.
pub fn seed(v: &Dynamic, func: &str) -> RResult<u32> {
    match v.as_int() {
        Ok(i) if (0..=i32::MAX as i64).contains(&(i as i64)) => Ok(i as u32),
        _ => fail(format!(
            "{func}: seed must be a whole number of at least 0, got {}",
            if v.is_int() {
                v.to_string()
            } else {
                kind(v).to_string()
            }
        )),
    }
}

/// A boolean.
pub fn flag(v: &Dynamic, func: &str, what: &str) -> RResult<bool> {
    v.as_bool().or_else(|_| {
        fail(format!(
            "{func}: {what} must be true or false, got {}",
            kind(v)
        ))
    })
}

/// A shape.
pub fn shape(v: &Dynamic, func: &str, what: &str) -> RResult<ScriptShape> {
    match v.read_lock::<ScriptShape>() {
        Some(s) => Ok(s.clone()),
        None => fail(format!("{func}: {what} must be a Shape, got {}", kind(v))),
    }
}

/// Three numbers as a vector.
pub fn vec3(x: &Dynamic, y: &Dynamic, z: &Dynamic, func: &str, what: &str) -> RResult<Vec3> {
    Ok(Vec3::new(
        num(x, func, &format!("{what} x"))?,
        num(y, func, &format!("{what} y"))?,
        num(z, func, &format!("{what} z"))?,
    ))
}

/// A `[x, y, z]` array of finite numbers.
pub fn point(v: &Dynamic, func: &str, what: &str) -> RResult<DVec3> {
    let items = array(v, func, what)?;
    if items.len() != 3 {
        return fail(format!(
            "{func}: {what} must be [x, y, z], got {} items",
            items.len()
        ));
    }
    let c = |i: usize, axis: &str| finite(&items[i], func, &format!("{what} {axis}"));
    Ok(DVec3::new(
        c(0, "x")? as f64,
        c(1, "y")? as f64,
        c(2, "z")? as f64,
    ))
}

/// An array.
pub fn array(v: &Dynamic, func: &str, what: &str) -> RResult<Array> {
    match v.read_lock::<Array>() {
        Some(a) => Ok(a.clone()),
        None => fail(format!("{func}: {what} must be an array, got {}", kind(v))),
    }
}

/// An object map whose keys are all among `allowed`.
pub fn map(v: &Dynamic, func: &str, allowed: &[&str]) -> RResult<Map> {
    let m = match v.read_lock::<Map>() {
        Some(m) => m.clone(),
        None => {
            return fail(format!(
                "{func}: expected a map like #{{ key: value }}, got {}",
                kind(v)
            ))
        }
    };
    if let Some(k) = m.keys().find(|k| !allowed.contains(&k.as_str())) {
        return fail(format!(
            "{func}: unknown key '{k}' (expected one of: {})",
            allowed.join(", ")
        ));
    }
    Ok(m)
}

/// A string.
pub fn string(v: &Dynamic, func: &str, what: &str) -> RResult<String> {
    if v.is_string() {
        Ok(v.to_string())
    } else {
        fail(format!("{func}: {what} must be a string, got {}", kind(v)))
    }
}
