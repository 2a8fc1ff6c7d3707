//! Bushing: six-component linear spring–damper between frame 1 on body A and frame 2 on
//! body B (thesis §2.2):
//!
//! ```text
//!     Δx = (R₁ᵀ (o₂ − o₁),  log(R₁ᵀ R₂))          translation and rotation vector, frame-1 axes
//!     Δv = (R₁ᵀ (v₂ − v₁),  R₁ᵀ (ω_B − ω_A))
//!     (f, m) on B = R₁ (−K Δx − C Δv)               K, C diagonal 6×6;  −(f, m) on A
//! ```
//!
//! The force acts at o₂ on both bodies, so the pair carries no spurious moment. Units: K in
//! N/m and N·m/rad, C in N·s/m and N·m·s/rad. The passive-flexion motion agent is a bushing
//! with only K_x, C_x non-zero; the canine meniscus (Li et al. 1999) one with only the AP and
//! ML stiffnesses. Potential: `½ Δx_tᵀ K_t Δx_t + ½ Δx_rᵀ K_r Δx_r`.

use super::{Attachment, Category, EvalContext, ForceElement};
use crate::math::{left_jacobian_inverse, log_so3, skew, Mat3, Vec3};
use crate::mech::Loads;

/// A bushing.
#[derive(Debug, Clone)]
pub struct Bushing {
    /// Name.
    pub name: String,
    /// Frame 1: origin on body A.
    pub frame1: Attachment,
    /// Frame 1 axes in body A (rotation A-from-frame).
    pub axes1: Mat3,
    /// Frame 2: origin on body B.
    pub frame2: Attachment,
    /// Frame 2 axes in body B.
    pub axes2: Mat3,
    /// Translational stiffness (N/m), frame-1 axes.
    pub k_t: Vec3,
    /// Rotational stiffness (N·m/rad).
    pub k_r: Vec3,
    /// Translational damping (N·s/m).
    pub c_t: Vec3,
    /// Rotational damping (N·m·s/rad).
    pub c_r: Vec3,
}

impl ForceElement for Bushing {
    fn name(&self) -> &str {
        &self.name
    }
    fn category(&self) -> Category {
        Category::Bushing
    }
    fn outputs(&self) -> Vec<&'static str> {
        vec!["fx_N", "fy_N", "fz_N", "dx_mm"]
    }
    fn eval(
        &self,
        ctx: &EvalContext,
        _scratch: &mut crate::mech::Scratch,
        loads: &mut Loads,
        out: &mut [f64],
    ) {
        let (ba, bb) = (self.frame1.body, self.frame2.body);
        let (sa, sb) = (&ctx.states[ba], &ctx.states[bb]);
        let (da, db) = (ctx.bodies[ba].dof, ctx.bodies[bb].dof);
        let (o1, r1, _, v1) = ctx.point(&self.frame1);
        let (o2, r2, _, v2) = ctx.point(&self.frame2);
        let rot1 = sa.world_from_body.r * self.axes1;
        let rot2 = sb.world_from_body.r * self.axes2;
        let d = o2 - o1;
        let dx_t = rot1.transpose() * d;
        let phi = log_so3(&(rot1.transpose() * rot2));
        let dv_t = rot1.transpose() * (v2 - v1);
        let dw = rot1.transpose() * (sb.w - sa.w);
        let (c_t, c_r) = if ctx.damping {
            (self.c_t, self.c_r)
        } else {
            (Vec3::zeros(), Vec3::zeros())
        };
        let f_local = -self.k_t.component_mul(&dx_t) - c_t.component_mul(&dv_t);
        let m_local = -self.k_r.component_mul(&phi) - c_r.component_mul(&dw);
        let f = rot1 * f_local;
        let m = rot1 * m_local;
        loads.energy += 0.5
            * (dx_t.dot(&self.k_t.component_mul(&dx_t)) + phi.dot(&self.k_r.component_mul(&phi)));
        out[0] = f_local.x;
        out[1] = f_local.y;
        out[2] = f_local.z;
        out[3] = dx_t.x * 1e3;
        // on B: f at o2 and m; on A: −f at o2 (lever s = o2 − p_A) and −m
        let s = o2 - sa.world_from_body.p;
        loads.force_at(db, &r2, &f);
        loads.torque(db, &m);
        loads.wrench(da, &(-f), &(s.cross(&(-f)) - m));
        if !loads.want_jacobian {
            return;
        }
        let kw = rot1 * Mat3::from_diagonal(&self.k_t) * rot1.transpose();
        let cw = rot1 * Mat3::from_diagonal(&c_t) * rot1.transpose();
        // ∂f: wrt o2 (material point of B) −K_w, wrt o1 (material point of A) +K_w,
        // plus frame-1 rotation: ∂f/∂θ_A = −[f]× − K_w [d]×
        loads.stiffness_pp(db, &r2, db, &r2, &(-kw));
        loads.stiffness_pp(db, &r2, da, &r1, &kw);
        loads.stiffness_prot(db, &r2, da, &(-skew(&f) - kw * skew(&d)));
        // A receives −f at o2, but o2 is a point of B: its lever s moves with B and A.
        // Q_A = (−f, s × (−f)): ∂ = [I; [s]×](−∂f) + [0; [f]× ∂s], ∂s = δo2 − δp_A.
        let neg = |m: &Mat3| -m;
        // −∂f/∂x_o2 = K_w (o2 moves with B, lever r2 on B's side), applied through lever s on A
        mixed_block(loads, da, &s, db, &r2, &kw);
        mixed_block(loads, da, &s, da, &r1, &neg(&kw));
        loads.stiffness_prot(da, &s, da, &(skew(&f) + kw * skew(&d)));
        // [f]× ∂s: ∂s/∂Δ_B = [I, −[r2]×], ∂s/∂Δ_A = [−I, 0]
        if let Some(a) = da {
            let fx = skew(&f);
            if let Some(b) = db {
                add(&mut loads.k, a + 3, b, &fx);
                add(&mut loads.k, a + 3, b + 3, &(-(fx * skew(&r2))));
            }
            add(&mut loads.k, a + 3, a, &(-fx));
        }
        // moment: ∂m/∂θ_B = −R₁K_rJ⁻¹R₁ᵀ, ∂m/∂θ_A = −[m]× + R₁K_rJ⁻¹R₁ᵀ
        let kr =
            rot1 * Mat3::from_diagonal(&self.k_r) * left_jacobian_inverse(&phi) * rot1.transpose();
        loads.stiffness_rotrot(db, db, &(-kr));
        loads.stiffness_rotrot(db, da, &(-skew(&m) + kr));
        loads.stiffness_rotrot(da, db, &kr);
        loads.stiffness_rotrot(da, da, &(skew(&m) - kr));
        // damping (velocity Jacobian)
        loads.damping_pp(db, &r2, db, &r2, &(-cw));
        loads.damping_pp(db, &r2, da, &r1, &cw);
        if let Some(a) = da {
            pp_into(&mut loads.d, a, &s, db, &r2, &cw);
            pp_into(&mut loads.d, a, &s, Some(a), &r1, &(-cw));
        }
        let crw = rot1 * Mat3::from_diagonal(&c_r) * rot1.transpose();
        for (i, si) in [(db, 1.0), (da, -1.0)] {
            for (j, sj) in [(db, 1.0), (da, -1.0)] {
                if let (Some(i), Some(j)) = (i, j) {
                    add(&mut loads.d, i + 3, j + 3, &(-(si * sj) * crw));
                }
            }
        }
    }
}

fn add(m: &mut nalgebra::DMatrix<f64>, r: usize, c: usize, b: &Mat3) {
    for i in 0..3 {
        for j in 0..3 {
            m[(r + i, c + j)] += b[(i, j)];
        }
    }
}

/// `M[i, j] += J_iᵀ x J_j` into an arbitrary matrix.
fn pp_into(
    m: &mut nalgebra::DMatrix<f64>,
    i: usize,
    ri: &Vec3,
    dj: Option<usize>,
    rj: &Vec3,
    x: &Mat3,
) {
    let Some(j) = dj else { return };
    let si = skew(ri);
    let b = -(x * skew(rj));
    add(m, i, j, x);
    add(m, i, j + 3, &b);
    add(m, i + 3, j, &(si * x));
    add(m, i + 3, j + 3, &(si * b));
}

/// Stiffness block without the lever's geometric term (the lever s is handled separately).
fn mixed_block(
    loads: &mut Loads,
    di: Option<usize>,
    ri: &Vec3,
    dj: Option<usize>,
    rj: &Vec3,
    x: &Mat3,
) {
    if let Some(i) = di {
        pp_into(&mut loads.k, i, ri, dj, rj, x);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::exp_so3;
    use crate::mech::BodyId;
    use crate::mech::{Body, BodyState, Motion, Pose};

    fn bodies() -> Vec<Body> {
        let b = |name: &str, dof| Body {
            name: name.into(),
            mass_kg: 1.0,
            inertia_kg_m2: Mat3::identity(),
            motion: Motion::Free,
            dof,
        };
        vec![b("a", Some(0)), b("b", Some(6))]
    }

    #[test]
    fn force_and_moment_follow_minus_k_dx_in_frame_one() {
        // frame 1 turned 90° about z: its x axis is the world y axis
        let rot = exp_so3(&Vec3::new(0.0, 0.0, std::f64::consts::FRAC_PI_2));
        let b = Bushing {
            name: "b".into(),
            frame1: Attachment {
                body: BodyId(0),
                local: Vec3::zeros(),
            },
            axes1: rot,
            frame2: Attachment {
                body: BodyId(1),
                local: Vec3::zeros(),
            },
            axes2: rot,
            k_t: Vec3::new(5000.0, 0.0, 0.0),
            k_r: Vec3::new(0.0, 0.0, 2.0),
            c_t: Vec3::zeros(),
            c_r: Vec3::zeros(),
        };
        // body b displaced 3 mm along world y (= frame-1 x) and 4 mm along world x (no stiffness
        // there), and turned 0.1 rad about z
        let states = vec![
            BodyState::at_rest(Pose::identity()),
            BodyState::at_rest(Pose {
                r: exp_so3(&Vec3::new(0.0, 0.0, 0.1)),
                p: Vec3::new(0.004, 0.003, 0.0),
            }),
        ];
        let bodies = bodies();
        let ctx = EvalContext {
            bodies: &bodies,
            states: &states,
            damping: true,
            stiction: true,
            t: 0.0,
            ideal_control: false,
            aux: &[],
            aux_base: 0,
        };
        let mut loads = Loads::new(12, false);
        let mut out = [0.0; 4];
        b.eval(
            &ctx,
            &mut crate::mech::Scratch::default(),
            &mut loads,
            &mut out,
        );
        // on B: F = −K_x dx along frame-1 x = world y: −5000 × 0.003 = −15 N; M_z = −2 × 0.1
        assert!(
            (loads.q[6] - 0.0).abs() < 1e-12 && (loads.q[7] + 15.0).abs() < 1e-9,
            "{}",
            loads.q
        );
        assert!((loads.q[11] + 0.2).abs() < 1e-12);
        // on A the reaction, with the moment of the force acting at B's origin
        assert!((loads.q[1] - 15.0).abs() < 1e-9);
        let moment_a = Vec3::new(0.004, 0.003, 0.0)
            .cross(&Vec3::new(0.0, 15.0, 0.0))
            .z
            + 0.2;
        assert!((loads.q[5] - moment_a).abs() < 1e-12);
        assert!((out[0] + 15.0).abs() < 1e-9 && (out[3] - 3.0).abs() < 1e-9);
        assert!(
            (loads.energy - (0.5 * 5000.0 * 0.003f64.powi(2) + 0.5 * 2.0 * 0.01)).abs() < 1e-12
        );
    }
}
