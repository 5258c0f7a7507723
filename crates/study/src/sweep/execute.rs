//! Running cases: one case into `OUT/cases/<id>/` gives a [`CaseResult`], which is also
//! written there as `case.toml` (its per-case record: [`CaseResult::save`],
//! [`CaseResult::load`]); the [`LocalExecutor`] runs a list of them on this machine's
//! threads.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Instant;

use anyhow::{bail, Context, Result};
use serde::{Deserialize, Serialize};

use super::plan::Case;
use crate::simulation::{self, RunKind};
use crate::units::{CaseUnits, UnitCache, UnitFiles};
use vbww_fmi_import::FmuPool;

/// The figures of one assessed vehicle that a study aggregates (`sweep.csv`'s columns; the
/// full assessment is in the case's `summary.json`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VehicleSummary {
    /// 1-based vehicle number.
    pub vehicle: usize,
    /// Overall vibration total value (m/s², paper eq. 20).
    pub ovtv: f64,
    /// Every Table 2 comfort level whose range holds the OVTV (one or two).
    pub comfort_level: Vec<String>,
    pub rsc: f64,
    pub ssc: f64,
    pub max_ltr: f64,
    pub max_friction_utilisation: f64,
    pub lifted_samples: usize,
    /// The assessment window: first and last sample (s), and whether the record shows the
    /// vehicle entering and leaving the deck.
    pub window_start: f64,
    pub window_end: f64,
    pub window_complete: bool,
}

impl From<&vbww_assess::Assessment> for VehicleSummary {
    fn from(a: &vbww_assess::Assessment) -> Self {
        VehicleSummary {
            vehicle: a.vehicle,
            ovtv: a.ovtv,
            comfort_level: a.comfort_level.iter().map(|l| l.to_string()).collect(),
            rsc: a.rsc,
            ssc: a.ssc,
            max_ltr: a.max_ltr,
            max_friction_utilisation: a.max_friction_utilisation,
            lifted_samples: a.lifted_samples,
            window_start: a.window_start,
            window_end: a.window_end,
            window_complete: a.window_complete,
        }
    }
}

/// What a case that ran to its end gave.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CaseOutcome {
    /// Wall time of the master's run (s).
    pub sim_wall_s: f64,
    pub iterations: vbww_cosim::IterationStats,
    /// The case's assessed vehicles, in `Case::assess` order.
    pub vehicles: Vec<VehicleSummary>,
}

/// One case and what it gave: the unit of aggregation.
#[derive(Debug, Clone, PartialEq)]
pub struct CaseResult {
    pub case: Case,
    /// The outcome, or why the case failed (the message of `OUT/cases/<id>/error.txt`).
    pub outcome: Result<CaseOutcome, String>,
    /// Wall time of the whole case (s): loading the units, the run, the assessment.
    pub case_wall_s: f64,
}

/// `case.toml` as written: a [`CaseResult`] with its outcome as `outcome` or `error`.
#[derive(Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct CaseRecord {
    case_wall_s: f64,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    error: Option<String>,
    case: Case,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    outcome: Option<CaseOutcome>,
}

/// The file name of a case's record in its folder.
const RECORD: &str = "case.toml";

impl CaseResult {
    /// (OVTV, RSC, SSC) of vehicle `v`, if the case succeeded and assessed it.
    pub fn indices(&self, v: usize) -> Option<[f64; 3]> {
        let a = self.vehicle(v)?;
        Some([a.ovtv, a.rsc, a.ssc])
    }

    /// The summary of assessed vehicle `v`, if the case succeeded and assessed it.
    pub fn vehicle(&self, v: usize) -> Option<&VehicleSummary> {
        let o = self.outcome.as_ref().ok()?;
        o.vehicles.iter().find(|a| a.vehicle == v)
    }

    /// `OUT/cases/<id>/case.toml`: where the record of case `id` of a study in `out` is.
    /// Its presence means the case is finished (it is written last, atomically).
    pub fn record_path(out: &Path, id: &str) -> PathBuf {
        out.join("cases").join(id).join(RECORD)
    }

    /// The record as TOML text. TOML, not JSON: it keeps an infinite RSC or SSC, and
    /// reads every f64 back bit for bit.
    pub fn to_toml(&self) -> Result<String> {
        let (outcome, error) = match &self.outcome {
            Ok(o) => (Some(o.clone()), None),
            Err(e) => (None, Some(e.clone())),
        };
        let record = CaseRecord {
            case_wall_s: self.case_wall_s,
            error,
            case: self.case.clone(),
            outcome,
        };
        toml::to_string(&record).with_context(|| format!("the record of case {}", self.case.id))
    }

    /// Reads [`CaseResult::to_toml`]'s text back.
    pub fn from_toml(text: &str) -> Result<CaseResult> {
        let r: CaseRecord = toml::from_str(text).context("parsing a case record")?;
        let outcome = match (r.outcome, r.error) {
            (Some(o), None) => Ok(o),
            (None, Some(e)) => Err(e),
            (Some(_), Some(_)) => bail!("case {}: both an outcome and an error", r.case.id),
            (None, None) => bail!("case {}: neither an outcome nor an error", r.case.id),
        };
        Ok(CaseResult {
            case: r.case,
            outcome,
            case_wall_s: r.case_wall_s,
        })
    }

    /// Writes the record to [`CaseResult::record_path`] (atomically).
    pub fn save(&self, out: &Path) -> Result<()> {
        let path = CaseResult::record_path(out, &self.case.id);
        crate::write_atomically(&path, &self.to_toml()?)
    }

    /// Reads the record of case `id` of the study in `out`.
    pub fn load(out: &Path, id: &str) -> Result<CaseResult> {
        let path = CaseResult::record_path(out, id);
        let text = std::fs::read_to_string(&path)
            .with_context(|| format!("reading {}", path.display()))?;
        let result =
            CaseResult::from_toml(&text).with_context(|| format!("in {}", path.display()))?;
        if result.case.id != id {
            bail!(
                "{}: the record is of case {}",
                path.display(),
                result.case.id
            );
        }
        Ok(result)
    }
}

/// Runs one case into `out/cases/<id>/` on `sources`; a failure (an error or a panic) is
/// the outcome, written to `error.txt`, never raised.
fn run_case_on(case: &Case, out: &Path, sources: &UnitFiles, pool: Option<&FmuPool>) -> CaseResult {
    let started = Instant::now();
    let dir = out.join("cases").join(&case.id);
    let attempt =
        std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| -> Result<CaseOutcome> {
            std::fs::create_dir_all(&dir).with_context(|| format!("creating {}", dir.display()))?;
            let dir = dir.canonicalize()?;
            let run = simulation::simulate_case(
                &case.scenario,
                &dir,
                sources,
                &case.assess,
                &format!("case {}", case.id),
                true,
                RunKind::SweepCase(pool),
            )?;
            simulation::require_completed(&run)?;
            let assessments = simulation::assess_case(&case.scenario, &run, &case.assess)?;
            simulation::write_case_summary(&case.scenario, &run, &assessments)?;
            Ok(CaseOutcome {
                sim_wall_s: run.wall,
                iterations: run.summary.iterations.clone(),
                vehicles: assessments.iter().map(VehicleSummary::from).collect(),
            })
        }));
    let outcome = match attempt {
        Ok(Ok(o)) => Ok(o),
        Ok(Err(e)) => Err(format!("{e:#}")),
        Err(panic) => Err(format!(
            "panicked: {}",
            panic
                .downcast_ref::<String>()
                .cloned()
                .or_else(|| panic.downcast_ref::<&str>().map(|s| s.to_string()))
                .unwrap_or_default()
        )),
    };
    if let Err(e) = &outcome {
        let _ = std::fs::write(dir.join("error.txt"), format!("{e}\n"));
    }
    CaseResult {
        case: case.clone(),
        outcome,
        case_wall_s: started.elapsed().as_secs_f64(),
    }
}

/// `--jobs`: the threads to run cases on (default: the available cores).
pub fn resolve_jobs(jobs: Option<usize>) -> Result<usize> {
    match jobs {
        Some(0) => bail!("--jobs 0: at least one"),
        Some(j) => Ok(j),
        None => Ok(std::thread::available_parallelism().map_or(1, |n| n.get())),
    }
}

/// Runs cases on this machine: on `jobs` threads of this process (a shared work queue),
/// each case into `OUT/cases/<id>/` on the units of its fleet.
#[derive(Debug, Clone)]
pub struct LocalExecutor {
    out: PathBuf,
    units: CaseUnits,
    jobs: usize,
    /// The units' FMUs, opened once and shared by the cases (`FmuPool::process_shared`):
    /// a unit's library stays loaded between cases, so what it remembers for its next
    /// instance (the flutter-derivative fit, the modal basis, the road tracks, the wind and
    /// wave fields) is computed once per distinct input, not once per case. `None` when
    /// `VBWW_FMU_POOL=off` (each case opens its units afresh: for measuring the pool).
    pool: Option<Arc<FmuPool>>,
}

impl LocalExecutor {
    /// Creates `out` and finds or packs the units of every fleet of `cases` (and of any
    /// case derived from them with another wind speed), before anything runs
    /// ([`UnitCache::provision`]; `fmus` as there).
    pub fn new(
        cases: &[Case],
        out: &Path,
        fmus: Option<&Path>,
        jobs: usize,
        units: &mut UnitCache,
    ) -> Result<LocalExecutor> {
        std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
        let out = out.canonicalize()?;
        let fmus = match fmus {
            Some(f) => Some(
                f.canonicalize()
                    .with_context(|| format!("--fmus {}", f.display()))?,
            ),
            None => None,
        };
        let units = units.provision(cases, &out, fmus.as_deref())?;
        Ok(LocalExecutor {
            out,
            units,
            jobs: jobs.max(1),
            pool: sweep_pool(),
        })
    }

    /// An executor on units already provisioned (e.g. by the task of a cluster job, from
    /// the list the planning wrote), so that nothing is packed; `out` must exist.
    pub fn with_units(out: &Path, units: CaseUnits, jobs: usize) -> Result<LocalExecutor> {
        let out = out
            .canonicalize()
            .with_context(|| format!("the output folder {}", out.display()))?;
        Ok(LocalExecutor {
            out,
            units,
            jobs: jobs.max(1),
            pool: sweep_pool(),
        })
    }

    /// The units every case runs on, by fleet.
    pub fn units(&self) -> &CaseUnits {
        &self.units
    }

    /// The study's output folder (absolute).
    pub fn out(&self) -> &Path {
        &self.out
    }

    /// Threads the cases run on.
    pub fn jobs(&self) -> usize {
        self.jobs
    }

    /// Runs one case on the calling thread and writes its record; a failure is its outcome.
    pub fn run_case(&self, case: &Case) -> CaseResult {
        let result = match self.units.for_case(case) {
            Some(sources) => run_case_on(case, &self.out, sources, self.pool.as_deref()),
            None => CaseResult {
                case: case.clone(),
                outcome: Err(format!(
                    "no units were provisioned for {} x {}",
                    case.scenario.fleet.count, case.scenario.fleet.vehicle
                )),
                case_wall_s: 0.0,
            },
        };
        if let Err(e) = result.save(&self.out) {
            eprintln!("case {}: {e:#}", case.id);
        }
        result
    }

    /// Runs `cases` on the executor's threads; `on_done` sees each result as it comes (from
    /// the worker thread). The results are in the order of `cases`.
    pub fn run_cases(
        &self,
        cases: &[Case],
        on_done: impl Fn(&CaseResult) + Sync,
    ) -> Vec<CaseResult> {
        // Run the cases that share a sky and a sea one after another (the threads take them
        // side by side), so the environment's remembered wind and wave fields
        // (`WindField::generate_memoised`) serve them all; results go back in case order.
        let order = sharing_order(cases);
        let results = parallel_map(&order, self.jobs, |&i| {
            let r = self.run_case(&cases[i]);
            on_done(&r);
            r
        });
        let mut slots: Vec<Option<CaseResult>> = (0..cases.len()).map(|_| None).collect();
        for (i, r) in order.into_iter().zip(results) {
            slots[i] = Some(r);
        }
        slots
            .into_iter()
            .map(|r| r.expect("every case ran"))
            .collect()
    }
}

/// The order to run `cases` in: grouped by what the wind and wave fields depend on in a
/// scenario (the wind and wave seeds and the mean wind speed), otherwise as given (a stable
/// sort). The order of running changes no result: each case is deterministic on its own.
pub(crate) fn sharing_order(cases: &[Case]) -> Vec<usize> {
    let mut order: Vec<usize> = (0..cases.len()).collect();
    order.sort_by(|&a, &b| {
        let (a, b) = (&cases[a].scenario, &cases[b].scenario);
        (a.wind.seed, a.waves.seed)
            .cmp(&(b.wind.seed, b.waves.seed))
            .then(a.wind.mean_speed.total_cmp(&b.wind.mean_speed))
    });
    order
}

/// The pool a sweep's cases take their units from: the process's, unless the environment
/// variable `VBWW_FMU_POOL` is `off` (every case then opens its units afresh, as before
/// the pool existed; a switch for measuring what the pool saves).
fn sweep_pool() -> Option<Arc<FmuPool>> {
    match std::env::var("VBWW_FMU_POOL").as_deref() {
        Ok("off") => None,
        _ => Some(FmuPool::process_shared()),
    }
}

/// Runs `f` over `items` on `jobs` threads (a shared work queue); results in item order.
pub(crate) fn parallel_map<T: Sync, R: Send>(
    items: &[T],
    jobs: usize,
    f: impl Fn(&T) -> R + Sync,
) -> Vec<R> {
    let next = AtomicUsize::new(0);
    let results: Mutex<Vec<Option<R>>> = Mutex::new((0..items.len()).map(|_| None).collect());
    std::thread::scope(|scope| {
        let mut handles = Vec::new();
        for k in 0..jobs.clamp(1, items.len().max(1)) {
            let worker = || loop {
                let i = next.fetch_add(1, Ordering::SeqCst);
                if i >= items.len() {
                    break;
                }
                let r = f(&items[i]);
                results.lock().expect("no worker panics holding the lock")[i] = Some(r);
            };
            // The units run on the calling thread: give it a main thread's stack and more.
            let handle = std::thread::Builder::new()
                .name(format!("sweep-{k}"))
                .stack_size(64 << 20)
                .spawn_scoped(scope, worker)
                .expect("spawning a worker thread");
            handles.push(handle);
        }
        for h in handles {
            if let Err(panic) = h.join() {
                std::panic::resume_unwind(panic);
            }
        }
    });
    results
        .into_inner()
        .expect("workers finished")
        .into_iter()
        .map(|r| r.expect("every item ran"))
        .collect()
}

/// A progress bar of `len` items (hidden when `quiet`).
pub(crate) fn case_bar(quiet: bool, len: usize, what: &str) -> indicatif::ProgressBar {
    let bar = if quiet {
        indicatif::ProgressBar::hidden()
    } else {
        indicatif::ProgressBar::new(len as u64)
    };
    bar.set_style(
        indicatif::ProgressStyle::with_template(&format!(
            "{{bar:40}} {{pos}}/{{len}} {what}{{msg}}, {{elapsed}} elapsed, eta {{eta}}"
        ))
        .expect("valid template"),
    );
    bar
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sweep::Phase;

    fn case(id: &str) -> Case {
        let scenario: crate::Scenario = toml::from_str(
            "[fleet]\nvehicle = \"light_truck\"\ncount = 30\nspacing = 30.0\nlane = 3\nspeed = 15.0\n",
        )
        .unwrap();
        Case {
            id: id.into(),
            phase: Phase::Refine,
            assess: vec![2, 15],
            scenario,
        }
    }

    /// Values that a lossy float format or JSON would not bring back.
    fn awkward(x: f64) -> VehicleSummary {
        VehicleSummary {
            vehicle: 2,
            ovtv: 0.1 + 0.2,
            comfort_level: vec!["not uncomfortable".into(), "a little uncomfortable".into()],
            rsc: f64::INFINITY,
            ssc: 5e-324,
            max_ltr: -0.0,
            max_friction_utilisation: f64::MAX,
            lifted_samples: 3,
            window_start: x,
            window_end: 1e-300,
            window_complete: false,
        }
    }

    #[test]
    fn cases_sharing_a_sky_and_a_sea_run_one_after_another_otherwise_in_order() {
        let with = |id: &str, u: f64, wind_seed: i32| {
            let mut c = case(id);
            c.scenario.wind.mean_speed = u;
            c.scenario.wind.seed = wind_seed;
            c
        };
        let cases = [
            with("truck-10", 10.0, 1),
            with("truck-5", 5.0, 1),
            with("sedan-10", 10.0, 1),
            with("sedan-5", 5.0, 1),
            with("truck-5-seed-0", 5.0, 0),
        ];
        let ids: Vec<&str> = sharing_order(&cases)
            .into_iter()
            .map(|i| cases[i].id.as_str())
            .collect();
        assert_eq!(
            ids,
            [
                "truck-5-seed-0",
                "truck-5",
                "sedan-5",
                "truck-10",
                "sedan-10"
            ]
        );
    }

    #[test]
    fn a_record_reads_back_bit_for_bit_and_so_does_its_row_of_the_table() {
        let ok = CaseResult {
            case: case("r007"),
            outcome: Ok(CaseOutcome {
                sim_wall_s: 1.25,
                iterations: vbww_cosim::IterationStats {
                    steps: 300,
                    mean_iterations_per_step: 2.0 / 3.0,
                    max_final_residual: f64::INFINITY,
                    ..Default::default()
                },
                vehicles: vec![awkward(std::f64::consts::PI), awkward(1.0 / 3.0)],
            }),
            case_wall_s: 2.5,
        };
        let failed = CaseResult {
            case: case("c001"),
            outcome: Err("running case c001: \"quoted\"\nand a second line".into()),
            case_wall_s: 0.125,
        };
        for r in [ok, failed] {
            let back = CaseResult::from_toml(&r.to_toml().unwrap()).unwrap();
            assert_eq!(back, r);
            assert_eq!(
                crate::sweep::tables::sweep_table(&[&back]),
                crate::sweep::tables::sweep_table(&[&r])
            );
        }
        let dir = tempfile::tempdir().unwrap();
        let r = CaseResult {
            case: case("c002"),
            outcome: Err("x".into()),
            case_wall_s: 1.0,
        };
        std::fs::create_dir_all(dir.path().join("cases/c002")).unwrap();
        r.save(dir.path()).unwrap();
        assert_eq!(CaseResult::load(dir.path(), "c002").unwrap(), r);
        let e = format!("{:#}", CaseResult::load(dir.path(), "c003").unwrap_err());
        assert!(e.contains("cases/c003/case.toml"), "{e}");
    }

    #[test]
    fn a_record_with_both_or_neither_outcome_is_an_error() {
        let text = CaseResult {
            case: case("c001"),
            outcome: Err("boom".into()),
            case_wall_s: 1.0,
        }
        .to_toml()
        .unwrap();
        let neither = text.replace("error = \"boom\"\n", "");
        let e = format!("{:#}", CaseResult::from_toml(&neither).unwrap_err());
        assert!(e.contains("neither an outcome nor an error"), "{e}");
    }
}
