//! FMI 2.0 co-simulation import layer: open any conforming `.fmu`, validate its
//! `modelDescription.xml`, load its binary and drive instances through a safe API.
//!
//! ```no_run
//! use vbww_fmi_import::Fmu;
//! # fn main() -> Result<(), Box<dyn std::error::Error>> {
//! let fmu = Fmu::open("fmus/bridge.fmu")?;
//! let out = fmu.model_description().variable_by_name("midspan.w").unwrap().value_reference;
//! let mut bridge = fmu.instantiate("bridge", false, false)?;
//! bridge.setup_experiment(None, 0.0, None)?;
//! bridge.enter_initialization_mode()?;
//! bridge.exit_initialization_mode()?;
//! let mut snapshot = bridge.get_fmu_state()?;
//! let mut w = [0.0];
//! bridge.do_step(0.0, 0.01, false)?;
//! bridge.get_real(&[out], &mut w)?;
//! bridge.set_fmu_state(&snapshot)?;      // roll back, iterate ...
//! bridge.get_fmu_state_into(&mut snapshot)?; // ... and re-snapshot without allocating
//! # Ok(()) }
//! ```
//!
//! See `README.md` for the safety model and the limits.
#![deny(clippy::undocumented_unsafe_blocks)]
#![deny(unsafe_op_in_unsafe_fn)]
#![warn(missing_debug_implementations)]

mod archive;
mod cleanup;
mod error;
pub mod ffi;
mod fmu;
mod instance;
pub mod model_description;
mod pool;

pub use archive::ExtractLimits;
pub use cleanup::remove_unpack_folders_on_termination_signals;
pub use error::{FmiError, ImportError, LogMessage};
pub use ffi::{Fmi2Status, Fmi2StatusKind, FMI2_CO_SIMULATION_SYMBOLS};
pub use fmu::{Fmu, OpenOptions, PLATFORM};
pub use instance::{FmuState, Instance, MAX_PENDING_MESSAGES};
pub use model_description::{
    Causality, CoSimulation, Initial, ModelDescription, ScalarVariable, Variability, VariableKind,
};
pub use pool::FmuPool;
