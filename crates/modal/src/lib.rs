//! Modal dynamics of the bridge: the modal-basis exchange format (ours, or exported from
//! another FE program), Newmark-beta in modal coordinates, moving contacts and load mapping.
//!
//! # Conventions
//! * Frame (INTERFACE.md "Frame, units, signs"): `x` along the deck axis from the west end,
//!   `y` transverse (the direction the mean wind blows), `z` up from still water; SI units;
//!   rotations right-handed about the global axes. Forces are the forces **on the bridge**.
//! * Mode shapes are mass-normalised (`Φᵀ M Φ = I`) with the nodal DOF order
//!   `[ux, uy, uz, rx, ry, rz]` ([`ModalBasis`]); a modal force is `Φᵀ F`.
//! * Deck interpolation ([`deck`]): cubic Hermite for bending with `dw/dx = −ry`,
//!   `dv/dx = +rz`, linear for torsion; a point `y` across and `h` above the axis moves by
//!   `w = w_axis + y rx`, `v = v_axis − h rx`. A contact off the deck moves by zero and
//!   takes no force.
//! * Time (INTERFACE.md "Time convention"): the inputs of a step are the values at its end,
//!   `t + h`; the outputs after it are at `t + h`.
//! * Flat state for FMU snapshots: `[q.., q̇.., q̈.., time]`
//!   ([`BridgeDynamics::write_state`], [`BridgeDynamics::read_state`]).
//!
//! # Example
//! ```
//! use vbww_layout::BridgeLayout;
//! use vbww_modal::{BridgeDynamics, BridgeParams, ModalBasis, NodeSet};
//!
//! // One vertical mode of a 100 m deck, uz = sin(πx/L), ry = −dw/dx (not mass-normalised:
//! // an illustration only).
//! let xs: Vec<f64> = (0..=10).map(|i| 10.0 * i as f64).collect();
//! let k = std::f64::consts::PI / 100.0;
//! let shapes = xs.iter().flat_map(|&x| [0.0, 0.0, (k * x).sin(), 0.0, -k * (k * x).cos(), 0.0]).collect();
//! let basis = ModalBasis {
//!     frequencies_hz: vec![1.0],
//!     damping_ratios: vec![0.005],
//!     deck: NodeSet { nodes: xs.iter().map(|&x| [x, 0.0, 45.0]).collect(), shapes },
//!     ..Default::default()
//! };
//! let layout = BridgeLayout { deck_length: 100.0, deck_points: 11, tower_x: vec![], piles: vec![], ..BridgeLayout::prototype() };
//! let mut bridge = BridgeDynamics::new(&basis, &layout, &BridgeParams::default(), 1)?;
//! let (mut inputs, mut outputs) = (bridge.inputs(), bridge.outputs());
//! inputs.contact_x[0] = 50.0;
//! inputs.contact_fz[0] = -1e4; // a wheel pushing down at mid-span
//! bridge.step(0.01, &inputs, &mut outputs)?;
//! assert!(outputs.contact_w[0] < 0.0 && outputs.time == 0.01);
//! # Ok::<(), vbww_modal::Error>(())
//! ```
#![forbid(unsafe_code)]

pub mod basis;
pub mod deck;
pub mod dynamics;
pub mod error;
pub mod import;
mod kernels;
pub mod newmark;

pub use basis::{ModalBasis, NodeSet, DOFS_PER_NODE, DOF_NAMES};
pub use deck::{DeckInterpolator, DeckWeights, PointCoefficients};
pub use dynamics::{
    BridgeDynamics, BridgeInputs, BridgeOutputs, BridgeParams, Damping, InitialState, MidspanMotion,
};
pub use error::Error;
pub use import::CsvTables;
pub use newmark::{ModalNewmark, NewmarkParams};
