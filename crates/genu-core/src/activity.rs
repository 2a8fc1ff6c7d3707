//! What this thread is running, for a report when genu itself fails (a panic): the scenario,
//! the configuration and the step. The runs set it as they go ([`Scope`], [`at`]); a panic
//! hook reads it on the panicking thread ([`current`]). Setting the step is a store to a
//! thread-local, cheap enough for every angle.

use std::cell::{Cell, RefCell};

thread_local! {
    static WHAT: RefCell<Option<String>> = const { RefCell::new(None) };
    static AT: Cell<Option<Step>> = const { Cell::new(None) };
}

/// Where in a run this thread is.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Step {
    /// A driver angle (deg).
    AngleDeg(f64),
    /// A simulated time (s).
    TimeS(f64),
}

/// A run in progress on this thread; the previous activity comes back when it is dropped.
pub struct Scope {
    previous: (Option<String>, Option<Step>),
}

impl Scope {
    /// Marks `what` (e.g. `passive flexion of 'tka' (quasi-static), varus 2°, slope 0°,
    /// thickness 0 mm`) as this thread's run, with no step yet.
    pub fn enter(what: String) -> Scope {
        let previous = (WHAT.replace(Some(what)), AT.replace(None));
        Scope { previous }
    }
}

impl Drop for Scope {
    fn drop(&mut self) {
        WHAT.set(self.previous.0.take());
        AT.set(self.previous.1);
    }
}

/// Marks the step this thread's run is at.
pub fn at(step: Step) {
    AT.set(Some(step));
}

/// This thread's run and step, e.g. `passive flexion of 'tka' (…), at driver 45.0°`; `None`
/// outside any run.
pub fn current() -> Option<String> {
    let what = WHAT.with_borrow(|w| w.clone())?;
    Some(match AT.get() {
        Some(Step::AngleDeg(a)) => format!("{what}, at driver {a:.1}°"),
        Some(Step::TimeS(t)) => format!("{what}, at t = {t:.6} s"),
        None => what,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Scopes nest and restore; each thread has its own.
    #[test]
    fn scopes_nest_and_threads_are_apart() {
        assert_eq!(current(), None);
        {
            let _outer = Scope::enter("sweep".into());
            at(Step::AngleDeg(5.0));
            {
                let _inner = Scope::enter("flexion".into());
                assert_eq!(current().unwrap(), "flexion");
                at(Step::TimeS(1.25));
                assert_eq!(current().unwrap(), "flexion, at t = 1.250000 s");
                std::thread::spawn(|| assert_eq!(current(), None))
                    .join()
                    .unwrap();
            }
            assert_eq!(current().unwrap(), "sweep, at driver 5.0°");
        }
        assert_eq!(current(), None);
    }
}
