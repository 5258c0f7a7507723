//! [`BridgeDynamics`]: the bridge time stepper the bridge FMU wraps.
//!
//! One step (INTERFACE.md "Time convention": every input is the value at the end of the
//! step, `t + h`; every output after the step is at `t + h`):
//!
//! 1. the contact positions at `t + h` give each contact's element and interpolation
//!    weights ([`crate::deck`]); the contact forces are summed into nodal loads of the deck
//!    nodes they touch and projected on the modes through the nodes' mode vectors,
//!    `f = Σ Fᵀ Φ` (work-consistent);
//! 2. the deck, tower and pile loads and the mid-span monitor are one mode-major table,
//!    done four modes at a time: the block's modal force (added to the contacts' share),
//!    average-acceleration Newmark ([`crate::newmark`]) for the block's modes, then the
//!    block's share of the response at those points, while the block's rows are in L1;
//! 3. the touched nodes' values and rates, and from them the motion at the contacts.
//!
//! Nothing is allocated in a step: every buffer is preallocated at construction.
//!
//! Deterministic: the same inputs and state give the same outputs bit for bit, on every
//! instruction set (kernels.rs). The summation order is fixed by the code, not by the data
//! layout: it changed (round-off only) when the fixed points moved to the mode-major table
//! and the contacts of one element were summed before adding them to its nodes.

use serde::{Deserialize, Serialize};
use vbww_layout::BridgeLayout;

use crate::basis::{ModalBasis, NodeSet, DOFS_PER_NODE};
use crate::deck::{padded, DeckInterpolator, DeckWeights, NODE_DOFS};
use crate::error::{invalid, Error};
use crate::kernels::{axpy5, axpy_modes, dots4, dots5, LANES};
use crate::newmark::{ModalNewmark, NewmarkParams, StepCoefficients};
use vbww_aligned::AlignedVec;

/// Modal damping used by the stepper.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Damping {
    /// The basis' own `damping_ratios`.
    #[default]
    FromBasis,
    /// One ratio for every mode (BRIDGE-DATA.md §6: 0.5 % for steel cable-stayed decks).
    Uniform { ratio: f64 },
    /// Rayleigh damping `C = αM + βK`: `ξ_i = α / (2ω_i) + β ω_i / 2` (Chopra, Dynamics of
    /// Structures, eq. 11.4.3). BRIDGE-DATA.md §6: α = 1.09e-2 1/s, β = 7.27e-4 s.
    Rayleigh { alpha: f64, beta: f64 },
}

/// Parameters of [`BridgeDynamics`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct BridgeParams {
    /// Newmark β, γ (default average acceleration, β = ¼, γ = ½).
    pub newmark: NewmarkParams,
    /// Use the first `modes` modes of the basis (mode truncation); `None` = all.
    pub modes: Option<usize>,
    /// Modal damping.
    pub damping: Damping,
    /// x of the mid-span monitor (m); `None` = centre of the main span, halfway between the
    /// first and the last tower (586 m for the prototype), or mid-deck without towers.
    pub midspan_x: Option<f64>,
}

impl Default for BridgeParams {
    fn default() -> Self {
        Self {
            newmark: NewmarkParams::AVERAGE_ACCELERATION,
            modes: None,
            damping: Damping::FromBasis,
            midspan_x: None,
        }
    }
}

/// Inputs of one step, all at the end of the step `t + h`. Forces are on the bridge, in
/// global components (INTERFACE.md "Frame, units, signs"). Create with
/// [`BridgeDynamics::inputs`] (zeros, sized for the layout and contact count).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct BridgeInputs {
    /// Contact positions x (m); outside the deck = off the bridge.
    pub contact_x: Vec<f64>,
    /// Contact positions y (m) across the deck.
    pub contact_y: Vec<f64>,
    /// Contact forces Fy, Fz (N) on the bridge at the road surface.
    pub contact_fy: Vec<f64>,
    pub contact_fz: Vec<f64>,
    /// Deck loads at the deck load points (on the axis): Fy, Fz (N), Mx (N·m).
    pub deck_fy: Vec<f64>,
    pub deck_fz: Vec<f64>,
    pub deck_mx: Vec<f64>,
    /// Tower loads Fx, Fy (N) at the tower load points.
    pub tower_fx: Vec<f64>,
    pub tower_fy: Vec<f64>,
    /// Pile loads Fy (N) at the pile load points.
    pub pile_fy: Vec<f64>,
}

/// Mid-span monitor on the deck axis: displacements and accelerations.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct MidspanMotion {
    pub v: f64,
    pub w: f64,
    pub rx: f64,
    pub vddot: f64,
    pub wddot: f64,
    pub rxddot: f64,
}

/// Outputs after a step, at `t + h`. Create with [`BridgeDynamics::outputs`].
#[derive(Debug, Clone, PartialEq, Default)]
pub struct BridgeOutputs {
    /// Time of the outputs (s).
    pub time: f64,
    /// Deck displacement at the contacts (road surface), global y and z (m), and rates (m/s).
    pub contact_v: Vec<f64>,
    pub contact_w: Vec<f64>,
    pub contact_vdot: Vec<f64>,
    pub contact_wdot: Vec<f64>,
    /// Deck-axis motion at the deck load points: v, w (m), rx (rad) and rates.
    pub deck_v: Vec<f64>,
    pub deck_w: Vec<f64>,
    pub deck_rx: Vec<f64>,
    pub deck_vdot: Vec<f64>,
    pub deck_wdot: Vec<f64>,
    pub deck_rxdot: Vec<f64>,
    /// Tower velocity (x: `udot`, y: `vdot`, m/s) and acceleration (m/s²) at the tower points.
    pub tower_udot: Vec<f64>,
    pub tower_vdot: Vec<f64>,
    pub tower_uddot: Vec<f64>,
    pub tower_vddot: Vec<f64>,
    /// Pile velocity and acceleration in y at the pile points.
    pub pile_vdot: Vec<f64>,
    pub pile_vddot: Vec<f64>,
    /// Main-span centre monitor.
    pub midspan: MidspanMotion,
}

/// How the initial state is set by [`BridgeDynamics::initialize`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum InitialState {
    /// At rest, q = q̇ = 0, with the acceleration in equilibrium with the loads at t0.
    Rest,
    /// In static equilibrium with the loads at t0: q = f/ω², q̇ = q̈ = 0.
    Static,
}

/// The bridge in modal coordinates, stepped with Newmark-beta.
#[derive(Debug, Clone)]
pub struct BridgeDynamics {
    /// The widest instruction set of this CPU (AVX2 where present) for the step kernels;
    /// the arithmetic is the same on every path (no FMA contraction, fixed summation
    /// order), so the results are bit-identical across machines.
    simd: pulp::Arch,
    newmark: ModalNewmark,
    deck: DeckInterpolator,
    modes: usize,
    /// Length of every mode vector below: `modes` rounded up to a multiple of the SIMD
    /// chunk, zero-padded ([`crate::deck::MODE_PADDING`]).
    stride: usize,
    road_above_axis: f64,
    layout_fingerprint: u64,
    n_contacts: usize,
    n_deck: usize,
    n_tower: usize,
    n_pile: usize,
    /// The deck, tower and pile load points and the mid-span monitor as one mode-major
    /// table, `fixed_table[m * fixed.len + e]` for mode `m` (`stride` modes, the padding
    /// zero) and entry `e` ([`FixedLayout`]): the fixed points are done a block of modes at
    /// a time, force, Newmark and response while the block's rows are in L1.
    fixed_table: AlignedVec,
    fixed: FixedLayout,
    /// The loads at the entries of the fixed table (zero at the padding and the monitor).
    fixed_loads: AlignedVec,
    /// The response at the entries: the first vector of each group, then the second
    /// ([`FixedLayout`]), `fixed.len` each.
    fixed_out: AlignedVec,
    midspan_x: f64,
    /// Per contact, where its latest position lies: the left node of its element
    /// ([`OFF_DECK`] off the deck), its Hermite functions and its local coordinate
    /// ([`DeckWeights`]). Kept as plain arrays: copying `DeckWeights` values through memory
    /// compiled to partial, overlapping moves that stalled on store forwarding.
    contact_element: Vec<usize>,
    contact_hermite: Vec<[f64; 4]>,
    contact_s: Vec<f64>,
    /// Per contact, its y at the latest position (m).
    contact_y: Vec<f64>,
    /// Contacts are mapped through the deck nodes they touch: their forces are summed into
    /// nodal loads `[Fy, Fz, Mx, My, Mz]`-like generalised forces on the interpolation
    /// table's DOFs, projected once per touched node; their motion is interpolated from the
    /// nodal values `[uy, uz, rx, ry, rz]` and rates, evaluated once per touched node. Cost
    /// per touched node and mode: 15 multiply-adds, however many contacts share the node.
    node_loads: Vec<[f64; NODE_DOFS]>,
    /// Nodal values, then rates, of the touched nodes after the step.
    node_motion: Vec<[f64; 2 * NODE_DOFS]>,
    node_is_touched: Vec<bool>,
    touched_nodes: Vec<usize>,
    /// Modal force of the step (padded).
    force: AlignedVec,
    /// Padded copies of q, q̇, q̈ for the output kernels.
    modal_padded: AlignedVec,
}

impl BridgeDynamics {
    /// A stepper at rest at t = 0 for `basis` on `layout` (load points from the layout), for
    /// `n_contacts` moving contacts.
    pub fn new(
        basis: &ModalBasis,
        layout: &BridgeLayout,
        params: &BridgeParams,
        n_contacts: usize,
    ) -> Result<Self, Error> {
        layout
            .validate()
            .map_err(|e| invalid("layout", e, "invalid bridge layout"))?;
        basis.validate()?;
        let modes = params.modes.unwrap_or(basis.mode_count());
        if modes == 0 || modes > basis.mode_count() {
            return Err(invalid(
                "params.modes",
                modes,
                &format!(
                    "must lie in 1..={} (modes of the basis)",
                    basis.mode_count()
                ),
            ));
        }
        let damping_ratios = damping_ratios(basis, modes, &params.damping)?;
        let newmark = ModalNewmark::new(
            &basis.frequencies_hz[..modes],
            &damping_ratios,
            params.newmark,
        )?;
        let deck = DeckInterpolator::new(basis, modes)?;
        let stride = padded(modes);
        debug_assert_eq!(stride, deck.stride());
        let (first, last) = deck.extent();
        let tolerance = 1e-6 * (last - first);
        let on_deck_axis = |field: String, x: f64| -> Result<DeckWeights, Error> {
            if !(x >= first - tolerance && x <= last + tolerance) {
                return Err(invalid(
                    field,
                    x,
                    &format!("lies outside the deck nodes of the basis, x in [{first}, {last}]"),
                ));
            }
            Ok(deck.weights(x.clamp(first, last)))
        };

        let deck_points = layout.deck_load_points();
        let tower_points = layout.tower_load_points();
        let pile_points = layout.pile_load_points();
        let fixed = FixedLayout::new(deck_points.len(), tower_points.len(), pile_points.len());
        // The rows are built point by point (each `stride` long), then transposed into the
        // mode-major table.
        let mut fixed_table = vec![0.0; stride * fixed.len];
        let mut put = |entry: usize, row: &[f64]| {
            for (m, &v) in row.iter().enumerate() {
                fixed_table[m * fixed.len + entry] = v;
            }
        };
        let mut rows = vec![0.0; 3 * stride];
        for (j, p) in deck_points.iter().enumerate() {
            let w = on_deck_axis(format!("deck[{j}].x"), p.x)?;
            let (rv, rest) = rows.split_at_mut(stride);
            let (rw, rr) = rest.split_at_mut(stride);
            deck.rows(&w, 0.0, 0.0, rv, rw, rr);
            for r in 0..3 {
                put(fixed.deck(j, r), &rows[r * stride..(r + 1) * stride]);
            }
        }

        let midspan_x = params.midspan_x.unwrap_or(match layout.tower_x.as_slice() {
            [first_tower, .., last_tower] => 0.5 * (first_tower + last_tower),
            _ => 0.5 * layout.deck_length,
        });
        {
            let w = on_deck_axis("params.midspan_x".to_string(), midspan_x)?;
            let (rv, rest) = rows.split_at_mut(stride);
            let (rw, rr) = rest.split_at_mut(stride);
            deck.rows(&w, 0.0, 0.0, rv, rw, rr);
            for r in 0..3 {
                put(fixed.midspan + r, &rows[r * stride..(r + 1) * stride]);
                put(fixed.midspan_rates + r, &rows[r * stride..(r + 1) * stride]);
            }
        }

        for (j, p) in tower_points.iter().enumerate() {
            let weights =
                vertical_weights(&basis.tower, "tower", &layout.tower_x, p.tower, p.z, j)?;
            rows.fill(0.0);
            accumulate_node_rows(&basis.tower, &weights, &[0, 1], modes, stride, &mut rows);
            for r in 0..2 {
                put(fixed.tower(j, r), &rows[r * stride..(r + 1) * stride]);
            }
        }
        for (j, p) in pile_points.iter().enumerate() {
            let weights =
                vertical_weights(&basis.pile, "pile", &layout.tower_x, p.foundation, p.z, j)?;
            rows.fill(0.0);
            accumulate_node_rows(&basis.pile, &weights, &[1], modes, stride, &mut rows);
            put(fixed.pile(j), &rows[..stride]);
        }

        Ok(Self {
            simd: pulp::Arch::new(),
            newmark,
            deck,
            modes,
            stride,
            road_above_axis: layout.road_above_axis,
            layout_fingerprint: layout.fingerprint(),
            n_contacts,
            n_deck: deck_points.len(),
            n_tower: tower_points.len(),
            n_pile: pile_points.len(),
            fixed_loads: AlignedVec::zeros(fixed.len),
            fixed_out: AlignedVec::zeros(2 * fixed.len),
            fixed_table: AlignedVec::from_slice(&fixed_table),
            fixed,
            midspan_x,
            contact_element: vec![OFF_DECK; n_contacts],
            contact_hermite: vec![[0.0; 4]; n_contacts],
            contact_s: vec![0.0; n_contacts],
            contact_y: vec![0.0; n_contacts],
            node_loads: vec![[0.0; NODE_DOFS]; basis.deck.nodes.len()],
            node_motion: vec![[0.0; 2 * NODE_DOFS]; basis.deck.nodes.len()],
            node_is_touched: vec![false; basis.deck.nodes.len()],
            touched_nodes: Vec::with_capacity(basis.deck.nodes.len()),
            force: AlignedVec::zeros(stride),
            modal_padded: AlignedVec::zeros(3 * stride),
        })
    }

    /// Runs the step kernels as portable scalar code instead of the widest instruction
    /// set of the CPU. Results are bit-identical either way (fused multiply-adds, fixed
    /// summation order); this exists so that tests can prove it. Slow: the scalar fused
    /// multiply-add is a software `fma` on most CPUs.
    #[doc(hidden)]
    pub fn use_scalar_kernels(&mut self) {
        self.simd = pulp::Arch::Scalar;
    }

    /// Number of modes used.
    pub fn mode_count(&self) -> usize {
        self.modes
    }

    /// Number of contacts.
    pub fn contact_count(&self) -> usize {
        self.n_contacts
    }

    /// Fingerprint of the layout the load points come from ([`BridgeLayout::fingerprint`]).
    pub fn layout_fingerprint(&self) -> u64 {
        self.layout_fingerprint
    }

    /// x of the mid-span monitor (m).
    pub fn midspan_x(&self) -> f64 {
        self.midspan_x
    }

    /// Time of the state (s).
    pub fn time(&self) -> f64 {
        self.newmark.time()
    }

    /// The modal integrator (modal state, frequencies).
    pub fn modal(&self) -> &ModalNewmark {
        &self.newmark
    }

    /// The modal force of the last step or evaluation, `f = Σ Fᵀ Φ`.
    pub fn modal_force(&self) -> &[f64] {
        &self.force[..self.modes]
    }

    /// Zero inputs sized for this stepper.
    pub fn inputs(&self) -> BridgeInputs {
        BridgeInputs {
            contact_x: vec![0.0; self.n_contacts],
            contact_y: vec![0.0; self.n_contacts],
            contact_fy: vec![0.0; self.n_contacts],
            contact_fz: vec![0.0; self.n_contacts],
            deck_fy: vec![0.0; self.n_deck],
            deck_fz: vec![0.0; self.n_deck],
            deck_mx: vec![0.0; self.n_deck],
            tower_fx: vec![0.0; self.n_tower],
            tower_fy: vec![0.0; self.n_tower],
            pile_fy: vec![0.0; self.n_pile],
        }
    }

    /// Zero outputs sized for this stepper.
    pub fn outputs(&self) -> BridgeOutputs {
        let z = |n: usize| vec![0.0; n];
        BridgeOutputs {
            time: self.time(),
            contact_v: z(self.n_contacts),
            contact_w: z(self.n_contacts),
            contact_vdot: z(self.n_contacts),
            contact_wdot: z(self.n_contacts),
            deck_v: z(self.n_deck),
            deck_w: z(self.n_deck),
            deck_rx: z(self.n_deck),
            deck_vdot: z(self.n_deck),
            deck_wdot: z(self.n_deck),
            deck_rxdot: z(self.n_deck),
            tower_udot: z(self.n_tower),
            tower_vdot: z(self.n_tower),
            tower_uddot: z(self.n_tower),
            tower_vddot: z(self.n_tower),
            pile_vdot: z(self.n_pile),
            pile_vddot: z(self.n_pile),
            midspan: MidspanMotion::default(),
        }
    }

    fn check_inputs(&self, inputs: &BridgeInputs) -> Result<(), Error> {
        let lists: [(&str, &[f64], usize); 10] = [
            ("contact_x", &inputs.contact_x, self.n_contacts),
            ("contact_y", &inputs.contact_y, self.n_contacts),
            ("contact_fy", &inputs.contact_fy, self.n_contacts),
            ("contact_fz", &inputs.contact_fz, self.n_contacts),
            ("deck_fy", &inputs.deck_fy, self.n_deck),
            ("deck_fz", &inputs.deck_fz, self.n_deck),
            ("deck_mx", &inputs.deck_mx, self.n_deck),
            ("tower_fx", &inputs.tower_fx, self.n_tower),
            ("tower_fy", &inputs.tower_fy, self.n_tower),
            ("pile_fy", &inputs.pile_fy, self.n_pile),
        ];
        for (name, values, expected) in lists {
            if values.len() != expected {
                return Err(invalid(
                    format!("inputs.{name}.len()"),
                    values.len(),
                    &format!("must be {expected}"),
                ));
            }
            // One branch per list; the index is looked for only on failure. A bitwise `&`
            // of the tests (no early exit, no floating-point sum whose order would be
            // fixed) vectorises; a sum would be one serial chain of ~800 additions a step.
            if !values.iter().fold(true, |ok, v| ok & v.is_finite()) {
                let i = values.iter().position(|v| !v.is_finite()).unwrap_or(0);
                return Err(invalid(
                    format!("inputs.{name}[{i}]"),
                    values[i],
                    "must be finite",
                ));
            }
        }
        Ok(())
    }

    fn check_outputs(&self, outputs: &BridgeOutputs) -> Result<(), Error> {
        let lists: [(&str, usize, usize); 16] = [
            ("contact_v", outputs.contact_v.len(), self.n_contacts),
            ("contact_w", outputs.contact_w.len(), self.n_contacts),
            ("contact_vdot", outputs.contact_vdot.len(), self.n_contacts),
            ("contact_wdot", outputs.contact_wdot.len(), self.n_contacts),
            ("deck_v", outputs.deck_v.len(), self.n_deck),
            ("deck_w", outputs.deck_w.len(), self.n_deck),
            ("deck_rx", outputs.deck_rx.len(), self.n_deck),
            ("deck_vdot", outputs.deck_vdot.len(), self.n_deck),
            ("deck_wdot", outputs.deck_wdot.len(), self.n_deck),
            ("deck_rxdot", outputs.deck_rxdot.len(), self.n_deck),
            ("tower_udot", outputs.tower_udot.len(), self.n_tower),
            ("tower_vdot", outputs.tower_vdot.len(), self.n_tower),
            ("tower_uddot", outputs.tower_uddot.len(), self.n_tower),
            ("tower_vddot", outputs.tower_vddot.len(), self.n_tower),
            ("pile_vdot", outputs.pile_vdot.len(), self.n_pile),
            ("pile_vddot", outputs.pile_vddot.len(), self.n_pile),
        ];
        for (name, len, expected) in lists {
            if len != expected {
                return Err(invalid(
                    format!("outputs.{name}.len()"),
                    len,
                    &format!("must be {expected}"),
                ));
            }
        }
        Ok(())
    }

    /// [`Self::assemble_force_kernel`] compiled for the widest instruction set available.
    fn assemble_force(&mut self, inputs: &BridgeInputs) {
        let simd = self.simd;
        simd.dispatch(AssembleForce { this: self, inputs })
    }

    /// [`Self::pass_kernel`] compiled for the widest instruction set available.
    fn pass(&mut self, pass: Pass, outputs: Option<&mut BridgeOutputs>) {
        let simd = self.simd;
        simd.dispatch(FixedAndRespond {
            this: self,
            pass,
            outputs,
        })
    }

    /// Nodal values and rates `[uy, uz, rx, ry, rz]` of the touched deck nodes.
    #[inline(always)]
    fn node_motion_kernel<S: pulp::Simd>(&mut self, simd: S) {
        let s = self.stride;
        let (q, rest) = self.modal_padded.split_at(s);
        let qd = &rest[..s];
        for &n in &self.touched_nodes {
            let block = self.deck.node_block(n);
            let [a, b, c, d, e] = dots5(simd, block, q, qd);
            self.node_motion[n] = [a[0], b[0], c[0], d[0], e[0], a[1], b[1], c[1], d[1], e[1]];
        }
    }

    /// Locates the contacts at their input positions, sums their forces into nodal loads
    /// of the touched deck nodes and projects them on the modes into `self.force`; copies
    /// the fixed points' loads into table order for [`Self::fixed_kernel`].
    #[inline(always)]
    fn assemble_force_kernel<S: pulp::Simd>(&mut self, simd: S, inputs: &BridgeInputs) {
        let m = self.stride;
        let h_road = self.road_above_axis;
        for &n in &self.touched_nodes {
            self.node_is_touched[n] = false;
        }
        self.touched_nodes.clear();
        // Per contact, its nodal loads on its element's two nodes. The contacts of a run on
        // one element (the wheels of an axle, next to each other in the list) are summed in
        // registers and added to the nodes once per run: summing through the nodes' memory
        // would chain every contact on the previous one's store. Likewise the previous
        // contact's x and weights stay in registers.
        let mut previous_x = f64::NAN;
        let mut previous = (OFF_DECK, [0.0; 4], 0.0);
        let mut run: Option<(usize, [[f64; NODE_DOFS]; 2])> = None;
        for k in 0..self.n_contacts {
            let x = inputs.contact_x[k];
            // The weights are a function of x alone (`weights_near`): the wheels of an axle
            // share them (no second division and search).
            let (element, hermite, s) = if x == previous_x {
                previous
            } else {
                let w = self.deck.weights_near(x, self.contact_element[k]);
                let element = if w.on_deck { w.element } else { OFF_DECK };
                (element, w.hermite, w.s)
            };
            (previous_x, previous) = (x, (element, hermite, s));
            self.contact_element[k] = element;
            self.contact_hermite[k] = hermite;
            self.contact_s[k] = s;
            if element == OFF_DECK {
                continue;
            }
            let y = inputs.contact_y[k];
            self.contact_y[k] = y;
            let (fy, fz) = (inputs.contact_fy[k], inputs.contact_fz[k]);
            // Work-consistent: the transpose of the interpolation in `contact_outputs`
            // (`DeckInterpolator::coefficients`): per node `[uy, uz, rx, ry, rz]` loads
            // `[N Fy, N Fz, l (y Fz − h Fy), −N' Fz, N' Fy]` with (N, N', l) = (N1, N2, 1 − s)
            // at node a and (N3, N4, s) at node b.
            let [n1, n2, n3, n4] = hermite;
            let torque = y * fz - h_road * fy;
            let sides = [(n1, n2, 1.0 - s), (n3, n4, s)];
            let acc = match &mut run {
                Some((run_element, acc)) if *run_element == element => acc,
                _ => {
                    if let Some((run_element, acc)) = run.take() {
                        self.add_node_loads(run_element, &acc);
                    }
                    &mut run.insert((element, [[0.0; NODE_DOFS]; 2])).1
                }
            };
            for (load, (n, slope, lin)) in acc.iter_mut().zip(sides) {
                load[0] += n * fy;
                load[1] += n * fz;
                load[2] += lin * torque;
                load[3] -= slope * fz;
                load[4] += slope * fy;
            }
        }
        if let Some((element, acc)) = run {
            self.add_node_loads(element, &acc);
        }
        let force = &mut self.force[..m];
        force.fill(0.0);
        // Two nodes per pass (kernels.rs: the force chunk stays in a register between them;
        // the same multiply-adds in the same order as one node at a time).
        let deck = &self.deck;
        let loads = &self.node_loads;
        let mut pairs = self.touched_nodes.chunks_exact(2);
        for pair in &mut pairs {
            let (a, b) = (pair[0], pair[1]);
            axpy5(
                simd,
                [&loads[a], &loads[b]],
                [deck.node_block(a), deck.node_block(b)],
                force,
            );
        }
        for &a in pairs.remainder() {
            axpy5(simd, [&loads[a]], [deck.node_block(a)], force);
        }
        let (fixed, fl) = (&self.fixed, &mut self.fixed_loads);
        for j in 0..self.n_deck {
            fl[fixed.deck(j, 0)] = inputs.deck_fy[j];
            fl[fixed.deck(j, 1)] = inputs.deck_fz[j];
            fl[fixed.deck(j, 2)] = inputs.deck_mx[j];
        }
        for j in 0..self.n_tower {
            fl[fixed.tower(j, 0)] = inputs.tower_fx[j];
            fl[fixed.tower(j, 1)] = inputs.tower_fy[j];
        }
        for j in 0..self.n_pile {
            fl[fixed.pile(j)] = inputs.pile_fy[j];
        }
    }

    /// Adds the loads of a run of contacts on `element` to its two nodes, marking them
    /// touched.
    fn add_node_loads(&mut self, element: usize, loads: &[[f64; NODE_DOFS]; 2]) {
        for (side, load) in loads.iter().enumerate() {
            let node = element + side;
            if self.node_is_touched[node] {
                for (total, l) in self.node_loads[node].iter_mut().zip(load) {
                    *total += l;
                }
            } else {
                self.node_is_touched[node] = true;
                self.touched_nodes.push(node);
                self.node_loads[node] = *load;
            }
        }
    }

    /// The fixed points, a block of [`FIXED_BLOCK`] modes at a time while the block's rows
    /// of the mode-major table are in L1: adds the fixed loads' modal force `Φᵀ F` to
    /// `self.force` (which holds the contacts' share) if `pass.add_force`, advances the
    /// block's modes if `pass.advance`, and accumulates the block's response at the fixed
    /// points into `self.fixed_out` if `pass.respond`. So the table is read once a step
    /// instead of twice (once for the force, once for the response).
    #[inline(always)]
    fn fixed_kernel<S: pulp::Simd>(&mut self, simd: S, pass: &Pass) {
        const B: usize = FIXED_BLOCK;
        let Self {
            fixed_table,
            fixed,
            fixed_loads,
            fixed_out,
            force,
            newmark,
            modes,
            stride,
            ..
        } = self;
        let (len, modes) = (fixed.len, *modes);
        let (out1, out2) = fixed_out.split_at_mut(len);
        if pass.respond {
            out1.fill(0.0);
            out2.fill(0.0);
        }
        let loads = &fixed_loads[..len];
        // The two groups of entries ([`FixedLayout`]).
        let groups = [(0, fixed.tower_start), (fixed.tower_start, len)];
        let block_rows = |m0: usize| {
            let mut rows: [&[f64]; B] = [&[]; B];
            for (b, row) in rows.iter_mut().enumerate() {
                *row = &fixed_table[(m0 + b) * len..(m0 + b + 1) * len];
            }
            rows
        };
        // Blocks up to the last real mode (`stride` is a multiple of B, so a block never
        // reads past the table; a block of padding modes only would add zeros). The force
        // of the next block is computed before the response of this one, so that its
        // multiply-adds overlap the latency of this block's reduction and Newmark update
        // (software pipelining; the same arithmetic as one block at a time).
        let end = modes.min(*stride);
        let mut next_force = if pass.add_force && end > 0 {
            dots4(simd, block_rows(0), loads)
        } else {
            [0.0; B]
        };
        for m0 in (0..end).step_by(B) {
            let rows = block_rows(m0);
            if pass.add_force {
                for (f, d) in force[m0..m0 + B].iter_mut().zip(next_force) {
                    *f += d;
                }
            }
            if let Some(k) = &pass.advance {
                let real = m0..(m0 + B).min(modes);
                for (m, &f) in real.clone().zip(&force[real]) {
                    newmark.advance_mode(k, m, f);
                }
            }
            if pass.add_force && m0 + B < end {
                next_force = dots4(simd, block_rows(m0 + B), loads);
            }
            if pass.respond {
                // The padding modes respond with zero.
                let mut u = [[0.0; B]; 3];
                let real = m0..(m0 + B).min(modes);
                let state = [newmark.q(), newmark.q_dot(), newmark.q_ddot()];
                for (u, state) in u.iter_mut().zip(state) {
                    u[..real.len()].copy_from_slice(&state[real.clone()]);
                }
                // Deck points and the monitor: q, q̇; towers, piles and the monitor: q̇, q̈.
                let vectors = [(0, 1), (1, 2)];
                for ((start, end), (v1, v2)) in groups.into_iter().zip(vectors) {
                    let mut group_rows: [&[f64]; B] = [&[]; B];
                    for (g, r) in group_rows.iter_mut().zip(rows) {
                        *g = &r[start..end];
                    }
                    axpy_modes(
                        simd,
                        group_rows,
                        u[v1],
                        u[v2],
                        &mut out1[start..end],
                        &mut out2[start..end],
                    );
                }
            }
        }
        if let Some(k) = &pass.advance {
            newmark.end_step(k);
        }
    }

    /// One pass after the contact force: the fixed points ([`Self::fixed_kernel`]), then,
    /// if `pass.respond`, every output (the fixed points', the touched nodes' motion and
    /// the contacts' from it).
    #[inline(always)]
    fn pass_kernel<S: pulp::Simd>(
        &mut self,
        simd: S,
        pass: &Pass,
        outputs: Option<&mut BridgeOutputs>,
    ) {
        self.fixed_kernel(simd, pass);
        let Some(outputs) = outputs else {
            return;
        };
        let (m, s) = (self.modes, self.stride);
        self.modal_padded[..m].copy_from_slice(self.newmark.q());
        self.modal_padded[s..s + m].copy_from_slice(self.newmark.q_dot());
        self.modal_padded[2 * s..2 * s + m].copy_from_slice(self.newmark.q_ddot());
        self.fixed_outputs(outputs);
        self.node_motion_kernel(simd);
        self.contact_outputs(outputs);
    }

    /// The outputs at the deck, tower and pile points and the mid-span monitor, from
    /// `self.fixed_out`.
    fn fixed_outputs(&self, outputs: &mut BridgeOutputs) {
        let f = &self.fixed;
        let (o1, o2) = self.fixed_out.split_at(f.len);
        for j in 0..self.n_deck {
            outputs.deck_v[j] = o1[f.deck(j, 0)];
            outputs.deck_w[j] = o1[f.deck(j, 1)];
            outputs.deck_rx[j] = o1[f.deck(j, 2)];
            outputs.deck_vdot[j] = o2[f.deck(j, 0)];
            outputs.deck_wdot[j] = o2[f.deck(j, 1)];
            outputs.deck_rxdot[j] = o2[f.deck(j, 2)];
        }
        for j in 0..self.n_tower {
            outputs.tower_udot[j] = o1[f.tower(j, 0)];
            outputs.tower_vdot[j] = o1[f.tower(j, 1)];
            outputs.tower_uddot[j] = o2[f.tower(j, 0)];
            outputs.tower_vddot[j] = o2[f.tower(j, 1)];
        }
        for j in 0..self.n_pile {
            outputs.pile_vdot[j] = o1[f.pile(j)];
            outputs.pile_vddot[j] = o2[f.pile(j)];
        }
        let (c, r) = (f.midspan, f.midspan_rates);
        outputs.midspan = MidspanMotion {
            v: o1[c],
            w: o1[c + 1],
            rx: o1[c + 2],
            vddot: o2[r],
            wddot: o2[r + 1],
            rxddot: o2[r + 2],
        };
    }

    /// The contact outputs from the motion of the touched nodes (scalar).
    #[inline(always)]
    fn contact_outputs(&self, outputs: &mut BridgeOutputs) {
        outputs.time = self.newmark.time();
        for k in 0..self.n_contacts {
            let element = self.contact_element[k];
            if element == OFF_DECK {
                outputs.contact_v[k] = 0.0;
                outputs.contact_w[k] = 0.0;
                outputs.contact_vdot[k] = 0.0;
                outputs.contact_wdot[k] = 0.0;
                continue;
            }
            let (a, b) = (&self.node_motion[element], &self.node_motion[element + 1]);
            // deck.rs: cubic Hermite for bending (dw/dx = −ry, dv/dx = +rz), linear torsion,
            // lever arms w = w_axis + y rx, v = v_axis − h rx. `a`, `b`: [uy, uz, rx, ry, rz]
            // then their rates.
            let [n1, n2, n3, n4] = self.contact_hermite[k];
            let s = self.contact_s[k];
            let (la, lb) = (1.0 - s, s);
            let (y, h) = (self.contact_y[k], self.road_above_axis);
            let motion = |o: usize| {
                let rx = la * a[o + 2] + lb * b[o + 2];
                let w = n1 * a[o + 1] - n2 * a[o + 3] + n3 * b[o + 1] - n4 * b[o + 3] + y * rx;
                let v = n1 * a[o] + n2 * a[o + 4] + n3 * b[o] + n4 * b[o + 4] - h * rx;
                (v, w)
            };
            let ((v, w), (vd, wd)) = (motion(0), motion(NODE_DOFS));
            outputs.contact_v[k] = v;
            outputs.contact_w[k] = w;
            outputs.contact_vdot[k] = vd;
            outputs.contact_wdot[k] = wd;
        }
    }

    /// Advances from `t` to `t + h`. `inputs` are the values at `t + h` (contact positions
    /// and every force); `outputs` are written at `t + h`. Allocation-free.
    pub fn step(
        &mut self,
        h: f64,
        inputs: &BridgeInputs,
        outputs: &mut BridgeOutputs,
    ) -> Result<(), Error> {
        self.check_inputs(inputs)?;
        self.check_outputs(outputs)?;
        self.assemble_force(inputs);
        let advance = Some(self.newmark.begin_step(h)?);
        let pass = Pass {
            add_force: true,
            advance,
            respond: true,
        };
        self.pass(pass, Some(outputs));
        Ok(())
    }

    /// The outputs at the current time for contacts at the positions in `inputs` (forces
    /// unused), without stepping: the FMU's outputs at initialisation, or after a contact
    /// moved without a step.
    pub fn current_outputs(
        &mut self,
        inputs: &BridgeInputs,
        outputs: &mut BridgeOutputs,
    ) -> Result<(), Error> {
        self.check_inputs(inputs)?;
        self.check_outputs(outputs)?;
        // Locates the contacts and writes their rows; the modal force of `inputs` is
        // computed on the way ([`Self::modal_force`]) and recomputed by the next step.
        self.assemble_force(inputs);
        let pass = Pass {
            add_force: true,
            advance: None,
            respond: true,
        };
        self.pass(pass, Some(outputs));
        Ok(())
    }

    /// Sets the state at `t0` from the loads at `t0` (either at rest with the acceleration
    /// in equilibrium, or in static equilibrium) and writes the outputs at `t0`.
    pub fn initialize(
        &mut self,
        t0: f64,
        inputs: &BridgeInputs,
        initial: InitialState,
        outputs: &mut BridgeOutputs,
    ) -> Result<(), Error> {
        self.check_inputs(inputs)?;
        self.check_outputs(outputs)?;
        self.assemble_force(inputs);
        let force_only = Pass {
            add_force: true,
            advance: None,
            respond: false,
        };
        self.pass(force_only, None);
        let m = self.modes;
        let zero = vec![0.0; m];
        let force = &self.force[..m];
        match initial {
            InitialState::Rest => self
                .newmark
                .set_initial_conditions(t0, &zero, &zero, force)?,
            InitialState::Static => {
                let q0: Vec<f64> = force
                    .iter()
                    .zip(self.newmark.omega())
                    .map(|(f, w)| f / (w * w))
                    .collect();
                self.newmark.set_initial_conditions(t0, &q0, &zero, force)?;
            }
        }
        let respond_only = Pass {
            add_force: false,
            advance: None,
            respond: true,
        };
        self.pass(respond_only, Some(outputs));
        Ok(())
    }

    /// Length of the flat state (modal displacements, velocities, accelerations, time).
    pub fn state_len(&self) -> usize {
        self.newmark.state_len()
    }

    /// Writes the state `[q.., q̇.., q̈.., time]` into `out` (length [`Self::state_len`]).
    ///
    /// # Panics
    /// If `out` has the wrong length (a programming error of the caller).
    pub fn write_state(&self, out: &mut [f64]) {
        self.newmark.write_state(out)
    }

    /// Restores a state written by [`Self::write_state`]; the next step is bit-identical to
    /// the one taken from the original state with the same inputs.
    pub fn read_state(&mut self, input: &[f64]) -> Result<(), Error> {
        self.newmark.read_state(input)
    }
}

/// The force assembly as a [`pulp::WithSimd`] operation: inlined into a function compiled
/// for the detected instruction set, so the loops of the kernels vectorise to its width.
struct AssembleForce<'a> {
    this: &'a mut BridgeDynamics,
    inputs: &'a BridgeInputs,
}

impl pulp::WithSimd for AssembleForce<'_> {
    type Output = ();
    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, simd: S) {
        self.this.assemble_force_kernel(simd, self.inputs)
    }
}

/// The element index of a contact off the deck.
const OFF_DECK: usize = usize::MAX;

/// What [`BridgeDynamics::fixed_kernel`] does in a pass.
struct Pass {
    /// Add the fixed loads' modal force to `force`.
    add_force: bool,
    /// Advance the modes (a step).
    advance: Option<StepCoefficients>,
    /// Accumulate the response at the fixed points.
    respond: bool,
}

/// The pass after the contact force as a [`pulp::WithSimd`] operation (see
/// [`AssembleForce`]).
struct FixedAndRespond<'a> {
    this: &'a mut BridgeDynamics,
    pass: Pass,
    outputs: Option<&'a mut BridgeOutputs>,
}

impl pulp::WithSimd for FixedAndRespond<'_> {
    type Output = ();
    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, simd: S) {
        self.this.pass_kernel(simd, &self.pass, self.outputs)
    }
}

/// Modes per block of the fixed-point pass: four rows of the mode-major table (≈ 10 kB for
/// the prototype's 330 entries) stay in L1 between the force and the response.
const FIXED_BLOCK: usize = 4;

/// Where the fixed points sit in a row of the mode-major table: two groups, each padded to
/// a multiple of [`LANES`] with zero entries: the deck load points (`[v, w, rx]` per point)
/// and the mid-span monitor (`[v, w, rx]`), which respond with q and q̇; the tower points
/// (`[ux, uy]` per point), the pile points (`uy`) and the monitor again, which respond
/// with q̇ and q̈ (the monitor's displacement comes from the first group, its acceleration
/// from the second).
#[derive(Debug, Clone)]
struct FixedLayout {
    /// First entry of the monitor in the first group, and in the second.
    midspan: usize,
    midspan_rates: usize,
    /// First entry of the tower points (and of the second group); the pile points follow.
    tower_start: usize,
    pile_start: usize,
    /// Entries per row.
    len: usize,
}

impl FixedLayout {
    fn new(deck: usize, tower: usize, pile: usize) -> Self {
        let pad = |n: usize| n.div_ceil(LANES) * LANES;
        let midspan = 3 * deck;
        let tower_start = pad(midspan + 3);
        let pile_start = tower_start + 2 * tower;
        let midspan_rates = pile_start + pile;
        Self {
            midspan,
            midspan_rates,
            tower_start,
            pile_start,
            len: pad(midspan_rates + 3),
        }
    }

    fn deck(&self, point: usize, component: usize) -> usize {
        3 * point + component
    }

    fn tower(&self, point: usize, component: usize) -> usize {
        self.tower_start + 2 * point + component
    }

    fn pile(&self, point: usize) -> usize {
        self.pile_start + point
    }
}

/// Damping ratios of the first `modes` modes under `damping`.
fn damping_ratios(basis: &ModalBasis, modes: usize, damping: &Damping) -> Result<Vec<f64>, Error> {
    let ratios: Vec<f64> = match *damping {
        Damping::FromBasis => basis.damping_ratios[..modes].to_vec(),
        Damping::Uniform { ratio } => vec![ratio; modes],
        Damping::Rayleigh { alpha, beta } => {
            if !(alpha.is_finite() && alpha >= 0.0) {
                return Err(invalid(
                    "params.damping.alpha",
                    alpha,
                    "must be finite and non-negative",
                ));
            }
            if !(beta.is_finite() && beta >= 0.0) {
                return Err(invalid(
                    "params.damping.beta",
                    beta,
                    "must be finite and non-negative",
                ));
            }
            basis.frequencies_hz[..modes]
                .iter()
                .map(|f| {
                    let w = 2.0 * std::f64::consts::PI * f;
                    alpha / (2.0 * w) + beta * w / 2.0
                })
                .collect()
        }
    };
    for (i, &xi) in ratios.iter().enumerate() {
        if !(xi.is_finite() && (0.0..1.0).contains(&xi)) {
            return Err(invalid(
                format!("params.damping: ratio of mode {i}"),
                xi,
                "must lie in [0, 1)",
            ));
        }
    }
    Ok(ratios)
}

/// Weights on the nodes of `set` for a load point at height `z` on tower/foundation
/// `which` (at x = `structure_x[which]`): the set's nodes are assigned to the nearest
/// structure by x; the nodes of one structure are grouped into levels of equal z (within
/// 1 mm: the legs of a tower, the piles of a group at one depth), a level's nodes share its
/// weight equally (their motions averaged, the load split equally), and the point is
/// interpolated linearly in z between the two levels that bracket it (clamped to the end
/// level outside them).
fn vertical_weights(
    set: &NodeSet,
    name: &str,
    structure_x: &[f64],
    which: usize,
    z: f64,
    point: usize,
) -> Result<Vec<(usize, f64)>, Error> {
    const LEVEL_TOLERANCE: f64 = 1e-3;
    let nearest = |x: f64| {
        (0..structure_x.len())
            .min_by(|&a, &b| {
                (structure_x[a] - x)
                    .abs()
                    .total_cmp(&(structure_x[b] - x).abs())
            })
            .unwrap_or(0)
    };
    let mut own: Vec<usize> = (0..set.nodes.len())
        .filter(|&n| nearest(set.nodes[n][0]) == which)
        .collect();
    if own.is_empty() {
        return Err(invalid(
            format!("{name}[{point}]"),
            format!(
                "structure {which} at x = {}",
                structure_x.get(which).copied().unwrap_or(f64::NAN)
            ),
            &format!(
                "the basis has no {name} nodes nearest to it (basis.{name}.nodes has {} nodes)",
                set.nodes.len()
            ),
        ));
    }
    own.sort_by(|&a, &b| set.nodes[a][2].total_cmp(&set.nodes[b][2]));
    // Levels: runs of nodes with z within the tolerance of the run's first node.
    let mut levels: Vec<(f64, Vec<usize>)> = Vec::new();
    for n in own {
        let zn = set.nodes[n][2];
        match levels.last_mut() {
            Some((z0, members)) if (zn - *z0).abs() <= LEVEL_TOLERANCE => members.push(n),
            _ => levels.push((zn, vec![n])),
        }
    }
    let above = levels.partition_point(|(zl, _)| *zl < z);
    let level_weights: Vec<(usize, f64)> = if above == 0 {
        vec![(0, 1.0)]
    } else if above == levels.len() {
        vec![(levels.len() - 1, 1.0)]
    } else {
        let (z0, z1) = (levels[above - 1].0, levels[above].0);
        let s = (z - z0) / (z1 - z0);
        vec![(above - 1, 1.0 - s), (above, s)]
    };
    let mut weights = Vec::new();
    for (level, w) in level_weights {
        let members = &levels[level].1;
        for &n in members {
            weights.push((n, w / members.len() as f64));
        }
    }
    Ok(weights)
}

/// `rows[r * stride + m] = Σ weight · shape(m, node, dofs[r])` for the first `modes` modes.
fn accumulate_node_rows(
    set: &NodeSet,
    weights: &[(usize, f64)],
    dofs: &[usize],
    modes: usize,
    stride: usize,
    rows: &mut [f64],
) {
    let nodes = set.nodes.len();
    for (r, &dof) in dofs.iter().enumerate() {
        for m in 0..modes {
            rows[r * stride + m] = weights
                .iter()
                .map(|&(n, w)| w * set.shapes[(m * nodes + n) * DOFS_PER_NODE + dof])
                .sum();
        }
    }
}
