//! The assembly of an implant variation: the tray and inserts lowered onto the femoral
//! component until the nearest contact just touches.

use super::Model;
use crate::force::EvalContext;
use crate::mech::{EvalOptions, Workspace};

impl Model {
    /// Moves the body carrying the sampled contact surfaces along the tray normal until the
    /// closest sample just touches (zero penetration, zero gap): the assembly for any implant
    /// variation. A no-op without an `[implant]` section.
    pub fn touch_down(&mut self) {
        let Some(n) = self.tray_normal else { return };
        let Some(body) = self
            .parts
            .iter()
            .find(|p| p.name == self.implant_tray)
            .map(|p| p.body)
        else {
            return;
        };
        // start clear of the target: an insert made thicker (or tilted) may begin millimetres
        // deep, where a thin femoral shell's inner surface would answer the distance query
        self.assembly[body].world_from_body.p -= n * 5e-3;
        // the touch-down's own warm starts, dropped with it
        let mut workspace = Workspace::new(&self.system);
        // the clearance c(s) as the tibia moves proximally by s: c' ≈ −1 (normals ≈ the tray
        // normal); steps of −c/c', with c' from the last two iterates once there are two (a
        // secant: superlinear, where the plain step closed only a few % of the remainder per
        // iteration for surfaces meeting the tray normal at an angle)
        let mut last: Option<(f64, f64)> = None;
        let mut s = 0.0;
        // the contacts, nearest (at the last iterate) first: each one after it is measured only
        // as far as it could be nearer
        let mut order: Vec<(f64, usize)> =
            (0..self.system.forces.len()).map(|i| (0.0, i)).collect();
        for _ in 0..12 {
            let ctx = EvalContext::new(&self.system.bodies, &self.assembly, EvalOptions::DYNAMIC);
            let mut clear = f64::INFINITY;
            for (c, i) in order.iter_mut() {
                let scratch = workspace.scratch(*i);
                if let Some(d) = self.system.forces[*i].clearance(&ctx, scratch, clear) {
                    *c = d;
                    clear = clear.min(d);
                }
            }
            order.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
            if !clear.is_finite() || clear.abs() < 1e-10 {
                break;
            }
            let slope = match last {
                Some((s0, c0)) if s != s0 => ((clear - c0) / (s - s0)).clamp(-1.5, -0.5),
                _ => -1.0,
            };
            last = Some((s, clear));
            let step = -clear / slope;
            s += step;
            self.assembly[body].world_from_body.p += n * step;
        }
    }
}
