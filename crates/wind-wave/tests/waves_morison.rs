//! Wave field and Morison loads against closed forms (PHYSICS.md 4.1–4.3).

use std::f64::consts::PI;
use vbww_layout::PileOffset;
use vbww_wind_wave::mean_wind::{MeanWind, Roughness, GRAVITY};
use vbww_wind_wave::spectra::wave_number;
use vbww_wind_wave::waves::{PileGroupGeometry, SeaSampling, WaveField, WaveParams};

fn sampling(samples: usize) -> SeaSampling {
    SeaSampling {
        dt: 0.01,
        samples,
        frequency_step_hz: 0.002,
    }
}

const H: f64 = 32.0;
const D: f64 = 3.0;

fn levels(n: usize) -> Vec<f64> {
    (0..n).map(|k| -(k as f64) * H / (n - 1) as f64).collect()
}

fn single_pile(params: &WaveParams) -> PileGroupGeometry {
    PileGroupGeometry::new(levels(9), H, D, &[PileOffset { dx: 0.0, dy: 0.0 }], params).unwrap()
}

#[test]
fn elevation_variance_matches_tma_m0_and_hs() {
    // U = 10 m/s at deck level, z0 = 0.01 -> U10 = 8.21; PHYSICS.md 4.2: Hs = 2.53 m.
    let u10 = MeanWind::from_speed_at(10.0, 45.0, Roughness::Fixed { z0: 0.01 })
        .unwrap()
        .u10();
    let params = WaveParams::default();
    // Half a period of the field, R/Δf = 1000 s for R = 2 (the field is anti-periodic, so
    // every pair of its harmonics is orthogonal over it): the sample variance of one record
    // is then exactly the variance of the realisation, Σ a_i²/2, with no leakage. A 2-level
    // single pile keeps the table small.
    let geometry =
        PileGroupGeometry::new(levels(2), H, D, &[PileOffset { dx: 0.0, dy: 0.0 }], &params)
            .unwrap();
    let samples = 100_000;
    let mut worst: f64 = 0.0;
    let mut m0 = 0.0;
    for seed in 0..3 {
        let field = WaveField::generate(&params, u10, geometry.clone(), 2, sampling(samples), seed)
            .unwrap();
        assert_eq!(field.subdivisions, 2);
        let s = field.spectrum.unwrap();
        assert!((s.alpha_s - 0.00792).abs() < 5e-6 && (s.omega_peak - 0.8545).abs() < 1e-3);
        m0 = s.m0(4.0 * PI, 40_000);
        for f in 0..2 {
            let eta = field.foundations[f].table().series(0);
            let mean = eta.iter().sum::<f64>() / eta.len() as f64;
            let var = eta.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / eta.len() as f64;
            worst = worst.max((var / m0 - 1.0).abs());
        }
        // The two foundations are independent realisations: correlation near 0.
        let a = field.foundations[0].table().series(0);
        let b = field.foundations[1].table().series(0);
        let cov: f64 = a.iter().zip(&b).map(|(x, y)| x * y).sum::<f64>() / a.len() as f64;
        assert!(
            cov.abs() / m0 < 0.15,
            "foundations correlated: {}",
            cov / m0
        );
    }
    let hs = 4.0 * m0.sqrt();
    println!(
        "Var(eta)/m0 worst deviation {:.3} %, Hs = {hs:.3} m",
        100.0 * worst
    );
    assert!(worst < 0.05, "variance deviates {worst}");
    assert!((hs - 2.53).abs() < 0.01, "Hs {hs}");
}

/// Regular wave of height 2 m, period ~8 s on a single fixed pile: total force and overturning
/// moment about the seabed vs the closed forms (∫cosh and ∫cosh² analytically).
#[test]
fn morison_fixed_pile_regular_wave_closed_form() {
    let params = WaveParams {
        regular_wave: Some((2.0, 8.0)),
        ..WaveParams::default()
    };
    let field =
        WaveField::generate(&params, 0.0, single_pile(&params), 1, sampling(2001), 3).unwrap();
    let omega = field.regular_omega.unwrap();
    let eps = field.regular_phase[0];
    let a = 1.0;
    let k = wave_number(omega, H);
    let rho = 1025.0;
    let area = PI * D * D / 4.0;
    let sh = (k * H).sinh();
    // ∫_{-h}^0 T dz = 1/k; ∫ T² dz = (sinh 2kh/(4k) + h/2)/sinh² kh   (T = cosh k(h+z)/sinh kh)
    let int_t = 1.0 / k;
    let int_t2 = ((2.0 * k * H).sinh() / (4.0 * k) + H / 2.0) / (sh * sh);
    // Moments about the seabed, s = h + z: ∫ s T ds, ∫ s T² ds.
    let mom_t = (H * sh / k - ((k * H).cosh() - 1.0) / (k * k)) / sh;
    let mom_t2 = (H * H / 4.0 + H * (2.0 * k * H).sinh() / (4.0 * k)
        - ((2.0 * k * H).cosh() - 1.0) / (8.0 * k * k))
        / (sh * sh);
    let fi = rho * 1.5 * area * a * omega * omega;
    let fd = 0.5 * rho * 1.2 * D * a * a * omega * omega;
    let zero = vec![0.0; 9];
    let mut out = vec![0.0; 9];
    let lv = levels(9);
    let (mut worst_f, mut worst_m): (f64, f64) = (0.0, 0.0);
    let amp_f = fi * int_t + fd * int_t2;
    let amp_m = fi * mom_t + fd * mom_t2;
    for p in (0..2001).step_by(7) {
        let t = p as f64 * 0.01;
        let theta = -omega * t + eps;
        field.pile_loads(0, t, &zero, &zero, &mut out);
        let total: f64 = out.iter().sum();
        let moment: f64 = out.iter().zip(&lv).map(|(f, z)| f * (z + H)).sum();
        let exact = fi * theta.sin() * int_t + fd * theta.cos() * theta.cos().abs() * int_t2;
        let exact_m = fi * theta.sin() * mom_t + fd * theta.cos() * theta.cos().abs() * mom_t2;
        worst_f = worst_f.max((total - exact).abs() / amp_f);
        worst_m = worst_m.max((moment - exact_m).abs() / amp_m);
        // η at the pile = a cos θ.
        assert!((field.eta(0, t) - a * theta.cos()).abs() < 1e-9);
    }
    println!("Morison regular wave: max rel. error force {worst_f:.2e}, moment {worst_m:.2e} (T = {:.4} s)", 2.0 * PI / omega);
    assert!(
        worst_f < 1e-6 && worst_m < 1e-6,
        "force {worst_f}, moment {worst_m}"
    );
}

/// A pile moving with the water: drag vanishes and the inertia force reduces from
/// ρ C_M A u̇ to the Froude–Krylov part ρ A u̇ (C_M − (C_M − 1) = 1).
#[test]
fn morison_relative_form_pile_moving_with_the_water() {
    let params = WaveParams {
        regular_wave: Some((2.0, 20.0)),
        added_mass_term: true,
        ..WaveParams::default()
    };
    let field =
        WaveField::generate(&params, 0.0, single_pile(&params), 1, sampling(4001), 5).unwrap();
    let omega = field.regular_omega.unwrap();
    let eps = field.regular_phase[0];
    let k = wave_number(omega, H);
    let rho = 1025.0;
    let area = PI * D * D / 4.0;
    let lv = levels(9);
    let t_of = |z: f64| (k * (H + z)).cosh() / (k * H).sinh();
    let mut out_fixed = vec![0.0; 9];
    let mut out_moving = vec![0.0; 9];
    let zero = vec![0.0; 9];
    let (mut max_fixed, mut max_moving, mut worst): (f64, f64, f64) = (0.0, 0.0, 0.0);
    let fk_amp = rho * area * omega * omega / k; // ρ A a ω² ∫T dz with a = 1
    for p in (0..4001).step_by(11) {
        let t = p as f64 * 0.01;
        let theta = -omega * t + eps;
        let vel: Vec<f64> = lv.iter().map(|&z| omega * t_of(z) * theta.cos()).collect();
        let acc: Vec<f64> = lv
            .iter()
            .map(|&z| omega * omega * t_of(z) * theta.sin())
            .collect();
        field.pile_loads(0, t, &zero, &zero, &mut out_fixed);
        field.pile_loads(0, t, &vel, &acc, &mut out_moving);
        let fixed: f64 = out_fixed.iter().sum();
        let moving: f64 = out_moving.iter().sum();
        max_fixed = max_fixed.max(fixed.abs());
        max_moving = max_moving.max(moving.abs());
        worst = worst.max((moving - fk_amp * theta.sin()).abs() / fk_amp);
    }
    println!("moving pile: max |F| {max_moving:.4e} vs fixed {max_fixed:.4e}; Froude–Krylov error {worst:.2e}");
    assert!(
        max_moving < max_fixed / 1.4,
        "moving {max_moving} fixed {max_fixed}"
    );
    // The remaining error is the linear interpolation of the pile motion between levels
    // (k²L²/8 ≈ 6e-4 for T = 20 s).
    assert!(worst < 2e-3, "Froude–Krylov {worst}");
}

#[test]
fn group_factors_and_rows() {
    // 3 rows x 10 piles (prototype): 10 distinct y; with K_z = 0.8, K_g = 1.2 the front pile
    // of each row (y = −33) is unsheltered, all have side neighbours.
    let piles: Vec<PileOffset> = [-8.0, 0.0, 8.0]
        .iter()
        .flat_map(|&dx| {
            (0..10).map(move |k| PileOffset {
                dx,
                dy: -33.0 + k as f64 * 66.0 / 9.0,
            })
        })
        .collect();
    let params = WaveParams {
        shelter_factor: 0.8,
        interference_factor: 1.2,
        ..WaveParams::default()
    };
    let g = PileGroupGeometry::new(levels(9), H, D, &piles, &params).unwrap();
    assert_eq!(g.rows_y.len(), 10);
    assert!((g.rows_factor[0] - 3.0 * 1.2).abs() < 1e-12);
    for r in 1..10 {
        assert!((g.rows_factor[r] - 3.0 * 0.8 * 1.2).abs() < 1e-12);
    }
    // Deep-water sanity of the dispersion relation used for the phases.
    assert!((wave_number(3.0, H) - 9.0 / GRAVITY).abs() < 1e-9);
}

#[test]
fn bad_wave_parameters_are_named() {
    for (p, name) in [
        (
            WaveParams {
                fetch: 0.0,
                ..WaveParams::default()
            },
            "waves.fetch",
        ),
        (
            WaveParams {
                gamma: -1.0,
                ..WaveParams::default()
            },
            "waves.gamma",
        ),
        (
            WaveParams {
                gauss_points: 0,
                ..WaveParams::default()
            },
            "waves.gauss_points",
        ),
    ] {
        let e = p.validate().unwrap_err().to_string();
        assert!(e.contains(name), "{e}");
    }
    let e = PileGroupGeometry::new(levels(9), -1.0, D, &[], &WaveParams::default())
        .unwrap_err()
        .to_string();
    assert!(e.contains("water_depth") && e.contains("-1"), "{e}");
}
