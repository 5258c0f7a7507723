//! One scenario simulated into a folder and its vehicles assessed: what `vbww run`, each
//! case of a sweep and the paper's case study have in common.

use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};

use crate::scenario::{self, Scenario};
use crate::units::UnitFiles;
use vbww_fmi_import::FmuPool;

/// One simulated scenario: where its files are and the master's figures.
#[derive(Debug)]
pub struct CaseRun {
    /// Simulated time (s).
    pub duration: f64,
    /// Wall time of the master's run (s), as `vbww run` prints it.
    pub wall: f64,
    pub summary: vbww_cosim::RunSummary,
    pub results: PathBuf,
    pub summary_path: PathBuf,
    pub guids: Vec<(String, String)>,
}

/// The system description for libcosim (`cosim_ssp_execution_create` on this file).
const LIBCOSIM_SSD: &str = "libcosim.ssd";

/// How a run is set up: on its own, or as one case of a sweep.
#[derive(Debug, Clone, Copy)]
pub enum RunKind<'a> {
    /// A run on its own (`vbww run`, the paper's case study): it opens its units itself and
    /// also writes `system.ssp`, the SSP archive with the three FMUs inside.
    Standalone,
    /// A sweep's case: its units come from the sweep's pool (loaded once, shared by the
    /// cases; `None` with `VBWW_FMU_POOL=off`: opened by the case), and no `system.ssp` is
    /// written: the archive is ~14 MB of FMUs deflated again per case, which costs about
    /// half a second and, over a study of hundreds of cases, gigabytes; the case's
    /// SystemStructure.ssd and run.toml still describe it.
    SweepCase(Option<&'a FmuPool>),
}

/// Opens the units `sources`, applies the scenario, and runs it into `out` (an existing,
/// absolute folder). Records the assessed vehicle of the scenario and the `extra` ones.
pub(crate) fn simulate_case(
    s: &Scenario,
    out: &Path,
    sources: &UnitFiles,
    extra: &[usize],
    label: &str,
    quiet: bool,
    kind: RunKind<'_>,
) -> Result<CaseRun> {
    use vbww_cosim::Slave;
    for (_, p) in sources {
        if !p.exists() {
            bail!("{} is missing", p.display());
        }
    }
    let mut slaves = Vec::new();
    for (name, p) in sources {
        let slave = match kind {
            RunKind::SweepCase(Some(pool)) => vbww_cosim::FmiSlave::open_in(pool, name, p, false),
            RunKind::Standalone | RunKind::SweepCase(None) => {
                vbww_cosim::FmiSlave::open(name, p, false)
            }
        };
        slaves.push(slave.with_context(|| format!("loading {}", p.display()))?);
    }
    scenario::check_fleet(s, &slaves[1])?;
    scenario::apply_parameters(s, &mut slaves)?;
    let mut system = scenario::build_system(&slaves, sources)?;
    let deck_length = vbww_layout::BridgeLayout::prototype().deck_length;
    let duration = s.checked_duration(deck_length)?;
    let mut settings = scenario::run_settings(s, duration, out)?;
    for &v in extra {
        if v == s.run.assess_vehicle {
            continue;
        }
        settings.record.variables.push(format!("vehicle[{v}].*"));
        let k0 = 4 * (v - 1);
        for k in k0 + 1..=k0 + 4 {
            settings.record.variables.push(format!("contact[{k}].*"));
        }
    }
    // What other SSP tools need to run the system as vbww does: its time grid and fixed
    // step, and the recorded variables as the system's outputs.
    system.default_experiment = Some(vbww_cosim::DefaultExperiment::from(&settings.time));
    let units: Vec<&dyn vbww_cosim::Slave> = slaves.iter().map(|x| x as _).collect();
    system
        .expose_recorded_outputs(&units, &settings.record)
        .context("declaring the recorded outputs in the system description")?;
    vbww_cosim::write_ssd(&system, &out.join("SystemStructure.ssd"))?;
    // libcosim's SSP parser requires both ends of every connection to be elements, so the
    // boundary connections that expose the recorded outputs (standard SSP 1.0, which
    // fmu-manipulation-toolbox's containers need) make it refuse the system: it gets the
    // same system without them.
    let mut for_libcosim = system.clone();
    for_libcosim.boundary_connections.clear();
    vbww_cosim::write_ssd(&for_libcosim, &out.join(LIBCOSIM_SSD))?;
    if let RunKind::Standalone = kind {
        // The same system as a self-contained SSP archive (FMUs inside), for other SSP tools.
        vbww_cosim::write_ssp(&system, &out.join("system.ssp"))?;
    }
    std::fs::write(out.join("run.toml"), settings.to_toml_string())?;
    let guids: Vec<(String, String)> = slaves
        .iter()
        .map(|x| (x.name().to_string(), x.guid().to_string()))
        .collect();
    let boxed: Vec<Box<dyn vbww_cosim::Slave>> = slaves
        .into_iter()
        .map(|x| Box::new(x) as Box<dyn vbww_cosim::Slave>)
        .collect();
    let steps = (duration / s.run.step).round() as u64;
    let bar = if quiet {
        indicatif::ProgressBar::hidden()
    } else {
        indicatif::ProgressBar::new(steps)
    };
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "{bar:40} {pos}/{len} steps, t = {msg} s, eta {eta}",
        )
        .expect("valid template"),
    );
    let started = std::time::Instant::now();
    let summary = vbww_cosim::run_with_observer(&system, boxed, &settings, &mut |r| {
        bar.inc(1);
        if r.time.rem_euclid(1.0) < r.step * 0.5 {
            bar.set_message(format!("{:.0}", r.time));
        }
    });
    bar.finish_and_clear();
    let summary = summary.with_context(|| format!("running {label}"))?;
    let wall = started.elapsed().as_secs_f64();
    Ok(CaseRun {
        duration,
        wall,
        summary,
        results: out.join(&settings.output.results),
        summary_path: out.join(&settings.output.summary),
        guids,
    })
}

/// An error when the master stopped before the stop time.
pub(crate) fn require_completed(run: &CaseRun) -> Result<()> {
    if !run.summary.completed {
        bail!(
            "the run stopped: {}",
            run.summary.error.as_deref().unwrap_or("no reason given")
        );
    }
    Ok(())
}

/// The columns of one vehicle (and the time) from a results CSV, for assessing or plotting it.
pub fn read_vehicle_record(results: &Path, vehicle: usize) -> Result<vbww_assess::record::Record> {
    let file =
        std::fs::File::open(results).with_context(|| format!("opening {}", results.display()))?;
    let options = vbww_assess::record::ReadOptions {
        only_vehicle: Some(vehicle),
        ..Default::default()
    };
    vbww_assess::record::Record::from_csv_with(std::io::BufReader::new(file), &options)
        .with_context(|| format!("reading {}", results.display()))
}

/// Assesses the vehicles `vehicles` of a simulated case (default assessment settings, the
/// scenario's seat reading).
pub(crate) fn assess_case(
    s: &Scenario,
    run: &CaseRun,
    vehicles: &[usize],
) -> Result<Vec<vbww_assess::Assessment>> {
    let settings = vbww_assess::Settings {
        seat_reading: s.seat_reading()?,
        ..Default::default()
    };
    let mut assessments = Vec::new();
    for &v in vehicles {
        let file = std::fs::File::open(&run.results)
            .with_context(|| format!("opening {}", run.results.display()))?;
        let options = vbww_assess::record::ReadOptions {
            only_vehicle: Some(v),
            ..Default::default()
        };
        let record =
            vbww_assess::record::Record::from_csv_with(std::io::BufReader::new(file), &options)?;
        let assessment = vbww_assess::assess_vehicle(&record, v, &settings)
            .with_context(|| format!("assessing vehicle {v}"))?;
        assessments.push(assessment);
    }
    Ok(assessments)
}

/// Adds the scenario, the GUIDs and the verdicts to the master's summary.json: `assessment`
/// is the first vehicle's; `assessments` lists them all when there are several.
pub(crate) fn write_case_summary(
    s: &Scenario,
    run: &CaseRun,
    assessments: &[vbww_assess::Assessment],
) -> Result<()> {
    let summary_path = &run.summary_path;
    let mut json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(summary_path)?)?;
    json["scenario"] = serde_json::to_value(s)?;
    json["fmu_guids"] = serde_json::to_value(
        run.guids
            .iter()
            .cloned()
            .collect::<std::collections::BTreeMap<_, _>>(),
    )?;
    if let Some(first) = assessments.first() {
        json["assessment"] = serde_json::to_value(first)?;
    }
    if assessments.len() > 1 {
        json["assessments"] = serde_json::to_value(assessments)?;
    }
    write_json_atomically(summary_path, &json)
}

/// Sets `key` in a summary.json, replacing the file atomically.
pub(crate) fn add_to_summary(path: &Path, key: &str, value: serde_json::Value) -> Result<()> {
    let mut json: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(path)?)?;
    json[key] = value;
    write_json_atomically(path, &json)
}

/// Writes `json` to `path` atomically.
fn write_json_atomically(path: &Path, json: &serde_json::Value) -> Result<()> {
    crate::write_atomically(path, &serde_json::to_string_pretty(json)?)
}
