//! The planning worker: what the app's planning tab shows — the current plan's gaps, the
//! proposed plan (auto-balance from the current one) and its gaps, the Monte Carlo bands and
//! the tornado — computed off the UI thread in that order, each stage delivered as it
//! finishes. The newest request wins: a new request cancels the one running (between stages,
//! and between the Monte Carlo's samples) and replaces any waiting one.

use crate::source::Source;
use genu_core::planning::balance::{balance, Free, Problem, Proposal, Settings};
use genu_core::planning::bands::{self, Bands, Spreads};
use genu_core::planning::objective::Weights;
use genu_core::planning::sensitivity::{tornado, Tornado};
use genu_core::planning::Configuration;
use genu_core::scenario::gaps::{self, Gaps};
use genu_core::sync::lock;
use std::sync::atomic::{AtomicU64, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};

/// What to plan.
#[derive(Debug, Clone, PartialEq)]
pub struct PlanRequest {
    /// The current plan.
    pub configuration: Configuration,
    /// The levers auto-balance may move.
    pub free: Vec<Free>,
    /// The objective.
    pub weights: Weights,
    /// The Monte Carlo's spreads, size and seed.
    pub spreads: Spreads,
}

/// A planning result, filled stage by stage.
#[derive(Debug, Clone, Default)]
pub struct Planned {
    /// The request number it answers.
    pub generation: u64,
    /// The current plan's gaps under the objective's distraction.
    pub gaps: Option<Result<Gaps, String>>,
    /// The proposal (and the current plan's evaluation in it).
    pub proposal: Option<Result<Proposal, String>>,
    /// The proposed plan's gaps.
    pub proposed_gaps: Option<Result<Gaps, String>>,
    /// The current plan's bands.
    pub bands: Option<Result<Bands, String>>,
    /// The current plan's tornado.
    pub tornado: Option<Result<Tornado, String>>,
}

impl Planned {
    /// Whether every stage has finished.
    pub fn complete(&self) -> bool {
        self.gaps.is_some()
            && self.proposal.is_some()
            && self.proposed_gaps.is_some()
            && self.bands.is_some()
            && self.tornado.is_some()
    }
}

/// Runs `req`'s stages on `source`, telling `stage` after each; `cancelled` is asked between
/// stages and between samples. Returns what finished.
pub fn plan(
    source: &Source,
    req: &PlanRequest,
    threads: usize,
    cancelled: &(dyn Fn() -> bool + Sync),
    stage: &dyn Fn(&Planned),
    samples_done: &(dyn Fn(usize) + Sync),
) -> Planned {
    let mut out = Planned::default();
    let c = &req.configuration;
    let build = |c: &Configuration| c.build(&source.text, &source.name, &source.base);
    out.gaps =
        Some(gaps::run(&|| build(c), req.weights.gap_distraction_n).map_err(|e| e.to_string()));
    stage(&out);
    if cancelled() {
        return out;
    }
    let problem = Problem {
        text: &source.text,
        name: &source.name,
        base: &source.base,
        start: c,
    };
    let proposal = if req.free.is_empty() {
        Err("no lever is free to move".to_string())
    } else {
        balance(
            &problem,
            &Settings {
                free: &req.free,
                weights: req.weights,
                max_evaluations: 400,
            },
        )
        .map_err(|e| e.to_string())
    };
    out.proposed_gaps = Some(match &proposal {
        Ok(p) => gaps::run(
            &|| build(&p.proposed.configuration),
            req.weights.gap_distraction_n,
        )
        .map_err(|e| e.to_string()),
        Err(e) => Err(e.clone()),
    });
    out.proposal = Some(proposal);
    stage(&out);
    if cancelled() {
        return out;
    }
    struct P<'a>(&'a (dyn Fn() -> bool + Sync), &'a (dyn Fn(usize) + Sync));
    impl bands::Progress for P<'_> {
        fn finished(&self, done: usize, _total: usize) {
            (self.1)(done)
        }
        fn cancelled(&self) -> bool {
            (self.0)()
        }
    }
    out.bands = Some(
        bands::run(
            &source.text,
            &source.name,
            &source.base,
            c,
            &req.spreads,
            threads,
            &P(cancelled, samples_done),
        )
        .map_err(|e| e.to_string()),
    );
    stage(&out);
    if cancelled() {
        return out;
    }
    out.tornado = Some(
        tornado(
            &source.text,
            &source.name,
            &source.base,
            c,
            &req.spreads,
            threads,
        )
        .map_err(|e| e.to_string()),
    );
    stage(&out);
    out
}

/// The worker thread and what it shares with the UI.
pub struct Planner {
    shared: Arc<Shared>,
}

struct Shared {
    /// The newest request and its number (taken by the worker).
    pending: crate::mailbox::Latest<(u64, PlanRequest)>,
    /// The newest request's number: a run of an older one stops.
    latest: AtomicU64,
    /// The newest result (possibly partial).
    result: Mutex<Planned>,
    /// Samples finished in the running Monte Carlo.
    samples: AtomicUsize,
}

impl Planner {
    /// Starts the worker on `source`; `repaint` is called when a stage finishes.
    pub fn spawn(source: Arc<Source>, repaint: impl Fn() + Send + 'static) -> Planner {
        let shared = Arc::new(Shared {
            pending: Default::default(),
            latest: AtomicU64::new(0),
            result: Mutex::new(Planned::default()),
            samples: AtomicUsize::new(0),
        });
        let s = shared.clone();
        std::thread::Builder::new()
            .name("genu-planner".into())
            .spawn(move || loop {
                let (generation, req) = s.pending.take();
                s.samples.store(0, Ordering::Relaxed);
                let threads = std::thread::available_parallelism().map_or(1, |n| n.get());
                let cancelled = || s.latest.load(Ordering::Relaxed) != generation;
                let stage = |p: &Planned| {
                    if !cancelled() {
                        let mut r = lock(&s.result);
                        *r = Planned {
                            generation,
                            ..p.clone()
                        };
                        drop(r);
                        repaint();
                    }
                };
                plan(&source, &req, threads, &cancelled, &stage, &|d| {
                    s.samples.store(d, Ordering::Relaxed)
                });
            })
            .expect("the planning thread starts");
        Planner { shared }
    }

    /// Asks for `req` (request number `generation`, increasing); the run in progress stops.
    pub fn request(&self, generation: u64, req: PlanRequest) {
        self.shared.latest.store(generation, Ordering::Relaxed);
        self.shared.pending.post((generation, req));
    }

    /// The newest result so far (possibly partial, possibly of an older request).
    pub fn result(&self) -> Planned {
        lock(&self.shared.result).clone()
    }

    /// Samples finished in the running Monte Carlo.
    pub fn samples_done(&self) -> usize {
        self.shared.samples.load(Ordering::Relaxed)
    }
}
