//! One-sided power spectral density by Welch's method, for Fig. 9.
//!
//! Why Welch and not the plain periodogram the assessment weights: a single periodogram
//! of a random record has a relative scatter of 100 % per bin, which hides the shape the
//! figure is meant to show; averaging Hann-windowed, half-overlapping segments trades
//! resolution for a readable curve. The scaling keeps Parseval: the PSD integrates to the
//! mean square of the signal (tested), in (m/s²)²/Hz for an acceleration.

use rustfft::num_complex::Complex64;
use rustfft::FftPlanner;

/// Samples per segment by default: 20.48 s at 0.01 s, so 0.049 Hz resolution.
pub const DEFAULT_SEGMENT: usize = 2048;

/// A one-sided spectrum: `density[k]` at `frequencies[k]`, from 0 to the Nyquist frequency.
#[derive(Debug, Clone, PartialEq)]
pub struct Spectrum {
    pub frequencies: Vec<f64>,
    pub density: Vec<f64>,
}

impl Spectrum {
    /// ∫ PSD df by the rectangle rule on the bins (the mean square of the signal).
    pub fn integral(&self) -> f64 {
        if self.frequencies.len() < 2 {
            return 0.0;
        }
        let df = self.frequencies[1] - self.frequencies[0];
        self.density.iter().sum::<f64>() * df
    }
}

/// Welch PSD of `signal` sampled at `time_step`: Hann windows of `segment` samples (or the
/// whole signal when it is shorter) overlapping by half, one-sided, mean-square scaling.
/// An empty or one-sample signal gives an empty spectrum.
pub fn welch_psd(signal: &[f64], time_step: f64, segment: usize) -> Spectrum {
    let n = segment.min(signal.len());
    if n < 2 || !(time_step.is_finite() && time_step > 0.0) {
        return Spectrum {
            frequencies: Vec::new(),
            density: Vec::new(),
        };
    }
    let window: Vec<f64> = (0..n)
        .map(|k| 0.5 - 0.5 * (2.0 * std::f64::consts::PI * k as f64 / n as f64).cos())
        .collect();
    let window_power: f64 = window.iter().map(|w| w * w).sum();
    let fft = FftPlanner::new().plan_fft_forward(n);
    let hop = (n / 2).max(1);
    let bins = n / 2 + 1;
    let mut sum = vec![0.0; bins];
    let mut segments = 0usize;
    let mut start = 0;
    let mut buffer = vec![Complex64::new(0.0, 0.0); n];
    while start + n <= signal.len() {
        for (b, (x, w)) in buffer
            .iter_mut()
            .zip(signal[start..start + n].iter().zip(&window))
        {
            *b = Complex64::new(x * w, 0.0);
        }
        fft.process(&mut buffer);
        for (k, s) in sum.iter_mut().enumerate() {
            *s += buffer[k].norm_sqr();
        }
        segments += 1;
        start += hop;
    }
    let sampling_rate = 1.0 / time_step;
    let scale = 1.0 / (sampling_rate * window_power * segments as f64);
    let density = sum
        .iter()
        .enumerate()
        .map(|(k, s)| {
            // Every bin but DC and (for even n) Nyquist stands for its negative twin too.
            let one_sided = if k == 0 || (n.is_multiple_of(2) && k == n / 2) {
                1.0
            } else {
                2.0
            };
            one_sided * s * scale
        })
        .collect();
    let frequencies = (0..bins)
        .map(|k| k as f64 * sampling_rate / n as f64)
        .collect();
    Spectrum {
        frequencies,
        density,
    }
}

/// Root mean square about zero.
pub fn rms(signal: &[f64]) -> f64 {
    if signal.is_empty() {
        return 0.0;
    }
    (signal.iter().map(|x| x * x).sum::<f64>() / signal.len() as f64).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_sine_peaks_at_its_frequency_and_the_psd_integrates_to_the_mean_square() {
        let dt = 0.01;
        let signal: Vec<f64> = (0..8000)
            .map(|k| 0.3 * (2.0 * std::f64::consts::PI * 4.0 * k as f64 * dt).sin())
            .collect();
        let psd = welch_psd(&signal, dt, DEFAULT_SEGMENT);
        assert_eq!(psd.frequencies.len(), DEFAULT_SEGMENT / 2 + 1);
        let peak = psd
            .density
            .iter()
            .enumerate()
            .max_by(|a, b| a.1.total_cmp(b.1))
            .unwrap()
            .0;
        assert!(
            (psd.frequencies[peak] - 4.0).abs() < 0.05,
            "{}",
            psd.frequencies[peak]
        );
        let mean_square = 0.3 * 0.3 / 2.0;
        assert!(
            (psd.integral() / mean_square - 1.0).abs() < 0.02,
            "{} vs {mean_square}",
            psd.integral()
        );
    }

    #[test]
    fn a_short_signal_is_one_segment_and_an_empty_one_gives_nothing() {
        let psd = welch_psd(&[1.0, -1.0, 1.0, -1.0], 0.5, DEFAULT_SEGMENT);
        assert_eq!(psd.frequencies, vec![0.0, 0.5, 1.0]);
        assert!(welch_psd(&[], 0.01, 16).density.is_empty());
    }
}
