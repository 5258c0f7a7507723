//! `vbww paper`: the paper's case study and every figure sweep of `examples/paper/`, their
//! figures, and `report.md`, which sets our numbers beside the paper's reported ones
//! (`examples/paper/paper-reported.toml`) and says where they disagree.
//!
//! Figures whose sweep has exactly the cases of an earlier one (Fig. 15 = Fig. 11's,
//! Fig. 17 = Fig. 13's) reuse its results instead of running them again.
//!
//! `--quick` shrinks everything so the whole pipeline runs in seconds (for tests): the
//! vehicles start on the deck (lead distance -300 m), 2 s are simulated, vehicle 2 of each
//! fleet is assessed, the wind grid keeps two speeds, every other axis its two end values,
//! and crossings are not bisected. Its numbers are not comparable with the paper's; the
//! report says so at the top.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{bail, Context, Result};
use serde::Deserialize;
use vbww_plots::Index;

use crate::figures::{describe, number, SweepTable};
use crate::scenario::Scenario;
use crate::simulation::{self, RunKind};
use crate::sweep::{Axis, Sweep, SweepOptions, SweepOutcome, SweepRun, Val};
use crate::units::UnitCache;

/// `paper-reported.toml`: the paper's numbers (see the file's header for the schema).
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Reported {
    #[serde(default = "default_tolerance")]
    pub default_tolerance: f64,
    pub case_study: CaseStudyReported,
    #[serde(default)]
    pub figure: Vec<FigureReported>,
}

fn default_tolerance() -> f64 {
    0.10
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CaseStudyReported {
    /// The scenario, relative to the file.
    pub scenario: String,
    pub caption: String,
    pub source: String,
    pub ovtv: f64,
    pub ovtv_source: String,
    pub ovtv_recomputed: f64,
    pub ovtv_recomputed_source: String,
    pub comfort_level: String,
    pub tolerance: f64,
    /// Per channel suffix (`vs` for `a_vs`, ...).
    pub rms_original: BTreeMap<String, f64>,
    pub rms_weighted: BTreeMap<String, f64>,
    #[serde(default)]
    pub statements: Vec<String>,
    /// Why our Table 4 rms values differ from the paper's, where it is known (one sentence:
    /// a named inconsistency of the paper, a datum it does not give, or a modelling choice
    /// of ours with its source).
    #[serde(default)]
    pub rms_cause: String,
    /// Why our OVTV differs from the paper's, where it is known.
    #[serde(default)]
    pub ovtv_cause: String,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FigureReported {
    pub id: String,
    pub title: String,
    /// The sweep file, relative to `paper-reported.toml`.
    pub sweep: String,
    /// `ovtv`, `rsc`, `ssc`: one panel each.
    pub indices: Vec<String>,
    pub caption: String,
    pub statement: String,
    pub source: String,
    #[serde(default)]
    pub compare: Vec<Compare>,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CompareKind {
    Critical,
    Value,
    Change,
    MaxChange,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Relation {
    #[default]
    Equal,
    Above,
    Below,
}

/// One graded comparison of a figure.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Compare {
    pub kind: CompareKind,
    pub index: String,
    #[serde(default, rename = "where")]
    pub conditions: toml::Table,
    #[serde(default)]
    pub from: toml::Table,
    #[serde(default)]
    pub to: toml::Table,
    pub wind_speed: Option<f64>,
    pub paper: f64,
    #[serde(default)]
    pub relation: Relation,
    pub tolerance: Option<f64>,
    #[serde(default)]
    pub note: String,
    /// Why ours differs from the paper's, where it is known (see
    /// [`CaseStudyReported::rms_cause`]); the report gives it beside a disagreement.
    #[serde(default)]
    pub cause: String,
}

impl Reported {
    pub fn load(path: &Path) -> Result<Reported> {
        let text =
            std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
        let r: Reported =
            toml::from_str(&text).with_context(|| format!("parsing {}", path.display()))?;
        for f in &r.figure {
            for i in &f.indices {
                if Index::from_name(i).is_none() {
                    bail!("{}: figure {}: unknown index '{i}'", path.display(), f.id);
                }
            }
            for c in &f.compare {
                if Index::from_name(&c.index).is_none() {
                    bail!(
                        "{}: figure {}: unknown index '{}'",
                        path.display(),
                        f.id,
                        c.index
                    );
                }
                let needs_wind = matches!(c.kind, CompareKind::Value | CompareKind::Change);
                if needs_wind && c.wind_speed.is_none() {
                    bail!(
                        "{}: figure {}: a {:?} comparison needs wind_speed",
                        path.display(),
                        f.id,
                        c.kind
                    );
                }
            }
        }
        Ok(r)
    }
}

/// A value of ours, or why there is none.
#[derive(Debug, Clone, PartialEq)]
pub enum Ours {
    Number(f64),
    /// Not reached up to this (the highest) wind speed of the grid.
    NotReachedUpTo(f64),
    /// Already reached at this (the lowest) wind speed of the grid.
    ReachedAtMin(f64),
    Missing(String),
}

impl Ours {
    fn cell(&self) -> String {
        self.cell_as(false)
    }

    /// The value as a percentage (relative changes) or a plain number.
    fn cell_as(&self, percent: bool) -> String {
        match self {
            Ours::Number(x) if percent => format!("{:+.1} %", 100.0 * x),
            Ours::Number(x) => format_number(*x),
            Ours::NotReachedUpTo(u) => format!("> {u} (not reached)"),
            Ours::ReachedAtMin(u) => format!("≤ {u} (already reached)"),
            Ours::Missing(why) => format!("— ({why})"),
        }
    }
}

fn format_number(x: f64) -> String {
    if x.is_infinite() {
        "∞".into()
    } else if x.abs() >= 100.0 {
        format!("{x:.1}")
    } else {
        format!("{x:.3}")
    }
}

#[derive(Debug, Clone, PartialEq)]
pub enum Verdict {
    Agrees,
    Disagrees,
    /// Neither: e.g. a paper value beyond our grid.
    Undecided(String),
    NoData,
}

impl Verdict {
    fn cell(&self) -> String {
        match self {
            Verdict::Agrees => "agrees".into(),
            Verdict::Disagrees => "**DISAGREES**".into(),
            Verdict::Undecided(why) => format!("undecided ({why})"),
            Verdict::NoData => "no data".into(),
        }
    }
}

/// The relative difference (ours − paper) / paper, where it means something, and the
/// verdict under `relation` and `tolerance`.
pub fn grade(
    ours: &Ours,
    paper: f64,
    relation: Relation,
    tolerance: f64,
) -> (Option<f64>, Verdict) {
    let relative = |x: f64| {
        if paper != 0.0 && x.is_finite() {
            Some((x - paper) / paper.abs())
        } else {
            None
        }
    };
    match (ours, relation) {
        (Ours::Missing(_), _) => (None, Verdict::NoData),
        (Ours::Number(x), Relation::Equal) => {
            let r = relative(*x);
            let ok = r.is_some_and(|r| r.abs() <= tolerance);
            (
                r,
                if ok {
                    Verdict::Agrees
                } else {
                    Verdict::Disagrees
                },
            )
        }
        (Ours::Number(x), Relation::Above) => (
            relative(*x),
            if *x >= paper {
                Verdict::Agrees
            } else {
                Verdict::Disagrees
            },
        ),
        (Ours::Number(x), Relation::Below) => (
            relative(*x),
            if *x < paper {
                Verdict::Agrees
            } else {
                Verdict::Disagrees
            },
        ),
        (Ours::NotReachedUpTo(max), Relation::Above) => {
            if *max >= paper {
                (None, Verdict::Agrees)
            } else {
                (None, Verdict::Undecided(format!("the grid ends at {max}")))
            }
        }
        (Ours::NotReachedUpTo(max), _) => {
            if paper <= *max {
                (None, Verdict::Disagrees)
            } else {
                (None, Verdict::Undecided(format!("the grid ends at {max}")))
            }
        }
        (Ours::ReachedAtMin(min), Relation::Below) => {
            if *min <= paper {
                (None, Verdict::Agrees)
            } else {
                (
                    None,
                    Verdict::Undecided(format!("the grid starts at {min}")),
                )
            }
        }
        (Ours::ReachedAtMin(min), _) => {
            if paper >= *min {
                (None, Verdict::Disagrees)
            } else {
                (
                    None,
                    Verdict::Undecided(format!("the grid starts at {min}")),
                )
            }
        }
    }
}

/// A condition of `paper-reported.toml` as text, to compare with a CSV field.
fn toml_text(v: &toml::Value) -> String {
    match v {
        toml::Value::String(s) => s.clone(),
        toml::Value::Integer(i) => i.to_string(),
        toml::Value::Float(x) => x.to_string(),
        toml::Value::Boolean(b) => b.to_string(),
        other => other.to_string(),
    }
}

/// Numbers compare as numbers (`25` = `25.0`), the rest as text.
fn same_value(field: &str, wanted: &str) -> bool {
    match (field.parse::<f64>(), wanted.parse::<f64>()) {
        (Ok(a), Ok(b)) => (a - b).abs() <= 1e-9 * b.abs().max(1.0),
        _ => field.eq_ignore_ascii_case(wanted),
    }
}

fn conditions(tables: &[&toml::Table]) -> Vec<(String, String)> {
    tables
        .iter()
        .flat_map(|t| t.iter().map(|(k, v)| (k.clone(), toml_text(v))))
        .collect()
}

fn matches(table: &SweepTable, row: &[String], conditions: &[(String, String)]) -> bool {
    conditions
        .iter()
        .all(|(k, v)| table.column(k).is_some() && same_value(table.get(row, k), v))
}

/// The seed-averaged curve (U, index) of the grid rows matching `conditions`; an error
/// when they hold more than one combination of the other conditions.
fn curve(
    table: &SweepTable,
    conditions: &[(String, String)],
    index: &str,
) -> Result<Vec<(f64, f64)>, String> {
    let rows: Vec<&[String]> = table
        .grid_rows()
        .into_iter()
        .filter(|r| matches(table, r, conditions))
        .collect();
    if rows.is_empty() {
        return Err("no successful case matches".into());
    }
    let keys: Vec<&str> = Axis::ALL
        .into_iter()
        .filter(|a| a.is_condition())
        .map(Axis::name)
        .chain(["assessed_vehicle"])
        .collect();
    let key = |r: &[String]| -> Vec<String> {
        keys.iter().map(|k| table.get(r, k).to_string()).collect()
    };
    let first = key(rows[0]);
    if let Some(other) = rows.iter().find(|r| key(r) != first) {
        let differing: Vec<String> = keys
            .iter()
            .filter(|k| table.get(rows[0], k) != table.get(other, k))
            .map(|k| k.to_string())
            .collect();
        return Err(format!(
            "ambiguous: the conditions leave {} open",
            differing.join(", ")
        ));
    }
    let mut points: Vec<(f64, Vec<f64>)> = Vec::new();
    for r in rows {
        let u = number(table.get(r, "wind.mean_speed"));
        let v = number(table.get(r, index));
        match points.iter_mut().find(|(x, _)| *x == u) {
            Some((_, list)) => list.push(v),
            None => points.push((u, vec![v])),
        }
    }
    let mut curve: Vec<(f64, f64)> = points
        .into_iter()
        .map(|(u, v)| (u, v.iter().sum::<f64>() / v.len() as f64))
        .collect();
    curve.sort_by(|a, b| a.0.total_cmp(&b.0));
    Ok(curve)
}

/// The curve at `u`: a grid point, or linear between the two around it.
fn at(curve: &[(f64, f64)], u: f64) -> Result<f64, String> {
    if let Some((_, v)) = curve.iter().find(|(x, _)| (x - u).abs() < 1e-9) {
        return Ok(*v);
    }
    let k = curve.iter().position(|(x, _)| *x > u);
    match k {
        Some(k) if k > 0 => {
            let ((x0, y0), (x1, y1)) = (curve[k - 1], curve[k]);
            Ok(y0 + (y1 - y0) * (u - x0) / (x1 - x0))
        }
        _ => Err(format!(
            "U = {u} is outside the grid {:?}",
            curve.iter().map(|p| p.0).collect::<Vec<_>>()
        )),
    }
}

/// A field of `critical.csv` or `critical_realisations.csv` as our value: a number, or
/// the grid bound it gives.
fn critical_field(value: &str, wind_min: f64, wind_max: f64) -> Ours {
    match value {
        "none below max" => Ours::NotReachedUpTo(wind_max),
        "already at min" => Ours::ReachedAtMin(wind_min),
        v => match v.parse::<f64>() {
            Ok(x) => Ours::Number(x),
            Err(_) => Ours::Missing(v.to_string()),
        },
    }
}

/// A value, change or largest change of a comparison, from `sweep.csv`'s rows.
fn value_from_sweep_table(table: &SweepTable, c: &Compare) -> Result<f64, String> {
    if c.kind == CompareKind::Value {
        let curve = curve(table, &conditions(&[&c.conditions]), &c.index)?;
        return at(&curve, c.wind_speed.unwrap_or(f64::NAN));
    }
    let from = curve(table, &conditions(&[&c.conditions, &c.from]), &c.index)?;
    let to = curve(table, &conditions(&[&c.conditions, &c.to]), &c.index)?;
    if c.kind == CompareKind::Change {
        let u = c.wind_speed.unwrap_or(f64::NAN);
        let (a, b) = (at(&from, u)?, at(&to, u)?);
        return Ok((b - a) / a);
    }
    let changes: Vec<f64> = from
        .iter()
        .filter_map(|(u, a)| {
            let b = to.iter().find(|(x, _)| x == u)?.1;
            let change = ((b - a) / a).abs();
            change.is_finite().then_some(change)
        })
        .collect();
    if changes.is_empty() {
        return Err("no wind speed with both conditions".into());
    }
    Ok(changes.into_iter().fold(0.0, f64::max))
}

/// Our side of one comparison, from a figure's output folder (`sweep.csv`, `critical.csv`).
pub fn our_value(dir: &Path, c: &Compare) -> Ours {
    let missing = |why: String| Ours::Missing(why);
    match c.kind {
        CompareKind::Critical => {
            let path = dir.join("critical.csv");
            let table = match SweepTable::load(&path) {
                Ok(t) => t,
                Err(e) => return missing(format!("{e:#}")),
            };
            let wanted = conditions(&[&c.conditions]);
            let rows: Vec<&Vec<String>> = table
                .rows
                .iter()
                .filter(|r| table.get(r, "index") == c.index && matches(&table, r, &wanted))
                .collect();
            match rows.as_slice() {
                [] => missing("no row of critical.csv matches".into()),
                [row] => critical_field(
                    table.get(row, "critical_wind_speed"),
                    number(table.get(row, "wind_min")),
                    number(table.get(row, "wind_max")),
                ),
                more => missing(format!(
                    "ambiguous: {} rows of critical.csv match",
                    more.len()
                )),
            }
        }
        CompareKind::Value | CompareKind::Change | CompareKind::MaxChange => {
            let path = dir.join("sweep.csv");
            match SweepTable::load(&path) {
                Ok(table) => match value_from_sweep_table(&table, c) {
                    Ok(x) => Ours::Number(x),
                    Err(why) => missing(why),
                },
                Err(e) => missing(format!("{e:#}")),
            }
        }
    }
}

/// Our band for one comparison: the 5–95 % band (nearest rank) of the value computed
/// realisation by realisation (each seed combination of the sweep alone).
#[derive(Debug, Clone, PartialEq)]
pub struct OurBand {
    pub realisations: usize,
    pub low: Ours,
    pub high: Ours,
}

/// Where the paper's value lies against [`OurBand`] ([`OurBand::grade`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BandVerdict {
    Inside = 0,
    /// The paper's value is above our band.
    Above = 1,
    /// The paper's value is below our band.
    Below = 2,
}

/// The values an [`Ours`] stands for: a number, or the interval a bound leaves open.
fn ours_interval(o: &Ours) -> Option<(f64, f64)> {
    match o {
        Ours::Number(x) => Some((*x, *x)),
        Ours::NotReachedUpTo(max) => Some((*max, f64::INFINITY)),
        Ours::ReachedAtMin(min) => Some((f64::NEG_INFINITY, *min)),
        Ours::Missing(_) => None,
    }
}

impl OurBand {
    /// From one value per realisation (missing ones left out): `None` with fewer than two.
    fn of(values: Vec<Ours>) -> Option<OurBand> {
        let mut known: Vec<(f64, Ours)> = values
            .into_iter()
            .filter_map(|o| {
                let (lo, hi) = ours_interval(&o)?;
                // Bounds order just outside the grid end they name.
                let rank = if lo == hi {
                    lo
                } else if hi.is_infinite() {
                    lo + 1e-6
                } else {
                    hi - 1e-6
                };
                (!rank.is_nan()).then_some((rank, o))
            })
            .collect();
        if known.len() < 2 {
            return None;
        }
        known.sort_by(|a, b| a.0.total_cmp(&b.0));
        let ranks: Vec<f64> = (0..known.len()).map(|k| k as f64).collect();
        let (band_low, band_high) = crate::sweep::stats::BAND;
        let pick = |p: f64| {
            known[crate::sweep::stats::nearest_rank(&ranks, p) as usize]
                .1
                .clone()
        };
        Some(OurBand {
            realisations: known.len(),
            low: pick(band_low),
            high: pick(band_high),
        })
    }

    /// Where the paper's number stands against the band, and how to say it. For a value
    /// (`Relation::Equal`): inside, above or below. For a bound the paper states ("< 5 %",
    /// "≥ 0.315"): `Inside` when the statement holds across the band or in part of it, and
    /// above or below when it fails for every realisation of the band.
    pub fn grade(&self, paper: f64, relation: Relation) -> Option<(BandVerdict, &'static str)> {
        let (low, _) = ours_interval(&self.low)?;
        let (_, high) = ours_interval(&self.high)?;
        Some(match relation {
            Relation::Equal if paper < low => (BandVerdict::Below, "paper below"),
            Relation::Equal if paper > high => (BandVerdict::Above, "paper above"),
            Relation::Equal => (BandVerdict::Inside, "inside"),
            // Ours must be below the paper's bound.
            Relation::Below if high < paper => (BandVerdict::Inside, "holds across the band"),
            Relation::Below if low < paper => (BandVerdict::Inside, "holds in part of the band"),
            Relation::Below => (BandVerdict::Below, "fails across the band"),
            // Ours must reach the paper's bound.
            Relation::Above if low >= paper => (BandVerdict::Inside, "holds across the band"),
            Relation::Above if high >= paper => (BandVerdict::Inside, "holds in part of the band"),
            Relation::Above => (BandVerdict::Above, "fails across the band"),
        })
    }

    fn cell(&self, percent: bool) -> String {
        let end = |o: &Ours| match o {
            Ours::Number(x) if percent => format!("{:+.1} %", 100.0 * x),
            Ours::Number(x) => format_number(*x),
            Ours::NotReachedUpTo(u) => format!("> {u}"),
            Ours::ReachedAtMin(u) => format!("≤ {u}"),
            Ours::Missing(why) => format!("— ({why})"),
        };
        format!(
            "[{}, {}] of {}",
            end(&self.low),
            end(&self.high),
            self.realisations
        )
    }
}

/// The seed columns' values of a row.
fn seed_combination(table: &SweepTable, row: &[String]) -> Vec<String> {
    Axis::ALL
        .into_iter()
        .filter(|a| a.is_seed())
        .map(|a| table.get(row, a.name()).to_string())
        .collect()
}

/// Our band for one comparison, when the figure's sweep has two or more realisations
/// (seed combinations): critical wind speeds from `critical_realisations.csv`, values and
/// changes from `sweep.csv` one seed combination at a time (a change compares the two
/// conditions under the same seeds).
pub fn our_band(dir: &Path, c: &Compare) -> Option<OurBand> {
    match c.kind {
        CompareKind::Critical => {
            let table = SweepTable::load(&dir.join("critical_realisations.csv")).ok()?;
            let criterion = match c.index.as_str() {
                "ovtv" => "comfort",
                "rsc" => "roll",
                "ssc" => "sideslip",
                _ => return None,
            };
            // The grid's ends, for the bounds, from critical.csv.
            let critical = SweepTable::load(&dir.join("critical.csv")).ok()?;
            let first = critical.rows.first()?;
            let (wind_min, wind_max) = (
                number(critical.get(first, "wind_min")),
                number(critical.get(first, "wind_max")),
            );
            let wanted = conditions(&[&c.conditions]);
            let rows: Vec<&Vec<String>> = table
                .rows
                .iter()
                .filter(|r| table.get(r, "criterion") == criterion && matches(&table, r, &wanted))
                .collect();
            // The conditions must single out one group, as for the mean curve's value.
            let groups: std::collections::BTreeSet<Vec<String>> = rows
                .iter()
                .map(|r| {
                    Axis::ALL
                        .into_iter()
                        .filter(|a| a.is_condition())
                        .map(|a| table.get(r, a.name()).to_string())
                        .chain([table.get(r, "assessed_vehicle").to_string()])
                        .collect()
                })
                .collect();
            if groups.len() != 1 {
                return None;
            }
            OurBand::of(
                rows.iter()
                    .map(|r| {
                        critical_field(table.get(r, "critical_wind_speed"), wind_min, wind_max)
                    })
                    .collect(),
            )
        }
        CompareKind::Value | CompareKind::Change | CompareKind::MaxChange => {
            let table = SweepTable::load(&dir.join("sweep.csv")).ok()?;
            let mut combinations: Vec<Vec<String>> = Vec::new();
            for r in table.grid_rows() {
                let k = seed_combination(&table, r);
                if !combinations.contains(&k) {
                    combinations.push(k);
                }
            }
            if combinations.len() < 2 {
                return None;
            }
            let values = combinations
                .iter()
                .map(|k| {
                    let alone = SweepTable {
                        header: table.header.clone(),
                        rows: table
                            .rows
                            .iter()
                            .filter(|r| seed_combination(&table, r) == *k)
                            .cloned()
                            .collect(),
                    };
                    value_from_sweep_table(&alone, c).map_or_else(Ours::Missing, Ours::Number)
                })
                .collect();
            OurBand::of(values)
        }
    }
}

/// Simulated time of a `--quick` case (s).
pub const QUICK_DURATION: f64 = 2.0;

/// Shortens a scenario for `--quick`: the fleet starts on the deck and
/// [`QUICK_DURATION`] is simulated; vehicle 2 is assessed in traffic (vehicle 1 when
/// single).
pub fn quicken_scenario(s: &mut Scenario) {
    s.fleet.lead_distance = -300.0;
    s.run.duration = QUICK_DURATION;
    s.run.assess_vehicle = if s.fleet.count > 1 { 2 } else { 1 };
}

/// Shortens a sweep for `--quick`: the quick base, two wind speeds (10 and 30 m/s where
/// the grid has them, else its ends), the two end values of every other axis, no
/// bisection.
pub fn quicken_sweep(sweep: &mut Sweep) {
    quicken_scenario(&mut sweep.base);
    sweep.assess = Some(vec![2]);
    sweep.critical.refine = false;
    for (axis, values) in &mut sweep.axes {
        if values.len() <= 2 {
            continue;
        }
        if *axis != Axis::WindSpeed {
            *values = vec![values[0].clone(), values[values.len() - 1].clone()];
            continue;
        }
        let preferred: Vec<Val> = [10.0, 30.0]
            .into_iter()
            .map(Val::Num)
            .filter(|v| values.contains(v))
            .collect();
        *values = if preferred.len() == 2 {
            preferred
        } else {
            vec![values[0].clone(), values[values.len() - 1].clone()]
        };
    }
}

/// What identifies a sweep's results: its cases (names aside), what each assesses, and
/// the refinement settings.
fn fingerprint(sweep: &Sweep) -> Result<String> {
    let mut text = format!("{:?}\n", sweep.critical);
    for case in sweep.cases()? {
        let mut s = case.scenario.clone();
        s.name.clear();
        let _ = writeln!(text, "{:?} {}", case.assess, toml::to_string(&s)?);
    }
    Ok(text)
}

/// The outcome of the case study.
#[derive(Debug, Clone)]
pub struct CaseStudyOutcome {
    /// The run's folder (results.csv, summary.json).
    pub dir: PathBuf,
    pub wall_seconds: f64,
    pub simulated_seconds: f64,
    pub error: Option<String>,
    pub figures: Vec<String>,
}

/// The outcome of one figure.
#[derive(Debug, Clone)]
pub struct FigureOutcome {
    pub reported: FigureReported,
    /// Where its sweep.csv and critical.csv are (its own folder, or the reused figure's).
    pub data_dir: PathBuf,
    pub run: Option<SweepRun>,
    pub reused_from: Option<String>,
    pub error: Option<String>,
    /// The PNG, relative to the report.
    pub image: Option<String>,
    /// Mean `case_wall_s` of its cases (one case on one thread, s).
    pub mean_case_seconds: Option<f64>,
}

/// Everything the report is made of.
#[derive(Debug, Clone)]
pub struct ReportInput {
    pub reported: Reported,
    pub quick: bool,
    pub jobs: usize,
    pub wall_seconds: f64,
    pub case_study: CaseStudyOutcome,
    pub figures: Vec<FigureOutcome>,
    /// The `--seat` given, if any (else each scenario's `run.seat_reading`).
    pub seat_reading: Option<String>,
    /// `--realisations N`, if given.
    pub realisations: Option<usize>,
    /// `--no-bisection`.
    pub no_bisection: bool,
    /// `--resume`: the wall times are those of the last leg.
    pub resumed: bool,
}

/// The Markdown report.
pub fn build_report(input: &ReportInput) -> String {
    let mut t = String::new();
    let r = &input.reported;
    let _ = writeln!(
        t,
        "# Reproduction of the paper's case study and Figs. 9–18\n"
    );
    let _ = writeln!(
        t,
        "Generated by `vbww paper{}{}{}{}{}` from `examples/paper/` (one sweep file per figure) and \
         `examples/paper/paper-reported.toml` (the paper's numbers, each with its source). \
         Nothing here is written by hand.\n",
        if input.quick { " --quick" } else { "" },
        input
            .seat_reading
            .as_ref()
            .map_or(String::new(), |r| format!(" --seat {r}")),
        input
            .realisations
            .map_or(String::new(), |n| format!(" --realisations {n}")),
        if input.no_bisection {
            " --no-bisection"
        } else {
            ""
        },
        if input.resumed { " --resume" } else { "" }
    );
    if input.resumed {
        let _ = writeln!(
            t,
            "Resumed: the cases finished before were kept, so the sweeps' wall times below are \
             those of the last leg; the per-case times are each case's own.\n"
        );
    }
    if let Some(n) = input.realisations {
        let _ = writeln!(
            t,
            "Monte Carlo: every figure's grid point ran {n} times (realisation k: wind, waves and \
             road seeds base + (k − 1) · 7919); the case study is one run. \"ours\" is the \
             realisation-averaged value; each number also has our 5–95 % band over the \
             realisations (nearest rank: with fewer than 20, their whole range).{}\n",
            if input.no_bisection {
                " Crossings are interpolated on the wind grid (no bisection), for the mean \
                 curve and each realisation alike."
            } else {
                ""
            }
        );
    }
    let reading = input
        .seat_reading
        .clone()
        .unwrap_or_else(|| vbww_assess::SeatReading::default().name().to_string());
    let _ = writeln!(
        t,
        "Seat, backrest and floor accelerations: **{reading}** ({}). The other reading is in \
         `{}`; `crates/vehicle/README.md` \"Seat reading\" gives the reasons for the default.\n",
        if reading == "equation19" {
            "paper eq. (19), the body's accelerations carried to the seat by its lever arms"
        } else {
            "the body's accelerations at its centre of gravity, the reading paper Table 4 \
             implies; the default"
        },
        if reading == "equation19" {
            "report.md"
        } else {
            "report-equation19.md"
        }
    );
    if input.quick {
        let _ = writeln!(
            t,
            "> **Quick mode**: {QUICK_DURATION} s simulated per case with the fleet already on the deck, \
             vehicle 2 assessed, two wind speeds, the end values of the other axes, no \
             bisection. These numbers test the pipeline; they are **not comparable** with \
             the paper's.\n"
        );
    }
    // The tally first, so disagreement is the first thing a reader sees.
    let mut graded = 0;
    let mut agreeing = 0;
    let mut disagreeing: Vec<String> = Vec::new();
    // Against our Monte Carlo band, where the sweep has one: [inside, paper above, below].
    let mut against_band = [0usize; 3];
    let mut agreeing_or_inside = 0;
    let mut explained = 0;
    let mut tally = |what: String, verdict: &Verdict, band: Option<BandVerdict>, cause: &str| {
        if let Some(b) = band {
            against_band[b as usize] += 1;
        }
        let inside = band == Some(BandVerdict::Inside);
        match verdict {
            Verdict::Agrees => {
                graded += 1;
                agreeing += 1;
                agreeing_or_inside += 1;
            }
            Verdict::Disagrees => {
                graded += 1;
                agreeing_or_inside += usize::from(inside);
                let mut line = what;
                if inside {
                    line.push_str(" (the paper's value is inside our band)");
                }
                if cause.is_empty() {
                    line.push_str(". Cause: not established yet.");
                } else {
                    explained += 1;
                    line.push_str(&format!(". Cause: {cause}"));
                }
                disagreeing.push(line);
            }
            _ => {}
        }
    };
    let cs = case_study_section(input, &mut tally);
    let figure_sections: Vec<String> = input
        .figures
        .iter()
        .map(|f| figure_section(f, r.default_tolerance, &mut tally))
        .collect();
    let ran: Vec<&SweepRun> = input
        .figures
        .iter()
        .filter_map(|f| f.run.as_ref())
        .collect();
    let cases: usize = ran.iter().map(|r| r.cases()).sum();
    let sweep_wall: f64 = ran.iter().map(|r| r.wall_seconds).sum();
    let _ = writeln!(t, "## Summary\n");
    if input.resumed {
        // This leg's wall time says nothing of the study's: give the cases' own times.
        let own: f64 = input
            .figures
            .iter()
            .filter_map(|f| Some(f.mean_case_seconds? * f.run?.cases() as f64))
            .sum();
        let _ = writeln!(
            t,
            "- Resumed run: the cases' own wall times sum to {own:.1} s on one thread each \
             ({:.2} s per case); the wall times below are this leg's.",
            if cases > 0 {
                own / cases as f64
            } else {
                f64::NAN
            }
        );
    }
    let _ = writeln!(
        t,
        "- Wall time: {:.1} s in all on {} job{} (case study {:.1} s; sweeps {:.1} s for {} cases, {} per case).",
        input.wall_seconds,
        input.jobs,
        if input.jobs == 1 { "" } else { "s" },
        input.case_study.wall_seconds,
        sweep_wall,
        cases,
        if cases > 0 {
            format!("{:.2} s wall", sweep_wall / cases as f64)
        } else {
            "n/a".into()
        }
    );
    let _ = writeln!(
        t,
        "- Graded comparisons: {agreeing} of {graded} agree with the paper (relative \
         tolerance {:.0} % unless stated; bounds such as \"< 5 %\" must hold as stated).",
        100.0 * r.default_tolerance
    );
    let banded: usize = against_band.iter().sum();
    if banded > 0 {
        let _ = writeln!(
            t,
            "- Against our band (the 5–95 % band, nearest rank, of each number computed \
             realisation by realisation; {banded} comparisons have one): the paper's value is \
             inside it in {}, above it in {}, below it in {}. Agreeing or inside the band: \
             {agreeing_or_inside} of {graded}.",
            against_band[0], against_band[1], against_band[2]
        );
    }
    if disagreeing.is_empty() {
        let _ = writeln!(t, "- No graded comparison disagrees.");
    } else {
        let _ = writeln!(
            t,
            "- **Disagreements ({}; {explained} with a named cause):**",
            disagreeing.len()
        );
        let mut listed: Vec<(&String, usize)> = Vec::new();
        for d in &disagreeing {
            match listed.iter_mut().find(|(x, _)| *x == d) {
                Some((_, n)) => *n += 1,
                None => listed.push((d, 1)),
            }
        }
        for (d, n) in listed {
            if n > 1 {
                let _ = writeln!(t, "  - {d}: {n} of them");
            } else {
                let _ = writeln!(t, "  - {d}");
            }
        }
    }
    let failures: Vec<String> = input
        .figures
        .iter()
        .filter_map(|f| f.error.as_ref().map(|e| format!("{}: {e}", f.reported.id)))
        .chain(
            input
                .case_study
                .error
                .iter()
                .map(|e| format!("case study: {e}")),
        )
        .collect();
    for f in &failures {
        let _ = writeln!(t, "- **Failed**: {f}");
    }
    t.push('\n');
    t.push_str(&cs);
    for s in figure_sections {
        t.push_str(&s);
    }
    t
}

fn case_study_section(
    input: &ReportInput,
    tally: &mut impl FnMut(String, &Verdict, Option<BandVerdict>, &str),
) -> String {
    let r = &input.reported.case_study;
    let cs = &input.case_study;
    let mut t = String::new();
    let _ = writeln!(t, "## Case study (Table 4, Figs. 9 and 10)\n");
    let _ = writeln!(t, "{} — {}.\n", r.caption, r.source);
    if let Some(e) = &cs.error {
        let _ = writeln!(t, "**The case study failed**: {e}\n");
    }
    let summary: Option<serde_json::Value> = std::fs::read_to_string(cs.dir.join("summary.json"))
        .ok()
        .and_then(|s| serde_json::from_str(&s).ok());
    let assessment = summary
        .as_ref()
        .map(|s| s["assessment"].clone())
        .filter(|a| !a.is_null());
    let Some(a) = assessment else {
        let _ = writeln!(t, "No assessment: summary.json is missing or has none.\n");
        return t;
    };
    let _ = writeln!(
        t,
        "Our run: {:.0} s simulated in {:.1} s wall; vehicle {} assessed from t = {:.2} s to {:.2} s{}.\n",
        cs.simulated_seconds,
        cs.wall_seconds,
        a["vehicle"],
        a["window_start"].as_f64().unwrap_or(f64::NAN),
        a["window_end"].as_f64().unwrap_or(f64::NAN),
        if a["window_complete"].as_bool() == Some(true) {
            ""
        } else {
            " (the record does not show it both entering and leaving)"
        }
    );
    let _ = writeln!(
        t,
        "| channel | rms original, ours | paper | difference | rms weighted, ours | paper | difference |"
    );
    let _ = writeln!(t, "|---|---|---|---|---|---|---|");
    let tolerance = r.tolerance;
    let channels = a["channels"].as_array().cloned().unwrap_or_default();
    for ch in &channels {
        let name = ch["name"].as_str().unwrap_or("?");
        let key = name.trim_start_matches("a_");
        let mut row = vec![format!(
            "{name} ({})",
            ch["weighting"].as_str().unwrap_or("")
        )];
        for (ours, paper) in [
            (ch["rms_original"].as_f64(), r.rms_original.get(key)),
            (ch["rms_weighted"].as_f64(), r.rms_weighted.get(key)),
        ] {
            let ours = ours.map_or(Ours::Missing("not in summary.json".into()), Ours::Number);
            row.push(ours.cell());
            match paper {
                Some(&p) => {
                    let (rel, verdict) = grade(&ours, p, Relation::Equal, tolerance);
                    // One summary line for the whole table; the rows below give each.
                    tally(
                        "case study: Table 4 rms values (see the table)".into(),
                        &verdict,
                        None,
                        &r.rms_cause,
                    );
                    row.push(p.to_string());
                    row.push(difference_cell(rel, &verdict));
                }
                None => {
                    row.push("—".into());
                    row.push("not reported".into());
                }
            }
        }
        let _ = writeln!(t, "| {} |", row.join(" | "));
    }
    t.push('\n');
    let ovtv = a["ovtv"]
        .as_f64()
        .map_or(Ours::Missing("no OVTV".into()), Ours::Number);
    let _ = writeln!(t, "| quantity | ours | paper | difference | source |");
    let _ = writeln!(t, "|---|---|---|---|---|");
    for (what, p, source) in [
        (
            "OVTV (m/s²), as the paper states it",
            r.ovtv,
            &r.ovtv_source,
        ),
        (
            "OVTV (m/s²), recomputed from Table 4",
            r.ovtv_recomputed,
            &r.ovtv_recomputed_source,
        ),
    ] {
        let (rel, verdict) = grade(&ovtv, p, Relation::Equal, tolerance);
        tally(
            format!("case study: {what}: ours {} vs paper {p}", ovtv.cell()),
            &verdict,
            None,
            &r.ovtv_cause,
        );
        let _ = writeln!(
            t,
            "| {what} | {} | {p} | {} | {source} |",
            ovtv.cell(),
            difference_cell(rel, &verdict)
        );
    }
    let levels: Vec<String> = a["comfort_level"]
        .as_array()
        .map(|l| {
            l.iter()
                .filter_map(|x| x.as_str().map(str::to_string))
                .collect()
        })
        .unwrap_or_default();
    let same_level = levels
        .iter()
        .any(|l| l.eq_ignore_ascii_case(&r.comfort_level));
    let verdict = if levels.is_empty() {
        Verdict::NoData
    } else if same_level {
        Verdict::Agrees
    } else {
        Verdict::Disagrees
    };
    tally(
        format!(
            "case study: comfort level: ours \"{}\" vs paper \"{}\"",
            levels.join(" / "),
            r.comfort_level
        ),
        &verdict,
        None,
        &r.ovtv_cause,
    );
    let _ = writeln!(
        t,
        "| comfort level | {} | {} | {} | paper text after Table 4 |",
        levels.join(" / "),
        r.comfort_level,
        verdict.cell()
    );
    t.push('\n');
    for s in &r.statements {
        let _ = writeln!(t, "- Paper (not graded): {s}");
    }
    if !r.statements.is_empty() {
        t.push('\n');
    }
    for f in &cs.figures {
        let _ = writeln!(t, "![{f}]({f})\n");
    }
    t
}

fn difference_cell(relative: Option<f64>, verdict: &Verdict) -> String {
    match relative {
        Some(r) => format!("{:+.1} % — {}", 100.0 * r, verdict.cell()),
        None => verdict.cell(),
    }
}

fn figure_section(
    f: &FigureOutcome,
    default_tolerance: f64,
    tally: &mut impl FnMut(String, &Verdict, Option<BandVerdict>, &str),
) -> String {
    let r = &f.reported;
    let mut t = String::new();
    let _ = writeln!(t, "## {}\n", r.title);
    let _ = writeln!(t, "Paper's caption: *{}*\n", r.caption);
    let _ = writeln!(t, "- Sweep: `examples/paper/{}`", r.sweep);
    match (&f.run, &f.reused_from) {
        (_, Some(other)) => {
            let _ = writeln!(
                t,
                "- Cases: the same as {other}'s, whose results are reused (no new runs)."
            );
        }
        (Some(run), None) => {
            let per_case = if run.cases() > 0 {
                format!(
                    "{:.2} s wall per case",
                    run.wall_seconds / run.cases() as f64
                )
            } else {
                "no cases".into()
            };
            let _ = writeln!(
                t,
                "- Cases: {} ({} on the grid, {} bisection runs), {} failed; {:.1} s wall, {per_case}{}.",
                run.cases(),
                run.grid_cases,
                run.refine_cases,
                run.failed,
                run.wall_seconds,
                f.mean_case_seconds
                    .map_or(String::new(), |s| format!(" ({s:.2} s per case on one thread)"))
            );
        }
        (None, None) => {
            let _ = writeln!(t, "- Cases: not run.");
        }
    }
    if let Some(e) = &f.error {
        let _ = writeln!(t, "- **Failed**: {e}");
    }
    let _ = writeln!(
        t,
        "- Paper's statement (text): {} [{}]\n",
        r.statement, r.source
    );
    if !r.compare.is_empty() {
        let bands: Vec<Option<OurBand>> =
            r.compare.iter().map(|c| our_band(&f.data_dir, c)).collect();
        let banded = bands.iter().any(Option::is_some);
        if banded {
            let _ = writeln!(
                t,
                "| quantity | conditions | paper | ours | difference | our band (5–95 %) | paper against it |"
            );
            let _ = writeln!(t, "|---|---|---|---|---|---|---|");
        } else {
            let _ = writeln!(t, "| quantity | conditions | paper | ours | difference |");
            let _ = writeln!(t, "|---|---|---|---|---|");
        }
        for (c, band) in r.compare.iter().zip(&bands) {
            let ours = our_value(&f.data_dir, c);
            let tolerance = c.tolerance.unwrap_or(default_tolerance);
            let (rel, verdict) = grade(&ours, c.paper, c.relation, tolerance);
            let quantity = quantity_label(c);
            let conds = condition_label(c);
            let percent = matches!(c.kind, CompareKind::Change | CompareKind::MaxChange);
            let ours_cell = ours.cell_as(percent);
            let band_grade = band.as_ref().and_then(|b| b.grade(c.paper, c.relation));
            let band_verdict = band_grade.map(|(v, _)| v);
            tally(
                format!(
                    "{}: {quantity} ({conds}): ours {ours_cell} vs paper {}",
                    r.id,
                    paper_cell(c)
                ),
                &verdict,
                band_verdict,
                &c.cause,
            );
            let difference = match c.relation {
                Relation::Equal => difference_cell(rel, &verdict),
                _ => verdict.cell(),
            };
            let band_cells = match (banded, band) {
                (false, _) => String::new(),
                (true, None) => " — | — |".to_string(),
                (true, Some(b)) => format!(
                    " {} | {} |",
                    b.cell(percent),
                    band_grade.map_or("—", |(_, said)| said)
                ),
            };
            let _ = writeln!(
                t,
                "| {quantity} | {conds} | {} | {ours_cell} | {difference} |{band_cells}",
                paper_cell(c),
            );
        }
        t.push('\n');
    }
    if let Some(img) = &f.image {
        let _ = writeln!(t, "![{}]({img})\n", r.id);
    }
    t
}

fn quantity_label(c: &Compare) -> String {
    let index = c.index.to_uppercase();
    let threshold = Index::from_name(&c.index).map_or(f64::NAN, Index::threshold);
    match c.kind {
        CompareKind::Critical => format!("critical U (m/s), {index} = {threshold}"),
        CompareKind::Value => format!("{index} at U = {} m/s", c.wind_speed.unwrap_or(f64::NAN)),
        CompareKind::Change => format!(
            "relative change of {index} at U = {} m/s",
            c.wind_speed.unwrap_or(f64::NAN)
        ),
        CompareKind::MaxChange => format!("largest relative change of {index} over U"),
    }
}

fn condition_label(c: &Compare) -> String {
    let list = |t: &toml::Table| -> String {
        t.iter()
            .map(|(k, v)| describe(k, &toml_text(v)))
            .collect::<Vec<_>>()
            .join(", ")
    };
    let mut text = list(&c.conditions);
    if !c.from.is_empty() || !c.to.is_empty() {
        if !text.is_empty() {
            text.push_str("; ");
        }
        let _ = write!(text, "{} → {}", list(&c.from), list(&c.to));
    }
    if !c.note.is_empty() {
        let _ = write!(text, " — {}", c.note);
    }
    text
}

fn paper_cell(c: &Compare) -> String {
    let value = match c.kind {
        CompareKind::Change | CompareKind::MaxChange => format!("{:+.1} %", 100.0 * c.paper),
        // As the paper writes it: 12.5, 22.
        _ => c.paper.to_string(),
    };
    match c.relation {
        Relation::Equal => value,
        Relation::Above => format!("≥ {value}"),
        Relation::Below => format!("< {value}"),
    }
}

/// `vbww paper` options.
#[derive(Debug, Clone)]
pub struct PaperOptions {
    pub out: PathBuf,
    pub jobs: Option<usize>,
    pub quick: bool,
    pub fmus: Option<PathBuf>,
    /// Folder with paper-reported.toml and the sweeps (default: examples/paper of the
    /// workspace).
    pub paper_dir: Option<PathBuf>,
    /// `run.seat_reading` for every case, when given.
    pub seat_reading: Option<String>,
    /// Monte Carlo realisations of every figure's grid point (wind, waves and road seeds
    /// varied together), when given; the case study stays one run.
    pub realisations: Option<usize>,
    /// No bisection of the crossings (`[critical] refine = false` for every figure): the
    /// critical wind speeds are interpolated on the grid. With realisations, bisection runs
    /// every realisation at each evaluation, which can cost more than the grid.
    pub no_bisection: bool,
    /// Keep every figure's finished cases in `out` (`vbww sweep --resume` for each sweep):
    /// a killed study goes on, and a finished one only re-aggregates and rewrites the report.
    pub resume: bool,
    /// With `resume` (implied): run the cases that failed again (`vbww sweep --retry-failed`).
    pub retry_failed: bool,
    pub quiet: bool,
}

/// What [`run_paper`] reports as it goes, for a front end to show.
#[derive(Debug)]
pub enum PaperProgress<'a> {
    /// The case study ran and its vehicle was assessed.
    CaseStudy {
        /// Simulated time (s).
        simulated_seconds: f64,
        /// Wall time of the master's run (s).
        wall_seconds: f64,
        ovtv: f64,
    },
    /// A figure's sweep ran (figures that reuse another's results run none).
    Sweep(&'a SweepOutcome),
}

/// What [`run_paper`] did.
#[derive(Debug, Clone)]
pub struct PaperOutcome {
    /// `OUT/report.md`.
    pub report: PathBuf,
    /// Figures of `paper-reported.toml` (each drawn, or its failure in the report).
    pub figures: usize,
    /// Cases of the sweeps that ran.
    pub sweep_cases: usize,
    pub wall_seconds: f64,
    pub jobs: usize,
}

/// Called with each [`PaperProgress`]; an error it returns is that step's failure.
pub type OnPaperProgress<'p> = dyn FnMut(PaperProgress<'_>) -> Result<()> + 'p;

fn run_case_study(
    scenario_path: &Path,
    dir: &Path,
    fmus: Option<&Path>,
    o: &PaperOptions,
    progress: &mut OnPaperProgress<'_>,
) -> Result<(f64, f64)> {
    let (quick, seat_reading, quiet) = (o.quick, o.seat_reading.as_deref(), o.quiet);
    let mut s = Scenario::load(scenario_path)?;
    if let Some(reading) = seat_reading {
        s.run.seat_reading = reading.to_string();
        s.validate()?;
    }
    if quick {
        quicken_scenario(&mut s);
    }
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    let sources = crate::units_for_scenario(&s, dir, fmus)?;
    let run = simulation::simulate_case(
        &s,
        dir,
        &sources,
        &[],
        "the case study",
        quiet,
        RunKind::Standalone,
    )?;
    simulation::require_completed(&run)?;
    let assessments = simulation::assess_case(&s, &run, &[s.run.assess_vehicle])?;
    simulation::write_case_summary(&s, &run, &assessments)?;
    progress(PaperProgress::CaseStudy {
        simulated_seconds: run.duration,
        wall_seconds: run.wall,
        ovtv: assessments[0].ovtv,
    })?;
    Ok((run.wall, run.duration))
}

/// Mean of the `case_wall_s` column of a sweep.csv.
fn mean_case_seconds(path: &Path) -> Option<f64> {
    let table = SweepTable::load(path).ok()?;
    let values: Vec<f64> = table
        .rows
        .iter()
        .map(|r| number(table.get(r, "case_wall_s")))
        .filter(|x| x.is_finite())
        .collect();
    (!values.is_empty()).then(|| values.iter().sum::<f64>() / values.len() as f64)
}

/// Runs the case study and every figure, draws the figures and writes OUT/report.md.
/// A step that fails is reported in the report, not raised; `progress` hears of each step.
pub fn run_paper(o: &PaperOptions, progress: &mut OnPaperProgress<'_>) -> Result<PaperOutcome> {
    // Every figure's sweep shares one pool of loaded units (`FmuPool::process_shared`).
    let _units_stay_loaded = vbww_fmi_import::FmuPool::process_shared();
    let started = Instant::now();
    let paper_dir = match &o.paper_dir {
        Some(d) => d.clone(),
        None => {
            let cwd = std::env::current_dir()?;
            vbww_pack::workspace_root(&cwd)
                .context("not inside the vbww workspace: pass --paper-dir DIR (the folder of paper-reported.toml)")?
                .join("examples/paper")
        }
    };
    let reported = Reported::load(&paper_dir.join("paper-reported.toml"))?;
    std::fs::create_dir_all(&o.out).with_context(|| format!("creating {}", o.out.display()))?;
    let out = o.out.canonicalize()?;
    let fmus = match &o.fmus {
        Some(f) => Some(
            f.canonicalize()
                .with_context(|| format!("--fmus {}", f.display()))?,
        ),
        None => None,
    };
    let jobs = crate::sweep::resolve_jobs(o.jobs)?;

    let cs_dir = out.join("case-study");
    let cs_started = Instant::now();
    let mut case_study = CaseStudyOutcome {
        dir: cs_dir.clone(),
        wall_seconds: 0.0,
        simulated_seconds: 0.0,
        error: None,
        figures: Vec::new(),
    };
    match run_case_study(
        &paper_dir.join(&reported.case_study.scenario),
        &cs_dir,
        fmus.as_deref(),
        o,
        progress,
    ) {
        Ok((_, simulated)) => {
            case_study.simulated_seconds = simulated;
            match crate::figures::run_figures(&cs_dir, &out, "paper case study") {
                Ok(files) => {
                    case_study.figures = files
                        .iter()
                        .filter_map(|f| f.png.file_name().map(|n| n.to_string_lossy().into_owned()))
                        .collect()
                }
                Err(e) => case_study.error = Some(format!("figures: {e:#}")),
            }
        }
        Err(e) => case_study.error = Some(format!("{e:#}")),
    }
    case_study.wall_seconds = cs_started.elapsed().as_secs_f64();

    let mut figures = Vec::new();
    let mut done: Vec<(String, String, PathBuf)> = Vec::new();
    let mut units = UnitCache::default();
    for fig in &reported.figure {
        let sweep_path = paper_dir.join(&fig.sweep);
        let mut outcome = FigureOutcome {
            reported: fig.clone(),
            data_dir: out.join(&fig.id),
            run: None,
            reused_from: None,
            error: None,
            image: None,
            mean_case_seconds: None,
        };
        let prepared = Sweep::load(&sweep_path).and_then(|mut sweep| {
            if o.quick {
                quicken_sweep(&mut sweep);
            }
            if let Some(reading) = &o.seat_reading {
                sweep.base.run.seat_reading = reading.clone();
                sweep.base.validate()?;
            }
            if let Some(n) = o.realisations {
                sweep.set_realisations(n)?;
            }
            if o.no_bisection {
                sweep.critical.refine = false;
            }
            let print = fingerprint(&sweep)?;
            Ok((sweep, print))
        });
        match prepared {
            Err(e) => outcome.error = Some(format!("{e:#}")),
            Ok((sweep, print)) => {
                if let Some((_, id, dir)) = done.iter().find(|(p, _, _)| *p == print) {
                    outcome.reused_from = Some(id.clone());
                    outcome.data_dir = dir.clone();
                } else {
                    eprintln!("{}: {}", fig.id, fig.title);
                    let options = SweepOptions {
                        out: outcome.data_dir.clone(),
                        fmus: fmus.clone(),
                        jobs: Some(jobs),
                        quiet: o.quiet,
                    };
                    let resume = crate::sweep::Resume::from_flags(o.resume, o.retry_failed);
                    let ran = crate::sweep::run_sweep_with_resume(
                        &sweep,
                        &sweep_path.display().to_string(),
                        &options,
                        resume,
                        &mut units,
                    )
                    .and_then(|ran| {
                        progress(PaperProgress::Sweep(&ran))?;
                        Ok(ran.run)
                    });
                    match ran {
                        Ok(run) => {
                            if run.failed > 0 {
                                outcome.error = Some(format!("{} case(s) failed", run.failed));
                            }
                            outcome.run = Some(run);
                            outcome.mean_case_seconds =
                                mean_case_seconds(&outcome.data_dir.join("sweep.csv"));
                            done.push((print, fig.id.clone(), outcome.data_dir.clone()));
                        }
                        Err(e) => outcome.error = Some(format!("{e:#}")),
                    }
                }
            }
        }
        let drawn = SweepTable::load(&outcome.data_dir.join("sweep.csv")).and_then(|table| {
            let indices: Vec<Index> = fig
                .indices
                .iter()
                .filter_map(|i| Index::from_name(i))
                .collect();
            let figure = crate::figures::index_figure(&table, &fig.title, &indices)?;
            Ok(vbww_plots::write_figure(&figure, &out.join(&fig.id))?)
        });
        match drawn {
            Ok(files) => {
                outcome.image = files
                    .png
                    .file_name()
                    .map(|n| n.to_string_lossy().into_owned())
            }
            Err(e) => {
                let e = format!("figure: {e:#}");
                outcome.error = Some(match outcome.error.take() {
                    Some(prev) => format!("{prev}; {e}"),
                    None => e,
                });
            }
        }
        figures.push(outcome);
    }

    let input = ReportInput {
        reported,
        quick: o.quick,
        jobs,
        wall_seconds: started.elapsed().as_secs_f64(),
        case_study,
        figures,
        seat_reading: o.seat_reading.clone(),
        realisations: o.realisations,
        no_bisection: o.no_bisection,
        resumed: o.resume || o.retry_failed,
    };
    let report = out.join("report.md");
    std::fs::write(&report, build_report(&input))
        .with_context(|| format!("writing {}", report.display()))?;
    let sweep_cases: usize = input
        .figures
        .iter()
        .filter_map(|f| f.run.map(|r| r.cases()))
        .sum();
    Ok(PaperOutcome {
        report,
        figures: input.figures.len(),
        sweep_cases,
        wall_seconds: input.wall_seconds,
        jobs,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn paper_dir() -> PathBuf {
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/paper")
    }

    #[test]
    fn the_reported_numbers_parse_and_name_existing_sweeps() {
        let dir = paper_dir();
        let r = Reported::load(&dir.join("paper-reported.toml")).unwrap();
        assert_eq!(r.case_study.ovtv, 0.165);
        assert_eq!(r.case_study.ovtv_recomputed, 0.153);
        assert_eq!(r.case_study.rms_weighted["vs"], 0.077);
        assert_eq!(r.case_study.rms_original.len(), 8);
        assert!(dir.join(&r.case_study.scenario).exists());
        let ids: Vec<&str> = r.figure.iter().map(|f| f.id.as_str()).collect();
        assert_eq!(
            ids,
            ["fig11", "fig12", "fig13", "fig14", "fig15", "fig16", "fig17", "fig18"]
        );
        for f in &r.figure {
            let sweep = Sweep::load(&dir.join(&f.sweep)).unwrap();
            assert!(!sweep.cases().unwrap().is_empty(), "{}", f.id);
            for c in &f.compare {
                // Every condition names a column of sweep.csv with a value the sweep has.
                for (k, v) in c.conditions.iter().chain(&c.from).chain(&c.to) {
                    let axis = Axis::from_name(k).unwrap_or_else(|| panic!("{}: {k}", f.id));
                    let has = sweep.cases().unwrap().iter().any(|case| {
                        same_value(&axis.get(&case.scenario).to_string(), &toml_text(v))
                    });
                    assert!(has, "{}: no case has {k} = {v}", f.id);
                }
            }
        }
    }

    #[test]
    fn grading_reads_bounds_and_tolerances() {
        let (rel, v) = grade(&Ours::Number(15.0), 12.5, Relation::Equal, 0.1);
        assert!((rel.unwrap() - 0.2).abs() < 1e-12);
        assert_eq!(v, Verdict::Disagrees);
        assert_eq!(
            grade(&Ours::Number(12.0), 12.5, Relation::Equal, 0.1).1,
            Verdict::Agrees
        );
        assert_eq!(
            grade(&Ours::Number(0.03), 0.05, Relation::Below, 0.1).1,
            Verdict::Agrees
        );
        assert_eq!(
            grade(&Ours::Number(0.4), 0.315, Relation::Above, 0.1).1,
            Verdict::Agrees
        );
        assert_eq!(
            grade(&Ours::NotReachedUpTo(35.0), 35.0, Relation::Above, 0.1).1,
            Verdict::Agrees
        );
        assert_eq!(
            grade(&Ours::NotReachedUpTo(35.0), 25.0, Relation::Equal, 0.1).1,
            Verdict::Disagrees
        );
        assert!(matches!(
            grade(&Ours::NotReachedUpTo(30.0), 32.0, Relation::Equal, 0.1).1,
            Verdict::Undecided(_)
        ));
        assert_eq!(
            grade(&Ours::ReachedAtMin(0.0), 12.5, Relation::Equal, 0.1).1,
            Verdict::Disagrees
        );
        assert_eq!(
            grade(&Ours::Missing("x".into()), 1.0, Relation::Equal, 0.1).1,
            Verdict::NoData
        );
    }

    #[test]
    fn a_band_of_realisations_grades_values_and_bounds() {
        let band = OurBand::of(vec![
            Ours::Number(14.0),
            Ours::Number(12.0),
            Ours::Missing("failed".into()),
            Ours::Number(13.0),
        ])
        .unwrap();
        // Three realisations (the failed one left out): nearest rank gives their range.
        assert_eq!(band.realisations, 3);
        assert_eq!(
            (band.low.clone(), band.high.clone()),
            (Ours::Number(12.0), Ours::Number(14.0))
        );
        let grade = |p: f64, r: Relation| band.grade(p, r).unwrap().0;
        assert_eq!(grade(12.5, Relation::Equal), BandVerdict::Inside);
        assert_eq!(grade(22.0, Relation::Equal), BandVerdict::Above);
        assert_eq!(grade(11.0, Relation::Equal), BandVerdict::Below);
        assert_eq!(
            band.grade(15.0, Relation::Below).unwrap().1,
            "holds across the band"
        );
        assert_eq!(
            band.grade(13.0, Relation::Below).unwrap().1,
            "holds in part of the band"
        );
        assert_eq!(grade(12.0, Relation::Below), BandVerdict::Below);
        assert_eq!(grade(15.0, Relation::Above), BandVerdict::Above);
        // A realisation not reaching the limit up to 35 leaves the band open above.
        let open = OurBand::of(vec![Ours::Number(30.0), Ours::NotReachedUpTo(35.0)]).unwrap();
        assert_eq!(open.high, Ours::NotReachedUpTo(35.0));
        assert_eq!(
            open.grade(40.0, Relation::Equal).unwrap().0,
            BandVerdict::Inside
        );
        assert_eq!(
            open.grade(29.0, Relation::Equal).unwrap().0,
            BandVerdict::Below
        );
        assert_eq!(open.cell(false), "[30.000, > 35] of 2");
        assert!(
            OurBand::of(vec![Ours::Number(1.0)]).is_none(),
            "one realisation has no band"
        );
    }

    #[test]
    fn quick_mode_keeps_two_winds_and_the_end_values() {
        let mut sweep = Sweep::load(&paper_dir().join("fig13-lanes.toml")).unwrap();
        quicken_sweep(&mut sweep);
        assert_eq!(sweep.wind_speeds(), vec![10.0, 30.0]);
        let cases = sweep.cases().unwrap();
        assert_eq!(
            cases.len(),
            2 * 2 * 2,
            "two winds, two vehicles, lanes 1 and 3"
        );
        assert!(cases
            .iter()
            .all(|c| c.scenario.run.duration == QUICK_DURATION && c.assess == [2]));
        assert!(!sweep.critical.refine);
        // Fig. 17 has the cases of Fig. 13: one fingerprint.
        let mut other = Sweep::load(&paper_dir().join("fig17-safety-lanes.toml")).unwrap();
        quicken_sweep(&mut other);
        assert_eq!(fingerprint(&sweep).unwrap(), fingerprint(&other).unwrap());
    }

    const REPORTED: &str = r#"
[case_study]
scenario = "x.toml"
caption = "the case"
source = "Table 4"
ovtv = 0.165
ovtv_source = "text"
ovtv_recomputed = 0.153
ovtv_recomputed_source = "PHYSICS.md"
comfort_level = "not uncomfortable"
tolerance = 0.10
rms_original = { vs = 0.257 }
rms_weighted = { vs = 0.077 }
statements = ["a statement that is not a number"]
rms_cause = "a named inconsistency of the paper."

[[figure]]
id = "figA"
title = "Fig. A: test"
sweep = "a.toml"
indices = ["ovtv"]
caption = "caption A"
statement = "the paper's words"
source = "paper.toml"

[[figure.compare]]
kind = "critical"
index = "ovtv"
where = { "fleet.vehicle" = "light_truck" }
paper = 12.5

[[figure.compare]]
kind = "critical"
index = "ovtv"
where = { "fleet.vehicle" = "sedan_car" }
paper = 22.0

[[figure.compare]]
kind = "value"
index = "ovtv"
wind_speed = 5.0
where = { "fleet.vehicle" = "light_truck" }
paper = 0.2

[[figure.compare]]
kind = "change"
index = "ovtv"
wind_speed = 10.0
from = { "fleet.vehicle" = "light_truck" }
to = { "fleet.vehicle" = "sedan_car" }
paper = -0.5
"#;

    const SWEEP_CSV: &str = "case,phase,wind.mean_speed,fleet.vehicle,fleet.count,fleet.lane,fleet.speed,road.class,waves.enabled,wind.seed,road.seed,waves.seed,assessed_vehicle,ovtv,rsc,ssc,case_wall_s,status
c1,grid,0,light_truck,30,1,25,good,true,1,3,2,15,0.1,5,3,2.0,ok
c2,grid,10,light_truck,30,1,25,good,true,1,3,2,15,0.3,4,2,2.0,ok
c3,grid,0,sedan_car,30,1,25,good,true,1,3,2,15,0.05,9,2,4.0,ok
c4,grid,10,sedan_car,30,1,25,good,true,1,3,2,15,0.12,8,1,4.0,ok
";

    const CRITICAL_CSV: &str = "fleet.vehicle,fleet.count,fleet.lane,fleet.speed,road.class,waves.enabled,assessed_vehicle,seed_combinations,criterion,index,threshold,critical_wind_speed,method,wind_min,wind_max,note
light_truck,30,1,25,good,true,15,1,comfort,ovtv,0.315,12.000,interpolation,0,10,
light_truck,30,1,25,good,true,15,1,roll,rsc,1.2,none below max,grid bound,0,10,
sedan_car,30,1,25,good,true,15,1,comfort,ovtv,0.315,none below max,grid bound,0,10,
";

    #[test]
    fn the_report_sets_our_numbers_beside_the_papers_and_computes_the_differences() {
        let dir = tempfile::tempdir().unwrap();
        let cs = dir.path().join("case-study");
        std::fs::create_dir_all(&cs).unwrap();
        let summary = serde_json::json!({
            "assessment": {
                "vehicle": 15, "ovtv": 0.33, "comfort_level": ["a little uncomfortable"],
                "window_start": 38.0, "window_end": 116.0, "window_complete": true,
                "channels": [{"name": "a_vs", "weighting": "Wk", "rms_original": 0.514, "rms_weighted": 0.08}]
            }
        });
        std::fs::write(cs.join("summary.json"), summary.to_string()).unwrap();
        let fig = dir.path().join("figA");
        std::fs::create_dir_all(&fig).unwrap();
        std::fs::write(fig.join("sweep.csv"), SWEEP_CSV).unwrap();
        std::fs::write(fig.join("critical.csv"), CRITICAL_CSV).unwrap();
        let reported: Reported = toml::from_str(REPORTED).unwrap();
        let input = ReportInput {
            seat_reading: None,
            realisations: None,
            no_bisection: false,
            resumed: false,
            figures: vec![FigureOutcome {
                reported: reported.figure[0].clone(),
                data_dir: fig.clone(),
                run: Some(SweepRun {
                    grid_cases: 4,
                    refine_cases: 2,
                    failed: 0,
                    wall_seconds: 12.0,
                }),
                reused_from: None,
                error: None,
                image: Some("figA.png".into()),
                mean_case_seconds: mean_case_seconds(&fig.join("sweep.csv")),
            }],
            reported,
            quick: false,
            jobs: 2,
            wall_seconds: 20.0,
            case_study: CaseStudyOutcome {
                dir: cs,
                wall_seconds: 3.0,
                simulated_seconds: 119.0,
                error: None,
                figures: vec!["fig09.png".into()],
            },
        };
        let report = build_report(&input);
        let has = |text: &str| assert!(report.contains(text), "missing {text:?} in\n{report}");
        // Table 4: ours beside the paper's, with the relative difference.
        has("| a_vs (Wk) | 0.514 | 0.257 | +100.0 % — **DISAGREES** | 0.080 | 0.077 | +3.9 % — agrees |");
        // OVTV beside 0.165 and 0.153; the comfort level compared as text.
        has("| OVTV (m/s²), as the paper states it | 0.330 | 0.165 | +100.0 % — **DISAGREES** |");
        has("| OVTV (m/s²), recomputed from Table 4 | 0.330 | 0.153 | +115.7 % — **DISAGREES** |");
        has("| comfort level | a little uncomfortable | not uncomfortable | **DISAGREES** |");
        has("Paper (not graded): a statement that is not a number");
        // Critical wind speeds: -4 % agrees; not reached up to 10 vs 22 is undecided.
        has("| 12.5 | 12.000 | -4.0 % — agrees |");
        has("| 22 | > 10 (not reached) | undecided (the grid ends at 10) |");
        // The truck's OVTV at U = 5 is interpolated: 0.2, exactly the paper's.
        has("| 0.2 | 0.200 | +0.0 % — agrees |");
        // Truck -> sedan at U = 10: 0.12 / 0.3 - 1 = -60 % against the paper's -50 %, so
        // (ours - paper) / |paper| = -20 %.
        has("| -50.0 % | -60.0 % | -20.0 % — **DISAGREES** |");
        has("Paper's statement (text): the paper's words");
        has("- Cases: 6 (4 on the grid, 2 bisection runs), 0 failed; 12.0 s wall, 2.00 s wall per case (3.00 s per case on one thread).");
        has("- Graded comparisons: 3 of 8 agree");
        has("case study: Table 4 rms values (see the table)");
        // Every disagreement carries its cause, or says that none is established.
        has("Table 4 rms values (see the table). Cause: a named inconsistency of the paper.");
        has(". Cause: not established yet.");
        has("with a named cause):**");
        has("![figA](figA.png)");
        has("![fig09.png](fig09.png)");
        assert!(!report.contains("Quick mode"));
    }
}
