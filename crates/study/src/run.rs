//! `vbww run SCENARIO`: one scenario simulated into a folder ([`simulate_scenario`]), then
//! its assessed vehicle assessed and the verdict added to `summary.json`
//! ([`assess_scenario`]). Two calls, so that a front end can report the run before the
//! assessment.

use std::path::Path;

use anyhow::{Context, Result};

use crate::scenario::Scenario;
use crate::simulation::{self, CaseRun, RunKind};

/// A scenario simulated by [`simulate_scenario`].
#[derive(Debug)]
pub struct ScenarioRun {
    pub scenario: Scenario,
    pub run: CaseRun,
}

/// What [`assess_scenario`] found for the scenario's assessed vehicle.
#[derive(Debug)]
pub enum ScenarioVerdict {
    Assessed(Box<vbww_assess::Assessment>),
    /// The run ended before the vehicle reached the bridge: its records stand, there is
    /// nothing to assess (issue 11 item 7). The note says so, and is in `summary.json`.
    NothingAssessed {
        note: String,
    },
}

/// Loads the scenario at `path`, checks it before anything is packed or written, and runs
/// it into `out`: `results.csv`, `summary.json`, `SystemStructure.ssd`, `libcosim.ssd`,
/// `system.ssp`, `run.toml`. The results of an earlier run there are set aside first as
/// `*.stale`. Units: as [`crate::units_for_scenario`].
pub fn simulate_scenario(
    path: &Path,
    out: &Path,
    fmus: Option<&Path>,
    quiet: bool,
) -> Result<ScenarioRun> {
    let s = Scenario::load(path)?;
    // Before anything is packed or written.
    s.checked_duration(vbww_layout::BridgeLayout::prototype().deck_length)
        .with_context(|| format!("in {}", path.display()))?;
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    let out = out.canonicalize()?;
    set_aside_previous_results(&out)?;
    let sources = crate::units_for_scenario(&s, &out, fmus)?;
    let run = simulation::simulate_case(
        &s,
        &out,
        &sources,
        &[],
        &path.display().to_string(),
        quiet,
        RunKind::Standalone,
    )?;
    Ok(ScenarioRun { scenario: s, run })
}

/// Assesses the scenario's `run.assess_vehicle` and adds the scenario, the FMU GUIDs and
/// the verdict to `summary.json`.
pub fn assess_scenario(r: &ScenarioRun) -> Result<ScenarioVerdict> {
    let (s, run) = (&r.scenario, &r.run);
    let assessments = match simulation::assess_case(s, run, &[s.run.assess_vehicle]) {
        Ok(a) => a,
        Err(e) => match never_on_the_bridge(&e) {
            Some(why) => {
                let note = format!("vehicle {} {why}: nothing assessed", s.run.assess_vehicle);
                simulation::write_case_summary(s, run, &[])?;
                simulation::add_to_summary(
                    &run.summary_path,
                    "assessment_note",
                    note.clone().into(),
                )?;
                return Ok(ScenarioVerdict::NothingAssessed { note });
            }
            None => return Err(e),
        },
    };
    simulation::write_case_summary(s, run, &assessments)?;
    let first = assessments
        .into_iter()
        .next()
        .expect("one vehicle assessed");
    Ok(ScenarioVerdict::Assessed(Box::new(first)))
}

/// The verdicts of an earlier run into the same folder, renamed to `*.stale` before anything
/// of this run can fail, so that a failed re-run never leaves them looking like its own.
fn set_aside_previous_results(out: &Path) -> Result<()> {
    let mut moved = Vec::new();
    for name in ["results.csv", "summary.json"] {
        let path = out.join(name);
        if path.exists() {
            let stale = out.join(format!("{name}.stale"));
            std::fs::rename(&path, &stale).with_context(|| {
                format!("setting aside the previous {} in {}", name, out.display())
            })?;
            moved.push(stale.display().to_string());
        }
    }
    if !moved.is_empty() {
        eprintln!("the previous run's results are now {}", moved.join(" and "));
    }
    Ok(())
}

/// "never reached the bridge …" when `e` says the assessed vehicle was never on the deck.
fn never_on_the_bridge(e: &anyhow::Error) -> Option<String> {
    e.chain().find_map(|cause| match cause.downcast_ref() {
        Some(vbww_assess::AssessError::EmptyWindow {
            deck_length,
            x_min,
            x_max,
            ..
        }) => Some(format!(
            "never reached the bridge in this run (its position went from {x_min:.1} to \
             {x_max:.1} m; the deck spans 0 to {deck_length} m)"
        )),
        _ => None,
    })
}
