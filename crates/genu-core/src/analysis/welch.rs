//! Power spectral density by Welch's method with a Hann window (physics.md: the contact
//! parameters' design of experiments sums the contact force's PSD over 5–50 Hz).
//!
//! The signal x (sampled at f_s) is cut into segments of `segment_len` = N samples, each
//! starting `N − overlap` after the previous (defaults: N = 256, half overlapping; a last
//! partial segment is left out). Each segment has its mean removed (or, with
//! [`Detrend::Linear`], its least-squares line: a slow motion's ramp is then no oscillation)
//! and is multiplied by the periodic Hann window `w[n] = ½ − ½ cos(2π n / N)`; its discrete Fourier transform X_k
//! gives the one-sided density
//!
//! ```text
//!     P_k = c_k |X_k|² / (f_s Σ_n w[n]²),   f_k = k f_s / N,   k = 0 … ⌊N/2⌋,
//! ```
//!
//! with c_k = 2 except at DC and (N even) at the Nyquist frequency, where c_k = 1; the
//! segments' densities are averaged. Units: the signal's unit squared per hertz (N²/Hz for a
//! force). Scaled so, the density integrates to the signal's power: Σ_k P_k Δf (Δf = f_s/N)
//! is each segment's mean square of the windowed signal over the window's mean square, which
//! for a sinusoid of amplitude A on a frequency bin is exactly A²/2. These are the
//! conventions of SciPy's `signal.welch` with its defaults (`window='hann'`, `detrend='constant'`
//! or `'linear'`, `scaling='density'`).

use super::butterworth::check_signal;
use crate::error::{Error, Result};
use nalgebra::Complex;

/// Welch's settings.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct WelchOptions {
    /// Samples per segment N (the frequency resolution is f_s / N).
    pub segment_len: usize,
    /// Samples shared by successive segments (less than N).
    pub overlap: usize,
    /// What each segment has removed before its window.
    pub detrend: Detrend,
}

/// What a segment has removed before its window (SciPy's `detrend`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Detrend {
    /// Its mean.
    #[default]
    Constant,
    /// Its least-squares straight line.
    Linear,
}

impl Default for WelchOptions {
    fn default() -> Self {
        WelchOptions {
            segment_len: 256,
            overlap: 128,
            detrend: Detrend::Constant,
        }
    }
}

/// A one-sided power spectral density.
#[derive(Debug, Clone, PartialEq)]
pub struct Spectrum {
    /// Frequencies f_k (Hz).
    pub freq_hz: Vec<f64>,
    /// Density P_k (signal unit² / Hz).
    pub density: Vec<f64>,
    /// Bin width Δf = f_s / N (Hz).
    pub bin_hz: f64,
    /// Segments averaged.
    pub segments: usize,
}

impl Spectrum {
    /// The power in the band `lo_hz ≤ f ≤ hi_hz`: Σ P_k Δf over the bins in it (signal
    /// unit²) — the design of experiments' criterion over 5–50 Hz.
    pub fn band_power(&self, lo_hz: f64, hi_hz: f64) -> f64 {
        self.freq_hz
            .iter()
            .zip(&self.density)
            .filter(|(f, _)| **f >= lo_hz && **f <= hi_hz)
            .map(|(_, p)| p * self.bin_hz)
            .sum()
    }
}

/// Welch's PSD of `x` sampled at `sample_rate_hz` (see the module doc). Refuses a segment
/// shorter than 2 samples, an overlap not below the segment, a signal shorter than one
/// segment or holding a non-finite value.
pub fn welch(x: &[f64], sample_rate_hz: f64, opts: WelchOptions) -> Result<Spectrum> {
    let WelchOptions {
        segment_len: n,
        overlap,
        detrend,
    } = opts;
    if !(sample_rate_hz.is_finite() && sample_rate_hz > 0.0) {
        return Err(Error::InvalidParameter {
            name: "sample_rate_hz".into(),
            message: format!("expected a positive sample rate in Hz, got {sample_rate_hz}"),
        });
    }
    if n < 2 || overlap >= n {
        return Err(Error::InvalidParameter {
            name: "segment_len".into(),
            message: format!("expected at least 2 samples per segment and an overlap below them, got {n} samples overlapping by {overlap}"),
        });
    }
    check_signal(x, n).map_err(|e| match e {
        Error::InvalidParameter { name, message } if message.starts_with("expected at least") => {
            Error::InvalidParameter { name, message: format!("{message} (one segment of segment_len = {n}; choose a shorter segment for a short signal)") }
        }
        e => e,
    })?;
    let window: Vec<f64> = (0..n)
        .map(|i| 0.5 - 0.5 * (2.0 * std::f64::consts::PI * i as f64 / n as f64).cos())
        .collect();
    let scale = 1.0 / (sample_rate_hz * window.iter().map(|w| w * w).sum::<f64>());
    let bins = n / 2 + 1;
    let mut density = vec![0.0; bins];
    let mut segments = 0;
    let mut buf = vec![Complex::new(0.0, 0.0); n];
    let plan = Dft::new(n);
    let mut start = 0;
    while start + n <= x.len() {
        let seg = &x[start..start + n];
        let mean = seg.iter().sum::<f64>() / n as f64;
        // the least-squares slope about the segment's middle sample index (0 for Constant)
        let mid = 0.5 * (n - 1) as f64;
        let slope = match detrend {
            Detrend::Constant => 0.0,
            Detrend::Linear => {
                let (sxy, sxx) = seg.iter().enumerate().fold((0.0, 0.0), |(a, b), (i, &v)| {
                    let d = i as f64 - mid;
                    (a + d * (v - mean), b + d * d)
                });
                sxy / sxx
            }
        };
        for (i, ((b, &v), &w)) in buf.iter_mut().zip(seg).zip(&window).enumerate() {
            let trend = mean + slope * (i as f64 - mid);
            *b = Complex::new((v - trend) * w, 0.0);
        }
        plan.transform(&mut buf);
        for (k, d) in density.iter_mut().enumerate() {
            // one-sided: the negative frequencies' power folded onto the positive ones
            let c = if k == 0 || (n % 2 == 0 && k == n / 2) {
                1.0
            } else {
                2.0
            };
            *d += c * buf[k].norm_sqr() * scale;
        }
        segments += 1;
        start += n - overlap;
    }
    for d in &mut density {
        *d /= segments as f64;
    }
    let bin_hz = sample_rate_hz / n as f64;
    Ok(Spectrum {
        freq_hz: (0..bins).map(|k| k as f64 * bin_hz).collect(),
        density,
        bin_hz,
        segments,
    })
}

/// A discrete Fourier transform of one length: X_k = Σ_n x_n e^(−2πi kn/N), by the radix-2
/// fast transform for a power of two, else directly (O(N²)).
struct Dft {
    n: usize,
    /// e^(−2πi k/N), k = 0 … N−1.
    twiddle: Vec<Complex<f64>>,
}

impl Dft {
    fn new(n: usize) -> Dft {
        let twiddle = (0..n)
            .map(|k| Complex::from_polar(1.0, -2.0 * std::f64::consts::PI * k as f64 / n as f64))
            .collect();
        Dft { n, twiddle }
    }

    fn transform(&self, x: &mut [Complex<f64>]) {
        let n = self.n;
        if n.is_power_of_two() {
            // bit-reversal permutation, then butterflies of growing span
            let bits = n.trailing_zeros();
            for i in 0..n {
                let j = i.reverse_bits() >> (usize::BITS - bits);
                if j > i {
                    x.swap(i, j);
                }
            }
            let mut span = 1;
            while span < n {
                let stride = n / (2 * span);
                for block in (0..n).step_by(2 * span) {
                    for k in 0..span {
                        let t = self.twiddle[k * stride] * x[block + k + span];
                        let u = x[block + k];
                        x[block + k] = u + t;
                        x[block + k + span] = u - t;
                    }
                }
                span *= 2;
            }
        } else {
            let input = x.to_vec();
            for (k, out) in x.iter_mut().enumerate() {
                *out = input
                    .iter()
                    .enumerate()
                    .map(|(j, v)| self.twiddle[(j * k) % n] * v)
                    .sum();
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    /// The fast transform agrees with the direct sum.
    #[test]
    fn the_fast_transform_is_the_discrete_fourier_transform() {
        let x: Vec<Complex<f64>> = (0..64)
            .map(|i| Complex::new(((i * 7919) % 13) as f64 - 6.0, ((i * 104729) % 5) as f64))
            .collect();
        let mut fast = x.clone();
        Dft::new(64).transform(&mut fast);
        let direct: Vec<Complex<f64>> = (0..64)
            .map(|k| {
                x.iter()
                    .enumerate()
                    .map(|(j, v)| Complex::from_polar(1.0, -2.0 * PI * (j * k) as f64 / 64.0) * v)
                    .sum()
            })
            .collect();
        for (a, b) in fast.iter().zip(&direct) {
            assert!((a - b).norm() < 1e-10, "{a} vs {b}");
        }
        // and a length that is not a power of two takes the direct sum
        let mut odd = x[..48].to_vec();
        Dft::new(48).transform(&mut odd);
        let want: Complex<f64> = x[..48]
            .iter()
            .enumerate()
            .map(|(j, v)| Complex::from_polar(1.0, -2.0 * PI * (j * 5) as f64 / 48.0) * v)
            .sum();
        assert!((odd[5] - want).norm() < 1e-10);
    }

    /// A sinusoid of amplitude A on a frequency bin: its power A²/2 lies in the three bins of
    /// the Hann window's main lobe, exactly, and the peak is at its frequency; a constant
    /// offset (removed per segment) adds nothing.
    #[test]
    fn a_sinusoid_on_a_bin_holds_its_power_in_the_main_lobe() {
        let (fs, a) = (1000.0, 3.0);
        for n in [256usize, 200] {
            let f0 = 20.0 * fs / n as f64;
            let x: Vec<f64> = (0..4000)
                .map(|i| 7.0 + a * (2.0 * PI * f0 * i as f64 / fs + 0.3).cos())
                .collect();
            let s = welch(
                &x,
                fs,
                WelchOptions {
                    segment_len: n,
                    overlap: n / 2,
                    ..Default::default()
                },
            )
            .unwrap();
            let peak = s
                .density
                .iter()
                .enumerate()
                .max_by(|a, b| a.1.total_cmp(b.1))
                .unwrap()
                .0;
            assert_eq!(peak, 20, "segment {n}");
            let lobe = s.band_power(f0 - 1.5 * s.bin_hz, f0 + 1.5 * s.bin_hz);
            assert!(
                (lobe - a * a / 2.0).abs() < 1e-9,
                "segment {n}: {lobe} vs {}",
                a * a / 2.0
            );
            assert!((s.band_power(0.0, fs / 2.0) - a * a / 2.0).abs() < 1e-9);
            assert_eq!(s.segments, (4000 - n) / (n / 2) + 1);
        }
    }

    /// White noise of variance σ² has the flat one-sided density 2σ²/f_s; averaged over many
    /// segments its mean level is within a few per cent of that (a fixed pseudo-random
    /// sequence, so the test is deterministic).
    #[test]
    fn white_noise_has_a_flat_density_of_its_variance() {
        let mut state: u64 = 0x9E3779B97F4A7C15;
        let mut uniform = || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 11) as f64 / (1u64 << 53) as f64
        };
        // uniform on [−½, ½): σ² = 1/12
        let x: Vec<f64> = (0..200_000).map(|_| uniform() - 0.5).collect();
        let fs = 500.0;
        let s = welch(&x, fs, WelchOptions::default()).unwrap();
        let inner = &s.density[1..s.density.len() - 1];
        let mean = inner.iter().sum::<f64>() / inner.len() as f64;
        let want = 2.0 / 12.0 / fs;
        assert!(
            (mean - want).abs() < 0.02 * want,
            "mean density {mean}, expected {want}"
        );
        // and the 5–50 Hz band holds its share of the variance, 45 of 250 Hz
        let band = s.band_power(5.0, 50.0);
        let share = (s
            .freq_hz
            .iter()
            .filter(|f| **f >= 5.0 && **f <= 50.0)
            .count() as f64
            * s.bin_hz)
            / (fs / 2.0);
        assert!(
            (band - share / 12.0).abs() < 0.03 * share / 12.0,
            "band {band}, expected {}",
            share / 12.0
        );
    }

    /// A ramp has no power left after a linear detrend (to rounding), where the mean's removal
    /// leaves its sawtooth's leakage; a sinusoid on a ramp keeps its power to the part of it a
    /// line through each segment takes (under 1 % for 20 cycles a segment).
    #[test]
    fn a_linear_detrend_removes_a_ramp() {
        let (fs, n) = (200.0, 64usize);
        let ramp: Vec<f64> = (0..400).map(|i| 500.0 + 6.0 * i as f64).collect();
        let opts = |detrend| WelchOptions {
            segment_len: n,
            overlap: n / 2,
            detrend,
        };
        let lin = welch(&ramp, fs, opts(Detrend::Linear)).unwrap();
        let con = welch(&ramp, fs, opts(Detrend::Constant)).unwrap();
        assert!(lin.band_power(0.0, fs / 2.0) < 1e-18, "{:?}", lin.density);
        assert!(con.band_power(5.0, 50.0) > 10.0);
        let f0 = 20.0 * fs / n as f64;
        let x: Vec<f64> = ramp
            .iter()
            .enumerate()
            .map(|(i, r)| r + 2.0 * (2.0 * PI * f0 * i as f64 / fs).sin())
            .collect();
        let s = welch(&x, fs, opts(Detrend::Linear)).unwrap();
        let p = s.band_power(0.0, fs / 2.0);
        assert!((p - 2.0).abs() < 0.02 * 2.0, "{p}");
    }

    #[test]
    fn bad_inputs_are_refused_with_what_was_expected() {
        let x = vec![0.0; 100];
        let e = welch(&x, 100.0, WelchOptions::default())
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("at least 256 samples, got 100") && e.contains("segment_len = 256"),
            "{e}"
        );
        let e = welch(
            &x,
            100.0,
            WelchOptions {
                segment_len: 50,
                overlap: 50,
                ..Default::default()
            },
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("overlap below them"), "{e}");
        assert!(welch(
            &x,
            0.0,
            WelchOptions {
                segment_len: 50,
                overlap: 25,
                ..Default::default()
            }
        )
        .is_err());
        let mut y = x.clone();
        y[3] = f64::INFINITY;
        assert!(welch(
            &y,
            100.0,
            WelchOptions {
                segment_len: 50,
                overlap: 25,
                ..Default::default()
            }
        )
        .unwrap_err()
        .to_string()
        .contains("sample 3 is inf"));
    }
}
