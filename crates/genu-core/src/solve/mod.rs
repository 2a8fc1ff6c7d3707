//! Solvers over one system evaluation ([`crate::mech::System::evaluate`]): the quasi-static
//! path solver and the implicit, error-controlled dynamic integrator.

pub mod dynamic;
pub mod quasi_static;

use crate::mech::System;
use nalgebra::DVector;

/// Largest force (N) and torque (N·m) components of a generalised-force vector.
pub fn residual_norms(sys: &System, r: &DVector<f64>) -> (f64, f64) {
    let mut f: f64 = 0.0;
    let mut t: f64 = 0.0;
    for b in &sys.bodies {
        if let Some(o) = b.dof {
            for k in 0..3 {
                f = f.max(r[o + k].abs());
                t = t.max(r[o + 3 + k].abs());
            }
        }
    }
    (f, t)
}
