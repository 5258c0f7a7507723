//! Road roughness (PHYSICS.md 5 and 12.3).
//!
//! PSD, one-sided, in spatial frequency n (cycle/m):
//! `phi(n) = A_r (n / n0)^-2`, `n1 <= n <= n2`, `n0 = 1/(2 pi)` cycle/m, A_r in m^3/cycle.
//! The variance is `sigma^2 = A_r n0^2 (1/n1 - 1/n2)` (PHYSICS.md 12.3).
//!
//! Conventions for the class value (they differ by factors of 4 and 2 pi: do not mix them):
//! * [`RoughnessConvention::VbiTable`] (default): the class table the vehicle-bridge
//!   literature prints in m^3/cycle at n0 = 1/(2 pi) (very good 0-2, good 2-8, average 8-32,
//!   poor 32-128 x 1e-6; Hindawi Adv. Civ. Eng. 2022, art. 9946957, Table 7), very poor
//!   128-512 by extension; class values 1, 4, 16, 64, 256 x 1e-6 m^3/cycle (middle of 0-2,
//!   geometric means above). Default because it is the reading that reproduces the paper's
//!   road-dependent results with this vehicle model (crates/vehicle/README.md, "Calibration"):
//!   the case study's comfort level (not uncomfortable at U = 10 m/s) and lateral rms, and the
//!   sedan's RSC at very good and poor roads in Fig. 18; the Dodds & Robson classes are 4x
//!   rougher and give the truck an OVTV of 0.55 at U = 10 m/s (paper 0.165).
//! * [`RoughnessConvention::PerCycle`]: A_r = phi(n0) in m^3/cycle, classes of
//!   Dodds & Robson (1973) as used by the Cai-Chen group, geometric means of the class ranges
//!   (very good 2-8, good 8-32, average 32-128, poor 128-512, very poor 512-2048 x 1e-6):
//!   4, 16, 64, 256, 1024 x 1e-6 m^3/cycle.
//! * [`RoughnessConvention::PerRadian`]: the table "very good 0-2, good 2-8, average 8-32, poor
//!   32-128 (very poor 128-512)" read as Phi(Omega0 = 1 rad/m) in m^3/rad; A_r = 2 pi Phi0.
//!   Class values: 1, 4, 16, 64, 256 x 1e-6 m^3/rad (middle of 0-2, geometric means above).
//! * [`RoughnessConvention::Iso8608`]: G_d(n0 = 0.1 cycle/m), waviness 2, classes A-E =
//!   16, 64, 256, 1024, 4096 x 1e-6 m^3; A_r = G_d (0.1 * 2 pi)^2 = 0.3948 G_d.
//!
//! Generation: harmonic superposition evaluated by one inverse FFT,
//! `r(x) = sum_k sqrt(2 phi(n_k) dn) cos(2 pi n_k x + theta_k)` with deterministic amplitudes
//! and random phases theta_k ~ U(0, 2 pi) (seeded ChaCha8), n_k = k dn in [n1, n2], on a grid
//! of spacing `dx`; the slope r'(x) comes from a second inverse FFT of the exact derivative.
//! Between grid points both are interpolated linearly.
//!
//! Tracks: each lane has two wheel tracks (the driver's left and right). The right track's
//! coefficients are `c_R = rho c_L + sqrt(1 - rho^2) c_indep` with coherence parameter
//! `rho` (default 0: independent tracks; 1: identical tracks, no roll input). All vehicles of a
//! lane share its tracks.
//!
//! Along the lane the track is defined over the distance travelled `s` from the start of the
//! approach: smooth (r = 0) over `[0, smooth_length]` (where the vehicles start), a raised-cosine
//! ramp to full roughness over `ramp_length`, then full roughness over the rest of the
//! approach, the bridge and an exit length, and smooth again beyond the record.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rustfft::num_complex::Complex;
use rustfft::FftPlanner;
use serde::{Deserialize, Serialize};

use crate::error::{invalid, Error};

/// Road condition classes of the paper (very good ... very poor).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RoadClass {
    VeryGood,
    Good,
    Average,
    Poor,
    VeryPoor,
}

/// How the class value is read (module docs).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RoughnessConvention {
    VbiTable,
    PerCycle,
    PerRadian,
    Iso8608,
}

impl RoughnessConvention {
    /// Every convention, in the order of their names in scenario files and FMU parameters.
    pub const ALL: [RoughnessConvention; 4] = [
        RoughnessConvention::VbiTable,
        RoughnessConvention::PerCycle,
        RoughnessConvention::PerRadian,
        RoughnessConvention::Iso8608,
    ];

    /// The name used in TOML files and the fleet unit's `roadConvention` parameter.
    pub fn name(self) -> &'static str {
        match self {
            RoughnessConvention::VbiTable => "vbi_table",
            RoughnessConvention::PerCycle => "per_cycle",
            RoughnessConvention::PerRadian => "per_radian",
            RoughnessConvention::Iso8608 => "iso8608",
        }
    }

    /// The convention of a name, or an error listing the valid names.
    pub fn from_name(name: &str) -> Result<Self, Error> {
        Self::ALL
            .into_iter()
            .find(|c| c.name() == name)
            .ok_or_else(|| {
                invalid(
                    "road",
                    "convention",
                    format!("'{name}'"),
                    &format!("expected one of {}", Self::ALL.map(|c| c.name()).join(", ")),
                )
            })
    }
}

/// n0 = 1/(2 pi) cycle/m.
pub const N0: f64 = 1.0 / (2.0 * std::f64::consts::PI);

impl RoadClass {
    fn index(self) -> usize {
        match self {
            RoadClass::VeryGood => 0,
            RoadClass::Good => 1,
            RoadClass::Average => 2,
            RoadClass::Poor => 3,
            RoadClass::VeryPoor => 4,
        }
    }

    /// Roughness coefficient A_r = phi(n0) (m^3/cycle) of this class in a convention.
    pub fn roughness_coefficient(self, convention: RoughnessConvention) -> f64 {
        let i = self.index();
        match convention {
            RoughnessConvention::VbiTable => [1.0e-6, 4.0e-6, 16.0e-6, 64.0e-6, 256.0e-6][i],
            RoughnessConvention::PerCycle => [4.0e-6, 16.0e-6, 64.0e-6, 256.0e-6, 1024.0e-6][i],
            RoughnessConvention::PerRadian => {
                2.0 * std::f64::consts::PI * [1.0e-6, 4.0e-6, 16.0e-6, 64.0e-6, 256.0e-6][i]
            }
            RoughnessConvention::Iso8608 => {
                let gd = [16.0e-6, 64.0e-6, 256.0e-6, 1024.0e-6, 4096.0e-6][i];
                gd * (0.1 / N0).powi(2)
            }
        }
    }
}

/// Road roughness settings of a fleet.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RoadSpec {
    /// false: perfectly smooth road everywhere.
    pub enabled: bool,
    pub class: RoadClass,
    pub convention: RoughnessConvention,
    /// Explicit A_r (m^3/cycle, per-cycle convention), overriding the class.
    pub roughness_coefficient: Option<f64>,
    /// Band n1..n2 (cycle/m). Default 0.005..3 (wavelengths 0.33-200 m, PHYSICS.md 5).
    pub lowest_wavenumber: f64,
    pub highest_wavenumber: f64,
    /// Grid spacing of the generated profile (m).
    pub spacing: f64,
    /// Left/right coherence rho in [0, 1].
    pub track_coherence: f64,
    /// Roughness ramp-in length on the approach (m).
    pub ramp_length: f64,
    /// Length of full roughness on the approach before the bridge (m).
    pub rough_approach_length: f64,
    /// Rough road beyond the far end of the bridge (m).
    pub exit_length: f64,
}

impl Default for RoadSpec {
    fn default() -> Self {
        RoadSpec {
            enabled: true,
            class: RoadClass::Good,
            convention: RoughnessConvention::VbiTable,
            roughness_coefficient: None,
            lowest_wavenumber: 0.005,
            highest_wavenumber: 3.0,
            spacing: 0.05,
            track_coherence: 0.0,
            ramp_length: 20.0,
            rough_approach_length: 100.0,
            exit_length: 100.0,
        }
    }
}

impl RoadSpec {
    /// A_r in m^3/cycle.
    pub fn coefficient(&self) -> f64 {
        self.roughness_coefficient
            .unwrap_or_else(|| self.class.roughness_coefficient(self.convention))
    }

    /// Standard deviation of the fully rough profile (m), PHYSICS.md 12.3.
    pub fn standard_deviation(&self) -> f64 {
        (self.coefficient()
            * N0
            * N0
            * (1.0 / self.lowest_wavenumber - 1.0 / self.highest_wavenumber))
            .sqrt()
    }

    /// One-sided PSD phi(n) (m^3/cycle) inside the band, 0 outside.
    pub fn psd(&self, n: f64) -> f64 {
        if n < self.lowest_wavenumber || n > self.highest_wavenumber {
            0.0
        } else {
            self.coefficient() * (n / N0).powi(-2)
        }
    }

    pub fn validate(&self) -> Result<(), Error> {
        let ctx = "road";
        let positive = |name: &str, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(invalid(ctx, name, v, "must be finite and positive"))
            }
        };
        if let Some(a) = self.roughness_coefficient {
            positive("roughness_coefficient", a)?;
        }
        positive("lowest_wavenumber", self.lowest_wavenumber)?;
        positive("spacing", self.spacing)?;
        if self.highest_wavenumber.partial_cmp(&self.lowest_wavenumber)
            != Some(std::cmp::Ordering::Greater)
        {
            return Err(invalid(
                ctx,
                "highest_wavenumber",
                self.highest_wavenumber,
                "must exceed lowest_wavenumber",
            ));
        }
        if self.highest_wavenumber > 0.5 / self.spacing {
            return Err(invalid(
                ctx,
                "highest_wavenumber",
                self.highest_wavenumber,
                "must be below the grid Nyquist 1/(2 spacing)",
            ));
        }
        if !(0.0..=1.0).contains(&self.track_coherence) {
            return Err(invalid(
                ctx,
                "track_coherence",
                self.track_coherence,
                "must lie in [0, 1]",
            ));
        }
        for (name, v) in [
            ("ramp_length", self.ramp_length),
            ("rough_approach_length", self.rough_approach_length),
            ("exit_length", self.exit_length),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(invalid(ctx, name, v, "must be finite and non-negative"));
            }
        }
        Ok(())
    }
}

/// One wheel track: height and slope on a grid in the distance travelled s.
#[derive(Debug, Clone)]
pub struct RoadTrack {
    spacing: f64,
    height: Vec<f64>,
    slope: Vec<f64>,
    /// `[height, slope]` interleaved: one cache line per lookup in the step loop.
    interleaved: Vec<[f64; 2]>,
}

impl RoadTrack {
    /// A perfectly smooth track.
    pub fn smooth() -> Self {
        RoadTrack::from_samples(1.0, vec![0.0; 2], vec![0.0; 2])
    }

    fn from_samples(spacing: f64, height: Vec<f64>, slope: Vec<f64>) -> Self {
        let interleaved = height.iter().zip(&slope).map(|(&h, &s)| [h, s]).collect();
        RoadTrack {
            spacing,
            height,
            slope,
            interleaved,
        }
    }

    /// Height r(s) (m) and slope r'(s) (-), linear interpolation, zero outside the record.
    #[inline]
    pub fn at(&self, s: f64) -> (f64, f64) {
        let p = s / self.spacing;
        if p.is_nan() || p < 0.0 {
            return (0.0, 0.0);
        }
        let i = p as usize;
        if i + 1 >= self.interleaved.len() {
            return (0.0, 0.0);
        }
        let t = p - i as f64;
        let (a, b) = (self.interleaved[i], self.interleaved[i + 1]);
        (a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1]))
    }

    /// Record length (m).
    pub fn length(&self) -> f64 {
        (self.height.len() - 1) as f64 * self.spacing
    }

    /// The raw grid values (height, slope).
    pub fn samples(&self) -> (&[f64], &[f64], f64) {
        (&self.height, &self.slope, self.spacing)
    }
}

/// Generates the left and right tracks of one lane over `[0, length]` of distance travelled,
/// smooth over `[0, smooth_length]`, ramped in over the next `spec.ramp_length`.
/// `stream` separates lanes: the same `(seed, stream)` gives the same tracks.
pub fn generate_lane_tracks(
    spec: &RoadSpec,
    length: f64,
    smooth_length: f64,
    seed: u64,
    stream: u64,
) -> Result<[RoadTrack; 2], Error> {
    spec.validate()?;
    if !(length.is_finite() && length > 0.0) {
        return Err(invalid(
            "road",
            "length",
            length,
            "must be finite and positive",
        ));
    }
    if !spec.enabled {
        return Ok([RoadTrack::smooth(), RoadTrack::smooth()]);
    }
    let dx = spec.spacing;
    let points = (length / dx).ceil() as usize + 2;
    // The FFT period must hold the record and resolve n1 with several lines below it.
    let period_points = points
        .max((8.0 / (spec.lowest_wavenumber * dx)) as usize)
        .next_power_of_two();
    let dn = 1.0 / (period_points as f64 * dx);
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(stream);
    let rho = spec.track_coherence;
    let mix = (1.0 - rho * rho).sqrt();
    let mut left = vec![Complex::new(0.0, 0.0); period_points];
    let mut right = vec![Complex::new(0.0, 0.0); period_points];
    let two_pi = 2.0 * std::f64::consts::PI;
    for k in 1..period_points / 2 {
        let n = k as f64 * dn;
        let phase_left = two_pi * rng.random::<f64>();
        let phase_other = two_pi * rng.random::<f64>();
        let phi = spec.psd(n);
        if phi == 0.0 {
            continue;
        }
        let amplitude = (2.0 * phi * dn).sqrt();
        let cl = Complex::from_polar(amplitude, phase_left);
        left[k] = cl;
        right[k] = cl * rho + Complex::from_polar(amplitude, phase_other) * mix;
    }
    let mut planner = FftPlanner::<f64>::new();
    let fft = planner.plan_fft_inverse(period_points);
    let ramp_start = smooth_length;
    let ramp_end = smooth_length + spec.ramp_length;
    let tracks = [left, right].map(|coefficients| {
        // Slope coefficients: d/dx of c e^{i 2 pi n x} = i 2 pi n c e^{...}.
        let mut slope: Vec<Complex<f64>> = coefficients
            .iter()
            .enumerate()
            .map(|(k, c)| c * Complex::new(0.0, two_pi * k as f64 * dn))
            .collect();
        let mut height = coefficients;
        fft.process(&mut height);
        fft.process(&mut slope);
        let mut h = Vec::with_capacity(points);
        let mut sl = Vec::with_capacity(points);
        for j in 0..points {
            let s = j as f64 * dx;
            // Raised-cosine ramp w(s) and its derivative (product rule for the slope).
            let (w, dw) = if s <= ramp_start {
                (0.0, 0.0)
            } else if s >= ramp_end {
                (1.0, 0.0)
            } else {
                let t = (s - ramp_start) / spec.ramp_length;
                let arg = std::f64::consts::PI * t;
                (
                    0.5 * (1.0 - arg.cos()),
                    0.5 * std::f64::consts::PI * arg.sin() / spec.ramp_length,
                )
            };
            let r = height[j].re;
            h.push(w * r);
            sl.push(w * slope[j].re + dw * r);
        }
        RoadTrack::from_samples(dx, h, sl)
    });
    Ok(tracks)
}
