//! A measurement aid for the real window: with `GENU_UI_BENCH=<cycles>` in the environment,
//! the app drags the varus/valgus control itself, as a user's hand would (a new value each
//! frame for 1.5 s, sweeping ±4°), then lets go and waits for the result of the last value;
//! after the given number of such cycles it prints the frame intervals while dragging and the
//! latency to the frame that draws the last value's result (taken when that frame has its
//! result, after any wait for it, before the plots are built) — from the frame that set the
//! value (when it sent the request; 0 … the wait if that frame draws the result itself), and
//! from the start of the next frame, the one letting go — and closes the window. After
//! letting go it asks for no frames of its own: as with a real hand off the mouse, the next
//! frame is the one the finished run asks for.

use std::time::Instant;

/// How long each drag lasts (s).
const DRAG_S: f64 = 1.5;

/// The benchmark's state.
pub struct UiBench {
    cycles: usize,
    started: Instant,
    last_frame: Option<Instant>,
    drag_started: Instant,
    /// The frame letting go (its start).
    released: Option<Instant>,
    /// The current frame's start.
    frame_start: Instant,
    /// The frame that set the last value.
    last_set: Option<Instant>,
    frame_ms: Vec<f64>,
    /// From the frame setting the last value to the frame drawing its result.
    latency_ms: Vec<f64>,
    /// From the frame letting go to the frame drawing the result.
    after_release_ms: Vec<f64>,
    /// When the frame that set the last value had its result itself: the time from setting
    /// it to having it (ms).
    own_frame_ms: Option<f64>,
}

impl UiBench {
    /// From `GENU_UI_BENCH`, if set to a number of cycles.
    pub fn from_env() -> Option<UiBench> {
        let cycles: usize = std::env::var("GENU_UI_BENCH").ok()?.parse().ok()?;
        let now = Instant::now();
        Some(UiBench {
            cycles: cycles.max(1),
            started: now,
            last_frame: None,
            drag_started: now,
            released: None,
            frame_start: now,
            last_set: None,
            frame_ms: Vec::new(),
            latency_ms: Vec::new(),
            after_release_ms: Vec::new(),
            own_frame_ms: None,
        })
    }

    /// Marks the start of a frame (before anything in it may wait).
    pub fn begin_frame(&mut self) {
        self.frame_start = Instant::now();
    }

    /// Whether this frame still drags (as [`UiBench::frame`] will decide, give or take the
    /// time between the two calls).
    pub fn drags(&self) -> bool {
        self.released.is_none() && self.drag_started.elapsed().as_secs_f64() <= DRAG_S
    }

    /// In a frame that set a value ([`UiBench::frame`] returned it), after it asked for the
    /// value's run and waited for it: whether it has the result to draw.
    pub fn set_value_shown(&mut self, shown: bool) {
        self.own_frame_ms = match (shown, self.last_set) {
            (true, Some(t)) => Some(t.elapsed().as_secs_f64() * 1e3),
            _ => None,
        };
    }

    /// One frame: returns the varus value to set while dragging, `None` otherwise. `shown` is
    /// whether the result on screen answers the last request.
    pub fn frame(&mut self, ctx: &egui::Context, shown: bool) -> Option<f64> {
        let now = Instant::now();
        if self.released.is_none() {
            ctx.request_repaint();
            if let Some(l) = self.last_frame {
                self.frame_ms.push((now - l).as_secs_f64() * 1e3);
            }
            self.last_frame = Some(now);
            let t = (now - self.drag_started).as_secs_f64();
            if t <= DRAG_S {
                self.last_set = Some(now);
                return Some(((4.0 * (t * 2.0).sin()) * 10.0).round() / 10.0);
            }
            // the last value was set in the previous frame; this one lets go (from its start,
            // before it may have waited for the result)
            self.released = Some(self.frame_start.min(now));
        }
        match self.released {
            None => None,
            Some(r) => {
                if shown {
                    // the frame that set the last value drew its result itself, or this one does
                    match self.own_frame_ms.take() {
                        Some(own) => {
                            self.latency_ms.push(own);
                            self.after_release_ms.push(0.0);
                        }
                        None => {
                            self.latency_ms
                                .push((now - self.last_set.unwrap_or(r)).as_secs_f64() * 1e3);
                            self.after_release_ms.push((now - r).as_secs_f64() * 1e3);
                        }
                    }
                    if self.latency_ms.len() >= self.cycles {
                        self.report();
                        ctx.send_viewport_cmd(egui::ViewportCommand::Close);
                    }
                    self.released = None;
                    self.last_frame = None;
                    self.last_set = None;
                    self.drag_started = now;
                    ctx.request_repaint();
                }
                None
            }
        }
    }

    fn report(&self) {
        let q = |v: &[f64], p: f64| {
            let mut s = v.to_vec();
            s.sort_by(f64::total_cmp);
            s.get(((s.len() as f64 - 1.0) * p).round() as usize)
                .copied()
                .unwrap_or(f64::NAN)
        };
        let (m, p95) = (q(&self.frame_ms, 0.5), q(&self.frame_ms, 0.95));
        eprintln!(
            "genu UI bench: {} frames while dragging, frame interval median {m:.1} ms ({:.0} fps), 95th percentile {p95:.1} ms; \
             result from the last change: median {:.0} ms, max {:.0} ms, {} over 50 ms (from letting go: median {:.0} ms, max {:.0} ms) over {} drags ({:.1} s)",
            self.frame_ms.len(),
            1e3 / m,
            q(&self.latency_ms, 0.5),
            q(&self.latency_ms, 1.0),
            self.latency_ms.iter().filter(|&&l| l > 50.0).count(),
            q(&self.after_release_ms, 0.5),
            q(&self.after_release_ms, 1.0),
            self.latency_ms.len(),
            self.started.elapsed().as_secs_f64()
        );
    }
}

/// The window's orbit measurement: with `GENU_UI_BENCH_ORBIT=<frames>` in the environment
/// the app turns the 3D view by 4 points' drag each frame, as a hand orbiting it would (every
/// frame redraws the view), for that many frames; then prints the frame intervals and closes
/// the window.
pub struct OrbitBench {
    frames: usize,
    done: bool,
    last: Option<Instant>,
    frame_ms: Vec<f64>,
}

impl OrbitBench {
    /// From `GENU_UI_BENCH_ORBIT`, if set to a number of frames.
    pub fn from_env() -> Option<OrbitBench> {
        let frames: usize = std::env::var("GENU_UI_BENCH_ORBIT").ok()?.parse().ok()?;
        Some(OrbitBench {
            frames: frames.clamp(2, 100_000),
            done: false,
            last: None,
            frame_ms: Vec::new(),
        })
    }

    /// One frame: whether to orbit in it (false once done, after the report).
    pub fn frame(&mut self, ctx: &egui::Context) -> bool {
        if self.done {
            return false;
        }
        let now = Instant::now();
        if let Some(l) = self.last {
            self.frame_ms.push((now - l).as_secs_f64() * 1e3);
        }
        self.last = Some(now);
        if self.frame_ms.len() + 1 >= self.frames {
            let mut s = self.frame_ms.clone();
            s.sort_by(f64::total_cmp);
            let q = |p: f64| s[((s.len() as f64 - 1.0) * p).round() as usize];
            eprintln!(
                "genu UI orbit bench: {} frames while orbiting, frame interval median {:.1} ms ({:.0} fps), 95th percentile {:.1} ms",
                s.len(),
                q(0.5),
                1e3 / q(0.5),
                q(0.95)
            );
            ctx.send_viewport_cmd(egui::ViewportCommand::Close);
            self.done = true;
            return false;
        }
        ctx.request_repaint();
        true
    }
}
