//! BridgeDynamics as the FMU sees it: state round trip, truncation, damping models,
//! initialisation, input checking.

use crate::support::{synthetic_basis, Rng};
use vbww_layout::BridgeLayout;
use vbww_modal::{
    BridgeDynamics, BridgeInputs, BridgeOutputs, BridgeParams, Damping, InitialState,
};

fn loaded_inputs(b: &BridgeDynamics, rng: &mut Rng, t: f64) -> BridgeInputs {
    let mut inputs = b.inputs();
    for k in 0..inputs.contact_x.len() {
        inputs.contact_x[k] = 50.0 + 35.0 * k as f64 + 20.0 * t;
        inputs.contact_y[k] = if k % 2 == 0 { -11.0 } else { 3.5 };
        inputs.contact_fz[k] = -3e4 + rng.range(-1e3, 1e3);
        inputs.contact_fy[k] = rng.range(-1e3, 1e3);
    }
    for v in [
        &mut inputs.deck_fy,
        &mut inputs.deck_fz,
        &mut inputs.deck_mx,
        &mut inputs.tower_fx,
        &mut inputs.tower_fy,
        &mut inputs.pile_fy,
    ] {
        v.iter_mut().for_each(|x| *x = rng.range(-1e4, 1e4));
    }
    inputs
}

fn bits(o: &BridgeOutputs) -> Vec<u64> {
    let mut all = vec![o.time];
    for v in [
        &o.contact_v,
        &o.contact_w,
        &o.contact_vdot,
        &o.contact_wdot,
        &o.deck_v,
        &o.deck_w,
        &o.deck_rx,
        &o.deck_vdot,
        &o.deck_wdot,
        &o.deck_rxdot,
        &o.tower_udot,
        &o.tower_vdot,
        &o.tower_uddot,
        &o.tower_vddot,
        &o.pile_vdot,
        &o.pile_vddot,
    ] {
        all.extend_from_slice(v);
    }
    let m = o.midspan;
    all.extend_from_slice(&[m.v, m.w, m.rx, m.vddot, m.wddot, m.rxddot]);
    all.iter().map(|v| v.to_bits()).collect()
}

#[test]
fn write_step_read_step_is_bit_identical() {
    let layout = BridgeLayout::prototype();
    let basis = synthetic_basis(&layout, 30, 120, 8);
    let mut b = BridgeDynamics::new(&basis, &layout, &BridgeParams::default(), 24).unwrap();
    let mut rng = Rng::new(2);
    let mut out = b.outputs();
    for i in 1..=20 {
        let inputs = loaded_inputs(&b, &mut rng, i as f64 * 0.01);
        b.step(0.01, &inputs, &mut out).unwrap();
    }
    let mut saved = vec![0.0; b.state_len()];
    assert_eq!(saved.len(), 3 * 30 + 1);
    b.write_state(&mut saved);
    let inputs = loaded_inputs(&b, &mut rng, 0.21);
    b.step(0.01, &inputs, &mut out).unwrap();
    let first = bits(&out);
    // A rejected iterate with other inputs and another step size, then roll back.
    let other = loaded_inputs(&b, &mut rng, 0.5);
    b.step(0.004, &other, &mut out).unwrap();
    assert_ne!(bits(&out), first);
    b.read_state(&saved).unwrap();
    b.step(0.01, &inputs, &mut out).unwrap();
    assert_eq!(bits(&out), first, "replayed step differs");
    assert!((b.time() - 0.21).abs() < 1e-12);
}

#[test]
fn truncation_uses_the_first_modes() {
    let layout = BridgeLayout::prototype();
    let basis = synthetic_basis(&layout, 30, 60, 3);
    let params = BridgeParams {
        modes: Some(10),
        ..Default::default()
    };
    let mut full_cut = BridgeDynamics::new(
        &basis.truncated(10).unwrap(),
        &layout,
        &BridgeParams::default(),
        4,
    )
    .unwrap();
    let mut cut = BridgeDynamics::new(&basis, &layout, &params, 4).unwrap();
    assert_eq!(cut.mode_count(), 10);
    let mut rng = Rng::new(1);
    let (mut a, mut b) = (cut.outputs(), full_cut.outputs());
    for i in 1..=10 {
        let inputs = loaded_inputs(&cut, &mut rng, i as f64 * 0.01);
        cut.step(0.01, &inputs, &mut a).unwrap();
        full_cut.step(0.01, &inputs, &mut b).unwrap();
    }
    assert_eq!(bits(&a), bits(&b));
    let e = BridgeDynamics::new(
        &basis,
        &layout,
        &BridgeParams {
            modes: Some(31),
            ..Default::default()
        },
        4,
    )
    .unwrap_err();
    assert!(e.to_string().contains("params.modes = 31"), "{e}");
}

#[test]
fn rayleigh_damping_follows_bridge_data() {
    // BRIDGE-DATA.md §6: α = 1.09e-2, β = 7.27e-4 give ≈ 0.5 % at 0.19 and 2 Hz, 0.98 % at
    // 0.09 Hz. Check through the free decay of one mode: log decrement 2πξ/√(1−ξ²).
    let layout = BridgeLayout::prototype();
    let mut basis = synthetic_basis(&layout, 1, 30, 1);
    basis.frequencies_hz = vec![0.09];
    let params = BridgeParams {
        damping: Damping::Rayleigh {
            alpha: 1.09e-2,
            beta: 7.27e-4,
        },
        ..Default::default()
    };
    let mut b = BridgeDynamics::new(&basis, &layout, &params, 0).unwrap();
    let mut state = vec![0.0; b.state_len()];
    let w = 2.0 * std::f64::consts::PI * 0.09;
    state[0] = 1.0;
    state[2] = -w * w; // equilibrium acceleration
    b.read_state(&state).unwrap();
    let inputs = b.inputs();
    let mut out = b.outputs();
    let mut peaks = Vec::new();
    let mut prev = [1.0, 1.0];
    for _ in 0..(3.0 / 0.09 / 0.001) as usize {
        b.step(0.001, &inputs, &mut out).unwrap();
        let q = b.modal().q()[0];
        if prev[1] > prev[0] && prev[1] > q {
            peaks.push(prev[1]);
        }
        prev = [prev[1], q];
    }
    let xi = (peaks[0] / peaks[1]).ln() / (2.0 * std::f64::consts::PI);
    assert!((xi - 0.0098).abs() < 0.0002, "ξ at 0.09 Hz = {xi}");
}

#[test]
fn initialisation_at_rest_and_static() {
    let layout = BridgeLayout::prototype();
    let basis = synthetic_basis(&layout, 12, 60, 6);
    let mut b = BridgeDynamics::new(&basis, &layout, &BridgeParams::default(), 4).unwrap();
    let mut rng = Rng::new(4);
    let inputs = loaded_inputs(&b, &mut rng, 0.0);
    let mut out = b.outputs();
    b.initialize(0.0, &inputs, InitialState::Static, &mut out)
        .unwrap();
    // In static equilibrium, stepping with the same loads keeps the state.
    let q0 = b.modal().q().to_vec();
    for _ in 0..50 {
        b.step(0.01, &inputs, &mut out).unwrap();
    }
    let drift = b
        .modal()
        .q()
        .iter()
        .zip(&q0)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    let scale = q0.iter().map(|v| v.abs()).fold(0.0, f64::max);
    assert!(
        drift < 1e-12 * scale && scale > 0.0,
        "drift {drift} of {scale}"
    );
    // At rest: q̈0 = f0.
    b.initialize(1.0, &inputs, InitialState::Rest, &mut out)
        .unwrap();
    assert_eq!(out.time, 1.0);
    assert!(b.modal().q().iter().all(|&q| q == 0.0));
    assert_eq!(b.modal().q_ddot(), b.modal_force());
}

#[test]
fn bad_inputs_are_named() {
    let layout = BridgeLayout::prototype();
    let basis = synthetic_basis(&layout, 5, 30, 6);
    let mut b = BridgeDynamics::new(&basis, &layout, &BridgeParams::default(), 2).unwrap();
    let mut inputs = b.inputs();
    let mut out = b.outputs();
    inputs.deck_fz[7] = f64::NAN;
    let e = b.step(0.01, &inputs, &mut out).unwrap_err().to_string();
    assert!(e.contains("inputs.deck_fz[7]"), "{e}");
    let mut inputs = b.inputs();
    inputs.contact_x.push(1.0);
    let e = b.step(0.01, &inputs, &mut out).unwrap_err().to_string();
    assert!(e.contains("inputs.contact_x.len() = 3"), "{e}");
    let inputs = b.inputs();
    assert!(b
        .step(0.0, &inputs, &mut out)
        .unwrap_err()
        .to_string()
        .contains("h = 0"));
    // A basis without tower nodes cannot serve a layout with towers.
    let mut no_towers = basis.clone();
    no_towers.tower = Default::default();
    let e = BridgeDynamics::new(&no_towers, &layout, &BridgeParams::default(), 2)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("tower[0]") && e.contains("no tower nodes"),
        "{e}"
    );
    // A deck shorter than the layout's.
    let mut short = basis.clone();
    let last = short.deck.nodes.len() - 1;
    short.deck.nodes[last][0] = 1150.0;
    let e = BridgeDynamics::new(&short, &layout, &BridgeParams::default(), 2)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("deck[") && e.contains("outside the deck nodes"),
        "{e}"
    );
}

#[test]
fn scalar_and_simd_kernels_give_identical_bits() {
    // The claim of kernels.rs: fused multiply-adds and a fixed summation order make every
    // instruction set produce the same bits (here: whatever this CPU has vs scalar).
    let layout = BridgeLayout::prototype();
    let basis = synthetic_basis(&layout, 21, 70, 17);
    let mut fast = BridgeDynamics::new(&basis, &layout, &BridgeParams::default(), 12).unwrap();
    let mut slow = fast.clone();
    slow.use_scalar_kernels();
    let mut rng = Rng::new(23);
    let (mut a, mut b) = (fast.outputs(), slow.outputs());
    for i in 1..=15 {
        let inputs = loaded_inputs(&fast, &mut rng, i as f64 * 0.01);
        fast.step(0.01, &inputs, &mut a).unwrap();
        slow.step(0.01, &inputs, &mut b).unwrap();
        assert_eq!(bits(&a), bits(&b), "step {i}");
    }
}

#[test]
fn outputs_of_a_step_equal_the_current_outputs_after_it() {
    // A step computes the response inside its fused pass (fixed points a block of modes at
    // a time, right after each block's Newmark update); `current_outputs` computes it from
    // the state alone. Same state, same inputs: the same bits.
    let layout = BridgeLayout::prototype();
    let basis = synthetic_basis(&layout, 37, 90, 4);
    let mut b = BridgeDynamics::new(&basis, &layout, &BridgeParams::default(), 10).unwrap();
    let mut rng = Rng::new(8);
    let (mut stepped, mut current) = (b.outputs(), b.outputs());
    for i in 1..=5 {
        let inputs = loaded_inputs(&b, &mut rng, i as f64 * 0.01);
        b.step(0.01, &inputs, &mut stepped).unwrap();
        let force: Vec<u64> = b.modal_force().iter().map(|f| f.to_bits()).collect();
        b.current_outputs(&inputs, &mut current).unwrap();
        assert_eq!(bits(&stepped), bits(&current), "step {i}");
        let again: Vec<u64> = b.modal_force().iter().map(|f| f.to_bits()).collect();
        assert_eq!(force, again, "step {i}: modal force");
    }
}
