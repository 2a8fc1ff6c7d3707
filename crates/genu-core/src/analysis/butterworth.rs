//! Second-order Butterworth low-pass filter and its zero-phase (forward–backward) application,
//! as physics.md decides for the squat's contact forces: 5 Hz cut-off, applied forward and
//! backward ("filtfilt").
//!
//! **Design** (bilinear transform with the cut-off pre-warped, so the digital filter's gain at
//! f_c is exactly that of the analogue prototype, 1/√2): with K = tan(π f_c / f_s),
//!
//! ```text
//!     b₀ = K² / (1 + √2 K + K²),   b₁ = 2 b₀,   b₂ = b₀
//!     a₁ = 2 (K² − 1) / (1 + √2 K + K²),   a₂ = (1 − √2 K + K²) / (1 + √2 K + K²)
//!     y[n] = b₀ x[n] + b₁ x[n−1] + b₂ x[n−2] − a₁ y[n−1] − a₂ y[n−2]
//! ```
//!
//! and its gain at frequency f is `|H| = 1 / √(1 + (tan(π f/f_s) / K)⁴)`: 1 at DC, 1/√2 at f_c,
//! 0 at the Nyquist frequency.
//!
//! **Zero phase**: [`Butterworth2::filtfilt`] filters forward, then the reversed result again,
//! so the phase shifts cancel and the gain is squared (|H|²: ½ at f_c, −6 dB). At the ends the
//! signal is extended by its point reflection over 3 × 3 = 9 samples (`2 x₀ − x_k`, which
//! continues a linear trend; SciPy's `filtfilt` does the same), and each pass starts from the
//! filter's steady state for the straight line fitted (least squares) to the pass's first 10
//! samples — a straight line `x̂[n] = c + s n` leaves the filter as `ŷ[n] = c + s (n − τ)`, τ its
//! group delay at DC, `τ = (b₁ + 2 b₂)/Σb − (a₁ + 2 a₂)/(1 + a₁ + a₂)` samples. So a constant
//! and a straight line pass unchanged, ends included, with no start-up transient (SciPy starts
//! from the steady state of a constant, which leaves a transient of a ramp's slope times τ at
//! each end).

use crate::error::{Error, Result};

/// Samples of odd extension at each end in [`Butterworth2::filtfilt`]: three times the number
/// of coefficients.
pub const PAD: usize = 9;

/// A second-order (biquad) Butterworth low-pass filter for one sample rate.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Butterworth2 {
    /// Numerator b₀, b₁, b₂.
    pub b: [f64; 3],
    /// Denominator a₁, a₂ (a₀ = 1).
    pub a: [f64; 2],
    /// Cut-off frequency (Hz).
    pub cutoff_hz: f64,
    /// Sample rate (Hz).
    pub sample_rate_hz: f64,
}

impl Butterworth2 {
    /// The low-pass with cut-off `cutoff_hz` for signals sampled at `sample_rate_hz`; the
    /// cut-off must lie strictly between 0 and the Nyquist frequency (half the sample rate).
    pub fn low_pass(cutoff_hz: f64, sample_rate_hz: f64) -> Result<Butterworth2> {
        if !(sample_rate_hz.is_finite() && sample_rate_hz > 0.0) {
            return Err(Error::InvalidParameter {
                name: "sample_rate_hz".into(),
                message: format!("expected a positive sample rate in Hz, got {sample_rate_hz}"),
            });
        }
        let nyquist = 0.5 * sample_rate_hz;
        if !(cutoff_hz.is_finite() && cutoff_hz > 0.0 && cutoff_hz < nyquist) {
            return Err(Error::InvalidParameter {
                name: "cutoff_hz".into(),
                message: format!("expected a cut-off between 0 and the Nyquist frequency {nyquist} Hz (half the sample rate {sample_rate_hz} Hz), got {cutoff_hz} Hz"),
            });
        }
        let k = (std::f64::consts::PI * cutoff_hz / sample_rate_hz).tan();
        let s2 = std::f64::consts::SQRT_2;
        let norm = 1.0 / (1.0 + s2 * k + k * k);
        let b0 = k * k * norm;
        Ok(Butterworth2 {
            b: [b0, 2.0 * b0, b0],
            a: [2.0 * (k * k - 1.0) * norm, (1.0 - s2 * k + k * k) * norm],
            cutoff_hz,
            sample_rate_hz,
        })
    }

    /// The gain |H| at frequency `f_hz` (0 ≤ f ≤ the Nyquist frequency), from the design's
    /// closed form.
    pub fn gain(&self, f_hz: f64) -> f64 {
        let k = (std::f64::consts::PI * self.cutoff_hz / self.sample_rate_hz).tan();
        let w = (std::f64::consts::PI * f_hz / self.sample_rate_hz).tan() / k;
        1.0 / (1.0 + w.powi(4)).sqrt()
    }

    /// The filter's state (transposed direct form II) at rest under a constant input of 1: a
    /// pass started from `x₀` times it has no start-up transient.
    fn steady_state(&self) -> [f64; 2] {
        let [b0, b1, b2] = self.b;
        let [a1, a2] = self.a;
        let dc = (b0 + b1 + b2) / (1.0 + a1 + a2);
        let z1 = b2 - a2 * dc;
        [b1 - a1 * dc + z1, z1]
    }

    /// The filter's state (transposed direct form II) at rest on the straight line fitted to
    /// the first samples of `x` (see the module doc): a pass over that line from it is the
    /// line delayed by τ from its first sample on.
    fn steady_state_on_line(&self, x: &[f64]) -> [f64; 2] {
        let [b0, b1, b2] = self.b;
        let [a1, a2] = self.a;
        // least-squares line c + s n over n = 0 … m−1
        let m = x.len().min(PAD + 1);
        let mf = m as f64;
        let n_mean = (mf - 1.0) / 2.0;
        let x_mean = x[..m].iter().sum::<f64>() / mf;
        let (sxy, sxx) = x[..m]
            .iter()
            .enumerate()
            .fold((0.0, 0.0), |(sxy, sxx), (n, v)| {
                let dn = n as f64 - n_mean;
                (sxy + dn * (v - x_mean), sxx + dn * dn)
            });
        let slope = if sxx > 0.0 { sxy / sxx } else { 0.0 };
        let c = x_mean - slope * n_mean;
        let dc = (b0 + b1 + b2) / (1.0 + a1 + a2);
        let tau = (b1 + 2.0 * b2) / (b0 + b1 + b2) - (a1 + 2.0 * a2) / (1.0 + a1 + a2);
        // input and output of the line at n = 0, 1; y₀ = b₀ x₀ + z₀ and, before sample 1,
        // z₀ ← b₁ x₀ − a₁ y₀ + z₁ = y₁ − b₀ x₁
        let (x0, x1) = (c, c + slope);
        let (y0, y1) = (dc * (c - slope * tau), dc * (c + slope * (1.0 - tau)));
        [y0 - b0 * x0, y1 - b0 * x1 - b1 * x0 + a1 * y0]
    }

    /// One forward pass over `x` from state `z` (transposed direct form II).
    fn pass(&self, x: &[f64], mut z: [f64; 2]) -> Vec<f64> {
        let [b0, b1, b2] = self.b;
        let [a1, a2] = self.a;
        x.iter()
            .map(|&xn| {
                // y = b₀ x + z₀;  z₀ ← b₁ x − a₁ y + z₁;  z₁ ← b₂ x − a₂ y
                let y = b0 * xn + z[0];
                z = [b1 * xn - a1 * y + z[1], b2 * xn - a2 * y];
                y
            })
            .collect()
    }

    /// The causal filter over `x`, started at rest at its first sample (a constant passes
    /// unchanged); it lags by the filter's group delay.
    pub fn filter(&self, x: &[f64]) -> Result<Vec<f64>> {
        check_signal(x, 1)?;
        let zi = self.steady_state();
        Ok(self.pass(x, [zi[0] * x[0], zi[1] * x[0]]))
    }

    /// The zero-phase filter over `x` (forward, then backward; see the module doc). The signal
    /// needs more than [`PAD`] samples, all finite.
    pub fn filtfilt(&self, x: &[f64]) -> Result<Vec<f64>> {
        check_signal(x, PAD + 1)?;
        let n = x.len();
        let (first, last) = (x[0], x[n - 1]);
        // odd extension: 2 x₀ − x[PAD..1], x, 2 x_{n−1} − x[n−2..n−1−PAD]
        let mut ext = Vec::with_capacity(n + 2 * PAD);
        ext.extend((1..=PAD).rev().map(|k| 2.0 * first - x[k]));
        ext.extend_from_slice(x);
        ext.extend((1..=PAD).map(|k| 2.0 * last - x[n - 1 - k]));
        let mut y = self.pass(&ext, self.steady_state_on_line(&ext));
        y.reverse();
        let mut y = self.pass(&y, self.steady_state_on_line(&y));
        y.reverse();
        Ok(y[PAD..PAD + n].to_vec())
    }
}

/// The sample rate (Hz) of uniformly spaced times `t` (s): refuses fewer than two samples,
/// times that do not increase, or spacings that differ by more than 1e-6 of the mean (a
/// filter or a spectrum of unevenly sampled data would be silently wrong).
pub fn sample_rate_of(t: &[f64]) -> Result<f64> {
    let bad = |message: String| Error::InvalidParameter {
        name: "time_s".into(),
        message,
    };
    if t.len() < 2 {
        return Err(bad(format!(
            "expected at least two samples, got {}",
            t.len()
        )));
    }
    let dt = (t[t.len() - 1] - t[0]) / (t.len() - 1) as f64;
    if !(dt.is_finite() && dt > 0.0) {
        return Err(bad(format!(
            "expected increasing times, got {} s … {} s",
            t[0],
            t[t.len() - 1]
        )));
    }
    for (i, w) in t.windows(2).enumerate() {
        let d = w[1] - w[0];
        if !d.is_finite() || (d - dt).abs() > 1e-6 * dt {
            return Err(bad(format!("expected uniformly spaced samples ({dt} s apart), but samples {i} and {} are {d} s apart", i + 1)));
        }
    }
    Ok(1.0 / dt)
}

/// Refuses a signal shorter than `min` samples or holding a non-finite value.
pub(crate) fn check_signal(x: &[f64], min: usize) -> Result<()> {
    if x.len() < min {
        return Err(Error::InvalidParameter {
            name: "signal".into(),
            message: format!("expected at least {min} samples, got {}", x.len()),
        });
    }
    if let Some(i) = x.iter().position(|v| !v.is_finite()) {
        return Err(Error::InvalidParameter {
            name: "signal".into(),
            message: format!("sample {i} is {}, expected a finite value", x[i]),
        });
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    fn sine(f: f64, fs: f64, n: usize) -> Vec<f64> {
        (0..n)
            .map(|i| (2.0 * PI * f * i as f64 / fs).sin())
            .collect()
    }

    /// Amplitude and phase (rad) of the best-fitting sinusoid at `f` over samples `from..to`
    /// (least squares on sin and cos; exact for a pure sinusoid over whole periods).
    fn fit(y: &[f64], f: f64, fs: f64, from: usize, to: usize) -> (f64, f64) {
        let (mut ss, mut sc, mut cc, mut ys, mut yc) = (0.0, 0.0, 0.0, 0.0, 0.0);
        for (i, &v) in y.iter().enumerate().take(to).skip(from) {
            let w = 2.0 * PI * f * i as f64 / fs;
            let (s, c) = w.sin_cos();
            ss += s * s;
            sc += s * c;
            cc += c * c;
            ys += v * s;
            yc += v * c;
        }
        let det = ss * cc - sc * sc;
        let (p, q) = ((ys * cc - yc * sc) / det, (yc * ss - ys * sc) / det);
        ((p * p + q * q).sqrt(), q.atan2(p))
    }

    /// The coefficients of the closed form: unit gain at DC (Σb = 1 + Σa), 1/√2 at the
    /// cut-off, and the transfer function's magnitude matching `gain` at any frequency.
    #[test]
    fn the_design_has_unit_dc_gain_and_half_power_at_the_cut_off() {
        let f = Butterworth2::low_pass(5.0, 1000.0).unwrap();
        let h = |fr: f64| {
            let w = 2.0 * PI * fr / 1000.0;
            let z = |k: f64| (-(k * w)).sin_cos();
            let (num_re, num_im) = (
                f.b[0] + f.b[1] * z(1.0).1 + f.b[2] * z(2.0).1,
                f.b[1] * z(1.0).0 + f.b[2] * z(2.0).0,
            );
            let (den_re, den_im) = (
                1.0 + f.a[0] * z(1.0).1 + f.a[1] * z(2.0).1,
                f.a[0] * z(1.0).0 + f.a[1] * z(2.0).0,
            );
            ((num_re * num_re + num_im * num_im) / (den_re * den_re + den_im * den_im)).sqrt()
        };
        assert!((h(0.0) - 1.0).abs() < 1e-12, "{}", h(0.0));
        assert!((h(5.0) - 0.5f64.sqrt()).abs() < 1e-9, "{}", h(5.0));
        for fr in [0.5, 2.0, 10.0, 50.0, 400.0] {
            assert!(
                (h(fr) - f.gain(fr)).abs() < 1e-9 * (1.0 + 1.0 / f.gain(fr)),
                "{fr} Hz: {} vs {}",
                h(fr),
                f.gain(fr)
            );
        }
        // second order: well above the cut-off the gain falls as the square of the (pre-warped)
        // frequency ratio, −40 dB per decade
        let warped = |fr: f64| (PI * fr / 1000.0).tan();
        for fr in [50.0, 100.0] {
            let asymptote = (warped(5.0) / warped(fr)).powi(2);
            assert!(
                (f.gain(fr) / asymptote - 1.0).abs() < 1e-3,
                "{fr} Hz: {} vs {asymptote}",
                f.gain(fr)
            );
        }
    }

    /// filtfilt squares the gain and removes the phase: a 2 Hz sine through the 5 Hz filter
    /// keeps |H(2 Hz)|² of its amplitude with no shift, one at the cut-off half of it; the
    /// causal filter alone lags.
    #[test]
    fn filtfilt_has_the_squared_gain_and_no_phase_shift() {
        let fs = 1000.0;
        let f = Butterworth2::low_pass(5.0, fs).unwrap();
        for fr in [2.0, 5.0, 8.0] {
            let x = sine(fr, fs, 8000);
            let y = f.filtfilt(&x).unwrap();
            // the middle 4 s: whole periods, transients of the ends long decayed
            let (amp, phase) = fit(&y, fr, fs, 2000, 6000);
            let want = f.gain(fr).powi(2);
            assert!(
                (amp - want).abs() < 1e-6,
                "{fr} Hz: amplitude {amp}, expected {want}"
            );
            assert!(phase.abs() < 1e-6, "{fr} Hz: phase {phase} rad");
            let (amp1, phase1) = fit(&f.filter(&x).unwrap(), fr, fs, 2000, 6000);
            assert!(
                (amp1 - f.gain(fr)).abs() < 1e-6,
                "{fr} Hz: causal amplitude {amp1}"
            );
            assert!(
                phase1 < -0.1,
                "{fr} Hz: the causal pass lags ({phase1} rad)"
            );
        }
    }

    /// A constant and a straight line pass unchanged, ends included (the odd extension
    /// continues the line and each pass starts at rest on it).
    #[test]
    fn constants_and_ramps_pass_unchanged() {
        let f = Butterworth2::low_pass(5.0, 200.0).unwrap();
        let c = vec![42.0; 50];
        for (a, b) in f.filtfilt(&c).unwrap().iter().zip(&c) {
            assert!((a - b).abs() < 1e-9, "{a} vs {b}");
        }
        let ramp: Vec<f64> = (0..300).map(|i| 3.0 - 0.25 * i as f64).collect();
        let y = f.filtfilt(&ramp).unwrap();
        let worst = y
            .iter()
            .zip(&ramp)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        assert!(worst < 1e-9, "ramp deviates by {worst}");
        // as slowly as the 5 Hz filter settles at 1 kHz (≈ 45 samples), the ends of a ramp
        // with a bend in the middle still follow it
        let bent: Vec<f64> = (0..2000)
            .map(|i| {
                if i < 1000 {
                    0.01 * i as f64
                } else {
                    10.0 - 0.02 * (i - 1000) as f64
                }
            })
            .collect();
        let y = Butterworth2::low_pass(5.0, 1000.0)
            .unwrap()
            .filtfilt(&bent)
            .unwrap();
        for i in (0..200).chain(1800..2000) {
            assert!(
                (y[i] - bent[i]).abs() < 1e-6,
                "sample {i}: {} vs {}",
                y[i],
                bent[i]
            );
        }
        // the causal pass lags a ramp by its group delay at DC: √2 / (2π f_c) (analogue)
        let y1 = f.filter(&ramp).unwrap();
        let lag_s = (y1[250] - ramp[250]) / 0.25 / 200.0;
        let want = 2f64.sqrt() / (2.0 * PI * 5.0);
        assert!(
            (lag_s - want).abs() < 0.05 * want,
            "causal lag {lag_s} s, analogue {want} s"
        );
    }

    #[test]
    fn bad_inputs_are_refused_with_what_was_expected() {
        let e = Butterworth2::low_pass(5.0, 10.0).unwrap_err().to_string();
        assert!(
            e.contains("cutoff_hz") && e.contains("Nyquist frequency 5 Hz"),
            "{e}"
        );
        assert!(Butterworth2::low_pass(0.0, 100.0).is_err());
        assert!(Butterworth2::low_pass(5.0, f64::NAN).is_err());
        let f = Butterworth2::low_pass(5.0, 100.0).unwrap();
        let e = f.filtfilt(&[1.0; 9]).unwrap_err().to_string();
        assert!(e.contains("at least 10 samples, got 9"), "{e}");
        let mut x = vec![0.0; 20];
        x[7] = f64::NAN;
        let e = f.filtfilt(&x).unwrap_err().to_string();
        assert!(e.contains("sample 7 is NaN"), "{e}");
        assert_eq!(
            sample_rate_of(&[0.0, 0.001, 0.002]).unwrap().round(),
            1000.0
        );
        let e = sample_rate_of(&[0.0, 0.001, 0.003])
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("samples 0 and 1") || e.contains("samples 1 and 2"),
            "{e}"
        );
        assert!(sample_rate_of(&[1.0, 1.0]).is_err());
    }
}
