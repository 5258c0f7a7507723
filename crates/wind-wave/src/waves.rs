//! Irregular linear waves at the two foundations (paper eqs. (7)–(10); PHYSICS.md 4.1–4.2)
//! and Morison loads on the pile groups (paper eqs. (13)–(15); PHYSICS.md 4.3–4.4).
//!
//! Waves travel along +y (with the mean wind). Components i = 1..N_f on bins of width
//! Δω = 2πΔf over (0, 2πf_c]; amplitude a_i = sqrt(2 S_η(ω_i) Δω) at the bin centre ω_i; the
//! frequency ω̃_i is random within bin i: one of R equally spaced sub-bin centres, drawn
//! uniformly (R ≥ 2 and R ≥ horizon·Δf, so the field never repeats within the horizon; it
//! is anti-periodic with R/Δf); k̃_i from ω̃_i by the dispersion relation; ε_i ~ U(0, 2π).
//! The two foundations get independent realisations (paper: 700 m apart).
//!
//! Kinematics (Airy): u = Σ a ω̃ T(z) cos(k̃y − ω̃t + ε), u̇ = Σ a ω̃² T(z) sin(k̃y − ω̃t + ε),
//! T(z) = cosh(k̃(h+z))/sinh(k̃h), evaluated from the seabed up to z = 0 (still water; no
//! stretching: Airy theory is not defined above the SWL, and the pile-cap bottom is far above
//! any crest).
//!
//! What is stored (time-major, sampled every dt, FFT-synthesised): per foundation η at the
//! group centre; the wave part of the INERTIA load lumped to each pile level, already summed
//! over the group (linear in the waves, so the sum over piles and the depth integral with the
//! linear shape functions N_a are done per frequency, in closed form); and u at every
//! (pile row y, quadrature depth) for the nonlinear relative-velocity DRAG, which is
//! evaluated in the step.
//!
//! Lumping: the pile between levels is a chain of linear elements; a load per unit length
//! f(z) goes to level a as ∫ N_a f dz, by `gauss_points`-point Gauss–Legendre per element
//! (drag) or exactly (inertia). The pile motion (velocity, acceleration at the levels, the
//! inputs) is interpolated linearly between levels.

use crate::error::{invalid, non_negative, positive, Error};
use crate::series::{SampleTable, Synthesiser};
use crate::spectra::{wave_number, TmaSpectrum};
use crate::wind_field::FrequencyGrid;
use num_complex::Complex64;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::f64::consts::PI;
use vbww_layout::PileOffset;

/// Sea-state and Morison parameters.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default)]
pub struct WaveParams {
    /// TMA peak enhancement γ (paper 3.3).
    pub gamma: f64,
    /// Fetch F (m) (paper 200 km).
    pub fetch: f64,
    /// Cut-off frequency (Hz) (paper 2 Hz).
    pub cutoff_hz: f64,
    /// Lower cut-off (Hz): components whose bin centre is below it get no energy (default 0;
    /// the TMA density vanishes there anyway).
    pub low_cutoff_hz: f64,
    /// Minimum number of sub-bins R for the random frequencies (≥ 2).
    pub min_subdivisions: usize,
    /// Morison drag coefficient C_D (paper 1.2).
    pub drag_coefficient: f64,
    /// Morison inertia coefficient C_M (paper 1.5).
    pub inertia_coefficient: f64,
    /// Water density ρ_w (kg/m³) (not given in the paper; 1025).
    pub water_density: f64,
    /// Gauss points per pile element for the drag integral.
    pub gauss_points: usize,
    /// Bonakdar et al. (2015) shelter coefficient K_z applied to piles with another pile
    /// upstream (along y) in their row. Formula not recovered: default 1 (PHYSICS.md 12.5).
    pub shelter_factor: f64,
    /// Bonakdar et al. (2015) interference coefficient K_g applied to piles with a side-by-side
    /// neighbour (same y). Formula not recovered: default 1 (PHYSICS.md 12.5).
    pub interference_factor: f64,
    /// Apply the added-mass term −ρ_w (C_M − 1) A ü_b of eq. (13). Off by default: the
    /// prototype bridge (BRIDGE-DATA.md §4, crates/bridge `pile_water`) already carries the
    /// piles' hydrodynamic added mass ρ_w C_a A (C_a = 1) in its structural mass, and counting
    /// it again here would add it twice. Turn on for a bridge model without it.
    pub added_mass_term: bool,
    /// Replace the TMA sea by one regular wave (for verification): height H (m) and the
    /// period T (s), snapped to the nearest grid frequency.
    pub regular_wave: Option<(f64, f64)>,
}

impl Default for WaveParams {
    fn default() -> Self {
        WaveParams {
            gamma: 3.3,
            fetch: 200e3,
            cutoff_hz: 2.0,
            low_cutoff_hz: 0.0,
            min_subdivisions: 2,
            drag_coefficient: 1.2,
            inertia_coefficient: 1.5,
            water_density: 1025.0,
            gauss_points: 3,
            shelter_factor: 1.0,
            interference_factor: 1.0,
            added_mass_term: false,
            regular_wave: None,
        }
    }
}

impl WaveParams {
    pub fn validate(&self) -> Result<(), Error> {
        positive("waves.gamma", self.gamma)?;
        positive("waves.fetch", self.fetch)?;
        positive("waves.cutoff_hz", self.cutoff_hz)?;
        non_negative("waves.low_cutoff_hz", self.low_cutoff_hz)?;
        if self.min_subdivisions < 2 {
            return Err(invalid(
                "waves.min_subdivisions",
                self.min_subdivisions,
                "must be at least 2",
            ));
        }
        non_negative("waves.drag_coefficient", self.drag_coefficient)?;
        positive("waves.inertia_coefficient", self.inertia_coefficient)?;
        positive("waves.water_density", self.water_density)?;
        if !(1..=5).contains(&self.gauss_points) {
            return Err(invalid(
                "waves.gauss_points",
                self.gauss_points,
                "must be 1..=5",
            ));
        }
        positive("waves.shelter_factor", self.shelter_factor)?;
        positive("waves.interference_factor", self.interference_factor)?;
        if let Some((h, t)) = self.regular_wave {
            positive("waves.regular_wave.height", h)?;
            positive("waves.regular_wave.period", t)?;
        }
        Ok(())
    }
}

/// Gauss–Legendre nodes and weights on [−1, 1].
fn gauss_legendre(n: usize) -> (Vec<f64>, Vec<f64>) {
    match n {
        1 => (vec![0.0], vec![2.0]),
        2 => {
            let a = 1.0 / 3f64.sqrt();
            (vec![-a, a], vec![1.0, 1.0])
        }
        3 => {
            let a = (0.6f64).sqrt();
            (vec![-a, 0.0, a], vec![5.0 / 9.0, 8.0 / 9.0, 5.0 / 9.0])
        }
        4 => {
            let a = (3.0 / 7.0 - 2.0 / 7.0 * (1.2f64).sqrt()).sqrt();
            let b = (3.0 / 7.0 + 2.0 / 7.0 * (1.2f64).sqrt()).sqrt();
            let wa = (18.0 + 30f64.sqrt()) / 36.0;
            let wb = (18.0 - 30f64.sqrt()) / 36.0;
            (vec![-b, -a, a, b], vec![wb, wa, wa, wb])
        }
        _ => {
            let a = (5.0 - 2.0 * (10.0f64 / 7.0).sqrt()).sqrt() / 3.0;
            let b = (5.0 + 2.0 * (10.0f64 / 7.0).sqrt()).sqrt() / 3.0;
            let wa = (322.0 + 13.0 * 70f64.sqrt()) / 900.0;
            let wb = (322.0 - 13.0 * 70f64.sqrt()) / 900.0;
            (vec![-b, -a, 0.0, a, b], vec![wb, wa, 128.0 / 225.0, wa, wb])
        }
    }
}

/// cosh(k s)/sinh(k h) and sinh(k s)/sinh(k h) for 0 ≤ s ≤ h, overflow-free.
fn profile(k: f64, s: f64, h: f64) -> (f64, f64) {
    if k * h < 1e-8 {
        // Shallow limit: cosh ≈ 1, sinh(ks) ≈ ks; ratio to sinh(kh) ≈ kh.
        return (1.0 / (k * h), s / h);
    }
    let denom = 1.0 - (-2.0 * k * h).exp();
    let a = (k * (s - h)).exp();
    let b = (-k * (s + h)).exp();
    ((a + b) / denom, (a - b) / denom)
}

/// Geometry of one pile group and its quadrature: shared by both foundations.
#[derive(Debug, Clone, PartialEq)]
pub struct PileGroupGeometry {
    /// Level elevations (m), from z = 0 down to the seabed −h.
    pub levels: Vec<f64>,
    pub depth: f64,
    pub diameter: f64,
    /// Distinct pile-row positions y (m) and the summed group factors of the piles there.
    pub rows_y: Vec<f64>,
    pub rows_factor: Vec<f64>,
    pub pile_count: usize,
    /// Quadrature points: (z, element index (upper level a = e, lower a = e+1), weight·N_a
    /// for the upper level, weight·N_{a+1} for the lower level, N_upper).
    quad: Vec<(f64, usize, f64, f64, f64)>,
}

impl PileGroupGeometry {
    pub fn new(
        levels: Vec<f64>,
        depth: f64,
        diameter: f64,
        piles: &[PileOffset],
        params: &WaveParams,
    ) -> Result<Self, Error> {
        positive("water_depth", depth)?;
        positive("pile_diameter", diameter)?;
        if levels.len() < 2 {
            return Err(invalid("pile_levels", levels.len(), "need at least 2"));
        }
        // Group factors per pile (PHYSICS.md 4.4): sheltered if another pile of its row lies
        // upstream (smaller y, |Δx| < D); interfered if another pile sits beside it (|Δy| < D).
        let mut rows_y: Vec<f64> = Vec::new();
        let mut rows_factor: Vec<f64> = Vec::new();
        for (i, p) in piles.iter().enumerate() {
            let sheltered = piles
                .iter()
                .enumerate()
                .any(|(j, q)| j != i && (q.dx - p.dx).abs() < diameter && q.dy < p.dy - diameter);
            let beside = piles.iter().enumerate().any(|(j, q)| {
                j != i && (q.dy - p.dy).abs() < diameter && (q.dx - p.dx).abs() >= diameter
            });
            let k = if sheltered {
                params.shelter_factor
            } else {
                1.0
            } * if beside {
                params.interference_factor
            } else {
                1.0
            };
            match rows_y.iter().position(|&y| (y - p.dy).abs() < 1e-9) {
                Some(r) => rows_factor[r] += k,
                None => {
                    rows_y.push(p.dy);
                    rows_factor.push(k);
                }
            }
        }
        let (xi, wi) = gauss_legendre(params.gauss_points);
        let mut quad = Vec::new();
        for e in 0..levels.len() - 1 {
            let (z_top, z_bot) = (levels[e], levels[e + 1]);
            let len = z_top - z_bot;
            for (&x, &w) in xi.iter().zip(&wi) {
                let z = z_bot + 0.5 * (x + 1.0) * len;
                let n_top = (z - z_bot) / len;
                let weight = 0.5 * w * len;
                quad.push((z, e, weight * n_top, weight * (1.0 - n_top), n_top));
            }
        }
        Ok(PileGroupGeometry {
            levels,
            depth,
            diameter,
            rows_y,
            rows_factor,
            pile_count: piles.len(),
            quad,
        })
    }

    pub fn quadrature_len(&self) -> usize {
        self.quad.len()
    }

    /// Elevations of the quadrature points.
    pub fn quadrature_z(&self) -> impl Iterator<Item = f64> + '_ {
        self.quad.iter().map(|q| q.0)
    }

    /// ∫ N_a(z) T(z) dz per level a for wave number k (closed form per element, s = h + z).
    fn inertia_integrals(&self, k: f64, out: &mut [f64]) {
        out.iter_mut().for_each(|v| *v = 0.0);
        let h = self.depth;
        for e in 0..self.levels.len() - 1 {
            let (s2, s1) = (h + self.levels[e], h + self.levels[e + 1]);
            let len = s2 - s1;
            let (ch2, sh2) = profile(k, s2, h);
            let (ch1, sh1) = profile(k, s1, h);
            if k * len < 1e-6 {
                // Linear T over a short element: trapezoid is exact to O((kL)²).
                out[e] += len * (2.0 * ch2 + ch1) / 6.0;
                out[e + 1] += len * (ch2 + 2.0 * ch1) / 6.0;
                continue;
            }
            // Rising N (upper level): sinh(k s2)/k − (cosh k s2 − cosh k s1)/(k² L);
            // falling N (lower level): (cosh k s2 − cosh k s1)/(k² L) − sinh(k s1)/k.
            let diff = (ch2 - ch1) / (k * k * len);
            out[e] += sh2 / k - diff;
            out[e + 1] += diff - sh1 / k;
        }
    }
}

/// Wave field of one foundation. Columns: 0 = η, 1..=L inertia load per level (N, wave part,
/// group sum), then u at (row r, quadrature q) at 1 + L + r·Q + q.
#[derive(Debug, Clone, PartialEq)]
pub struct FoundationWaves {
    table: SampleTable,
    levels: usize,
    quad: usize,
}

impl FoundationWaves {
    pub fn table(&self) -> &SampleTable {
        &self.table
    }
    pub fn eta_column(&self) -> usize {
        0
    }
    pub fn inertia_column(&self, level: usize) -> usize {
        1 + level
    }
    pub fn velocity_column(&self, row: usize, q: usize) -> usize {
        1 + self.levels + row * self.quad + q
    }
}

/// The sea at all foundations plus the Morison model.
#[derive(Debug, Clone, PartialEq)]
pub struct WaveField {
    pub geometry: PileGroupGeometry,
    pub foundations: Vec<FoundationWaves>,
    pub spectrum: Option<TmaSpectrum>,
    /// Sub-bins R actually used.
    pub subdivisions: usize,
    /// The frequency of the regular wave (rad/s) if one was asked for.
    pub regular_omega: Option<f64>,
    /// The phase ε of the regular wave per foundation (verification).
    pub regular_phase: Vec<f64>,
    drag_factor: f64,
    added_mass_factor: f64,
}

/// Time sampling of a generated sea.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SeaSampling {
    /// Sampling step (s).
    pub dt: f64,
    /// Number of samples (horizon/dt + 1).
    pub samples: usize,
    /// Frequency interval Δf (Hz) of the bins.
    pub frequency_step_hz: f64,
}

impl WaveField {
    /// [`WaveField::generate`], remembered for the life of the process by all its inputs
    /// (as [`crate::wind_field::WindField::generate_memoised`]: a sweep's cases that share
    /// the sea share one generation; the field is immutable and shared, not copied).
    pub fn generate_memoised(
        params: &WaveParams,
        u10: f64,
        geometry: PileGroupGeometry,
        foundations: usize,
        sampling: SeaSampling,
        seed: u64,
    ) -> Result<std::sync::Arc<Self>, Error> {
        type Key = (WaveParams, f64, PileGroupGeometry, usize, SeaSampling, u64);
        static SEAS: vbww_memo::Memo<Key, std::sync::Arc<WaveField>> = vbww_memo::Memo::new(2);
        let key = (
            params.clone(),
            u10,
            geometry.clone(),
            foundations,
            sampling,
            seed,
        );
        SEAS.get_or_try_insert_with_if(
            key,
            || {
                Self::generate(params, u10, geometry, foundations, sampling, seed)
                    .map(std::sync::Arc::new)
            },
            |sea| sea.bytes() <= crate::wind_field::MEMOISED_FIELD_BYTES,
        )
    }

    /// Generates the sea for `foundations` foundations.
    pub fn generate(
        params: &WaveParams,
        u10: f64,
        geometry: PileGroupGeometry,
        foundations: usize,
        sampling: SeaSampling,
        seed: u64,
    ) -> Result<Self, Error> {
        params.validate()?;
        let SeaSampling {
            dt,
            samples,
            frequency_step_hz: df_hz,
        } = sampling;
        let base = FrequencyGrid::new(params.cutoff_hz, df_hz, dt)?;
        let horizon = (samples.saturating_sub(1)) as f64 * dt;
        let r = params
            .min_subdivisions
            .max((horizon / base.half_period()).ceil() as usize);
        let fine_len = base.fft_len * r;
        let fine_d_omega = base.d_omega / r as f64;
        let n_bins = base.harmonics;
        let h = geometry.depth;
        let area = PI * geometry.diameter * geometry.diameter / 4.0;
        let rho = params.water_density;
        let n_levels = geometry.levels.len();
        let n_quad = geometry.quadrature_len();
        let n_rows = geometry.rows_y.len();
        let width = 1 + n_levels + n_rows * n_quad;
        let spectrum = if u10 > 0.0 && params.regular_wave.is_none() {
            Some(TmaSpectrum::new(u10, params.fetch, params.gamma, h))
        } else {
            None
        };
        // One component list per foundation: (fine index m ≥ 1, amplitude, phase ε).
        let mut synth = Synthesiser::new(fine_len);
        let n_fine = n_bins * r;
        let mut regular_omega = None;
        let mut regular_phase = Vec::new();
        let mut out = Vec::with_capacity(foundations);
        let mut ints = vec![0.0; n_levels];
        let quad_z: Vec<f64> = geometry.quadrature_z().collect();
        for f in 0..foundations {
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            rng.set_stream(10 + f as u64);
            let mut components: Vec<(usize, f64, f64)> = Vec::new();
            if let Some((height, period)) = params.regular_wave {
                let target = 2.0 * PI / period;
                let m = ((target / fine_d_omega) + 0.5).round().max(1.0) as usize;
                if m > n_fine {
                    return Err(invalid(
                        "waves.regular_wave.period",
                        period,
                        "frequency above the cut-off",
                    ));
                }
                regular_omega = Some((m as f64 - 0.5) * fine_d_omega);
                let eps = 2.0 * PI * rng.random::<f64>();
                regular_phase.push(eps);
                components.push((m, height / 2.0, eps));
            } else if let Some(s) = &spectrum {
                for i in 0..n_bins {
                    let centre = (i as f64 + 0.5) * base.d_omega;
                    let sub = rng.random_range(0..r);
                    let eps = 2.0 * PI * rng.random::<f64>();
                    if centre < 2.0 * PI * params.low_cutoff_hz {
                        continue;
                    }
                    // a_i = sqrt(2 S(ω_i) Δω) (PHYSICS.md 4.1; the square root lost in print).
                    let a = (2.0 * s.density(centre) * base.d_omega).sqrt();
                    components.push((i * r + sub + 1, a, eps));
                }
            }
            let mut table = SampleTable::zeros(dt, samples, width + (width % 2));
            // Coefficient arrays on the fine grid (index m − 1), one per column.
            let mut coef = vec![vec![Complex64::new(0.0, 0.0); n_fine]; width];
            for &(m, a, eps) in &components {
                let omega = (m as f64 - 0.5) * fine_d_omega;
                let k = wave_number(omega, h);
                // cos(ky − ωt + ε) = Re[e^{−i(ky+ε)} e^{iωt}];  sin(ky − ωt + ε) = Re[i e^{−i(ky+ε)} e^{iωt}].
                coef[0][m - 1] += a * Complex64::from_polar(1.0, -eps);
                geometry.inertia_integrals(k, &mut ints);
                let mut group = Complex64::new(0.0, 0.0);
                for (&y, &kf) in geometry.rows_y.iter().zip(&geometry.rows_factor) {
                    group += kf * Complex64::from_polar(1.0, -(k * y + eps));
                }
                let i_unit = Complex64::new(0.0, 1.0);
                for (lev, &int) in ints.iter().enumerate() {
                    coef[1 + lev][m - 1] += rho
                        * params.inertia_coefficient
                        * area
                        * a
                        * omega
                        * omega
                        * int
                        * i_unit
                        * group;
                }
                for (row, &y) in geometry.rows_y.iter().enumerate() {
                    let ph = Complex64::from_polar(1.0, -(k * y + eps));
                    for (q, &z) in quad_z.iter().enumerate() {
                        let (t, _) = profile(k, h + z, h);
                        coef[1 + n_levels + row * n_quad + q][m - 1] += a * omega * t * ph;
                    }
                }
            }
            let zero = vec![Complex64::new(0.0, 0.0); n_fine];
            let mut col = 0;
            while col < width {
                let second = if col + 1 < width {
                    &coef[col + 1]
                } else {
                    &zero
                };
                synth.synthesise_pair(&coef[col], second, &mut table, col, Some(col + 1));
                col += 2;
            }
            out.push(FoundationWaves {
                table,
                levels: n_levels,
                quad: n_quad,
            });
        }
        let drag_factor = 0.5 * rho * params.drag_coefficient * geometry.diameter;
        let added_mass_factor = if params.added_mass_term {
            rho * (params.inertia_coefficient - 1.0) * area * geometry.pile_count as f64
        } else {
            0.0
        };
        Ok(WaveField {
            geometry,
            foundations: out,
            spectrum,
            subdivisions: r,
            regular_omega,
            regular_phase,
            drag_factor,
            added_mass_factor,
        })
    }

    /// Bytes of stored samples.
    pub fn bytes(&self) -> usize {
        self.foundations.iter().map(|f| f.table.bytes()).sum()
    }

    /// Wave elevation η (m) at the centre of foundation `f` at time `t`.
    pub fn eta(&self, f: usize, t: f64) -> f64 {
        let tab = &self.foundations[f].table;
        tab.at(tab.locate(t), 0)
    }

    /// Morison force (N, +y, on the bridge) lumped to the levels of foundation `f` at time
    /// `t`, for the pile velocity `vel` and acceleration `acc` at the levels (m/s, m/s², +y);
    /// writes `out` (one entry per level). Eq. (13) relative-velocity form, times the group
    /// factors; no allocation.
    pub fn pile_loads(&self, f: usize, t: f64, vel: &[f64], acc: &[f64], out: &mut [f64]) {
        let g = &self.geometry;
        let fw = &self.foundations[f];
        let tab = &fw.table;
        let loc = tab.locate(t);
        let (r0, r1) = tab.rows(loc);
        let s = loc.1;
        let n_levels = g.levels.len();
        let n_quad = g.quad.len();
        for (a, o) in out.iter_mut().enumerate().take(n_levels) {
            let c = 1 + a;
            *o = r0[c] + s * (r1[c] - r0[c]);
        }
        // Added mass −ρ(C_M − 1)A ∫ N_a ü_b dz with ü_b linear between levels (consistent
        // "mass" matrix L/6 [2 1; 1 2] per element), for all piles of the group.
        if self.added_mass_factor != 0.0 {
            for e in 0..n_levels - 1 {
                let len = g.levels[e] - g.levels[e + 1];
                let (a0, a1) = (acc[e], acc[e + 1]);
                out[e] -= self.added_mass_factor * len * (2.0 * a0 + a1) / 6.0;
                out[e + 1] -= self.added_mass_factor * len * (a0 + 2.0 * a1) / 6.0;
            }
        }
        // Drag ½ρ C_D D (u − u̇_b)|u − u̇_b| per pile row.
        if self.drag_factor != 0.0 {
            for (row, &kf) in g.rows_factor.iter().enumerate() {
                let base = 1 + n_levels + row * n_quad;
                for (q, &(_, e, w_top, w_bot, n_top)) in g.quad.iter().enumerate() {
                    let c = base + q;
                    let u = r0[c] + s * (r1[c] - r0[c]);
                    let vb = n_top * vel[e] + (1.0 - n_top) * vel[e + 1];
                    let rel = u - vb;
                    let fd = self.drag_factor * kf * rel * rel.abs();
                    out[e] += w_top * fd;
                    out[e + 1] += w_bot * fd;
                }
            }
        }
    }
}
