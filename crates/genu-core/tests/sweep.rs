//! The one sweep (scenario::variations): its outcomes are each configuration's own flexion,
//! bit for bit, in the configurations' order, for any number of threads; a cancelled sweep
//! stops, the configurations it did not finish ending as cancelled.

use genu_core::error::Error;
use genu_core::model::Lever;
use genu_core::model::Model;
use genu_core::record::Record;
use genu_core::scenario::passive_flexion::{run, FlexionOptions, Solver};
use genu_core::scenario::variations::{one_at_a_time, Sweep, SweepObserver};

fn lever(name: &str) -> &'static Lever {
    Lever::named(name).unwrap()
}
use std::path::Path;
use std::sync::atomic::{AtomicUsize, Ordering};

fn shipped() -> String {
    std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets/models/tka_balancing.toml"),
    )
    .unwrap()
}

fn bits(r: &Record) -> Vec<Vec<Option<u64>>> {
    r.rows
        .iter()
        .map(|row| row.iter().map(|x| x.map(f64::to_bits)).collect())
        .collect()
}

#[test]
fn a_sweep_gives_each_configurations_own_flexion_for_any_thread_count() {
    let text = shipped();
    let configs = one_at_a_time(&[
        (lever("varus"), &[-4.0, 2.0]),
        (lever("slope"), &[3.0]),
        (lever("thickness"), &[-1.0, 1.5]),
    ])
    .unwrap();
    let probe = Model::from_str(&text, "tka", Path::new(".")).unwrap();
    let opts = FlexionOptions::from_model(&probe, Solver::QuasiStatic);
    let none = Default::default();
    let sweep = |threads| Sweep {
        text: &text,
        name: "tka",
        base: Path::new("."),
        configurations: &configs,
        first: opts,
        standin: None,
        threads,
        releases_pct: &none,
    };
    let one = sweep(1).run(&());
    let three = sweep(3).run(&());
    assert_eq!(one.len(), configs.len());
    for ((a, b), c) in one.iter().zip(&three).zip(&configs) {
        assert_eq!(a.variation, *c);
        assert_eq!(b.variation, *c);
        let (fa, fb) = (a.flexion.as_ref().unwrap(), b.flexion.as_ref().unwrap());
        assert!(fa.error.is_none() && fb.error.is_none());
        let alone = run(
            &Model::from_str_with(&text, "tka", Path::new("."), c).unwrap(),
            &opts,
        )
        .unwrap();
        assert_eq!(bits(&fa.record), bits(&alone), "{c:?}, 1 thread");
        assert_eq!(bits(&fb.record), bits(&alone), "{c:?}, 3 threads");
    }
}

/// Cancels once `after` configurations have finished.
struct CancelAfter {
    after: usize,
    done: AtomicUsize,
}

impl SweepObserver for CancelAfter {
    fn finished(&self, done: usize, _total: usize) {
        self.done.store(done, Ordering::Relaxed);
    }
    fn cancelled(&self) -> bool {
        self.done.load(Ordering::Relaxed) >= self.after
    }
}

#[test]
fn a_cancelled_sweep_stops_and_says_so() {
    let text = shipped();
    let configs = one_at_a_time(&[
        (lever("varus"), &[-4.0, -2.0, 2.0, 4.0]),
        (lever("slope"), &[-2.0, 2.0]),
    ])
    .unwrap();
    let probe = Model::from_str(&text, "tka", Path::new(".")).unwrap();
    let observer = CancelAfter {
        after: 2,
        done: AtomicUsize::new(0),
    };
    let outcomes = Sweep {
        text: &text,
        name: "tka",
        base: Path::new("."),
        configurations: &configs,
        first: FlexionOptions::from_model(&probe, Solver::QuasiStatic),
        standin: None,
        threads: 1,
        releases_pct: &Default::default(),
    }
    .run(&observer);
    let complete = |o: &genu_core::scenario::variations::Outcome| {
        o.flexion.as_ref().is_ok_and(|f| f.error.is_none())
    };
    assert!(outcomes[..2].iter().all(complete));
    for o in &outcomes[2..] {
        let cancelled = match &o.flexion {
            Err(e) => matches!(e, Error::Cancelled { .. }),
            Ok(f) => matches!(f.error, Some(Error::Cancelled { .. })),
        };
        assert!(
            cancelled,
            "{:?}: {:?}",
            o.variation,
            o.flexion.as_ref().err()
        );
    }
    assert_eq!(observer.done.load(Ordering::Relaxed), configs.len());
}
