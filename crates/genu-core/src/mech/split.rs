//! A system evaluation split over two threads: the detached elements
//! ([`crate::force::ForceElement::detached`], the mesh contacts, ≈ 90 % of an evaluation of a
//! model on meshes) are each evaluated into loads of their own and added to the system's in
//! the elements' order, whether by the evaluating thread or by a [`Helper`] — so the numbers
//! are the same, bit for bit, with or without one. With a helper, every second detached
//! element (the first, the third, …) is posted to it at the start of the evaluation; the
//! evaluating thread meanwhile evaluates the other detached elements, then the rest in order,
//! collecting the helper's loads where their turn comes. (The first detached element of a knee
//! is its medial compartment, the busier one: the lateral with the ligaments and the joints
//! balance it.)
//!
//! The helper is a scoped thread serving one run ([`with_helper`]): it waits for a job
//! spinning for a while (a solver's evaluations follow each other within microseconds), then
//! parked; a job carries everything it touches by value (the states, the elements' per-run
//! state and loads), so nothing is shared while it runs.

use super::{BodyState, EvalOptions, Loads, Scratch, System};
use crate::force::EvalContext;
use std::sync::atomic::{AtomicU8, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

/// How long a waiting thread spins before it parks (helper) or yields (evaluating thread).
const SPIN: Duration = Duration::from_micros(200);

const IDLE: u8 = 0;
const POSTED: u8 = 1;
const DONE: u8 = 2;
const EXIT: u8 = 3;

/// One detached element's evaluation: its index, the loads it writes into (zeroed first),
/// its outputs, and while it travels to the helper its per-run state (the workspace's
/// scratch of the element, moved out and back).
#[derive(Debug)]
pub(crate) struct Item {
    pub element: usize,
    pub scratch: Scratch,
    pub loads: Loads,
    pub out: Vec<f64>,
}

impl Item {
    /// An item for `element` of `sys` (loads with room for the Jacobian).
    pub fn new(sys: &System, element: usize) -> Item {
        Item {
            element,
            scratch: Scratch::default(),
            loads: Loads::new(sys.ndof, true),
            out: vec![0.0; sys.output_offsets[element + 1] - sys.output_offsets[element]],
        }
    }

    /// Evaluates the element with its per-run state `scratch` into its own loads
    /// (`want_jacobian` as asked) and outputs.
    pub fn evaluate(
        &mut self,
        sys: &System,
        scratch: &mut Scratch,
        states: &[BodyState],
        options: EvalOptions,
        want_jacobian: bool,
    ) {
        self.loads.want_jacobian = want_jacobian;
        self.loads.clear();
        let ctx = EvalContext {
            aux_base: sys.aux_offsets[self.element],
            ..EvalContext::new(&sys.bodies, states, options)
        };
        sys.forces[self.element].eval(&ctx, scratch, &mut self.loads, &mut self.out);
    }
}

/// What the evaluating thread posts: the states and options of the evaluation and the
/// helper's items.
#[derive(Debug)]
struct Job {
    states: Vec<BodyState>,
    options: EvalOptions,
    want_jacobian: bool,
    items: Vec<Item>,
}

#[derive(Debug, Default)]
struct Shared {
    state: AtomicU8,
    /// The posted job, then its items evaluated (or the panic of an element).
    slot: Mutex<Option<std::thread::Result<Job>>>,
}

/// The handle of a run's helper thread (see the module doc), kept in the run's workspace.
#[derive(Debug, Clone)]
pub struct Helper {
    shared: Arc<Shared>,
    thread: std::thread::Thread,
}

/// Runs `f` with a helper thread serving `sys`'s evaluations, when the machine has two cores
/// or more and `sys` two detached elements or more (else with none).
pub fn with_helper<R>(sys: &System, f: impl FnOnce(Option<Helper>) -> R) -> R {
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    if cores < 2 || sys.detached_count() < 2 {
        return f(None);
    }
    std::thread::scope(|s| {
        let shared = Arc::new(Shared::default());
        let served = shared.clone();
        let handle = s.spawn(move || serve(sys, &served));
        let helper = Helper {
            shared,
            thread: handle.thread().clone(),
        };
        // on return or unwinding the helper is told to exit, so the scope's join ends
        struct Exit(Helper);
        impl Drop for Exit {
            fn drop(&mut self) {
                self.0.shared.state.store(EXIT, Ordering::Release);
                self.0.thread.unpark();
            }
        }
        let _exit = Exit(helper.clone());
        f(Some(helper))
    })
}

/// Spins until `done()`; after [`SPIN`] calls `idle` between the checks instead.
fn wait(done: impl Fn() -> bool, idle: impl Fn()) {
    let start = Instant::now();
    let mut spins = 0u32;
    while !done() {
        spins = spins.wrapping_add(1);
        if spins.is_multiple_of(64) && start.elapsed() > SPIN {
            idle();
        } else {
            std::hint::spin_loop();
        }
    }
}

/// The helper's loop: waits for a job (or the exit), evaluates its items, hands them back.
fn serve(sys: &System, shared: &Shared) {
    loop {
        wait(
            || matches!(shared.state.load(Ordering::Acquire), POSTED | EXIT),
            || std::thread::park_timeout(Duration::from_millis(5)),
        );
        let state = shared.state.load(Ordering::Acquire);
        if state == EXIT {
            return;
        }
        let job = crate::sync::lock(&shared.slot)
            .take()
            .and_then(|j| j.ok())
            .expect("a posted state comes with its job");
        let done = std::panic::catch_unwind(std::panic::AssertUnwindSafe(move || {
            let mut job = job;
            for item in &mut job.items {
                let mut scratch = std::mem::take(&mut item.scratch);
                item.evaluate(
                    sys,
                    &mut scratch,
                    &job.states,
                    job.options,
                    job.want_jacobian,
                );
                item.scratch = scratch;
            }
            job
        }));
        *crate::sync::lock(&shared.slot) = Some(done);
        // told to exit while it ran (the run unwound from an element's panic): exits, where
        // storing DONE over EXIT would leave it waiting for a job that never comes
        if shared
            .state
            .compare_exchange(POSTED, DONE, Ordering::AcqRel, Ordering::Acquire)
            .is_err()
        {
            return;
        }
    }
}

impl Helper {
    /// Whether the helper still serves jobs: false once its [`with_helper`] scope has ended
    /// (a workspace kept past it then evaluates the helper's share itself).
    pub(crate) fn alive(&self) -> bool {
        self.shared.state.load(Ordering::Acquire) != EXIT
    }

    /// Posts `items` for evaluation at `states`.
    pub(crate) fn post(
        &self,
        states: &[BodyState],
        options: EvalOptions,
        want_jacobian: bool,
        items: Vec<Item>,
    ) {
        *crate::sync::lock(&self.shared.slot) = Some(Ok(Job {
            states: states.to_vec(),
            options,
            want_jacobian,
            items,
        }));
        self.shared.state.store(POSTED, Ordering::Release);
        self.thread.unpark();
    }

    /// Waits for the posted items, evaluated (an element's panic is resumed here).
    pub(crate) fn collect(&self) -> Vec<Item> {
        wait(
            || self.shared.state.load(Ordering::Acquire) == DONE,
            std::thread::yield_now,
        );
        self.shared.state.store(IDLE, Ordering::Release);
        match crate::sync::lock(&self.shared.slot).take() {
            Some(Ok(job)) => job.items,
            Some(Err(panic)) => std::panic::resume_unwind(panic),
            None => unreachable!("a done state comes with its items"),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::force::{Category, ForceElement};
    use crate::math::{Mat3, Vec3};
    use crate::mech::{Body, Motion, Pose, Workspace};

    /// A detached spring of the body's centre to `anchor` (stiffness `k`), counting its calls
    /// in its scratch (an output), panicking where the body's x passes `panic_beyond`.
    struct Spring {
        k: f64,
        anchor: Vec3,
        panic_beyond: f64,
    }

    impl ForceElement for Spring {
        fn name(&self) -> &str {
            "spring"
        }
        fn category(&self) -> Category {
            Category::Contact
        }
        fn outputs(&self) -> Vec<&'static str> {
            vec!["force_N", "calls"]
        }
        fn detached(&self, _bodies: &[Body]) -> bool {
            true
        }
        fn eval(
            &self,
            ctx: &EvalContext,
            scratch: &mut Scratch,
            loads: &mut Loads,
            out: &mut [f64],
        ) {
            let s = &ctx.states[0];
            assert!(s.world_from_body.p.x <= self.panic_beyond, "spring torn");
            let f = self.k * (self.anchor - s.world_from_body.p);
            loads.force_at(ctx.bodies[0].dof, &Vec3::zeros(), &f);
            loads.energy += 0.5 * f.norm_squared() / self.k;
            *scratch.get::<u64>() += 1;
            out[0] = f.norm();
            out[1] = *scratch.get::<u64>() as f64;
        }
    }

    /// Five springs; the first, the third and the fifth (the helper's) tear beyond `tear` (m),
    /// the others beyond `own_tear`.
    fn system(own_tear: f64, tear: f64) -> System {
        let forces: Vec<Box<dyn ForceElement>> = (0..5)
            .map(|k| {
                Box::new(Spring {
                    k: 100.0 + 37.0 * k as f64,
                    anchor: Vec3::new(0.1 * k as f64, -0.03, 0.07 / (k + 1) as f64),
                    panic_beyond: if k % 2 == 0 { tear } else { own_tear },
                }) as Box<dyn ForceElement>
            })
            .collect();
        let body = Body {
            name: "b".into(),
            mass_kg: 1.0,
            inertia_kg_m2: Mat3::identity(),
            motion: Motion::Free,
            dof: None,
        };
        System::new(vec![body], forces, vec![])
    }

    fn evaluate(sys: &System, ws: &mut Workspace, x: f64) -> (Loads, Vec<f64>) {
        let states = vec![crate::mech::BodyState::at_rest(Pose {
            r: Mat3::identity(),
            p: Vec3::new(x, 0.02, -0.01),
        })];
        let mut loads = Loads::new(sys.ndof, true);
        let mut out = vec![0.0; *sys.output_offsets.last().unwrap()];
        sys.evaluate_with_aux(
            ws,
            &states,
            &[],
            EvalOptions::QUASI_STATIC,
            &mut loads,
            &mut out,
        );
        (loads, out)
    }

    /// With a helper the loads, the energy, the Jacobian and the outputs are those of the
    /// evaluation without one, bit for bit, and each element keeps its own per-run state
    /// across evaluations (its call count).
    #[test]
    fn a_helper_changes_no_bit() {
        let sys = system(f64::INFINITY, f64::INFINITY);
        assert_eq!(sys.detached_count(), 5);
        let mut alone = Workspace::new(&sys);
        let mut runs = Vec::new();
        for x in [0.0, 0.013, -0.2, 0.7] {
            runs.push(evaluate(&sys, &mut alone, x));
        }
        with_helper(&sys, |helper| {
            // on a one-core machine there is none, and the test checks the plain path alone
            let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
            assert_eq!(helper.is_some(), cores >= 2);
            let mut ws = Workspace::new(&sys);
            ws.set_helper(&sys, helper);
            for (x, (l, o)) in [0.0, 0.013, -0.2, 0.7].into_iter().zip(&runs) {
                let (l2, o2) = evaluate(&sys, &mut ws, x);
                assert_eq!(l.q, l2.q);
                assert_eq!(l.k, l2.k);
                assert_eq!(l.energy.to_bits(), l2.energy.to_bits());
                assert_eq!(o, &o2);
            }
        });
        // the calls counted by each element: 4 evaluations each
        assert_eq!(
            runs[3].1.iter().skip(1).step_by(2).collect::<Vec<_>>(),
            [&4.0; 5]
        );
    }

    /// A workspace kept past its helper's scope evaluates the helper's share itself: the same
    /// bits as without a helper, and no wait for a thread that has exited.
    #[test]
    fn a_workspace_outliving_its_helper_needs_none() {
        let sys = system(f64::INFINITY, f64::INFINITY);
        let mut alone = Workspace::new(&sys);
        let reference: Vec<_> = [0.0, 0.013, -0.2]
            .into_iter()
            .map(|x| evaluate(&sys, &mut alone, x))
            .collect();
        let mut ws = Workspace::new(&sys);
        let first = with_helper(&sys, |helper| {
            ws.set_helper(&sys, helper);
            evaluate(&sys, &mut ws, 0.0)
        });
        assert_eq!(first.0.q, reference[0].0.q);
        for (x, (l, o)) in [0.013, -0.2].into_iter().zip(&reference[1..]) {
            let (l2, o2) = evaluate(&sys, &mut ws, x);
            assert_eq!(l.q, l2.q);
            assert_eq!(l.k, l2.k);
            assert_eq!(l.energy.to_bits(), l2.energy.to_bits());
            assert_eq!(o, &o2);
        }
    }

    /// An element that panics on the helper (or without one, on the caller) panics the
    /// evaluation that posted it, and so does one on the caller while the helper works; the
    /// run's scope still ends (the helper is told to exit): no hang.
    #[test]
    fn a_panic_on_either_thread_reaches_the_caller() {
        for (own_tear, tear) in [(f64::INFINITY, 0.5), (0.5, f64::INFINITY)] {
            let sys = system(own_tear, tear);
            let caught = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
                with_helper(&sys, |helper| {
                    let mut ws = Workspace::new(&sys);
                    ws.set_helper(&sys, helper);
                    evaluate(&sys, &mut ws, 0.1);
                    evaluate(&sys, &mut ws, 0.6);
                })
            }));
            let msg = caught.unwrap_err();
            assert_eq!(msg.downcast_ref::<&str>(), Some(&"spring torn"));
        }
    }
}
