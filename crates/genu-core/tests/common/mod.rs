//! Helpers shared by the physics tests.
#![allow(dead_code, reason = "each test crate uses only some of the helpers")]

use genu_core::math::{Mat3, Vec3};
use genu_core::mech::{Body, BodyState, EvalOptions, Loads, Motion, System, Workspace};
use nalgebra::{DMatrix, DVector};

/// The stiffness K = ∂Q/∂x of `sys` at `states` (quasi-static evaluation, in `ws`), its
/// outputs there, and K's central-difference columns, coordinate j stepped by `h(j)`, in the
/// same workspace.
pub fn stiffness_and_differences(
    sys: &System,
    ws: &mut Workspace,
    states: &[BodyState],
    h: impl Fn(usize) -> f64,
) -> (DMatrix<f64>, Vec<f64>, Vec<DVector<f64>>) {
    let n = sys.ndof;
    let mut out = vec![0.0; *sys.output_offsets.last().unwrap()];
    let mut loads = Loads::new(n, true);
    sys.evaluate(ws, states, EvalOptions::QUASI_STATIC, &mut loads, &mut out);
    let at = out.clone();
    let mut plain = Loads::new(n, false);
    let columns = (0..n)
        .map(|j| {
            let mut e = DVector::zeros(n);
            e[j] = h(j);
            sys.evaluate(
                ws,
                &sys.moved(states, &e),
                EvalOptions::QUASI_STATIC,
                &mut plain,
                &mut out,
            );
            let qp = plain.q.clone();
            sys.evaluate(
                ws,
                &sys.moved(states, &(-&e)),
                EvalOptions::QUASI_STATIC,
                &mut plain,
                &mut out,
            );
            (qp - &plain.q) / (2.0 * h(j))
        })
        .collect();
    (loads.k, at, columns)
}

/// A free body.
pub fn free(name: &str, mass: f64, inertia: f64) -> Body {
    Body {
        name: name.into(),
        mass_kg: mass,
        inertia_kg_m2: Mat3::identity() * inertia,
        motion: Motion::Free,
        dof: None,
    }
}

/// The ground.
pub fn ground() -> Body {
    Body {
        name: "ground".into(),
        mass_kg: 0.0,
        inertia_kg_m2: Mat3::zeros(),
        motion: Motion::Fixed,
        dof: None,
    }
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

/// A model's text with its analytic contacts on `geometry`
/// ([`genu_core::model::variants::with_geometry`]).
pub fn with_geometry(text: &str, geometry: &str) -> String {
    genu_core::model::variants::with_geometry(text, geometry)
        .expect("a model with analytic contacts")
}

/// The shipped model's text with its Hertz contacts on the elastic-foundation law
/// ([`genu_core::model::variants::on_foundation`]).
#[allow(dead_code, reason = "each test file uses a part")]
pub fn with_foundation(text: &str) -> String {
    genu_core::model::variants::on_foundation(text).expect("a model with Hertz contacts")
}

/// The downward zero crossings of a swinging coordinate, sampled at times `t` (linearly
/// interpolated between samples), and the mean period between them.
#[derive(Debug, Default)]
pub struct Crossings {
    last: Option<(f64, f64)>,
    /// The crossing times (s).
    pub times: Vec<f64>,
}

impl Crossings {
    /// Adds the sample `x` at time `t`.
    pub fn push(&mut self, t: f64, x: f64) {
        if let Some((t0, x0)) = self.last {
            if x0 > 0.0 && x <= 0.0 {
                self.times.push(t0 + (t - t0) * x0 / (x0 - x));
            }
        }
        self.last = Some((t, x));
    }

    /// The mean period and how many periods it is over.
    pub fn mean_period(&self) -> (f64, usize) {
        let periods: Vec<f64> = self.times.windows(2).map(|w| w[1] - w[0]).collect();
        (
            periods.iter().sum::<f64>() / periods.len() as f64,
            periods.len(),
        )
    }
}

/// The period of a compound pendulum (moment of inertia `ip` about the pivot, mass `m`, centre
/// of mass at `l` from the pivot) swinging with amplitude `theta0`, to fourth order in it.
pub fn compound_pendulum_period(ip: f64, m: f64, g: f64, l: f64, theta0: f64) -> f64 {
    2.0 * std::f64::consts::PI
        * (ip / (m * g * l)).sqrt()
        * (1.0 + theta0 * theta0 / 16.0 + 11.0 * theta0.powi(4) / 3072.0)
}

/// A pendulum on a revolute joint about z at the origin: a bob of mass `m` and inertia `ic`
/// about its centre, the hinge `l` above that centre, under `gravity`, released at rest turned
/// by `theta0` about z from hanging straight down: its system and initial states.
pub fn pendulum(m: f64, l: f64, ic: f64, gravity: Vec3, theta0: f64) -> (System, Vec<BodyState>) {
    use genu_core::force::gravity::Gravity;
    use genu_core::force::Attachment;
    use genu_core::math::exp_so3;
    use genu_core::mech::joint::Revolute;
    use genu_core::mech::{BodyId, Pose};
    let joint = Revolute {
        name: "hinge".into(),
        on_parent: Attachment {
            body: BodyId(0),
            local: Vec3::zeros(),
        },
        on_child: Attachment {
            body: BodyId(1),
            local: Vec3::new(0.0, l, 0.0),
        },
        axis_parent: Vec3::z(),
        perp_child: [Vec3::x(), Vec3::y()],
    };
    let sys = System::new(
        vec![ground(), free("bob", m, ic)],
        vec![Box::new(Gravity { g: gravity })],
        vec![Box::new(joint)],
    );
    let r = exp_so3(&Vec3::new(0.0, 0.0, theta0));
    let com = -(r * Vec3::new(0.0, l, 0.0));
    let states = vec![
        BodyState::at_rest(Pose::identity()),
        BodyState::at_rest(Pose { r, p: com }),
    ];
    (sys, states)
}

/// A shipped model file's text (`assets/models/<file>`) and the folder it is in.
pub fn shipped_model(file: &str) -> (String, std::path::PathBuf) {
    let base = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets/models");
    let text = std::fs::read_to_string(base.join(file))
        .unwrap_or_else(|e| panic!("{}: {e}", base.join(file).display()));
    (text, base)
}
