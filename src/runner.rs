//! The simulation worker: requests go in, results come out, off the UI thread. The newest
//! request wins: a new request cancels the one running (checked between angles) and
//! replaces any waiting one. Every run starts from the model's assembled pose, so results
//! never depend on the order of requests.
//!
//! While a control is being dragged the worker yields three quarters of its time
//! ([`LIVE_DUTY`]): on a software renderer a run competes with the rasterizer for the cores,
//! and every finished run's result costs a frame's drawing. Once the control is let go
//! ([`Runner::settle`])
//! the run in progress goes on at full speed — the same run, so the result is the same bit
//! for bit whatever the pace — and the frame that lets go may wait a little for it
//! ([`Runner::settle_and_wait`]) rather than leave it to the frame after. A run expected to
//! be quick (the recent runs' median compute time within a frame's small budget, as the
//! built-in knee's runs are) is let go at once by the frame that asked for it, which waits for it
//! ([`Runner::wait_if_quick`]) and draws its result itself.

pub use crate::source::Source;
use genu_core::model::{Model, Variation};
use genu_core::record::Record;
use genu_core::scenario::passive_flexion::{run_with, FlexionOptions, Hooks, Solver};
use genu_core::sync::lock;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::mpsc::{channel, Receiver, Sender};
use std::sync::{Arc, Condvar, Mutex};
use std::time::{Duration, Instant};

/// What to simulate.
#[derive(Debug, Clone, PartialEq)]
pub struct Request {
    /// Implant variation.
    pub variation: Variation,
    /// Per-bundle zero-load length change (% of the balanced length), in model order.
    pub release_pct: Vec<(String, f64)>,
}

/// A run's result: its table and what the runner's user prepares from the configured model
/// (the app: the 3D scene), both made off the UI thread.
#[derive(Debug)]
pub struct Run<V> {
    /// The result table.
    pub record: Arc<Record>,
    /// What was prepared from the run's model.
    pub view: Arc<V>,
    /// The solver that produced the table.
    pub solver: Solver,
    /// Why the quasi-static solver did not: its error, when the dynamic one stood in.
    pub fallback: Option<String>,
}

/// Which solver a run is in and the angles it steps through (its progress is the count of
/// angles begun since).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Phase {
    /// The solver.
    pub solver: Solver,
    /// First driver angle (deg).
    pub start_deg: f64,
    /// Driver angle step (deg).
    pub step_deg: f64,
}

/// How far the newest request's run has come.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Progress {
    /// Its phase (`None` before the model is built).
    pub phase: Option<Phase>,
    /// The driver angle being solved (deg), once there is one.
    pub driver_deg: Option<f64>,
    /// Wall-clock time since it started.
    pub elapsed: Duration,
}

impl<V> Clone for Run<V> {
    fn clone(&self) -> Self {
        Run {
            record: self.record.clone(),
            view: self.view.clone(),
            solver: self.solver,
            fallback: self.fallback.clone(),
        }
    }
}

/// A finished run (or its error).
#[derive(Debug, Clone)]
pub struct Outcome<V> {
    /// The request it answers.
    pub request: Request,
    /// The result, or the error message.
    pub result: Result<Run<V>, String>,
    /// Simulation time (ms; wall clock, without the time a live run yielded to the UI).
    pub ms: f64,
    /// Request number.
    pub generation: u64,
}

/// Runs one request synchronously and prepares its view (`prepare`, from the configured
/// model).
///
/// When the quasi-static solver does not converge (corners of the range on the mesh contacts,
/// such as the elastic-foundation law at 2° valgus, 3° anterior slope and a 3 mm thicker
/// insert, where Newton stagnates at 29°: docs/validation.md), or its state becomes non-finite ([`genu_core::Error::is_solver_failure`]),
/// the dynamic solver runs the same flexion instead — it converges there — and the run says so
/// ([`Run::fallback`]); only if both fail is it an error. [`run_with`] does this, for
/// `--solver auto` too.
/// `phase` is told when each solver starts; `cancelled` is asked before each angle.
pub fn simulate_with<V>(
    source: &Source,
    req: &Request,
    cancelled: &dyn Fn() -> bool,
    phase: &dyn Fn(Phase),
    prepare: &dyn Fn(&Model) -> V,
) -> Result<Run<V>, String> {
    let model = configured(source, req)?;
    // one flexion at a time: a helper thread for the mesh contacts where there are two cores
    let threads = std::thread::available_parallelism().map_or(1, |n| n.get());
    let quasi_static = FlexionOptions {
        threads,
        ..FlexionOptions::from_model(&model, Solver::QuasiStatic)
    };
    let dynamic = FlexionOptions {
        threads,
        ..FlexionOptions::from_model(&model, Solver::Dynamic)
    };
    let begin = |opts: &FlexionOptions, _: Option<&genu_core::Error>| {
        phase(Phase {
            solver: opts.solver,
            start_deg: opts.start_deg,
            step_deg: opts.step_deg,
        })
    };
    let hooks = Hooks {
        begin,
        cancelled: |_| cancelled(),
    };
    let flexion = run_with(&model, &quasi_static, Some(&dynamic), &hooks);
    let fallback = flexion.first_failure.as_ref().map(|e| e.to_string());
    let solver = flexion.opts.solver;
    let record = match (flexion.error, &fallback) {
        (None, _) => flexion.record,
        // cancelled, or what no solver can get through (a model without a driven joint): said
        // once
        (Some(e), None) | (Some(e @ genu_core::Error::Cancelled { .. }), Some(_)) => {
            return Err(e.to_string())
        }
        (Some(d), Some(why)) => {
            return Err(format!(
                "{why}; the dynamic solver, tried instead, failed too: {d}"
            ))
        }
    };
    Ok(Run {
        record: Arc::new(record),
        view: Arc::new(prepare(&model)),
        solver,
        fallback,
    })
}

/// The model of a request: its implant variation and soft-tissue releases applied.
fn configured(source: &Source, req: &Request) -> Result<Model, String> {
    let mut model = source.model(&req.variation).map_err(|e| e.to_string())?;
    for (bundle, pct) in &req.release_pct {
        if let Some(i) = model.system.force_index(bundle) {
            if let Some(l0) = model.system.forces[i].zero_load_length() {
                model.system.forces[i].set_zero_load_length(l0 * (1.0 + pct / 100.0));
            }
        }
    }
    Ok(model)
}

/// A run's progress as the worker keeps it.
#[derive(Debug, Clone, Copy)]
struct Running {
    generation: u64,
    /// Compute time so far (µs; without the pauses).
    busy_us: u64,
    phase: Option<Phase>,
    /// Angles begun in this phase.
    begun: u32,
    started: Instant,
}

impl Running {
    fn new(generation: u64, started: Instant) -> Running {
        Running {
            generation,
            busy_us: 0,
            phase: None,
            begun: 0,
            started,
        }
    }
}

/// The compute times (µs) of the last few finished runs. A run's time is judged by their
/// median, not by the last one alone: beside a software rasterizer an occasional run takes
/// several times as long as the others, and judged alone it would send the next run to the
/// live pace.
#[derive(Debug, Default)]
struct RunTimes {
    recent: std::collections::VecDeque<u64>,
}

impl RunTimes {
    /// How many runs the median is over.
    const KEPT: usize = 5;

    fn push(&mut self, busy_us: u64) {
        if self.recent.len() == Self::KEPT {
            self.recent.pop_front();
        }
        self.recent.push_back(busy_us);
    }

    /// The median of the kept runs (the lower middle of an even count), once there is one.
    fn typical(&self) -> Option<u64> {
        let mut v: Vec<u64> = self.recent.iter().copied().collect();
        v.sort_unstable();
        v.get(v.len().saturating_sub(1) / 2).copied()
    }
}

struct Shared {
    pending: crate::mailbox::Latest<(u64, Request)>,
    generation: AtomicU64,
    /// The newest request's control has been let go: run at full speed.
    settled: AtomicBool,
    /// Wakes a live run's pause when its request settles or a newer one comes.
    pause: (Mutex<()>, Condvar),
    /// The running (or last finished) request's progress.
    progress: Mutex<Running>,
    /// The last finished runs' compute times.
    run_times: Mutex<RunTimes>,
}

/// While a control is dragged, the worker computes this share of the time (between angles it
/// pauses three times as long as it computed): the curves follow the hand, and drawing the
/// finished runs' results does not slow the frames (the share was chosen by measurement,
/// docs/history/performance-2026-12.md).
pub const LIVE_DUTY: f64 = 0.25;

/// The worker thread and its channels; `V` is what each run prepares from its model.
pub struct Runner<V> {
    shared: Arc<Shared>,
    results: Receiver<Outcome<V>>,
}

impl<V: Send + Sync + 'static> Runner<V> {
    /// Starts the worker; `prepare` makes each run's view from its configured model, and
    /// `repaint` is called when a result is ready.
    pub fn spawn(
        source: Arc<Source>,
        prepare: impl Fn(&Model) -> V + Send + 'static,
        repaint: impl Fn() + Send + 'static,
    ) -> Runner<V> {
        let shared = Arc::new(Shared {
            pending: Default::default(),
            generation: AtomicU64::new(0),
            settled: AtomicBool::new(true),
            pause: (Mutex::new(()), Condvar::new()),
            progress: Mutex::new(Running::new(0, Instant::now())),
            run_times: Mutex::new(RunTimes::default()),
        });
        let (tx, rx): (Sender<Outcome<V>>, Receiver<Outcome<V>>) = channel();
        let s = shared.clone();
        std::thread::Builder::new()
            .name("genu-simulation".into())
            .spawn(move || loop {
                let (generation, req) = s.pending.take();
                let t = Instant::now();
                // asked between angles: a stale run stops; a live one yields its share
                let since = std::cell::Cell::new(Instant::now());
                let yielded = std::cell::Cell::new(std::time::Duration::ZERO);
                *lock(&s.progress) = Running::new(generation, t);
                let phase = |p: Phase| {
                    let mut g = lock(&s.progress);
                    g.phase = Some(p);
                    g.begun = 0;
                };
                let cancelled = || {
                    let busy_us = t.elapsed().saturating_sub(yielded.get()).as_micros() as u64;
                    {
                        let mut g = lock(&s.progress);
                        g.busy_us = busy_us;
                        g.begun += 1;
                    }
                    if !s.settled.load(Ordering::Relaxed) {
                        let busy = since.get().elapsed();
                        let pause = Instant::now();
                        let (pause_lock, cv) = &s.pause;
                        let guard = lock(pause_lock);
                        // ends early when the control is let go or a newer request comes
                        let _ = cv.wait_timeout_while(
                            guard,
                            busy.mul_f64((1.0 - LIVE_DUTY) / LIVE_DUTY),
                            |_| {
                                !s.settled.load(Ordering::Relaxed)
                                    && s.generation.load(Ordering::Relaxed) == generation
                            },
                        );
                        yielded.set(yielded.get() + pause.elapsed());
                        since.set(Instant::now());
                    }
                    s.generation.load(Ordering::Relaxed) != generation
                };
                let result = simulate_with(&source, &req, &cancelled, &phase, &prepare);
                // stale by now: dropped (no pause: the run is over)
                if s.generation.load(Ordering::Relaxed) != generation {
                    continue;
                }
                // the run's own time, without the time it yielded
                let busy = t.elapsed().saturating_sub(yielded.get());
                lock(&s.run_times).push(busy.as_micros() as u64);
                let outcome = Outcome {
                    request: req,
                    result,
                    ms: busy.as_secs_f64() * 1e3,
                    generation,
                };
                if tx.send(outcome).is_err() {
                    break;
                }
                repaint();
            })
            .expect("cannot start the simulation thread");
        Runner {
            shared,
            results: rx,
        }
    }

    /// Asks for a run; cancels the one running and replaces any waiting one. `settled`: its
    /// control is no longer moving (else the run yields time to the UI until [`Runner::settle`]).
    pub fn request(&self, req: Request, settled: bool) -> u64 {
        self.shared.settled.store(settled, Ordering::Relaxed);
        let generation = self.shared.generation.fetch_add(1, Ordering::Relaxed) + 1;
        // a paused stale run ends now
        self.wake_pause();
        self.shared.pending.post((generation, req));
        generation
    }

    /// The newest request's control has been let go: its run goes on at full speed.
    pub fn settle(&self) {
        self.shared.settled.store(true, Ordering::Relaxed);
        self.wake_pause();
    }

    /// As [`Runner::settle`], then, if the run, now at full speed, is expected to finish within
    /// `budget` (from its progress and the recent runs' median pace), waits for the newest request's
    /// result until it comes or the budget is spent. For the frame that lets a control go: its
    /// result can be drawn at once instead of a frame later.
    pub fn settle_and_wait(&self, budget: Duration) -> Option<Outcome<V>> {
        self.settle();
        let generation = self.generation();
        let Running {
            generation: g,
            busy_us,
            ..
        } = *lock(&self.shared.progress);
        // no run finished yet: no pace to go by
        let Some(total_us) = lock(&self.shared.run_times).typical() else {
            return self.poll();
        };
        // the compute still to do if this run takes as long as the recent ones (by time, not by
        // angles: the model build before the first angle is a good part) decides whether to wait
        // at all; then the whole budget: neighbouring values' runs differ by milliseconds, and
        // the worker shares the cores with the rasterizer finishing the last frame (a deadline
        // of a small multiple of the estimate missed many releases)
        let busy_us = if g == generation { busy_us } else { 0 };
        let left = Duration::from_micros(total_us.saturating_sub(busy_us));
        if left > budget {
            return self.poll();
        }
        let deadline = Instant::now() + budget;
        let mut last = None;
        loop {
            let now = Instant::now();
            let Some(wait) = deadline
                .checked_duration_since(now)
                .filter(|d| !d.is_zero())
            else {
                break;
            };
            match self.results.recv_timeout(wait) {
                Ok(o) => {
                    let newest = o.generation == generation;
                    last = Some(o);
                    if newest {
                        break;
                    }
                }
                Err(_) => break,
            }
        }
        // and whatever else arrived
        while let Ok(o) = self.results.try_recv() {
            last = Some(o);
        }
        last
    }

    /// For the frame that changes a control: if the newest request's run is expected to take
    /// no longer than `budget` (the recent runs' median compute time), lets it go at full speed and
    /// waits for it ([`Runner::settle_and_wait`]), so that this frame draws its result; a
    /// longer run (the dynamic solver standing in) keeps the live pace, and this only polls.
    pub fn wait_if_quick(&self, budget: Duration) -> Option<Outcome<V>> {
        let typical = lock(&self.shared.run_times).typical();
        match typical {
            Some(total_us) if Duration::from_micros(total_us) <= budget => {
                self.settle_and_wait(budget)
            }
            _ => self.poll(),
        }
    }

    fn wake_pause(&self) {
        // under the pause's lock: a run about to wait sees the flag or gets the notification
        let _guard = lock(&self.shared.pause.0);
        self.shared.pause.1.notify_all();
    }

    /// The newest finished result, if any arrived.
    pub fn poll(&self) -> Option<Outcome<V>> {
        let mut last = None;
        while let Ok(o) = self.results.try_recv() {
            last = Some(o);
        }
        last
    }

    /// How far the newest request's run has come, if it is running.
    pub fn progress(&self) -> Option<Progress> {
        let Running {
            generation: g,
            phase,
            begun,
            started,
            ..
        } = *lock(&self.shared.progress);
        (g == self.generation()).then(|| Progress {
            phase,
            driver_deg: phase
                .filter(|_| begun > 0)
                .map(|p| p.start_deg + f64::from(begun - 1) * p.step_deg),
            elapsed: started.elapsed(),
        })
    }

    /// The number of the newest request.
    pub fn generation(&self) -> u64 {
        self.shared.generation.load(Ordering::Relaxed)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A request's table, run at once (quasi-static; the dynamic solver where it fails).
    fn simulate(source: &Source, req: &Request) -> Arc<Record> {
        simulate_with(source, req, &|| false, &|_| {}, &|_| ())
            .expect("the run failed")
            .record
    }

    /// One slow run among quick ones does not make the next look slow; a slow stretch does.
    #[test]
    fn a_run_is_judged_by_the_recent_runs_median() {
        let mut t = RunTimes::default();
        assert_eq!(t.typical(), None);
        t.push(3000);
        assert_eq!(t.typical(), Some(3000));
        for us in [2800, 9500, 3100, 2900] {
            t.push(us);
        }
        assert_eq!(t.typical(), Some(3000));
        // only the last five count: three slow runs in a row are the median
        for us in [9000, 9200, 9100] {
            t.push(us);
        }
        assert_eq!(t.typical(), Some(9000));
        // an even count takes the lower middle
        let mut e = RunTimes::default();
        for us in [4000, 1000, 3000, 2000] {
            e.push(us);
        }
        assert_eq!(e.typical(), Some(2000));
    }

    /// A live request overtaken by a newer one, which is then let go: the answer is the newest
    /// request's, bit for bit the result of running it at once, whatever the pauses.
    #[test]
    fn a_live_run_let_go_answers_as_a_run_at_full_speed() {
        let text = Arc::new(Source::builtin());
        let (tx, rx) = channel();
        let tx = Mutex::new(tx);
        let runner = Runner::spawn(
            text.clone(),
            |_| (),
            move || {
                let _ = tx.lock().unwrap().send(());
            },
        );
        let req = |varus_deg: f64| Request {
            variation: Variation {
                varus_deg,
                ..Default::default()
            },
            release_pct: Vec::new(),
        };
        runner.request(req(1.0), false);
        let newest = runner.request(req(2.0), false);
        std::thread::sleep(std::time::Duration::from_millis(5));
        runner.settle();
        let outcome = loop {
            rx.recv_timeout(std::time::Duration::from_secs(120))
                .expect("no result within 2 min");
            if let Some(o) = runner.poll().filter(|o| o.generation == newest) {
                break o;
            }
        };
        assert_eq!(outcome.request, req(2.0));
        assert!(
            outcome.ms.is_finite() && outcome.ms > 0.0,
            "{} ms",
            outcome.ms
        );
        let live = outcome.result.expect("the run failed").record;
        let direct = simulate(&text, &req(2.0));
        assert_eq!(live.columns, direct.columns);
        assert_eq!(bits(&live), bits(&direct));
    }

    /// The answer to request `newest`, from `first` (what a wait returned, if anything) or
    /// else polled for (two minutes at most); an earlier request's answer is skipped, never
    /// taken for it.
    fn answer_to(runner: &Runner<()>, first: Option<Outcome<()>>, newest: u64) -> Outcome<()> {
        let deadline = Instant::now() + Duration::from_secs(120);
        let mut got = first;
        loop {
            if let Some(o) = got.take() {
                if o.generation == newest {
                    return o;
                }
                assert!(
                    o.generation < newest,
                    "an answer from the future: {} > {newest}",
                    o.generation
                );
            }
            assert!(Instant::now() < deadline, "no result within 2 min");
            std::thread::sleep(Duration::from_millis(2));
            got = runner.poll();
        }
    }

    /// A table's values, bit for bit.
    fn bits(r: &Record) -> Vec<Vec<Option<u64>>> {
        r.rows
            .iter()
            .map(|row| row.iter().map(|x| x.map(f64::to_bits)).collect())
            .collect()
    }

    /// Letting go of a live run and waiting for it: what the wait returns (if the run was done
    /// in time) or what comes after answers the newest request, the same as a direct run, bit
    /// for bit; an earlier request's answer is never taken for it.
    #[test]
    fn letting_go_waits_for_the_newest_run() {
        let text = Arc::new(Source::builtin());
        let runner = Runner::spawn(text.clone(), |_| (), || {});
        let req = |varus_deg: f64| Request {
            variation: Variation {
                varus_deg,
                ..Default::default()
            },
            release_pct: Vec::new(),
        };
        // the first run sets the pace the wait estimates from
        let g0 = runner.request(req(0.0), false);
        let first = runner.settle_and_wait(Duration::from_millis(50));
        answer_to(&runner, first, g0);
        runner.request(req(1.0), false);
        let newest = runner.request(req(3.0), false);
        let waited = runner.settle_and_wait(Duration::from_secs(5));
        let outcome = answer_to(&runner, waited, newest);
        assert_eq!(outcome.request, req(3.0));
        let live = outcome.result.expect("the run failed").record;
        let direct = simulate(&text, &req(3.0));
        assert_eq!(bits(&live), bits(&direct));
    }

    /// A finished run's progress is its last angle in the solver that produced it: the
    /// quasi-static one for the balanced knee; the dynamic one where the quasi-static solver
    /// stalls (coarse condyles under the Hertz law at 6° anterior slope: at 108°) and it stood
    /// in.
    #[test]
    fn progress_names_the_solver_and_the_angle() {
        let text = Arc::new(Source::builtin());
        let runner = Runner::spawn(text, |_| (), || {});
        let wait = |g: u64| answer_to(&runner, None, g);
        let g = runner.request(
            Request {
                variation: Variation::default(),
                release_pct: Vec::new(),
            },
            true,
        );
        wait(g);
        let p = runner.progress().expect("the newest run's progress");
        assert_eq!(
            p.phase.map(|ph| (ph.solver, ph.start_deg, ph.step_deg)),
            Some((Solver::QuasiStatic, 5.0, 1.0))
        );
        assert_eq!(p.driver_deg, Some(110.0));
        // a model that stalls: coarse condyles under the Hertz law, 6° anterior slope, at 108°
        let dir = std::env::temp_dir().join(format!("genu-runner-stall-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = genu_core::model::variants::write_coarse_hertz(&dir).unwrap();
        let source = Source::from_file(&path).unwrap();
        let runner = Runner::spawn(Arc::new(source), |_| (), || {});
        let wait = |g: u64| answer_to(&runner, None, g);
        let ([varus_deg, slope_deg, thickness_mm], _) =
            genu_core::model::variants::COARSE_HERTZ_STALL;
        let stall = Variation {
            varus_deg,
            slope_deg,
            thickness_mm,
            ..Default::default()
        };
        let g = runner.request(
            Request {
                variation: stall,
                release_pct: Vec::new(),
            },
            true,
        );
        wait(g);
        let p = runner.progress().unwrap();
        assert_eq!(p.phase.map(|ph| ph.solver), Some(Solver::Dynamic));
        assert_eq!(p.driver_deg, Some(110.0));
        drop(runner);
        let _ = std::fs::remove_dir_all(&dir);
    }
}
