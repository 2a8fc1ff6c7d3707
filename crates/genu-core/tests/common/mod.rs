//! Helpers shared by the physics tests.
#![allow(dead_code)]

use genu_core::math::{Mat3, Vec3};
use genu_core::mech::{Body, Motion};

/// A free body.
pub fn free(name: &str, mass: f64, inertia: f64) -> Body {
    Body { name: name.into(), mass_kg: mass, inertia_kg_m2: Mat3::identity() * inertia, motion: Motion::Free, dof: None }
}

/// The ground.
pub fn ground() -> Body {
    Body { name: "ground".into(), mass_kg: 0.0, inertia_kg_m2: Mat3::zeros(), motion: Motion::Fixed, dof: None }
}

/// A square grid of points in the plane y = 0, spacing `s`, half-width `n` points.
pub fn grid(n: i32, s: f64, offset: Vec3) -> Vec<Vec3> {
    let mut v = Vec::new();
    for i in -n..=n {
        for k in -n..=n {
            v.push(Vec3::new(i as f64 * s, 0.0, k as f64 * s) + offset);
        }
    }
    v
}

/// A model's text with its contacts' `geometry = "analytic"` (the shipped model's: the
/// built-in implant in closed form) set to `geometry` — `"sampled"` for the insert's grid
/// against the component's mesh.
pub fn with_geometry(text: &str, geometry: &str) -> String {
    assert!(text.contains("geometry = \"analytic\""), "a model with analytic contacts");
    text.replace("geometry = \"analytic\"", &format!("geometry = \"{geometry}\""))
}
