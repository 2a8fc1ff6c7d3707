//! The PID controller that drives a muscle force (thesis §2.4, eq. 8; physics.md).
//!
//! With the setpoint q_d(t) and the measured position q_m (the femoral head's or hip's height),
//!
//! ```text
//!     q_e = q_d − q_m,   q̇_e = q̇_d − q̇_m          (more sag ⇒ more force)
//!     f_PID = K_p q_e + K_i I + K_d q̇_e,          İ = q_e  (I = ∫ q_e dτ)
//!     f = clamp(f_PID, 0.01 F_max, F_max),         F_max = PCSA × 1 MPa
//! ```
//!
//! **Anti-windup**: while the output is clamped, I stops integrating (İ = 0), as physics.md
//! decides; I is a state of the ODE, integrated with the mechanical state ([`Pid::integral_rate`]).
//!
//! **Units** (physics.md's decision; the thesis gives none): the gains act on millimetres —
//! K_p in N/mm, K_i in N/(mm·s), K_d in N·s/mm — while the errors here are in SI (m, m/s, m·s);
//! [`PidGains`] holds the gains as given and converts once.
//!
//! Several muscles share the controller's force by their cross-sections: each gets
//! f × PCSA_i / mean(PCSA) ([`share_by_pcsa`]).

use crate::error::{Error, Result};

/// The largest muscle stress (Pa): F_max = PCSA × 1 MPa.
pub const MAX_STRESS_PA: f64 = 1e6;

/// The smallest output as a fraction of F_max.
pub const MIN_FRACTION: f64 = 0.01;

/// Controller gains in the units of model files (on millimetres).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PidGains {
    /// Proportional gain K_p (N/mm).
    pub kp_n_per_mm: f64,
    /// Integral gain K_i (N/(mm·s)).
    pub ki_n_per_mm_s: f64,
    /// Derivative gain K_d (N·s/mm).
    pub kd_n_s_per_mm: f64,
}

/// A force-output PID controller with its output range.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pid {
    /// K_p (N/m).
    pub kp: f64,
    /// K_i (N/(m·s)).
    pub ki: f64,
    /// K_d (N·s/m).
    pub kd: f64,
    /// Smallest output, 0.01 F_max (N).
    pub f_min_n: f64,
    /// Largest output F_max (N).
    pub f_max_n: f64,
}

/// One evaluation of the controller.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PidOutput {
    /// The force f after clamping (N).
    pub force_n: f64,
    /// f_PID before clamping (N).
    pub unclamped_n: f64,
    /// Whether f_PID lay outside [0.01 F_max, F_max].
    pub clamped: bool,
}

impl Pid {
    /// The controller for a muscle (or muscle group) of cross-section `pcsa_mm2` (mm²); gains
    /// must be finite and not negative, the cross-section positive.
    pub fn new(gains: PidGains, pcsa_mm2: f64) -> Result<Pid> {
        let PidGains {
            kp_n_per_mm,
            ki_n_per_mm_s,
            kd_n_s_per_mm,
        } = gains;
        for (name, v, unit) in [
            ("kp", kp_n_per_mm, "N/mm"),
            ("ki", ki_n_per_mm_s, "N/(mm·s)"),
            ("kd", kd_n_s_per_mm, "N·s/mm"),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(Error::InvalidParameter {
                    name: format!("{name} ({unit})"),
                    message: format!("expected a gain ≥ 0, got {v}"),
                });
            }
        }
        if !(pcsa_mm2.is_finite() && pcsa_mm2 > 0.0) {
            return Err(Error::InvalidParameter {
                name: "pcsa_mm2".into(),
                message: format!("expected a positive cross-section in mm², got {pcsa_mm2}"),
            });
        }
        let f_max_n = pcsa_mm2 * 1e-6 * MAX_STRESS_PA;
        // gains on millimetres: N/mm = 1000 N/m
        Ok(Pid {
            kp: kp_n_per_mm * 1e3,
            ki: ki_n_per_mm_s * 1e3,
            kd: kd_n_s_per_mm * 1e3,
            f_min_n: MIN_FRACTION * f_max_n,
            f_max_n,
        })
    }

    /// The force for position error `error_m` (q_d − q_m, m), its rate `error_rate_m_s` (m/s)
    /// and the integral state `integral_m_s` (∫ q_e dτ, m·s).
    pub fn output(&self, error_m: f64, error_rate_m_s: f64, integral_m_s: f64) -> PidOutput {
        let unclamped_n = self.kp * error_m + self.ki * integral_m_s + self.kd * error_rate_m_s;
        let force_n = unclamped_n.clamp(self.f_min_n, self.f_max_n);
        PidOutput {
            force_n,
            unclamped_n,
            clamped: force_n != unclamped_n,
        }
    }

    /// The integral state's rate İ (m): the error, or 0 while the output is clamped
    /// (anti-windup).
    pub fn integral_rate(&self, error_m: f64, out: &PidOutput) -> f64 {
        if out.clamped {
            0.0
        } else {
            error_m
        }
    }

    /// The output's derivatives with respect to the error, its rate and the integral state
    /// (N/m, N·s/m, N/(m·s)): the gains inside the range, zero while clamped.
    pub fn derivatives(&self, out: &PidOutput) -> (f64, f64, f64) {
        if out.clamped {
            (0.0, 0.0, 0.0)
        } else {
            (self.kp, self.kd, self.ki)
        }
    }
}

/// Each muscle's share of the controller's force `force_n`: f × PCSA_i / mean(PCSA).
pub fn share_by_pcsa(force_n: f64, pcsa_mm2: &[f64]) -> Vec<f64> {
    let mean = pcsa_mm2.iter().sum::<f64>() / pcsa_mm2.len().max(1) as f64;
    pcsa_mm2.iter().map(|p| force_n * p / mean).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn thesis_case3() -> Pid {
        // the thesis's case-3 starting gains and the quadriceps' mean cross-section (physics.md)
        Pid::new(
            PidGains {
                kp_n_per_mm: 300.0,
                ki_n_per_mm_s: 5.0,
                kd_n_s_per_mm: 3.0,
            },
            2147.0,
        )
        .unwrap()
    }

    /// The law by hand: gains on millimetres, F_max = PCSA × 1 MPa, the clamp and its flags.
    #[test]
    fn the_law_acts_on_millimetres_and_clamps_to_its_range() {
        let c = thesis_case3();
        assert!((c.f_max_n - 2147.0).abs() < 1e-9 && (c.f_min_n - 21.47).abs() < 1e-9);
        // 2 mm of sag, 1 mm/s, 3 mm·s: 300·2 + 5·3 + 3·1 = 618 N
        let o = c.output(2e-3, 1e-3, 3e-3);
        assert!((o.force_n - 618.0).abs() < 1e-9 && !o.clamped, "{o:?}");
        assert_eq!(c.integral_rate(2e-3, &o), 2e-3);
        assert_eq!(c.derivatives(&o), (3e5, 3e3, 5e3));
        // 10 mm of sag asks for 3000 N: F_max, clamped, no integration, no derivative
        let o = c.output(10e-3, 0.0, 0.0);
        assert_eq!((o.force_n, o.clamped), (2147.0, true));
        assert!((o.unclamped_n - 3000.0).abs() < 1e-9);
        assert_eq!(c.integral_rate(10e-3, &o), 0.0);
        assert_eq!(c.derivatives(&o), (0.0, 0.0, 0.0));
        // too high: the 1 % floor (a muscle never pushes)
        let o = c.output(-1e-3, 0.0, 0.0);
        assert_eq!((o.force_n, o.clamped), (21.47, true));
        let shares = share_by_pcsa(1000.0, &[1000.0, 2000.0, 3000.0]);
        assert_eq!(shares, vec![500.0, 1000.0, 1500.0]);
        assert!(Pid::new(
            PidGains {
                kp_n_per_mm: -1.0,
                ki_n_per_mm_s: 0.0,
                kd_n_s_per_mm: 0.0
            },
            100.0
        )
        .unwrap_err()
        .to_string()
        .contains("kp (N/mm)"));
        assert!(Pid::new(
            PidGains {
                kp_n_per_mm: 1.0,
                ki_n_per_mm_s: 0.0,
                kd_n_s_per_mm: 0.0
            },
            0.0
        )
        .is_err());
    }

    /// A mass m hanging from the controlled force (the squat's body weight on its quadriceps,
    /// reduced to one coordinate), held at a setpoint: with K_i = 0 it settles with the sag
    /// that the proportional term needs, (m g − f_settle) / K_p = 0 error only if K_p were
    /// infinite; with K_i the sag goes to zero. Integrated with RK4 at 0.1 ms.
    #[test]
    fn the_integral_term_removes_the_steady_sag_of_a_hanging_mass() {
        let (m, g) = (30.0, 9.81);
        // setpoint height 0; q_m = position (up positive); f acts upward
        let run = |gains: PidGains, t_end: f64| -> (f64, f64) {
            let c = Pid::new(gains, 2147.0).unwrap();
            // state: position, velocity, integral
            let rhs = |s: [f64; 3]| -> [f64; 3] {
                let (e, de) = (-s[0], -s[1]);
                let o = c.output(e, de, s[2]);
                [s[1], o.force_n / m - g, c.integral_rate(e, &o)]
            };
            let mut s = [0.0; 3];
            let h = 1e-4;
            for _ in 0..(t_end / h) as usize {
                let k1 = rhs(s);
                let at = |k: [f64; 3], f: f64| {
                    [
                        s[0] + f * h * k[0],
                        s[1] + f * h * k[1],
                        s[2] + f * h * k[2],
                    ]
                };
                let k2 = rhs(at(k1, 0.5));
                let k3 = rhs(at(k2, 0.5));
                let k4 = rhs(at(k3, 1.0));
                for i in 0..3 {
                    s[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
                }
            }
            (s[0], s[2])
        };
        // P and D only: it settles where K_p × sag = m g (294.3 N at 300 N/mm: 0.981 mm)
        let (x, _) = run(
            PidGains {
                kp_n_per_mm: 300.0,
                ki_n_per_mm_s: 0.0,
                kd_n_s_per_mm: 3.0,
            },
            2.0,
        );
        let sag = m * g / 300e3;
        assert!(
            (-x - sag).abs() < 1e-6 * sag.max(1e-3),
            "sag {} mm, expected {} mm",
            -x * 1e3,
            sag * 1e3
        );
        // with the integral term the sag decays, with time constant ≈ K_p / K_i = 60 s
        // at the thesis's gains; at K_i = 3000 N/(mm·s) (0.1 s) it is gone within 2 s
        let (x, i) = run(
            PidGains {
                kp_n_per_mm: 300.0,
                ki_n_per_mm_s: 3000.0,
                kd_n_s_per_mm: 3.0,
            },
            2.0,
        );
        assert!(x.abs() < 1e-3 * sag, "remaining sag {} µm", -x * 1e6);
        // and the integral then carries the whole weight: K_i I = m g
        assert!(
            (3000e3 * i - m * g).abs() < 1e-3 * m * g,
            "K_i I = {} N",
            3000e3 * i
        );
    }
}
