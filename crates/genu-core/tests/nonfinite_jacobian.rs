//! A force element whose force is finite but whose Jacobian is not (a wrap path's shooting
//! that failed in a far Newton trial, say) never lets the dynamic solver accept a state: its
//! Newton step is not finite, which the step's sizes (maxima, which pass over NaN) would have
//! taken for a converged one. The step is rejected and retried smaller, and where every step
//! size fails the run ends with the error naming the body and the Jacobian.

mod common;
use common::{free, ground};
use genu_core::error::Error;
use genu_core::force::{Category, EvalContext, ForceElement};
use genu_core::math::Vec3;
use genu_core::mech::{BodyId, BodyState, Loads, Pose, Scratch, System};
use genu_core::solve::dynamic::{DynamicOptions, Integrator};

/// A spring of `k` N/m pulling body 1's centre to the origin along x, its Jacobian NaN
/// wherever the body's x exceeds `beyond` (m).
struct Spring {
    k: f64,
    beyond: f64,
}

impl ForceElement for Spring {
    fn name(&self) -> &str {
        "spring"
    }
    fn category(&self) -> Category {
        Category::Bushing
    }
    fn outputs(&self) -> Vec<&'static str> {
        vec!["force_N"]
    }
    fn eval(&self, ctx: &EvalContext, _: &mut Scratch, loads: &mut Loads, out: &mut [f64]) {
        let dof = ctx.bodies[BodyId(1)].dof;
        let x = ctx.states[1].world_from_body.p.x;
        loads.force_q(dof, &Vec3::zeros(), &Vec3::new(-self.k * x, 0.0, 0.0));
        if let (true, Some(o)) = (loads.want_jacobian, dof) {
            loads.k[(o, o)] -= if x > self.beyond { f64::NAN } else { self.k };
        }
        out[0] = self.k * x;
    }
}

fn run(beyond: f64) -> Result<Vec<BodyState>, Error> {
    let sys = System::new(
        vec![ground(), free("mass", 1.0, 1e-3)],
        vec![Box::new(Spring { k: 100.0, beyond })],
        vec![],
    );
    let mut start = BodyState::at_rest(Pose::identity());
    start.world_from_body.p.x = 0.01;
    let opts = DynamicOptions {
        h_max: 1e-2,
        ..Default::default()
    };
    let mut it = Integrator::new(
        &sys,
        0.0,
        vec![BodyState::at_rest(Pose::identity()), start],
        opts,
    );
    it.advance_to(&sys, 0.5, "spring")?;
    Ok(it.states.clone())
}

#[test]
fn a_jacobian_that_is_not_finite_is_never_accepted() {
    // finite everywhere the mass goes (|x| ≤ 10 mm): it oscillates as the spring says
    let s = run(1.0).unwrap();
    let expect = 0.01 * (10.0f64 * 0.5).cos();
    assert!(
        (s[1].world_from_body.p.x - expect).abs() < 1e-4,
        "{:?}",
        s[1].world_from_body.p
    );
    // not finite from the start: every step size fails, and the error says where and what
    match run(-1.0) {
        Err(Error::NonFinite { body, what, .. }) => {
            assert_eq!(body, "body 'mass'");
            assert!(what.contains("Jacobian"), "{what}");
        }
        other => panic!("{other:?}"),
    }
}
