//! Statistical verification of the turbulence fields against the target spectra and
//! coherence (PHYSICS.md 3.2–3.3), with fixed seeds.
//!
//! Record length: the fields live on the half-offset grid ω_l = (l − ½)Δω, so they are
//! anti-periodic with 1/Δf = 500 s. A record of exactly that length has no leakage: after a
//! half-bin demodulation its DFT puts each generated harmonic in one bin, so the sample PSD
//! at every generated frequency is read without window bias, and the sample variance is the
//! variance of the realisation. (Welch averaging with shorter segments cannot resolve the
//! 0.01 Hz band, which holds only ~1 generated frequency per 0.002 Hz.)

use num_complex::Complex64;
use rustfft::FftPlanner;
use std::f64::consts::PI;
use vbww_wind_wave::mean_wind::{MeanWind, Roughness};
use vbww_wind_wave::spectra::{davenport_coherence, simpson, turbulence_psd_hz, Component};
use vbww_wind_wave::wind_field::{
    DeckCoherence, FrequencyGrid, WindField, WindFieldSpec, WindPoint,
};

const SPACING: f64 = 1172.0 / 82.0; // paper deck spacing Δ
const Z_DECK: f64 = 45.0;

fn grid() -> FrequencyGrid {
    FrequencyGrid::new(2.0, 0.002, 0.01).unwrap()
}

fn wind() -> MeanWind {
    MeanWind::from_speed_at(10.0, Z_DECK, Roughness::Fixed { z0: 0.01 }).unwrap()
}

/// Complex amplitudes c_l of the generated harmonics l = 1..N (x = Re Σ c_l e^{iω_l t}) from
/// a record of one half period M·dt = 1/Δf: the half-bin demodulation e^{iπp/M} moves
/// ω_l = (l − ½)Δω onto DFT bin l, and over this record all harmonics and their images are
/// orthogonal (l + l' − 1 < M), so the read-out is exact.
fn harmonics(series: &[f64], n: usize) -> Vec<Complex64> {
    let len = series.len();
    let mut buf: Vec<Complex64> = series
        .iter()
        .enumerate()
        .map(|(p, &v)| v * Complex64::from_polar(1.0, PI * p as f64 / len as f64))
        .collect();
    FftPlanner::new().plan_fft_forward(len).process(&mut buf);
    (1..=n).map(|l| buf[l] * (2.0 / len as f64)).collect()
}

fn deck_points(n: usize) -> Vec<WindPoint> {
    (0..n)
        .map(|j| WindPoint {
            x: j as f64 * SPACING,
            z: Z_DECK,
        })
        .collect()
}

fn one_third_octave_bands(lo: f64, hi: f64) -> Vec<(f64, f64, f64)> {
    let mut out = Vec::new();
    for n in -40..=10 {
        let c = 10f64.powf(n as f64 / 10.0);
        if c >= lo * 0.999 && c <= hi * 1.001 {
            out.push((c, c * 10f64.powf(-0.05), c * 10f64.powf(0.05)));
        }
    }
    out
}

fn generate(
    points: &[WindPoint],
    towers: &[WindPoint],
    scheme: DeckCoherence,
    seed: u64,
) -> WindField {
    let g = grid();
    let spec = WindFieldSpec {
        grid: g,
        decay: 10.0,
        deck_scheme: scheme,
        seed,
    };
    WindField::generate(&spec, &wind(), points, towers, g.fft_len).unwrap()
}

#[test]
fn deck_psd_in_third_octave_bands_and_variance() {
    let g = grid();
    let w = wind();
    let n = g.harmonics;
    let df = g.d_omega / (2.0 * PI);
    let seeds = 20;
    let pts = deck_points(12);
    let mid = 6;
    let bands = one_third_octave_bands(0.01, 1.0);
    for (scheme, pooled) in [(DeckCoherence::PhaseWalk, false)] {
        for comp in [Component::U, Component::W] {
            let mut power = vec![0.0; n];
            let mut variance = 0.0;
            let mut count = 0.0;
            for seed in 0..seeds {
                let f = generate(&pts, &[], scheme, 1000 + seed);
                // The mid-span point alone. (CholeskyRecursion is not held to this test: its
                // per-point amplitudes |X_j(ω)| are random, so a point's PSD scatters like a
                // periodogram, ±16 % per band with 20 seeds at 0.01 Hz; README.)
                let which: Vec<usize> = if pooled {
                    (0..pts.len()).collect()
                } else {
                    vec![mid]
                };
                for &j in &which {
                    let col = if comp == Component::U {
                        f.deck_u_column(j)
                    } else {
                        f.deck_w_column(j)
                    };
                    let x = f.table().series(col);
                    // Mean square about the known zero mean: over a half period the harmonics
                    // (l − ½)Δω do not average to zero individually, but they are orthogonal.
                    variance += x.iter().map(|v| v * v).sum::<f64>() / x.len() as f64;
                    for (l, c) in harmonics(&x, n).iter().enumerate() {
                        // Component power |c|²/2 spread over its bin Δf -> one-sided PSD.
                        power[l] += c.norm_sqr() / 2.0 / df;
                    }
                    count += 1.0;
                }
            }
            let target =
                |l: usize| turbulence_psd_hz(comp, (l as f64 + 0.5) * df, Z_DECK, 10.0, w.u_star);
            let mut worst: f64 = 0.0;
            for &(c, lo, hi) in &bands {
                let ls: Vec<usize> = (0..n)
                    .filter(|&l| {
                        let f = (l as f64 + 0.5) * df;
                        f >= lo && f < hi
                    })
                    .collect();
                assert!(!ls.is_empty(), "band {c} holds no generated frequency");
                let est: f64 = ls.iter().map(|&l| power[l] / count).sum::<f64>() / ls.len() as f64;
                let tgt: f64 = ls.iter().map(|&l| target(l)).sum::<f64>() / ls.len() as f64;
                let err = (est / tgt - 1.0).abs();
                worst = worst.max(err);
                assert!(
                    err < 0.10,
                    "{scheme:?} {comp:?} band {c:.4} Hz: PSD {est:.5} vs target {tgt:.5}"
                );
            }
            // Variance vs ∫_0^fc S(n) dn (Simpson on 200 000 panels: independent of the
            // midpoint sum used by the generator).
            let integral = simpson(
                |f| turbulence_psd_hz(comp, f, Z_DECK, 10.0, w.u_star),
                0.0,
                2.0,
                200_000,
            );
            let var = variance / count;
            let verr = (var / integral - 1.0).abs();
            println!("{scheme:?} {comp:?}: worst band PSD error {:.2} %, variance {var:.4} vs {integral:.4} ({:.2} %)", 100.0 * worst, 100.0 * verr);
            assert!(
                verr < 0.05,
                "{scheme:?} {comp:?}: variance {var} vs {integral}"
            );
        }
    }
}

#[test]
fn deck_coherence_of_adjacent_points_matches_davenport() {
    let g = grid();
    let w = wind();
    let n = g.harmonics;
    let df = g.d_omega / (2.0 * PI);
    let pts = deck_points(25);
    let bands = one_third_octave_bands(0.0199, 0.2);
    for scheme in [DeckCoherence::PhaseWalk, DeckCoherence::CholeskyRecursion] {
        let mut sxy = vec![Complex64::new(0.0, 0.0); n];
        let mut sxx = vec![0.0; n];
        let mut syy = vec![0.0; n];
        for seed in 0..20 {
            let f = generate(&pts, &[], scheme, 5000 + seed);
            let h: Vec<Vec<Complex64>> = (0..pts.len())
                .map(|j| harmonics(&f.table().series(f.deck_u_column(j)), n))
                .collect();
            // Pooled over all 24 adjacent pairs (the field is homogeneous along the deck):
            // 20 seeds × 1–3 frequencies per band alone would leave a standard error of
            // ≈ 0.12 in the coherence estimate.
            for j in 0..pts.len() - 1 {
                for l in 0..n {
                    sxy[l] += h[j][l] * h[j + 1][l].conj();
                    sxx[l] += h[j][l].norm_sqr();
                    syy[l] += h[j + 1][l].norm_sqr();
                }
            }
        }
        let mut worst: f64 = 0.0;
        for &(c, lo, hi) in &bands {
            let ls: Vec<usize> = (0..n)
                .filter(|&l| {
                    let f = (l as f64 + 0.5) * df;
                    f >= lo && f < hi
                })
                .collect();
            let cross: Complex64 = ls.iter().map(|&l| sxy[l]).sum();
            let ax: f64 = ls.iter().map(|&l| sxx[l]).sum();
            let ay: f64 = ls.iter().map(|&l| syy[l]).sum();
            let coh = cross.norm() / (ax * ay).sqrt();
            // Expected value of the same estimator: S-weighted mean of C over the band.
            let s = |l: usize| {
                turbulence_psd_hz(Component::U, (l as f64 + 0.5) * df, Z_DECK, 10.0, w.u_star)
            };
            let target: f64 = ls
                .iter()
                .map(|&l| {
                    s(l) * davenport_coherence(
                        2.0 * PI * (l as f64 + 0.5) * df,
                        SPACING,
                        10.0,
                        10.0,
                    )
                })
                .sum::<f64>()
                / ls.iter().map(|&l| s(l)).sum::<f64>();
            worst = worst.max((coh - target).abs());
            assert!(
                (coh - target).abs() < 0.05,
                "{scheme:?} band {c:.3} Hz: coherence {coh:.3} vs Davenport {target:.3}"
            );
        }
        println!("{scheme:?}: worst |coherence − Davenport| over 0.02–0.2 Hz bands = {worst:.4}");
    }
}

#[test]
fn tower_field_cross_spectra_and_variance() {
    let g = grid();
    let w = wind();
    let n = g.harmonics;
    let df = g.d_omega / (2.0 * PI);
    let seg = 186.0 / 11.0;
    let towers: Vec<WindPoint> = [236.0, 936.0]
        .iter()
        .flat_map(|&x| {
            (0..11).map(move |k| WindPoint {
                x,
                z: 14.0 + (k as f64 + 0.5) * seg,
            })
        })
        .collect();
    let nt = towers.len();
    let seeds = 30;
    let mut auto = vec![vec![0.0; n]; nt];
    let mut cross = vec![vec![Complex64::new(0.0, 0.0); n]; nt - 1];
    let mut var = vec![0.0; nt];
    for seed in 0..seeds {
        let f = generate(&[], &towers, DeckCoherence::PhaseWalk, 9000 + seed);
        let h: Vec<Vec<Complex64>> = (0..nt)
            .map(|j| harmonics(&f.table().series(f.tower_u_column(j)), n))
            .collect();
        for j in 0..nt {
            let x = f.table().series(f.tower_u_column(j));
            var[j] += x.iter().map(|v| v * v).sum::<f64>() / x.len() as f64 / seeds as f64;
            for l in 0..n {
                auto[j][l] += h[j][l].norm_sqr();
                if j + 1 < nt && towers[j + 1].x == towers[j].x {
                    cross[j][l] += h[j][l] * h[j + 1][l].conj();
                }
            }
        }
    }
    // Variance vs ∫ S_u(n, z) dn up to the cut-off. The Cholesky scheme gives random
    // per-point amplitudes except at the first point (|X_0| = L_00), so: the first point of
    // tower 1, and the mean ratio over all 22 points (per-point scatter is ±6 % at 30 seeds,
    // printed).
    let mut ratio_sum = 0.0;
    for j in 0..nt {
        let z = towers[j].z;
        let integral = simpson(
            |f| turbulence_psd_hz(Component::U, f, z, w.speed_at(z), w.u_star),
            0.0,
            2.0,
            100_000,
        );
        println!(
            "tower point {j}: variance {:.4} vs {integral:.4} ({:+.1} %)",
            var[j],
            100.0 * (var[j] / integral - 1.0)
        );
        ratio_sum += var[j] / integral;
        if j == 0 {
            assert!(
                (var[j] / integral - 1.0).abs() < 0.05,
                "tower point {j}: variance {} vs {integral}",
                var[j]
            );
        }
    }
    let mean_ratio = ratio_sum / nt as f64;
    println!("tower: mean variance ratio over {nt} points = {mean_ratio:.4}");
    assert!(
        (mean_ratio - 1.0).abs() < 0.05,
        "mean tower variance ratio {mean_ratio}"
    );
    // Coherence of vertically adjacent points, pooled over the 20 adjacent pairs, in
    // one-third-octave bands 0.02–0.2 Hz, vs the target cross-spectral matrix.
    for (c, lo, hi) in one_third_octave_bands(0.0199, 0.2) {
        let ls: Vec<usize> = (0..n)
            .filter(|&l| {
                let f = (l as f64 + 0.5) * df;
                f >= lo && f < hi
            })
            .collect();
        let (mut sab, mut saa, mut sbb) = (Complex64::new(0.0, 0.0), 0.0, 0.0);
        let (mut tab, mut taa, mut tbb) = (0.0, 0.0, 0.0);
        for j in 0..nt - 1 {
            if towers[j + 1].x != towers[j].x {
                continue;
            }
            let (za, zb) = (towers[j].z, towers[j + 1].z);
            let (ua, ub) = (w.speed_at(za), w.speed_at(zb));
            for &l in &ls {
                sab += cross[j][l];
                saa += auto[j][l];
                sbb += auto[j + 1][l];
                let fr = (l as f64 + 0.5) * df;
                let sa = turbulence_psd_hz(Component::U, fr, za, ua, w.u_star);
                let sb = turbulence_psd_hz(Component::U, fr, zb, ub, w.u_star);
                tab += (sa * sb).sqrt()
                    * davenport_coherence(2.0 * PI * fr, zb - za, 0.5 * (ua + ub), 10.0);
                taa += sa;
                tbb += sb;
            }
        }
        let est = sab.norm() / (saa * sbb).sqrt();
        let target = tab / (taa * tbb).sqrt();
        println!("tower band {c:.3}: {est:.3} vs {target:.3}");
        assert!(
            (est - target).abs() < 0.05,
            "tower band {c:.3} Hz: {est:.3} vs {target:.3}"
        );
    }
}

/// Pearson correlation of two equally long series.
fn correlation(a: &[f64], b: &[f64]) -> f64 {
    let n = a.len() as f64;
    let (ma, mb) = (a.iter().sum::<f64>() / n, b.iter().sum::<f64>() / n);
    let (mut sab, mut saa, mut sbb) = (0.0, 0.0, 0.0);
    for (x, y) in a.iter().zip(b) {
        sab += (x - ma) * (y - mb);
        saa += (x - ma) * (x - ma);
        sbb += (y - mb) * (y - mb);
    }
    sab / (saa * sbb).sqrt()
}

#[test]
fn deck_field_varies_smoothly_with_the_mean_wind() {
    // One seed must be one realisation across a wind-speed sweep: a bisection for a
    // critical wind speed compares neighbouring U of the same seed. Fig. 11's bisection
    // steps U = 19.375 → 19.53125 m/s (0.8 %); along the paper's 83-point deck the field at
    // the far end (1172 m from the first point) must stay nearly the same series. (With
    // the Cauchy draw mod 2π it did not: the phases at the far end were re-randomised.)
    let g = grid();
    let pts = deck_points(83);
    let field = |u: f64| {
        let w = MeanWind::from_speed_at(u, Z_DECK, Roughness::Fixed { z0: 0.01 }).unwrap();
        let spec = WindFieldSpec {
            grid: g,
            decay: 10.0,
            deck_scheme: DeckCoherence::PhaseWalk,
            seed: 1,
        };
        WindField::generate(&spec, &w, &pts, &[], g.fft_len).unwrap()
    };
    let (a, b) = (field(19.375), field(19.53125));
    let mut worst: f64 = 1.0;
    for j in [0, 41, 82] {
        for col in [a.deck_u_column(j), a.deck_w_column(j)] {
            let r = correlation(&a.table().series(col), &b.table().series(col));
            worst = worst.min(r);
        }
    }
    println!("worst correlation between U = 19.375 and 19.53125 m/s along the deck: {worst:.4}");
    assert!(
        worst > 0.99,
        "the field changed with a 0.8 % change of U: correlation {worst}"
    );
}
