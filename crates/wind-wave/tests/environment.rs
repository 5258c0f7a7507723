//! The time-stepping Environment: determinism, state, switches, signs, bad input.

use vbww_layout::BridgeLayout;
use vbww_wind_wave::mean_wind::Roughness;
use vbww_wind_wave::{Environment, EnvironmentInputs, EnvironmentOutputs, EnvironmentParams};

const HORIZON: f64 = 20.0;
const DT: f64 = 0.01;

fn env(params: &EnvironmentParams) -> Environment {
    Environment::new(params, &BridgeLayout::prototype(), HORIZON, DT).unwrap()
}

/// A deterministic, smooth deck and pile motion with consistent rates.
fn drive(e: &Environment, t: f64, i: &mut EnvironmentInputs) {
    for j in 0..e.deck_count() {
        let ph = j as f64 * 0.1;
        i.deck_v[j] = 0.05 * (0.7 * t + ph).sin();
        i.deck_v_dot[j] = 0.035 * (0.7 * t + ph).cos();
        i.deck_w[j] = 0.1 * (1.2 * t + ph).sin();
        i.deck_w_dot[j] = 0.12 * (1.2 * t + ph).cos();
        i.deck_rx[j] = 0.002 * (2.5 * t + ph).sin();
        i.deck_rx_dot[j] = 0.005 * (2.5 * t + ph).cos();
    }
    for (k, (v, a)) in i
        .pile_v_dot
        .iter_mut()
        .zip(i.pile_v_ddot.iter_mut())
        .enumerate()
    {
        *v = 0.01 * (0.9 * t + k as f64).sin();
        *a = 0.009 * (0.9 * t + k as f64).cos();
    }
    for (n, x) in i.vehicle_x.iter_mut().enumerate() {
        *x = 100.0 + 30.0 * n as f64 + 25.0 * t;
    }
}

fn run(e: &mut Environment, steps: usize, h: f64) -> Vec<EnvironmentOutputs> {
    let mut i = e.inputs();
    let mut o = e.outputs();
    let mut rec = Vec::new();
    let t0 = e.time();
    for n in 1..=steps {
        let t = t0 + n as f64 * h;
        drive(e, t, &mut i);
        e.step(t, &i, &mut o).unwrap();
        rec.push(o.clone());
    }
    rec
}

fn bits(o: &EnvironmentOutputs) -> Vec<u64> {
    let mut v: Vec<u64> = Vec::new();
    for s in [
        &o.deck_fy,
        &o.deck_fz,
        &o.deck_mx,
        &o.tower_fy,
        &o.pile_fy,
        &o.vehicle_wind_u,
        &o.vehicle_wind_w,
        &o.foundation_eta,
    ] {
        v.extend(s.iter().map(|x| x.to_bits()));
    }
    v.push(o.midspan_wind_u.to_bits());
    v.push(o.midspan_wind_w.to_bits());
    v
}

#[test]
fn same_seed_same_bits_different_seed_differs_and_state_round_trips() {
    let p = EnvironmentParams::default();
    let mut a = env(&p);
    let mut b = env(&p);
    let ra = run(&mut a, 150, DT);
    let rb = run(&mut b, 150, DT);
    for (x, y) in ra.iter().zip(&rb) {
        assert_eq!(bits(x), bits(y));
    }
    // Counts follow the layout and the vehicle count.
    let o = &ra[0];
    assert_eq!(
        (
            o.deck_fy.len(),
            o.tower_fy.len(),
            o.pile_fy.len(),
            o.vehicle_wind_u.len(),
            o.foundation_eta.len()
        ),
        (83, 22, 18, 30, 2)
    );
    // Different wind and wave seeds: everything random differs.
    let mut c = env(&EnvironmentParams {
        wind_seed: 99,
        wave_seed: 98,
        ..p.clone()
    });
    let rc = run(&mut c, 150, DT);
    let last_a = ra.last().unwrap();
    let last_c = rc.last().unwrap();
    assert_ne!(last_a.deck_fy, last_c.deck_fy);
    assert_ne!(last_a.tower_fy, last_c.tower_fy);
    assert_ne!(last_a.pile_fy, last_c.pile_fy);
    assert_ne!(last_a.foundation_eta, last_c.foundation_eta);
    // State: save at t = 1.5 s, run on, restore, run again: identical bits.
    let mut s = vec![0.0; a.state_len()];
    a.write_state(&mut s);
    assert!(s[0] > 1.49 && s[0] < 1.51);
    let first = run(&mut a, 40, DT);
    a.read_state(&s).unwrap();
    let second = run(&mut a, 40, DT);
    for (x, y) in first.iter().zip(&second) {
        assert_eq!(bits(x), bits(y));
    }
    // A fresh unit restored from the state continues identically too.
    let mut d = env(&p);
    d.read_state(&s).unwrap();
    let third = run(&mut d, 40, DT);
    assert_eq!(bits(third.last().unwrap()), bits(first.last().unwrap()));
    assert!(a
        .read_state(&s[1..])
        .unwrap_err()
        .to_string()
        .contains("state"));
}

#[test]
fn varying_steps_are_accepted_and_consistent() {
    // Self-excited forces with step 0.01 vs 0.005 agree closely (exact lag integration for
    // piecewise-linear rates); the fields are interpolated in time.
    let p = EnvironmentParams::default();
    let mut a = env(&p);
    let mut b = env(&p);
    let ra = run(&mut a, 200, 0.01);
    let rb = run(&mut b, 400, 0.005);
    let (x, y) = (ra.last().unwrap(), rb.last().unwrap());
    let scale = x.deck_mx.iter().map(|v| v.abs()).fold(0.0, f64::max);
    let diff = x
        .deck_mx
        .iter()
        .zip(&y.deck_mx)
        .map(|(u, v)| (u - v).abs())
        .fold(0.0, f64::max);
    assert!(diff < 1e-3 * scale, "Mx differs by {diff} (scale {scale})");
}

#[test]
fn static_forces_signs_and_magnitudes() {
    // Static wind only (no turbulence: compare against the mean drag by averaging out the
    // fluctuations is noisy, so check the closed form at the deck point with u = w = 0):
    let p = EnvironmentParams::default();
    let f = p.deck.static_buffeting(1.225, 10.0, 0.0, 0.0);
    let q = 0.5 * 1.225 * 100.0;
    assert!((f[0] - q * 3.5 * 0.7).abs() < 1e-9); // drag +y
    assert!((f[1] - q * 40.0 * -0.1).abs() < 1e-9); // lift +z (C_L < 0 -> down)
    assert!((f[2] + q * 1600.0 * 0.02).abs() < 1e-9); // nose-up C_M > 0 -> Mx < 0
                                                      // Held rotation: rx > 0 lowers the windward edge (nose-down). Flat-plate aerodynamics
                                                      // then pushes the deck down (Fz < 0) and twists it further nose-down (Mx > 0).
    let mut e = env(&EnvironmentParams {
        switches: vbww_wind_wave::Switches {
            wind_on_bridge: true,
            self_excited: true,
            ..Default::default()
        },
        ..p.clone()
    });
    let mut base = env(&p);
    let mut i = e.inputs();
    let mut o = e.outputs();
    let mut ob = base.outputs();
    let rx = 0.01;
    for n in 0..=400 {
        let t = n as f64 * 0.05;
        i.deck_rx.iter_mut().for_each(|v| *v = rx);
        e.step(t, &i, &mut o).unwrap();
        base.step(t, &base.inputs(), &mut ob).unwrap();
    }
    let j = 41;
    let trib = 1172.0 / 82.0;
    let dfz = (o.deck_fz[j] - ob.deck_fz[j]) / trib;
    let dmx = (o.deck_mx[j] - ob.deck_mx[j]) / trib;
    let lift_slope = -dfz / (q * 40.0 * rx);
    let moment_slope = dmx / (q * 1600.0 * rx);
    println!("held rotation: lift slope {lift_slope:.3} (2π = 6.283), moment slope {moment_slope:.3} (π/2 = 1.571)");
    assert!(dfz < 0.0 && dmx > 0.0);
    assert!((lift_slope / (2.0 * std::f64::consts::PI) - 1.0).abs() < 0.15);
    assert!((moment_slope / (std::f64::consts::PI / 2.0) - 1.0).abs() < 0.15);
}

#[test]
fn vehicle_wind_interpolates_the_deck_points_and_switches_work() {
    let p = EnvironmentParams {
        vehicle_count: 3,
        ..EnvironmentParams::default()
    };
    let mut e = env(&p);
    let mut i = e.inputs();
    let mut o = e.outputs();
    let dx = 1172.0 / 82.0;
    i.vehicle_x.copy_from_slice(&[10.0 * dx, 10.5 * dx, -50.0]);
    e.step(3.0, &i, &mut o).unwrap();
    let (u10, w10) = e.wind_at_deck(10.0 * dx, 3.0);
    let (u11, w11) = e.wind_at_deck(11.0 * dx, 3.0);
    let (u0, _) = e.wind_at_deck(0.0, 3.0);
    assert_eq!(o.vehicle_wind_u[0], u10);
    assert_eq!(o.vehicle_wind_w[0], w10);
    assert!((o.vehicle_wind_u[1] - 0.5 * (u10 + u11)).abs() < 1e-12);
    assert!((o.vehicle_wind_w[1] - 0.5 * (w10 + w11)).abs() < 1e-12);
    assert_eq!(o.vehicle_wind_u[2], u0); // off the deck: the end value
                                         // Mid-span (x = 586 m = deck point 41).
    assert_eq!(o.midspan_wind_u, e.wind_at_deck(586.0, 3.0).0);
    assert!(o.vehicle_wind_u[0] > 5.0 && o.vehicle_wind_u[0] < 15.0);
    // Switches.
    e.switches_mut().wind_on_vehicles = false;
    e.switches_mut().wind_on_bridge = false;
    e.switches_mut().waves = false;
    e.step(3.5, &i, &mut o).unwrap();
    assert!(o
        .vehicle_wind_u
        .iter()
        .chain(&o.deck_fy)
        .chain(&o.tower_fy)
        .chain(&o.pile_fy)
        .all(|&v| v == 0.0));
    assert!(o.foundation_eta.iter().all(|&v| v != 0.0));
    // Beyond the horizon and backwards in time are errors naming t_end.
    assert!(e
        .step(HORIZON + 1.0, &i, &mut o)
        .unwrap_err()
        .to_string()
        .contains("t_end"));
    assert!(e
        .step(1.0, &i, &mut o)
        .unwrap_err()
        .to_string()
        .contains("t_end"));
    // Wrong buffer sizes are named.
    let mut short = e.inputs();
    short.deck_v.pop();
    assert!(e
        .step(4.0, &short, &mut o)
        .unwrap_err()
        .to_string()
        .contains("deck_v"));
}

#[test]
fn bad_parameters_are_rejected_with_their_names() {
    let layout = BridgeLayout::prototype();
    let cases: Vec<(EnvironmentParams, &str)> = vec![
        (
            EnvironmentParams {
                mean_wind_speed: -5.0,
                ..Default::default()
            },
            "mean_wind_speed",
        ),
        (
            EnvironmentParams {
                wind_cutoff_hz: 60.0,
                ..Default::default()
            },
            "cutoff_hz",
        ),
        (
            EnvironmentParams {
                frequency_step_hz: 0.0,
                ..Default::default()
            },
            "frequency_step_hz",
        ),
        (
            EnvironmentParams {
                roughness: Roughness::Fixed { z0: -0.01 },
                ..Default::default()
            },
            "z0",
        ),
        (
            EnvironmentParams {
                roughness: Roughness::Charnock { alpha0: 0.0 },
                ..Default::default()
            },
            "charnock_alpha0",
        ),
        (
            EnvironmentParams {
                rfa_lags: 0,
                ..Default::default()
            },
            "rfa_lags",
        ),
        (
            EnvironmentParams {
                waves: vbww_wind_wave::waves::WaveParams {
                    fetch: -1.0,
                    ..Default::default()
                },
                ..Default::default()
            },
            "fetch",
        ),
        (
            EnvironmentParams {
                deck: vbww_wind_wave::aero::DeckSection {
                    width: 0.0,
                    ..Default::default()
                },
                ..Default::default()
            },
            "deck.width",
        ),
    ];
    for (p, name) in cases {
        let e = Environment::new(&p, &layout, 10.0, 0.01)
            .err()
            .expect("must fail")
            .to_string();
        assert!(e.contains(name), "expected `{name}` in: {e}");
    }
    // Cut-off at Nyquist: 1/(2 dt) = 2 Hz for dt = 0.25 s.
    let e = Environment::new(&EnvironmentParams::default(), &layout, 10.0, 0.25)
        .err()
        .unwrap()
        .to_string();
    assert!(e.contains("cutoff_hz") && e.contains("Nyquist"), "{e}");
    let mut l = BridgeLayout::prototype();
    l.water_depth = 0.0;
    assert!(
        Environment::new(&EnvironmentParams::default(), &l, 10.0, 0.01)
            .err()
            .unwrap()
            .to_string()
            .contains("water_depth")
    );
    let mut l = BridgeLayout::prototype();
    l.deck_points = 0;
    assert!(
        Environment::new(&EnvironmentParams::default(), &l, 10.0, 0.01)
            .err()
            .unwrap()
            .to_string()
            .contains("deck_points")
    );
    assert!(
        Environment::new(&EnvironmentParams::default(), &layout, -1.0, 0.01)
            .err()
            .unwrap()
            .to_string()
            .contains("horizon")
    );
    // TOML parsing: unknown keys and bad values are reported.
    let p = EnvironmentParams::from_toml_str(
        "mean_wind_speed = 20.0\nwind_seed = 7\n[roughness]\nkind = \"charnock\"\nalpha0 = 0.015\n",
    )
    .unwrap();
    assert_eq!(p.mean_wind_speed, 20.0);
    assert_eq!(p.roughness, Roughness::Charnock { alpha0: 0.015 });
    assert!(EnvironmentParams::from_toml_str("mean_wind_speed = \"x\"").is_err());
}

#[test]
fn zero_wind_gives_zero_loads() {
    let p = EnvironmentParams {
        mean_wind_speed: 0.0,
        ..Default::default()
    };
    let mut e = env(&p);
    let r = run(&mut e, 5, DT);
    let o = r.last().unwrap();
    assert!(o
        .deck_fy
        .iter()
        .chain(&o.tower_fy)
        .chain(&o.pile_fy)
        .chain(&o.vehicle_wind_u)
        .all(|&v| v == 0.0));
}

#[test]
fn aerodynamic_damping_in_the_global_frame() {
    // Heave (w) and sway (v) of the deck at 0.05 Hz (K = Bω/U = 1.26, inside the fit range),
    // measured over two whole periods: the self-excited forces (difference to
    // an identical unit at rest, same seed) must do negative work on the motion, i.e. Fz
    // opposes ẇ (flat-plate H1* < 0) and Fy opposes v̇ (quasi-steady P1* < 0). A sign error in
    // the global <-> Scanlan mapping would make them positive.
    let p = EnvironmentParams::default();
    for lateral in [false, true] {
        let mut moving = Environment::new(&p, &BridgeLayout::prototype(), 60.0, DT).unwrap();
        let mut still = Environment::new(&p, &BridgeLayout::prototype(), 60.0, DT).unwrap();
        let mut i = moving.inputs();
        let rest = still.inputs();
        let mut o = moving.outputs();
        let mut os = still.outputs();
        let omega = 2.0 * std::f64::consts::PI * 0.05;
        let mut work = 0.0;
        let mut scale = 0.0;
        for n in 1..=6000 {
            let t = n as f64 * 0.01;
            let (x, xd) = (0.2 * (omega * t).sin(), 0.2 * omega * (omega * t).cos());
            if lateral {
                i.deck_v.iter_mut().for_each(|v| *v = x);
                i.deck_v_dot.iter_mut().for_each(|v| *v = xd);
            } else {
                i.deck_w.iter_mut().for_each(|v| *v = x);
                i.deck_w_dot.iter_mut().for_each(|v| *v = xd);
            }
            moving.step(t, &i, &mut o).unwrap();
            still.step(t, &rest, &mut os).unwrap();
            if t > 20.0 {
                let j = 41;
                let df = if lateral {
                    o.deck_fy[j] - os.deck_fy[j]
                } else {
                    o.deck_fz[j] - os.deck_fz[j]
                };
                work += df * xd;
                scale += df.abs() * xd.abs();
            }
        }
        println!(
            "lateral = {lateral}: normalised work of the self-excited force {:.3}",
            work / scale
        );
        assert!(
            work < -0.5 * scale,
            "self-excited force feeds energy: {work} (scale {scale})"
        );
    }
}

/// The tower drag is taken on the relative wind: a tower moving downwind at ẏ loses
/// 2 K U ẏ of its drag (K = ½ρ C_D W h), the linearised aerodynamic damping, and the static
/// part K U² is what a still tower sees without turbulence.
#[test]
fn tower_drag_uses_the_relative_wind() {
    let mut e = env(&EnvironmentParams::default());
    let mut i = e.inputs();
    let mut still = e.outputs();
    let mut moving = e.outputs();
    e.step(2.0, &i, &mut still).unwrap();
    let mut e2 = env(&EnvironmentParams::default());
    let tower_speed = 0.2;
    i.tower_v_dot.iter_mut().for_each(|v| *v = tower_speed);
    e2.step(2.0, &i, &mut moving).unwrap();
    for j in 0..e.tower_count() {
        // With u the turbulence: still = K (U² + 2Uu), moving = K (U² + 2U(u − ẏ)).
        let loss = still.tower_fy[j] - moving.tower_fy[j];
        assert!(
            loss > 0.0,
            "tower point {j}: drag must drop when moving downwind"
        );
    }
    // Deck forces do not depend on the tower motion.
    assert_eq!(still.deck_fy, moving.deck_fy);
    // The ratio loss / (2 ẏ) is K U; with a second speed the loss is linear in ẏ.
    let mut e3 = env(&EnvironmentParams::default());
    let mut twice = e3.outputs();
    i.tower_v_dot
        .iter_mut()
        .for_each(|v| *v = 2.0 * tower_speed);
    e3.step(2.0, &i, &mut twice).unwrap();
    for j in 0..e.tower_count() {
        let one = still.tower_fy[j] - moving.tower_fy[j];
        let two = still.tower_fy[j] - twice.tower_fy[j];
        assert!((two / one - 2.0).abs() < 1e-9, "point {j}: {one} {two}");
    }
    // Wrong input length is named.
    let mut short = e.inputs();
    short.tower_v_dot.pop();
    assert!(e
        .step(2.5, &short, &mut still)
        .unwrap_err()
        .to_string()
        .contains("tower_v_dot"));
}
