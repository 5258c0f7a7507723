//! Stochastic turbulence fields u (along-wind) and w (vertical) at the deck and tower load
//! points by the spectral representation method (paper eq. (2); PHYSICS.md 3.3), evaluated
//! with FFTs for the whole horizon at construction.
//!
//! Frequency grid shared by all points: ω_l = (l − ½)Δω, l = 1..N (Δω = 2πΔf, N = f_c/Δf).
//! Because the grid is shared, each point needs ONE FFT (u and w of a point share it), not
//! Deodatis' n²/2 FFTs of the double-indexed grid ω_ml.
//!
//! Deck (equally spaced points, one height, identical spectra): the spatial correlation per
//! frequency has to be C^{|j−m|} (Davenport, C = exp(−λωΔ/(2πU))). Two schemes:
//! * [`DeckCoherence::PhaseWalk`] (default): point j carries the harmonic
//!   sqrt(2S(ω_l)Δω) cos(ω_l t + θ_jl) with θ_1l ~ U(0, 2π) and θ_{j+1,l} = θ_jl + δ_jl,
//!   δ_jl i.i.d. Cauchy with scale γ_l = λω_lΔ/(2πU), wrapped to (−π, π) and drawn by the
//!   wrapped Cauchy's quantile so that a seed's field varies smoothly with U
//!   ([`wrapped_cauchy_increment`]). The Cauchy characteristic function
//!   gives E[e^{i(θ_j−θ_{j+r})}] = e^{−rγ_l} = C^r exactly, so the ensemble cross-spectrum is
//!   S·C^{|j−k|}; every point has deterministic amplitudes (its temporal PSD equals the
//!   target exactly, as in Shinozuka/Deodatis' schemes).
//! * [`DeckCoherence::CholeskyRecursion`]: the closed-form Cholesky factor G_jm (Cao, Xiang &
//!   Zhou 2000) applied on the shared grid, which reduces to the recursion
//!   X_1 = e^{iφ_1}, X_j = C X_{j−1} + sqrt(1−C²) e^{iφ_j}; per-frequency Gaussian, but the
//!   amplitude |X_j| at a point is random (its temporal PSD scatters like a periodogram).
//!
//! Towers: U(z) and the spectra vary with height, so the cross-spectral matrix
//! S_jk = sqrt(S_j S_k)·exp(−λω d_jk/(2π(U_j+U_k)/2)) (d_jk = distance between the points,
//! both towers in one matrix) is factored numerically (nalgebra Cholesky) per frequency.
//!
//! u and w are independent (no u–w cross-spectrum), the deck and tower fields are
//! independent of each other (assumption; PHYSICS.md 3.3).

use crate::error::{invalid, positive, Error};
use crate::mean_wind::MeanWind;
use crate::series::{SampleTable, Synthesiser};
use crate::spectra::{davenport_coherence, turbulence_psd_omega, Component};
use nalgebra::DMatrix;
use num_complex::Complex64;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::f64::consts::PI;

/// How the deck's spatial coherence is realised (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum DeckCoherence {
    #[default]
    PhaseWalk,
    CholeskyRecursion,
}

/// Spectral discretisation shared by the wind and wave fields.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FrequencyGrid {
    /// Sampling step of the stored fields (s).
    pub dt: f64,
    /// FFT length M = 1/(Δf dt) (rounded).
    pub fft_len: usize,
    /// Number of harmonics N below the cut-off.
    pub harmonics: usize,
    /// Effective Δω = 2π/(M dt) (rad/s).
    pub d_omega: f64,
}

impl FrequencyGrid {
    /// From the cut-off f_c (Hz), interval Δf (Hz) and sampling step dt (s). Rejects a cut-off
    /// at or beyond Nyquist, 1/(2dt).
    pub fn new(cutoff_hz: f64, df_hz: f64, dt: f64) -> Result<Self, Error> {
        positive("dt", dt)?;
        positive("cutoff_hz", cutoff_hz)?;
        positive("frequency_step_hz", df_hz)?;
        if cutoff_hz >= 0.5 / dt {
            return Err(invalid(
                "cutoff_hz",
                cutoff_hz,
                &format!(
                    "must be below the Nyquist frequency 1/(2 dt) = {} Hz",
                    0.5 / dt
                ),
            ));
        }
        if df_hz >= cutoff_hz {
            return Err(invalid(
                "frequency_step_hz",
                df_hz,
                "must be below the cut-off",
            ));
        }
        let m = (1.0 / (df_hz * dt)).round();
        if m > 5.0e7 {
            return Err(invalid(
                "frequency_step_hz",
                df_hz,
                "gives an FFT longer than 5e7 points",
            ));
        }
        let m = m as usize;
        let d_omega = 2.0 * PI / (m as f64 * dt);
        let harmonics = (2.0 * PI * cutoff_hz / d_omega).round() as usize;
        if harmonics == 0 || 2 * harmonics >= m {
            return Err(invalid(
                "cutoff_hz",
                cutoff_hz,
                "gives no harmonics or reaches Nyquist",
            ));
        }
        Ok(FrequencyGrid {
            dt,
            fft_len: m,
            harmonics,
            d_omega,
        })
    }

    /// ω_l = (l − ½)Δω for l = 1..N (index l − 1).
    pub fn omega(&self, index: usize) -> f64 {
        (index as f64 + 0.5) * self.d_omega
    }

    /// Half period M dt = 1/Δf after which the fields change sign.
    pub fn half_period(&self) -> f64 {
        self.fft_len as f64 * self.dt
    }
}

/// A point where the wind is simulated.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WindPoint {
    pub x: f64,
    pub z: f64,
}

/// Parameters of the turbulence simulation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WindFieldSpec {
    pub grid: FrequencyGrid,
    /// Davenport decay λ (paper 10).
    pub decay: f64,
    pub deck_scheme: DeckCoherence,
    pub seed: u64,
}

/// Turbulence samples for the whole horizon. Columns: deck u (n_d), deck w (n_d),
/// tower u (n_t), tower w (n_t).
#[derive(Debug, Clone, PartialEq)]
pub struct WindField {
    table: SampleTable,
    deck_count: usize,
    tower_count: usize,
}

fn rng_stream(seed: u64, stream: u64) -> ChaCha8Rng {
    let mut r = ChaCha8Rng::seed_from_u64(seed);
    r.set_stream(stream);
    r
}

fn uniform_phase(rng: &mut ChaCha8Rng) -> Complex64 {
    Complex64::from_polar(1.0, 2.0 * PI * rng.random::<f64>())
}

/// The phase increment δ of [`DeckCoherence::PhaseWalk`] between neighbouring deck points
/// for the coherence `c` = C = e^{−γ}, from the uniform number `r` ∈ [0, 1).
///
/// A Cauchy increment of scale γ taken modulo 2π is wrapped-Cauchy distributed with
/// ρ = e^{−γ} = C, whose CDF F(δ) = ½ + atan(((1 + ρ)/(1 − ρ)) tan(δ/2))/π inverts to
/// δ = 2 atan(tanh(γ/2) tan(π(r − ½))) on (−π, π) (differentiate F: the wrapped Cauchy
/// density (1 − ρ²)/(2π(1 + ρ² − 2ρ cos δ)); Mardia & Jupp, *Directional Statistics*,
/// 2000, on the wrapped Cauchy). Same distribution, so E[e^{iδ}] = C still; but drawn through this
/// quantile, δ moves by at most |Δγ/γ| rad when γ changes (|∂δ/∂γ| ≤ 1/sinh γ, and γ/sinh γ ≤ 1).
/// The earlier draw γ·tan(π(r − ½)) mod 2π moved by Δγ·|tan| — unbounded with the Cauchy
/// tail — so a 1 % change of the mean wind re-randomised the field a few hundred metres
/// along the deck: with one seed, OVTV against U jumped between neighbouring wind speeds
/// (fig. 11's single-seed study: 0.270 at U = 19.375, 0.371 at 19.531 m/s) and bisections
/// converged onto those jumps. Now one seed is one realisation that varies smoothly with
/// U, the other parameters of the coherence and the deck spacing (common random numbers
/// across a sweep; test `deck_field_varies_smoothly_with_the_mean_wind`).
pub fn wrapped_cauchy_increment(c: f64, r: f64) -> f64 {
    // tanh(γ/2) = (1 − C)/(1 + C); C ≤ 0 (no coherence) gives a uniform increment.
    let c = c.clamp(0.0, 1.0);
    let slope = (1.0 - c) / (1.0 + c);
    2.0 * (slope * (PI * (r - 0.5)).tan()).atan()
}

/// The largest wind or wave field remembered past its instance (bytes): two of each are
/// kept, so a process holds at most 4 × 256 MB of remembered fields.
pub const MEMOISED_FIELD_BYTES: usize = 256 << 20;

impl WindField {
    /// [`WindField::generate`], remembered for the life of the process by everything that
    /// defines the field (spectral grid, coherence, seed, mean-wind profile, points, sample
    /// count): cases of a sweep that differ only in what the wind does not depend on (the
    /// vehicle, its lane and speed when the horizon is the same, waves on or off, the road)
    /// share one generation, the largest cost of an environment's set-up (issue 13). The
    /// field is immutable once made, so it is shared, not copied. At most two fields of at
    /// most [`MEMOISED_FIELD_BYTES`] each are kept (the paper case's is 40 MB: 23,900
    /// samples × 210 columns); a larger field (a long horizon) is not remembered, so it goes
    /// with its instance.
    pub fn generate_memoised(
        spec: &WindFieldSpec,
        wind: &MeanWind,
        deck: &[WindPoint],
        towers: &[WindPoint],
        samples: usize,
    ) -> Result<std::sync::Arc<Self>, Error> {
        type Key = (
            WindFieldSpec,
            MeanWind,
            Vec<WindPoint>,
            Vec<WindPoint>,
            usize,
        );
        static FIELDS: vbww_memo::Memo<Key, std::sync::Arc<WindField>> = vbww_memo::Memo::new(2);
        FIELDS.get_or_try_insert_with_if(
            (*spec, *wind, deck.to_vec(), towers.to_vec(), samples),
            || Self::generate(spec, wind, deck, towers, samples).map(std::sync::Arc::new),
            |field| field.table().bytes() <= MEMOISED_FIELD_BYTES,
        )
    }

    /// Generates the fields for `samples` samples (horizon/dt + 1). `deck` are equally spaced
    /// points at one height (spacing = distance of the first two); `towers` any points.
    pub fn generate(
        spec: &WindFieldSpec,
        wind: &MeanWind,
        deck: &[WindPoint],
        towers: &[WindPoint],
        samples: usize,
    ) -> Result<Self, Error> {
        positive("coherence_decay", spec.decay)?;
        let nd = deck.len();
        let nt = towers.len();
        let mut table = SampleTable::zeros(spec.grid.dt, samples, 2 * (nd + nt));
        let grid = spec.grid;
        let n = grid.harmonics;
        let mut synth = Synthesiser::new(grid.fft_len);
        if nd > 0 {
            let z = deck[0].z;
            if z <= wind.z0 {
                return Err(invalid(
                    "deck_elevation",
                    z,
                    "must be above the roughness length",
                ));
            }
            let spacing = if nd > 1 {
                (deck[1].x - deck[0].x).abs()
            } else {
                0.0
            };
            let mean = wind.speed_at(z);
            let amp_u: Vec<f64> = (0..n)
                .map(|l| {
                    (2.0 * turbulence_psd_omega(Component::U, grid.omega(l), z, mean, wind.u_star)
                        * grid.d_omega)
                        .sqrt()
                })
                .collect();
            let amp_w: Vec<f64> = (0..n)
                .map(|l| {
                    (2.0 * turbulence_psd_omega(Component::W, grid.omega(l), z, mean, wind.u_star)
                        * grid.d_omega)
                        .sqrt()
                })
                .collect();
            let coh: Vec<f64> = (0..n)
                .map(|l| davenport_coherence(grid.omega(l), spacing, mean, spec.decay))
                .collect();
            let mut rng_u = rng_stream(spec.seed, 1);
            let mut rng_w = rng_stream(spec.seed, 2);
            // Current per-frequency phasors X_j(l) of u and w.
            let mut xu = vec![Complex64::new(0.0, 0.0); n];
            let mut xw = vec![Complex64::new(0.0, 0.0); n];
            let mut pu = vec![Complex64::new(0.0, 0.0); n];
            let mut pw = vec![Complex64::new(0.0, 0.0); n];
            for j in 0..nd {
                for (x, rng) in [(&mut xu, &mut rng_u), (&mut xw, &mut rng_w)] {
                    for l in 0..n {
                        x[l] = if j == 0 {
                            uniform_phase(rng)
                        } else {
                            match spec.deck_scheme {
                                DeckCoherence::PhaseWalk => {
                                    let r: f64 = rng.random();
                                    x[l] * Complex64::from_polar(
                                        1.0,
                                        wrapped_cauchy_increment(coh[l], r),
                                    )
                                }
                                DeckCoherence::CholeskyRecursion => {
                                    // G_jm = C^{j−m} sqrt(1−C²) (m ≥ 2), C^{j−1} (m = 1):
                                    // X_j = C X_{j−1} + sqrt(1 − C²) e^{iφ_j}.
                                    let c = coh[l];
                                    c * x[l] + (1.0 - c * c).sqrt() * uniform_phase(rng)
                                }
                            }
                        };
                    }
                }
                for l in 0..n {
                    pu[l] = amp_u[l] * xu[l];
                    pw[l] = amp_w[l] * xw[l];
                }
                synth.synthesise_pair(&pu, &pw, &mut table, j, Some(nd + j));
            }
        }
        if nt > 0 {
            for (i, p) in towers.iter().enumerate() {
                if p.z <= wind.z0 {
                    return Err(invalid(
                        &format!("tower point {i} z"),
                        p.z,
                        "must be above the roughness length",
                    ));
                }
            }
            let means: Vec<f64> = towers.iter().map(|p| wind.speed_at(p.z)).collect();
            let mut rng_u = rng_stream(spec.seed, 3);
            let mut rng_w = rng_stream(spec.seed, 4);
            // X[point][l] for u and w.
            let mut xu = vec![vec![Complex64::new(0.0, 0.0); n]; nt];
            let mut xw = vec![vec![Complex64::new(0.0, 0.0); n]; nt];
            let mut phases = vec![Complex64::new(0.0, 0.0); nt];
            for l in 0..n {
                let omega = grid.omega(l);
                for (comp, x, rng) in [
                    (Component::U, &mut xu, &mut rng_u),
                    (Component::W, &mut xw, &mut rng_w),
                ] {
                    let s: Vec<f64> = towers
                        .iter()
                        .zip(&means)
                        .map(|(p, &u)| turbulence_psd_omega(comp, omega, p.z, u, wind.u_star))
                        .collect();
                    let mut csd = DMatrix::<f64>::zeros(nt, nt);
                    for a in 0..nt {
                        for b in 0..=a {
                            let d = ((towers[a].x - towers[b].x).powi(2)
                                + (towers[a].z - towers[b].z).powi(2))
                            .sqrt();
                            let c = davenport_coherence(
                                omega,
                                d,
                                0.5 * (means[a] + means[b]),
                                spec.decay,
                            );
                            let v = (s[a] * s[b]).sqrt() * c * 2.0 * grid.d_omega;
                            csd[(a, b)] = v;
                            csd[(b, a)] = v;
                        }
                    }
                    let lower = cholesky_with_jitter(csd).map_err(|why| {
                        invalid(
                            "tower cross-spectral matrix",
                            format!("at {omega} rad/s"),
                            &why,
                        )
                    })?;
                    for ph in phases.iter_mut() {
                        *ph = uniform_phase(rng);
                    }
                    for a in 0..nt {
                        let mut acc = Complex64::new(0.0, 0.0);
                        for (b, ph) in phases.iter().enumerate().take(a + 1) {
                            acc += lower[(a, b)] * ph;
                        }
                        x[a][l] = acc;
                    }
                }
            }
            for a in 0..nt {
                synth.synthesise_pair(
                    &xu[a],
                    &xw[a],
                    &mut table,
                    2 * nd + a,
                    Some(2 * nd + nt + a),
                );
            }
        }
        Ok(WindField {
            table,
            deck_count: nd,
            tower_count: nt,
        })
    }

    pub fn table(&self) -> &SampleTable {
        &self.table
    }
    pub fn deck_count(&self) -> usize {
        self.deck_count
    }
    pub fn tower_count(&self) -> usize {
        self.tower_count
    }
    pub fn deck_u_column(&self, j: usize) -> usize {
        j
    }
    pub fn deck_w_column(&self, j: usize) -> usize {
        self.deck_count + j
    }
    pub fn tower_u_column(&self, j: usize) -> usize {
        2 * self.deck_count + j
    }
    pub fn tower_w_column(&self, j: usize) -> usize {
        2 * self.deck_count + self.tower_count + j
    }
}

/// Relative diagonal jitters tried in turn when round-off (very high coherence) makes a
/// positive semi-definite matrix fail the factorisation. A matrix that still fails at the
/// last one is not a cross-spectral matrix, and trying larger ones would change the field.
const JITTERS: [f64; 6] = [0.0, 1e-12, 1e-10, 1e-8, 1e-6, 1e-4];

/// Lower Cholesky factor; a positive semi-definite matrix that fails (round-off at very
/// high coherence) gets a relative diagonal jitter of 1e-12, 1e-10, ... up to 1e-4. A matrix
/// with a non-finite entry (a mean wind of 1e300 m/s gives one) or one that fails every
/// jitter is an error: before, the jitter loop ran for ever on it.
pub(crate) fn cholesky_with_jitter(m: DMatrix<f64>) -> Result<DMatrix<f64>, String> {
    if let Some(bad) = m.iter().find(|x| !x.is_finite()) {
        return Err(format!("has the non-finite entry {bad}"));
    }
    let scale = (0..m.nrows()).map(|i| m[(i, i)]).fold(0.0, f64::max);
    if scale == 0.0 {
        return Ok(DMatrix::zeros(m.nrows(), m.ncols()));
    }
    for jitter in JITTERS {
        let mut a = m.clone();
        for i in 0..a.nrows() {
            a[(i, i)] += jitter * scale;
        }
        if let Some(c) = a.cholesky() {
            return Ok(c.l());
        }
    }
    Err(format!(
        "is not positive semi-definite (Cholesky fails even with a relative jitter of {:e})",
        JITTERS[JITTERS.len() - 1]
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// E[e^{ikδ}] over r uniform, by the midpoint rule on a fine grid of r: the quantile
    /// maps the uniform measure onto the increment's distribution, so this is its
    /// characteristic function at k.
    fn characteristic(c: f64, k: f64) -> Complex64 {
        let n = 400_000;
        let sum: Complex64 = (0..n)
            .map(|i| {
                let r = (i as f64 + 0.5) / n as f64;
                Complex64::from_polar(1.0, k * wrapped_cauchy_increment(c, r))
            })
            .sum();
        sum / n as f64
    }

    #[test]
    fn the_phase_walk_increment_is_wrapped_cauchy_with_the_target_coherence() {
        // The wrapped Cauchy's characteristic function is ρ^|k| (a Cauchy's e^{−γ|k|} at
        // integer k): the first gives the Davenport coherence C between neighbours, the
        // second a property the previous draw (Cauchy mod 2π) had as well.
        for c in [0.02, 0.3, 0.7, 0.95] {
            for k in [1.0, 2.0, 3.0] {
                let phi = characteristic(c, k);
                let expected = c.powf(k);
                assert!(
                    (phi.re - expected).abs() < 1e-4 && phi.im.abs() < 1e-9,
                    "C = {c}, k = {k}: E[e^(ik delta)] = {phi}, expected {expected}"
                );
            }
        }
        // No coherence: uniform on the circle; full coherence: no increment.
        assert!(characteristic(0.0, 1.0).norm() < 1e-5);
        assert!(wrapped_cauchy_increment(1.0, 0.123).abs() < 1e-15);
        assert!(wrapped_cauchy_increment(1.0, 0.0).abs() < 1e-15);
    }

    #[test]
    fn the_phase_walk_increment_moves_little_when_the_coherence_moves() {
        // |∂δ/∂ln γ| ≤ γ/sinh γ ≤ 1 for every r, so a 1 % change of γ (of U) moves δ by at
        // most 0.01 rad, whatever the tail of r.
        for &c in &[0.01, 0.2, 0.6, 0.9, 0.99] {
            let gamma: f64 = -f64::ln(c);
            let c2 = (-(gamma * 1.01)).exp();
            for i in 0..10_000 {
                let r = (i as f64 + 0.5) / 10_000.0;
                let d = wrapped_cauchy_increment(c, r) - wrapped_cauchy_increment(c2, r);
                assert!(d.abs() <= 0.0101, "C = {c}, r = {r}: δ moved by {d}");
            }
        }
    }

    #[test]
    fn a_remembered_field_is_the_generated_one_and_only_for_the_same_inputs() {
        let grid = FrequencyGrid::new(1.0, 0.01, 0.05).unwrap();
        let spec = WindFieldSpec {
            grid,
            decay: 10.0,
            deck_scheme: DeckCoherence::PhaseWalk,
            seed: 77,
        };
        let wind =
            MeanWind::from_speed_at(12.0, 45.0, crate::mean_wind::Roughness::Fixed { z0: 0.01 })
                .unwrap();
        let deck: Vec<WindPoint> = (0..5)
            .map(|j| WindPoint {
                x: 14.0 * j as f64,
                z: 45.0,
            })
            .collect();
        let towers = [WindPoint { x: 0.0, z: 60.0 }];
        let first = WindField::generate_memoised(&spec, &wind, &deck, &towers, 400).unwrap();
        let again = WindField::generate_memoised(&spec, &wind, &deck, &towers, 400).unwrap();
        assert!(std::sync::Arc::ptr_eq(&first, &again), "not remembered");
        let fresh = WindField::generate(&spec, &wind, &deck, &towers, 400).unwrap();
        assert_eq!(*first, fresh);
        let other_seed = WindFieldSpec { seed: 78, ..spec };
        let other = WindField::generate_memoised(&other_seed, &wind, &deck, &towers, 400).unwrap();
        assert_ne!(*other, fresh);
        let faster =
            MeanWind::from_speed_at(12.5, 45.0, crate::mean_wind::Roughness::Fixed { z0: 0.01 })
                .unwrap();
        let other = WindField::generate_memoised(&spec, &faster, &deck, &towers, 400).unwrap();
        assert_ne!(*other, fresh);
        let longer = WindField::generate_memoised(&spec, &wind, &deck, &towers, 401).unwrap();
        assert_eq!(longer.table().samples(), 401);
    }

    #[test]
    fn cholesky_of_a_non_finite_matrix_is_an_error_not_a_hang() {
        // Issue 12 U1: U = 1e300 made this loop for ever.
        let mut m = DMatrix::<f64>::identity(3, 3);
        m[(1, 1)] = f64::INFINITY;
        assert!(cholesky_with_jitter(m).unwrap_err().contains("non-finite"));
        let mut nan = DMatrix::<f64>::identity(2, 2);
        nan[(0, 1)] = f64::NAN;
        nan[(1, 0)] = f64::NAN;
        assert!(cholesky_with_jitter(nan).is_err());
    }

    #[test]
    fn cholesky_of_an_indefinite_matrix_is_an_error() {
        let m = DMatrix::from_row_slice(2, 2, &[1.0, 2.0, 2.0, 1.0]);
        assert!(cholesky_with_jitter(m)
            .unwrap_err()
            .contains("not positive semi-definite"));
    }

    #[test]
    fn cholesky_of_a_singular_psd_matrix_succeeds_with_jitter() {
        // Fully coherent points: rank one, fails without jitter, factors with it.
        let m = DMatrix::from_element(3, 3, 2.0);
        let l = cholesky_with_jitter(m.clone()).unwrap();
        let back = &l * l.transpose();
        assert!((back - m).abs().max() < 1e-6);
    }
}
