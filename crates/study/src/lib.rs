#![doc = include_str!("../README.md")]
#![forbid(unsafe_code)]

pub mod figures;
pub mod paper;
pub mod run;
pub mod scenario;
mod simulation;
pub mod slurm;
pub mod sweep;
mod units;

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};

pub use run::{assess_scenario, simulate_scenario, ScenarioRun, ScenarioVerdict};
pub use scenario::Scenario;
pub use simulation::{read_vehicle_record, CaseRun, RunKind};
pub use sweep::{
    run_sweep, run_sweep_with_resume, write_outputs, Case, CaseOutcome, CaseResult, CriticalSpeeds,
    LocalExecutor, MonteCarloSpec, Phase, Resume, SeedSource, Spread, Sweep, SweepOptions,
    SweepOutcome, VehicleSummary, SEED_STRIDE,
};
pub use units::{units_for_scenario, CaseUnits, FleetUnits, UnitCache, UnitFile, UnitFiles, UNITS};

/// Writes `text` to `path` under a `.partial` name and renames it over, so that a reader
/// never sees half of it (and a crash leaves no file that looks complete).
pub(crate) fn write_atomically(path: &Path, text: &str) -> Result<()> {
    let mut tmp = path.as_os_str().to_owned();
    tmp.push(".partial");
    let tmp = PathBuf::from(tmp);
    std::fs::write(&tmp, text).with_context(|| format!("writing {}", tmp.display()))?;
    std::fs::rename(&tmp, path).with_context(|| format!("renaming to {}", path.display()))
}
