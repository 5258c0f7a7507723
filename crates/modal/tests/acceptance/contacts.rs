//! Moving contacts and load mapping: interpolation exactness, lever-arm signs, the
//! transpose (work) property, off-deck contacts, tower and pile mapping.

use crate::support::{deck_only_layout, synthetic_basis, Rng};
use vbww_layout::BridgeLayout;
use vbww_modal::{
    BridgeDynamics, BridgeParams, DeckInterpolator, ModalBasis, NodeSet, DOFS_PER_NODE,
};

/// Cubic test fields and their slopes.
fn p(x: f64) -> f64 {
    1e-3 * (1.0 + 0.02 * x - 3e-4 * x * x + 2e-6 * x * x * x)
}
fn dp(x: f64) -> f64 {
    1e-3 * (0.02 - 6e-4 * x + 6e-6 * x * x)
}
fn r(x: f64) -> f64 {
    -2e-3 * (0.5 - 0.01 * x + 1e-4 * x * x - 7e-7 * x * x * x)
}
fn dr(x: f64) -> f64 {
    -2e-3 * (-0.01 + 2e-4 * x - 2.1e-6 * x * x)
}
fn torsion(x: f64) -> f64 {
    3e-4 * (1.0 - 0.004 * x)
}

/// One mode with w = p, v = r (cubic) and rx linear at irregular deck nodes on [0, 100].
fn cubic_basis(field: impl Fn(f64) -> [f64; 6]) -> ModalBasis {
    let xs = [0.0, 7.0, 19.0, 23.5, 40.0, 41.0, 66.0, 80.0, 100.0];
    let nodes: Vec<[f64; 3]> = xs.iter().map(|&x| [x, 0.0, 45.0]).collect();
    let shapes = xs.iter().flat_map(|&x| field(x)).collect();
    ModalBasis {
        frequencies_hz: vec![1.0],
        damping_ratios: vec![0.0],
        deck: NodeSet { nodes, shapes },
        ..Default::default()
    }
}

fn cubic_field(x: f64) -> [f64; 6] {
    // [ux, uy, uz, rx, ry, rz] with dw/dx = −ry and dv/dx = +rz.
    [0.0, r(x), p(x), torsion(x), -dp(x), dr(x)]
}

/// A stepper whose modal state is q = 1, q̇ = 2 (all modes), q̈ = 0, at t = 0.
fn with_unit_state(basis: &ModalBasis, layout: &BridgeLayout, contacts: usize) -> BridgeDynamics {
    let mut b = BridgeDynamics::new(basis, layout, &BridgeParams::default(), contacts).unwrap();
    let n = b.mode_count();
    let mut state = vec![0.0; b.state_len()];
    state[..n].fill(1.0);
    state[n..2 * n].fill(2.0);
    b.read_state(&state).unwrap();
    b
}

#[test]
fn cubic_shape_is_reproduced_exactly_between_nodes() {
    let basis = cubic_basis(cubic_field);
    let layout = deck_only_layout(100.0, 11);
    let h = layout.road_above_axis;
    let xs: Vec<f64> = (0..=200).map(|i| i as f64 * 0.5).collect();
    let mut b = with_unit_state(&basis, &layout, xs.len());
    let mut inputs = b.inputs();
    let mut rng = Rng::new(7);
    for (k, &x) in xs.iter().enumerate() {
        inputs.contact_x[k] = x;
        inputs.contact_y[k] = rng.range(-12.0, 12.0);
    }
    let mut out = b.outputs();
    b.current_outputs(&inputs, &mut out).unwrap();
    let mut worst = 0.0_f64;
    for (k, &x) in xs.iter().enumerate() {
        let y = inputs.contact_y[k];
        let (w, v) = (p(x) + y * torsion(x), r(x) - h * torsion(x));
        worst = worst
            .max((out.contact_w[k] - w).abs())
            .max((out.contact_v[k] - v).abs());
        worst = worst
            .max((out.contact_wdot[k] - 2.0 * w).abs())
            .max((out.contact_vdot[k] - 2.0 * v).abs());
    }
    println!("cubic: largest error {worst:.1e} (fields ~1e-3)");
    assert!(
        worst < 1e-15,
        "cubic not reproduced: {worst:e} (fields are ~1e-3)"
    );
    // Deck load points (on the axis) too, through the fixed rows.
    let mut worst_axis = 0.0_f64;
    for (j, pt) in layout.deck_load_points().iter().enumerate() {
        worst_axis = worst_axis
            .max((out.deck_w[j] - p(pt.x)).abs())
            .max((out.deck_v[j] - r(pt.x)).abs());
        worst_axis = worst_axis.max((out.deck_rx[j] - torsion(pt.x)).abs());
    }
    assert!(worst_axis < 1e-15, "{worst_axis:e}");
    // A quartic is not reproduced: the check above can fail.
    let quartic = cubic_basis(|x| [0.0, 0.0, 1e-9 * x.powi(4), 0.0, -4e-9 * x.powi(3), 0.0]);
    let interp = DeckInterpolator::new(&quartic, 1).unwrap();
    let (mut rv, mut rw, mut rr) = ([0.0], [0.0], [0.0]);
    interp.rows(&interp.weights(30.0), 0.0, 0.0, &mut rv, &mut rw, &mut rr);
    assert!((rw[0] - 1e-9 * 30f64.powi(4)).abs() > 1e-6 * 1e-9 * 30f64.powi(4));
}

#[test]
fn pure_torsion_lever_arms_have_the_right_signs() {
    // rx = 1 rad per unit q everywhere: a point at +y rises, the road surface (above the
    // axis) moves towards −y.
    let basis = cubic_basis(|_| [0.0, 0.0, 0.0, 1.0, 0.0, 0.0]);
    let layout = deck_only_layout(100.0, 11);
    let mut b = with_unit_state(&basis, &layout, 3);
    let mut inputs = b.inputs();
    inputs.contact_x.copy_from_slice(&[10.0, 50.0, 90.0]);
    inputs.contact_y.copy_from_slice(&[5.0, -11.0, 0.0]);
    let mut out = b.outputs();
    b.current_outputs(&inputs, &mut out).unwrap();
    let h = layout.road_above_axis;
    assert!(h > 1.0);
    for k in 0..3 {
        assert!(
            (out.contact_w[k] - inputs.contact_y[k]).abs() < 1e-15,
            "w = y rx: {}",
            out.contact_w[k]
        );
        assert!(
            (out.contact_v[k] + h).abs() < 1e-15,
            "v = −h rx: {}",
            out.contact_v[k]
        );
    }
    // And the transpose: Fz = 1 N at y = 5 is a torque y Fz = +5 N·m about +x; Fy = 1 N at
    // the road surface is −h N·m.
    inputs.contact_fz.copy_from_slice(&[1.0, 0.0, 0.0]);
    inputs.contact_fy.copy_from_slice(&[0.0, 0.0, 1.0]);
    b.current_outputs(&inputs, &mut out).unwrap();
    assert!((b.modal_force()[0] - (5.0 - h)).abs() < 1e-14);
}

#[test]
fn contact_and_load_forces_are_work_consistent() {
    let layout = BridgeLayout::prototype();
    let basis = synthetic_basis(&layout, 40, 150, 11);
    let mut rng = Rng::new(3);
    let contacts = 60;
    let mut b = BridgeDynamics::new(&basis, &layout, &BridgeParams::default(), contacts).unwrap();
    let n = b.mode_count();
    let mut state = vec![0.0; b.state_len()];
    for v in &mut state[..3 * n] {
        *v = rng.range(-1.0, 1.0);
    }
    b.read_state(&state).unwrap();
    let mut inputs = b.inputs();
    for k in 0..contacts {
        // A few off the bridge at either end.
        inputs.contact_x[k] = rng.range(-30.0, layout.deck_length + 30.0);
        inputs.contact_y[k] = rng.range(-12.0, 12.0);
        inputs.contact_fy[k] = rng.range(-5e3, 5e3);
        inputs.contact_fz[k] = rng.range(-1e5, 0.0);
    }
    let fill =
        |v: &mut Vec<f64>, rng: &mut Rng, s: f64| v.iter_mut().for_each(|x| *x = rng.range(-s, s));
    fill(&mut inputs.deck_fy, &mut rng, 1e5);
    fill(&mut inputs.deck_fz, &mut rng, 1e5);
    fill(&mut inputs.deck_mx, &mut rng, 1e6);
    fill(&mut inputs.tower_fx, &mut rng, 1e5);
    fill(&mut inputs.tower_fy, &mut rng, 1e5);
    fill(&mut inputs.pile_fy, &mut rng, 1e5);
    let mut out = b.outputs();
    b.current_outputs(&inputs, &mut out).unwrap();
    let q_dot = &state[n..2 * n];
    let modal_power: f64 = b.modal_force().iter().zip(q_dot).map(|(f, v)| f * v).sum();
    let mut physical_power = 0.0;
    let mut magnitude = 0.0;
    let mut add = |f: f64, v: f64| {
        physical_power += f * v;
        magnitude += (f * v).abs();
    };
    for k in 0..contacts {
        add(inputs.contact_fy[k], out.contact_vdot[k]);
        add(inputs.contact_fz[k], out.contact_wdot[k]);
    }
    for j in 0..inputs.deck_fy.len() {
        add(inputs.deck_fy[j], out.deck_vdot[j]);
        add(inputs.deck_fz[j], out.deck_wdot[j]);
        add(inputs.deck_mx[j], out.deck_rxdot[j]);
    }
    for j in 0..inputs.tower_fy.len() {
        add(inputs.tower_fx[j], out.tower_udot[j]);
        add(inputs.tower_fy[j], out.tower_vdot[j]);
    }
    for j in 0..inputs.pile_fy.len() {
        add(inputs.pile_fy[j], out.pile_vdot[j]);
    }
    let rel = (physical_power - modal_power).abs() / magnitude;
    println!("work: Σ F·v = {physical_power:.6e}, Σ f·q̇ = {modal_power:.6e}, relative {rel:.1e}");
    assert!(
        rel < 1e-13,
        "Σ F·v = {physical_power}, Σ f·q̇ = {modal_power}, relative {rel:e}"
    );
    assert!(
        modal_power.abs() > 1e-3 * magnitude,
        "a vacuous comparison: {modal_power} vs {magnitude}"
    );
}

#[test]
fn contact_motion_matches_an_independent_nodal_interpolation() {
    // Physical nodal displacements u = Σ φ q first, then the Hermite formula written out
    // here; against the stepper's rows applied to q.
    let layout = BridgeLayout::prototype();
    let basis = synthetic_basis(&layout, 12, 60, 5);
    let mut rng = Rng::new(9);
    let contacts = 25;
    let mut b = BridgeDynamics::new(&basis, &layout, &BridgeParams::default(), contacts).unwrap();
    let n = b.mode_count();
    let mut state = vec![0.0; b.state_len()];
    let q: Vec<f64> = (0..n).map(|_| rng.range(-1.0, 1.0)).collect();
    state[..n].copy_from_slice(&q);
    b.read_state(&state).unwrap();
    let mut inputs = b.inputs();
    for k in 0..contacts {
        inputs.contact_x[k] = rng.range(0.0, layout.deck_length);
        inputs.contact_y[k] = rng.range(-12.0, 12.0);
    }
    let mut out = b.outputs();
    b.current_outputs(&inputs, &mut out).unwrap();
    let nodes = basis.deck.nodes.len();
    let u = |node: usize, dof: usize| -> f64 {
        (0..n)
            .map(|m| basis.deck.shapes[(m * nodes + node) * DOFS_PER_NODE + dof] * q[m])
            .sum()
    };
    for k in 0..contacts {
        let (x, y) = (inputs.contact_x[k], inputs.contact_y[k]);
        let a = basis
            .deck
            .nodes
            .iter()
            .rposition(|p| p[0] <= x)
            .unwrap()
            .min(nodes - 2);
        let (xa, xb) = (basis.deck.nodes[a][0], basis.deck.nodes[a + 1][0]);
        let l = xb - xa;
        let s = (x - xa) / l;
        let h1 = (1.0 - s) * (1.0 - s) * (1.0 + 2.0 * s);
        let h2 = l * s * (1.0 - s) * (1.0 - s);
        let h3 = s * s * (3.0 - 2.0 * s);
        let h4 = -l * s * s * (1.0 - s);
        let rx = (1.0 - s) * u(a, 3) + s * u(a + 1, 3);
        let w = h1 * u(a, 2) + h2 * (-u(a, 4)) + h3 * u(a + 1, 2) + h4 * (-u(a + 1, 4)) + y * rx;
        let v = h1 * u(a, 1) + h2 * u(a, 5) + h3 * u(a + 1, 1) + h4 * u(a + 1, 5)
            - layout.road_above_axis * rx;
        assert!(
            (out.contact_w[k] - w).abs() < 1e-14,
            "contact {k}: {} vs {w}",
            out.contact_w[k]
        );
        assert!(
            (out.contact_v[k] - v).abs() < 1e-14,
            "contact {k}: {} vs {v}",
            out.contact_v[k]
        );
    }
}

#[test]
fn contacts_off_the_deck_have_no_motion_and_take_no_force() {
    let layout = BridgeLayout::prototype();
    let basis = synthetic_basis(&layout, 10, 40, 1);
    let mut b = with_unit_state(&basis, &layout, 4);
    let mut inputs = b.inputs();
    inputs
        .contact_x
        .copy_from_slice(&[-0.001, layout.deck_length + 0.001, -500.0, 300.0]);
    inputs.contact_y.copy_from_slice(&[3.5, 3.5, -3.5, 7.25]);
    inputs.contact_fz.copy_from_slice(&[-1e5, -1e5, -1e5, 0.0]);
    inputs.contact_fy.copy_from_slice(&[1e4, 1e4, 1e4, 0.0]);
    let mut out = b.outputs();
    b.current_outputs(&inputs, &mut out).unwrap();
    for k in 0..3 {
        assert_eq!(
            [
                out.contact_v[k],
                out.contact_w[k],
                out.contact_vdot[k],
                out.contact_wdot[k]
            ],
            [0.0; 4]
        );
    }
    assert!(
        b.modal_force().iter().all(|&f| f == 0.0),
        "off-deck forces leaked into the modes"
    );
    // The contact on the deck moves (the check above is not vacuous).
    assert!(out.contact_w[3] != 0.0);
    // Stepping with only off-deck forces leaves a bridge at rest at rest.
    let mut rest = BridgeDynamics::new(&basis, &layout, &BridgeParams::default(), 4).unwrap();
    for _ in 0..10 {
        rest.step(0.01, &inputs, &mut out).unwrap();
    }
    assert!(rest.modal().q().iter().all(|&q| q == 0.0));
    // Exactly at the deck ends the contact is on the bridge.
    inputs
        .contact_x
        .copy_from_slice(&[0.0, layout.deck_length, 1.0, 2.0]);
    b.current_outputs(&inputs, &mut out).unwrap();
    assert!(out.contact_w[0] != 0.0 && out.contact_w[1] != 0.0);
}

#[test]
fn tower_and_pile_points_interpolate_in_z_and_average_legs() {
    let layout = BridgeLayout::prototype();
    let mut basis = synthetic_basis(&layout, 2, 30, 2);
    // Mode 0: tower uy = z/100 on leg y < 0 and 3 z/100 on leg y > 0 (average 2z/100), ux =
    // −z/50; pile uy = 1 + z/10 (linear in depth).
    for set in [&mut basis.tower, &mut basis.pile] {
        let nodes = set.nodes.len();
        for n in 0..nodes {
            let [_, y, z] = set.nodes[n];
            let base = n * DOFS_PER_NODE;
            set.shapes[base..base + DOFS_PER_NODE].fill(0.0);
            if z > 0.0 {
                set.shapes[base + 1] = if y < 0.0 { z / 100.0 } else { 3.0 * z / 100.0 };
                set.shapes[base] = -z / 50.0;
            } else {
                set.shapes[base + 1] = 1.0 + z / 10.0;
            }
        }
    }
    let mut b = BridgeDynamics::new(&basis, &layout, &BridgeParams::default(), 0).unwrap();
    let n = b.mode_count();
    let mut state = vec![0.0; b.state_len()];
    state[n] = 1.0; // q̇0 = 1
    state[2 * n] = -2.0; // q̈0 = −2
    b.read_state(&state).unwrap();
    let inputs = b.inputs();
    let mut out = b.outputs();
    b.current_outputs(&inputs, &mut out).unwrap();
    for (j, pt) in layout.tower_load_points().iter().enumerate() {
        assert!(
            (out.tower_vdot[j] - 2.0 * pt.z / 100.0).abs() < 1e-12,
            "tower[{j}] at z = {}: {}",
            pt.z,
            out.tower_vdot[j]
        );
        assert!((out.tower_vddot[j] + 4.0 * pt.z / 100.0).abs() < 1e-12);
        assert!((out.tower_udot[j] + pt.z / 50.0).abs() < 1e-12);
    }
    for (j, pt) in layout.pile_load_points().iter().enumerate() {
        assert!(
            (out.pile_vdot[j] - (1.0 + pt.z / 10.0)).abs() < 1e-12,
            "pile[{j}] at z = {}",
            pt.z
        );
        assert!((out.pile_vddot[j] + 2.0 * (1.0 + pt.z / 10.0)).abs() < 1e-12);
    }
}

#[test]
fn midspan_monitor_is_at_the_main_span_centre() {
    let layout = BridgeLayout::prototype();
    let basis = cubic_basis_on(&layout);
    let mut b = BridgeDynamics::new(&basis, &layout, &BridgeParams::default(), 0).unwrap();
    assert_eq!(b.midspan_x(), 586.0);
    let mut state = vec![0.0; b.state_len()];
    state[0] = 1.0;
    state[2] = 3.0; // q̈
    b.read_state(&state).unwrap();
    let inputs = b.inputs();
    let mut out = b.outputs();
    b.current_outputs(&inputs, &mut out).unwrap();
    // uz = x/1000, rx = x/2000 (linear, reproduced exactly), uy = 0.
    assert!((out.midspan.w - 0.586).abs() < 1e-12 && (out.midspan.rx - 0.293).abs() < 1e-12);
    assert!((out.midspan.wddot - 3.0 * 0.586).abs() < 1e-12 && out.midspan.v == 0.0);
}

/// One mode with uz = x/1000, ry = −1/1000 (slope), rx = x/2000 on the prototype deck, and
/// zero tower and pile shapes.
fn cubic_basis_on(layout: &BridgeLayout) -> ModalBasis {
    let mut basis = synthetic_basis(layout, 1, 50, 4);
    let nodes = basis.deck.nodes.clone();
    for (n, p) in nodes.iter().enumerate() {
        basis.deck.shapes[n * 6..n * 6 + 6].copy_from_slice(&[
            0.0,
            0.0,
            p[0] / 1000.0,
            p[0] / 2000.0,
            -1e-3,
            0.0,
        ]);
    }
    basis
}

#[test]
fn element_search_with_a_hint_finds_the_same_element() {
    let layout = BridgeLayout::prototype();
    let basis = synthetic_basis(&layout, 2, 50, 13);
    let interp = DeckInterpolator::new(&basis, 2).unwrap();
    let mut rng = Rng::new(5);
    let nodes: Vec<f64> = basis.deck.nodes.iter().map(|p| p[0]).collect();
    // Random points, the nodes themselves (element boundaries) and the deck ends.
    let mut xs: Vec<f64> = (0..500)
        .map(|_| rng.range(-10.0, layout.deck_length + 10.0))
        .collect();
    xs.extend_from_slice(&nodes);
    for x in xs {
        let plain = interp.weights(x);
        for hint in [0, 1, 7, 23, 47, 48, 49, 1000, usize::MAX] {
            assert_eq!(interp.weights_near(x, hint), plain, "x = {x}, hint {hint}");
        }
        if plain.on_deck {
            let a = plain.element;
            assert!(nodes[a] <= x && (x < nodes[a + 1] || a + 2 == nodes.len()));
        }
    }
}

#[test]
fn axles_and_runs_on_one_element_map_like_contacts_taken_one_by_one() {
    // The stepper shares the weights of consecutive contacts with the same x (the wheels
    // of an axle) and sums a run of contacts on one element before adding it to the
    // nodes. The same contacts in an order with no runs (every neighbour in the list far
    // away) must give the same modal force to round-off and the same contact motion bit
    // for bit (the motion depends on the state and the contact alone).
    let layout = BridgeLayout::prototype();
    let basis = synthetic_basis(&layout, 30, 120, 5);
    let mut rng = Rng::new(9);
    let contacts = 48;
    let mut runs =
        BridgeDynamics::new(&basis, &layout, &BridgeParams::default(), contacts).unwrap();
    let n = runs.mode_count();
    let mut state = vec![0.0; runs.state_len()];
    for v in &mut state[..3 * n] {
        *v = rng.range(-1.0, 1.0);
    }
    runs.read_state(&state).unwrap();
    let mut singles = runs.clone();
    // 12 vehicles of two axles (two wheels each, same x); axles 1.2 m apart, so both axles
    // of a vehicle mostly lie on one element (9.8 m long); the last one off the deck.
    let mut inputs = runs.inputs();
    for k in 0..contacts {
        let (vehicle, axle) = (k / 4, (k % 4) / 2);
        inputs.contact_x[k] = if vehicle == 11 {
            layout.deck_length + 5.0
        } else {
            40.0 + 97.0 * vehicle as f64 + 1.2 * axle as f64
        };
        inputs.contact_y[k] = if k % 2 == 0 { -7.9 } else { -6.1 };
        inputs.contact_fy[k] = rng.range(-5e3, 5e3);
        inputs.contact_fz[k] = rng.range(-1e5, 0.0);
    }
    // A permutation that separates every pair of neighbours: stride 7 through 48 contacts.
    let order: Vec<usize> = (0..contacts).map(|i| (7 * i) % contacts).collect();
    let mut shuffled = inputs.clone();
    for (i, &k) in order.iter().enumerate() {
        shuffled.contact_x[i] = inputs.contact_x[k];
        shuffled.contact_y[i] = inputs.contact_y[k];
        shuffled.contact_fy[i] = inputs.contact_fy[k];
        shuffled.contact_fz[i] = inputs.contact_fz[k];
    }
    let (mut a, mut b) = (runs.outputs(), singles.outputs());
    runs.current_outputs(&inputs, &mut a).unwrap();
    singles.current_outputs(&shuffled, &mut b).unwrap();
    let scale = runs
        .modal_force()
        .iter()
        .fold(0.0_f64, |m, f| m.max(f.abs()));
    for (m, (f, g)) in runs
        .modal_force()
        .iter()
        .zip(singles.modal_force())
        .enumerate()
    {
        assert!((f - g).abs() <= 1e-13 * scale, "mode {m}: {f} vs {g}");
    }
    for (i, &k) in order.iter().enumerate() {
        assert_eq!(
            a.contact_v[k].to_bits(),
            b.contact_v[i].to_bits(),
            "contact {k}"
        );
        assert_eq!(
            a.contact_w[k].to_bits(),
            b.contact_w[i].to_bits(),
            "contact {k}"
        );
        assert_eq!(a.contact_vdot[k].to_bits(), b.contact_vdot[i].to_bits());
        assert_eq!(a.contact_wdot[k].to_bits(), b.contact_wdot[i].to_bits());
    }
    assert!(a.contact_w[0] != 0.0 && a.contact_w[contacts - 1] == 0.0);
}
