//! Planning: the sweep file parsed and checked ([`Sweep::parse`]), then expanded into its
//! grid of [`Case`]s ([`Sweep::cases`]). The file format is in the module's docs
//! ([`crate::sweep`]).

use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};
use serde::{Deserialize, Serialize};

use crate::scenario::Scenario;

/// Values a `{ from, to, step }` range may expand to.
const MAX_RANGE_VALUES: usize = 10_000;
/// Cases a grid may have.
const MAX_CASES: usize = 100_000;

/// The sweep file as written.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct SweepFile {
    #[serde(default)]
    name: String,
    base: toml::Value,
    #[serde(default)]
    axes: toml::Table,
    #[serde(default)]
    assess: Option<Vec<usize>>,
    #[serde(default)]
    critical: CriticalSpec,
    #[serde(default)]
    monte_carlo: Option<MonteCarloSpec>,
    #[serde(default)]
    slurm: crate::slurm::SlurmSpec,
}

/// Realisations a Monte Carlo point may have.
const MAX_REALISATIONS: usize = 10_000;

/// Between realisation k and k + 1 a varied seed grows by this much. A stride of 1 would
/// give realisation 2's wind the seed of realisation 1's waves (the base seeds are 1, 2,
/// 3), and two generators started from one seed draw the same phases. A prime stride keeps
/// the sources apart for any base seeds that differ by less than it.
pub const SEED_STRIDE: i32 = 7919;

/// A random source whose seed a Monte Carlo sweep varies.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Deserialize, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum SeedSource {
    Wind,
    Waves,
    Road,
}

impl SeedSource {
    /// The seed axis of the source.
    pub fn axis(self) -> Axis {
        match self {
            SeedSource::Wind => Axis::WindSeed,
            SeedSource::Waves => Axis::WaveSeed,
            SeedSource::Road => Axis::RoadSeed,
        }
    }
}

fn every_source() -> Vec<SeedSource> {
    vec![SeedSource::Wind, SeedSource::Waves, SeedSource::Road]
}

/// `[monte_carlo]`: N realisations of every grid point. Realisation k (1-based) runs with
/// seed `base + (k − 1) · SEED_STRIDE` for each source in `vary`, together, and the
/// base's seed for the others. To vary one source at a time, name only it.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MonteCarloSpec {
    pub realisations: usize,
    #[serde(default = "every_source")]
    pub vary: Vec<SeedSource>,
}

impl MonteCarloSpec {
    /// The seed of `source` in realisation `k` (0-based), given the base scenario's seed.
    pub fn seed(&self, base_seed: i32, k: usize) -> i32 {
        // Checked at parse time for the last realisation.
        base_seed + k as i32 * SEED_STRIDE
    }
}

/// `[critical]`: refinement of the crossings by bisection on the wind speed.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CriticalSpec {
    pub refine: bool,
    /// Width (m/s) of the final bisection bracket.
    pub tolerance: f64,
    /// Simulations per crossing at most (0: as many as the tolerance needs).
    pub max_evaluations: usize,
}

impl Default for CriticalSpec {
    fn default() -> Self {
        CriticalSpec {
            refine: false,
            tolerance: 0.25,
            max_evaluations: 0,
        }
    }
}

/// A parameter a sweep can vary.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Axis {
    WindSpeed,
    Vehicle,
    Count,
    Lane,
    Speed,
    RoadClass,
    Waves,
    WindSeed,
    RoadSeed,
    WaveSeed,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Kind {
    Number,
    Integer,
    Bool,
    Text,
}

impl Axis {
    /// Every axis, in the column order of the CSV files.
    pub const ALL: [Axis; 10] = [
        Axis::WindSpeed,
        Axis::Vehicle,
        Axis::Count,
        Axis::Lane,
        Axis::Speed,
        Axis::RoadClass,
        Axis::Waves,
        Axis::WindSeed,
        Axis::RoadSeed,
        Axis::WaveSeed,
    ];

    pub fn name(self) -> &'static str {
        match self {
            Axis::WindSpeed => "wind.mean_speed",
            Axis::Vehicle => "fleet.vehicle",
            Axis::Count => "fleet.count",
            Axis::Lane => "fleet.lane",
            Axis::Speed => "fleet.speed",
            Axis::RoadClass => "road.class",
            Axis::Waves => "waves.enabled",
            Axis::WindSeed => "wind.seed",
            Axis::RoadSeed => "road.seed",
            Axis::WaveSeed => "waves.seed",
        }
    }

    pub fn from_name(name: &str) -> Option<Axis> {
        Axis::ALL.into_iter().find(|a| a.name() == name)
    }

    /// Seeds are averaged over for the critical wind speeds.
    pub fn is_seed(self) -> bool {
        matches!(self, Axis::WindSeed | Axis::RoadSeed | Axis::WaveSeed)
    }

    /// The axes that key a critical wind speed and a curve of a figure: neither the wind
    /// speed nor a seed.
    pub fn is_condition(self) -> bool {
        self != Axis::WindSpeed && !self.is_seed()
    }

    fn kind(self) -> Kind {
        match self {
            Axis::WindSpeed | Axis::Speed => Kind::Number,
            Axis::Count | Axis::Lane | Axis::WindSeed | Axis::RoadSeed | Axis::WaveSeed => {
                Kind::Integer
            }
            Axis::Waves => Kind::Bool,
            Axis::Vehicle | Axis::RoadClass => Kind::Text,
        }
    }

    pub fn get(self, s: &Scenario) -> Val {
        match self {
            Axis::WindSpeed => Val::Num(s.wind.mean_speed),
            Axis::Vehicle => Val::Text(s.fleet.vehicle.clone()),
            Axis::Count => Val::Int(s.fleet.count as i64),
            Axis::Lane => Val::Int(s.fleet.lane as i64),
            Axis::Speed => Val::Num(s.fleet.speed),
            Axis::RoadClass => Val::Text(s.road.class.clone()),
            Axis::Waves => Val::Bool(s.waves.enabled),
            Axis::WindSeed => Val::Int(s.wind.seed as i64),
            Axis::RoadSeed => Val::Int(s.road.seed as i64),
            Axis::WaveSeed => Val::Int(s.waves.seed as i64),
        }
    }

    /// Sets the value (of this axis' kind, as [`parse_value`] makes it).
    fn set(self, s: &mut Scenario, v: &Val) {
        match (self, v) {
            (Axis::WindSpeed, Val::Num(x)) => s.wind.mean_speed = *x,
            (Axis::Speed, Val::Num(x)) => s.fleet.speed = *x,
            (Axis::Vehicle, Val::Text(t)) => s.fleet.vehicle = t.clone(),
            (Axis::RoadClass, Val::Text(t)) => s.road.class = t.clone(),
            (Axis::Waves, Val::Bool(b)) => s.waves.enabled = *b,
            (Axis::Count, Val::Int(i)) => s.fleet.count = *i as usize,
            (Axis::Lane, Val::Int(i)) => s.fleet.lane = *i as usize,
            (Axis::WindSeed, Val::Int(i)) => s.wind.seed = *i as i32,
            (Axis::RoadSeed, Val::Int(i)) => s.road.seed = *i as i32,
            (Axis::WaveSeed, Val::Int(i)) => s.waves.seed = *i as i32,
            (axis, v) => unreachable!("{v:?} is not a value of {}", axis.name()),
        }
    }
}

/// A value of an axis.
#[derive(Debug, Clone, PartialEq)]
pub enum Val {
    Num(f64),
    Int(i64),
    Bool(bool),
    Text(String),
}

impl std::fmt::Display for Val {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Val::Num(x) => write!(f, "{x}"),
            Val::Int(i) => write!(f, "{i}"),
            Val::Bool(b) => write!(f, "{b}"),
            Val::Text(t) => write!(f, "{t}"),
        }
    }
}

fn parse_value(axis: Axis, v: &toml::Value) -> Result<Val> {
    let name = axis.name();
    Ok(match axis.kind() {
        Kind::Number => match v {
            toml::Value::Float(x) => Val::Num(*x),
            toml::Value::Integer(i) => Val::Num(*i as f64),
            other => bail!("axis {name}: value {other} is not a number"),
        },
        Kind::Integer => match v {
            toml::Value::Integer(i) => {
                if axis.is_seed() {
                    if i32::try_from(*i).is_err() {
                        bail!("axis {name}: value {i} does not fit a 32-bit seed");
                    }
                } else if *i < 1 {
                    bail!("axis {name}: value {i} must be a positive integer");
                }
                Val::Int(*i)
            }
            other => bail!("axis {name}: value {other} is not an integer"),
        },
        Kind::Bool => match v {
            toml::Value::Boolean(b) => Val::Bool(*b),
            other => bail!("axis {name}: value {other} is not true or false"),
        },
        Kind::Text => match v {
            toml::Value::String(t) => Val::Text(t.clone()),
            other => bail!("axis {name}: value {other} is not a string"),
        },
    })
}

/// `{ from, to, step }`: from, from + step, ..., up to `to` inclusive.
fn expand_range(name: &str, t: &toml::Table) -> Result<Vec<toml::Value>> {
    for key in t.keys() {
        if !["from", "to", "step"].contains(&key.as_str()) {
            bail!("axis {name}: unknown key '{key}' in a range (expected from, to, step)");
        }
    }
    let get = |key: &str| -> Result<f64> {
        match t.get(key) {
            Some(toml::Value::Float(x)) => Ok(*x),
            Some(toml::Value::Integer(i)) => Ok(*i as f64),
            Some(other) => bail!("axis {name}: range {key} = {other} is not a number"),
            None => bail!("axis {name}: a range needs from, to and step ({key} is missing)"),
        }
    };
    let (from, to, step) = (get("from")?, get("to")?, get("step")?);
    if !(from.is_finite() && to.is_finite() && step.is_finite() && step > 0.0 && to >= from) {
        bail!("axis {name}: range from = {from}, to = {to}, step = {step} needs step > 0 and to >= from");
    }
    // In f64 before any cast: (to - from) / step can overflow to infinity (never NaN:
    // all three are finite and step > 0).
    let n = ((to - from) / step + 1e-9).floor() + 1.0;
    if n > MAX_RANGE_VALUES as f64 {
        bail!("axis {name}: the range has {n} values");
    }
    let n = n as usize;
    Ok((0..n)
        .map(|k| {
            let x = from + k as f64 * step;
            toml::Value::Float((x * 1e9).round() / 1e9)
        })
        .collect())
}

fn flatten_axes(prefix: &str, t: &toml::Table, out: &mut Vec<(String, toml::Value)>) {
    for (k, v) in t {
        let name = if prefix.is_empty() {
            k.clone()
        } else {
            format!("{prefix}.{k}")
        };
        match v {
            toml::Value::Table(inner) if Axis::from_name(&name).is_none() => {
                flatten_axes(&name, inner, out)
            }
            _ => out.push((name, v.clone())),
        }
    }
}

fn check_monte_carlo(
    mc: &MonteCarloSpec,
    base: &Scenario,
    axes: &[(Axis, Vec<Val>)],
) -> Result<()> {
    if !(1..=MAX_REALISATIONS).contains(&mc.realisations) {
        bail!(
            "monte_carlo.realisations = {}: must be 1 to {MAX_REALISATIONS}",
            mc.realisations
        );
    }
    if mc.vary.is_empty() {
        bail!("monte_carlo.vary = []: name at least one of \"wind\", \"waves\", \"road\"");
    }
    for (i, source) in mc.vary.iter().enumerate() {
        let axis = source.axis();
        if mc.vary[..i].contains(source) {
            bail!("monte_carlo.vary names {} twice", axis.name());
        }
        // An axis of the same seed would be overwritten by the realisation's seed.
        if axes.iter().any(|(a, _)| *a == axis) {
            bail!(
                "monte_carlo.vary varies {0}, and [axes] gives {0} too: drop one of them",
                axis.name()
            );
        }
        let base_seed = match axis.get(base) {
            Val::Int(i) => i,
            _ => unreachable!("seeds are integers"),
        };
        let last = base_seed + (mc.realisations as i64 - 1) * SEED_STRIDE as i64;
        if i32::try_from(last).is_err() {
            bail!(
                "monte_carlo.realisations = {}: realisation {} would need {} = {last}, which \
                 does not fit a 32-bit seed (base {base_seed}, stride {SEED_STRIDE})",
                mc.realisations,
                mc.realisations,
                axis.name()
            );
        }
    }
    Ok(())
}

/// A parsed and checked sweep.
#[derive(Debug, Clone)]
pub struct Sweep {
    pub name: String,
    pub base: Scenario,
    /// The axes given, each with its values (the wind speeds sorted ascending).
    pub axes: Vec<(Axis, Vec<Val>)>,
    pub assess: Option<Vec<usize>>,
    pub critical: CriticalSpec,
    /// Realisations per grid point (`[monte_carlo]`), if any.
    pub monte_carlo: Option<MonteCarloSpec>,
    /// How `vbww sweep --executor slurm` submits it (the `[slurm]` table).
    pub slurm: crate::slurm::SlurmSpec,
}

/// One simulation of the study: what a case list file holds, and what an executor runs
/// into `OUT/cases/<id>/`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Case {
    /// `c001`, `c002`, ... on the grid (plan order), `r<group>-<criterion>-e<n>-s<seeds>`
    /// for the bisection runs ([`super::CriticalSpeeds::refine`]); names its folder.
    pub id: String,
    pub phase: Phase,
    /// Vehicles assessed (1-based, ascending; the last is `scenario.run.assess_vehicle`).
    pub assess: Vec<usize>,
    pub scenario: Scenario,
}

/// Where a case comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Phase {
    /// The cartesian product of the axes ([`Sweep::cases`]).
    Grid,
    /// A bisection run between two grid wind speeds ([`super::CriticalSpeeds::refine`]).
    Refine,
}

impl Phase {
    /// As `sweep.csv` writes it: `grid`, `refine`.
    pub fn name(self) -> &'static str {
        match self {
            Phase::Grid => "grid",
            Phase::Refine => "refine",
        }
    }
}

impl Case {
    /// Simulated time (s) of the case on the prototype bridge ([`Scenario::duration`]).
    pub fn duration(&self) -> f64 {
        self.scenario
            .duration(vbww_layout::BridgeLayout::prototype().deck_length)
    }
}

impl Sweep {
    pub fn load(path: &Path) -> Result<Sweep> {
        let text =
            std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
        let dir = path.parent().unwrap_or(Path::new("."));
        Sweep::parse(&text, dir).with_context(|| format!("in {}", path.display()))
    }

    /// Parses a sweep file's text; a base given as a path is relative to `dir`.
    pub fn parse(text: &str, dir: &Path) -> Result<Sweep> {
        let file: SweepFile = toml::from_str(text).context("parsing the sweep file")?;
        let base = match file.base {
            toml::Value::String(p) => {
                let p = PathBuf::from(p);
                let p = if p.is_absolute() { p } else { dir.join(p) };
                Scenario::load(&p).context("the base scenario")?
            }
            toml::Value::Table(t) => {
                let s: Scenario = toml::Value::Table(t)
                    .try_into()
                    .context("the inline base scenario [base]")?;
                s.validate().context("the inline base scenario [base]")?;
                s
            }
            other => bail!("base = {other}: expected a scenario file path or a [base] table"),
        };
        let mut flat = Vec::new();
        flatten_axes("", &file.axes, &mut flat);
        let mut axes: Vec<(Axis, Vec<Val>)> = Vec::new();
        for (name, raw) in flat {
            let axis = Axis::from_name(&name).with_context(|| {
                format!(
                    "unknown axis '{name}' in [axes]: expected one of {}",
                    Axis::ALL.map(|a| a.name()).join(", ")
                )
            })?;
            // `"wind.mean_speed" = ...` and `wind.mean_speed = ...` are different TOML keys
            // but one axis: two lists of it would make every case twice, the first list
            // silently overridden.
            if axes.iter().any(|(a, _)| *a == axis) {
                bail!("axis {name} is given twice in [axes] (quoted and as a dotted key)");
            }
            let raw_values = match raw {
                toml::Value::Array(a) => a,
                toml::Value::Table(t) => {
                    if axis.kind() != Kind::Number {
                        bail!("axis {name}: a range {{ from, to, step }} needs a numeric axis");
                    }
                    expand_range(&name, &t)?
                }
                scalar => vec![scalar],
            };
            if raw_values.is_empty() {
                bail!("axis {name} is empty: give at least one value");
            }
            let mut values = Vec::new();
            for v in &raw_values {
                let val = parse_value(axis, v)?;
                if values.contains(&val) {
                    bail!("axis {name}: value {val} is given twice");
                }
                // Each value must make a valid scenario on its own.
                let mut s = base.clone();
                axis.set(&mut s, &val);
                if axis == Axis::Count && s.fleet.count == 1 {
                    s.run.assess_vehicle = 1;
                }
                if axis == Axis::Vehicle {
                    vbww_vehicle::FleetSpec::platoon(&s.fleet.vehicle, 1, 1, 100.0, 10.0, 0.0)
                        .with_context(|| format!("axis {name} = {val}"))?;
                }
                if axis != Axis::Count {
                    s.validate()
                        .with_context(|| format!("axis {name} = {val}"))?;
                }
                values.push(val);
            }
            if axis == Axis::WindSpeed {
                values.sort_by(|a, b| match (a, b) {
                    (Val::Num(x), Val::Num(y)) => x.total_cmp(y),
                    _ => std::cmp::Ordering::Equal,
                });
            }
            axes.push((axis, values));
        }
        if let Some(list) = &file.assess {
            if list.is_empty() {
                bail!("assess = []: name at least one vehicle");
            }
            if let Some(v) = list.iter().find(|v| **v == 0) {
                bail!("assess: vehicle {v}: vehicles are numbered from 1");
            }
        }
        let c = &file.critical;
        if !(c.tolerance.is_finite() && c.tolerance > 0.0) {
            bail!("critical.tolerance = {}: must be positive", c.tolerance);
        }
        if let Some(mc) = &file.monte_carlo {
            check_monte_carlo(mc, &base, &axes)?;
        }
        Ok(Sweep {
            name: file.name,
            base,
            axes,
            assess: file.assess,
            critical: file.critical,
            monte_carlo: file.monte_carlo,
            slurm: file.slurm,
        })
    }

    /// Runs every grid point `realisations` times, wind, waves and road seeds varied
    /// together (as `[monte_carlo] realisations = N` does); checked as the file's table is.
    pub fn set_realisations(&mut self, realisations: usize) -> Result<()> {
        let mc = MonteCarloSpec {
            realisations,
            vary: every_source(),
        };
        check_monte_carlo(&mc, &self.base, &self.axes)?;
        self.monte_carlo = Some(mc);
        Ok(())
    }

    /// How outputs and messages name the sweep: its name, or `sweep`.
    pub fn label(&self) -> String {
        if self.name.is_empty() {
            "sweep".to_string()
        } else {
            self.name.clone()
        }
    }

    /// The wind speeds of the grid.
    pub fn wind_speeds(&self) -> Vec<f64> {
        match self.axes.iter().find(|(a, _)| *a == Axis::WindSpeed) {
            Some((_, vals)) => vals
                .iter()
                .map(|v| match v {
                    Val::Num(x) => *x,
                    _ => f64::NAN,
                })
                .collect(),
            None => vec![self.base.wind.mean_speed],
        }
    }

    /// The cases: the cartesian product of the axes, the wind speed varying fastest.
    pub fn cases(&self) -> Result<Vec<Case>> {
        let mut order: Vec<&(Axis, Vec<Val>)> = self.axes.iter().collect();
        order.sort_by_key(|(a, _)| (*a == Axis::WindSpeed, Axis::ALL.iter().position(|x| x == a)));
        // Checked: a product of long axes must be an error, not a wrapped count.
        let realisations = self.monte_carlo.as_ref().map_or(1, |mc| mc.realisations);
        let total = match order
            .iter()
            .try_fold(realisations, |n, (_, v)| n.checked_mul(v.len()))
        {
            Some(total) if total <= MAX_CASES => total,
            Some(total) => bail!("the sweep has {total} cases"),
            None => bail!("the sweep has more than {} cases", usize::MAX),
        };
        let width = total.to_string().len().max(3);
        let mut cases = Vec::with_capacity(total);
        for n in 0..total {
            let mut s = self.base.clone();
            let mut rem = n;
            let mut picked = Vec::new();
            for (axis, vals) in order.iter().rev() {
                let v = &vals[rem % vals.len()];
                rem /= vals.len();
                axis.set(&mut s, v);
                picked.push(format!("{} = {v}", axis.name()));
            }
            picked.reverse();
            // The realisation varies slowest: the first realisation of the whole grid
            // comes first, so a sweep stopped early has whole curves.
            if let Some(mc) = &self.monte_carlo {
                for source in &mc.vary {
                    let axis = source.axis();
                    let Val::Int(base_seed) = axis.get(&self.base) else {
                        unreachable!("seeds are integers")
                    };
                    let seed = mc.seed(base_seed as i32, rem);
                    axis.set(&mut s, &Val::Int(seed.into()));
                    picked.push(format!("{} = {seed}", axis.name()));
                }
            }
            let id = format!("c{:0width$}", n + 1);
            let mut assess = if s.fleet.count == 1 {
                if self.base.fleet.count > 1 {
                    // A single vehicle taken from a traffic base is the base's assessed
                    // vehicle with the others removed: the same start, so it crosses the
                    // bridge at the same time, in the same wind, waves and road, and the
                    // comparison isolates the traffic (paper Fig. 14). Started at the
                    // fleet's head instead it met another stretch of the same wind field:
                    // with one seed that alone moved the truck's OVTV at U = 15 by +34 %.
                    let k = self
                        .assess
                        .as_ref()
                        .and_then(|a| a.iter().max().copied())
                        .unwrap_or(self.base.run.assess_vehicle);
                    s.fleet.lead_distance += (k.max(1) - 1) as f64 * s.fleet.spacing;
                }
                vec![1]
            } else {
                self.assess
                    .clone()
                    .unwrap_or_else(|| vec![self.base.run.assess_vehicle])
            };
            assess.sort_unstable();
            assess.dedup();
            s.run.assess_vehicle = *assess.last().expect("at least one vehicle");
            if !self.name.is_empty() {
                s.name = format!("{} {id}", self.name);
            }
            s.validate()
                .with_context(|| format!("case {id} ({})", picked.join(", ")))?;
            cases.push(Case {
                id,
                phase: Phase::Grid,
                assess,
                scenario: s,
            });
        }
        Ok(cases)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    const BASE: &str = r#"
[base]
[base.fleet]
vehicle = "light_truck"
count = 30
spacing = 30.0
lane = 3
speed = 15.0
"#;

    fn parse(axes: &str) -> Result<Sweep> {
        Sweep::parse(&format!("{BASE}\n[axes]\n{axes}"), Path::new("."))
    }

    #[test]
    fn the_product_varies_wind_fastest_and_assesses_vehicle_1_when_single() {
        let s =
            parse("\"wind.mean_speed\" = [10, 0, 5]\nfleet.count = [1, 30]\nfleet.lane = [1, 2]\n")
                .unwrap();
        assert_eq!(s.wind_speeds(), vec![0.0, 5.0, 10.0]);
        let cases = s.cases().unwrap();
        assert_eq!(cases.len(), 12);
        let u: Vec<f64> = cases.iter().map(|c| c.scenario.wind.mean_speed).collect();
        assert_eq!(&u[..4], &[0.0, 5.0, 10.0, 0.0]);
        assert_eq!(cases[0].scenario.fleet.count, 1);
        assert_eq!(cases[0].assess, vec![1]);
        assert_eq!(cases[11].assess, vec![15]);
        assert_eq!(cases[0].id, "c001");
        // The single vehicle is the traffic's 15th alone: it starts where the 15th does
        // (14 spacings behind the head), so it crosses in the same wind at the same time.
        let (single, traffic) = (&cases[0].scenario.fleet, &cases[11].scenario.fleet);
        assert_eq!(
            single.lead_distance,
            traffic.lead_distance + 14.0 * traffic.spacing
        );
        assert_eq!(
            cases[0].scenario.duration(1172.0),
            cases[11].scenario.duration(1172.0)
        );
    }

    fn parse_with(axes: &str, rest: &str) -> Result<Sweep> {
        Sweep::parse(&format!("{BASE}\n{rest}\n[axes]\n{axes}"), Path::new("."))
    }

    #[test]
    fn monte_carlo_realisations_vary_the_seeds_together_slowest_and_record_them() {
        let s = parse_with(
            "\"wind.mean_speed\" = [0, 10]\n",
            "[monte_carlo]\nrealisations = 4\n",
        )
        .unwrap();
        let cases = s.cases().unwrap();
        assert_eq!(cases.len(), 8);
        let seeds: Vec<(f64, i32, i32, i32)> = cases
            .iter()
            .map(|c| {
                let s = &c.scenario;
                (s.wind.mean_speed, s.wind.seed, s.waves.seed, s.road.seed)
            })
            .collect();
        // Base seeds: wind 1, waves 2, road 3.
        assert_eq!(seeds[0], (0.0, 1, 2, 3));
        assert_eq!(seeds[1], (10.0, 1, 2, 3));
        assert_eq!(seeds[2], (0.0, 1 + 7919, 2 + 7919, 3 + 7919));
        assert_eq!(seeds[7], (10.0, 1 + 3 * 7919, 2 + 3 * 7919, 3 + 3 * 7919));
        let mut distinct: Vec<i32> = seeds.iter().flat_map(|s| [s.1, s.2, s.3]).collect();
        distinct.sort_unstable();
        distinct.dedup();
        assert_eq!(
            distinct.len(),
            12,
            "every source's seed differs in every realisation"
        );
    }

    #[test]
    fn monte_carlo_varies_one_source_alone_when_told() {
        let s = parse_with(
            "\"wind.mean_speed\" = [5]\n",
            "[monte_carlo]\nrealisations = 3\nvary = [\"road\"]\n",
        )
        .unwrap();
        let cases = s.cases().unwrap();
        let road: Vec<i32> = cases.iter().map(|c| c.scenario.road.seed).collect();
        assert_eq!(road, vec![3, 3 + 7919, 3 + 2 * 7919]);
        assert!(cases
            .iter()
            .all(|c| c.scenario.wind.seed == 1 && c.scenario.waves.seed == 2));
    }

    #[test]
    fn bad_monte_carlo_tables_are_named() {
        let err = |rest: &str, axes: &str| format!("{:#}", parse_with(axes, rest).unwrap_err());
        let e = err("[monte_carlo]\nrealisations = 0\n", "");
        assert!(e.contains("monte_carlo.realisations = 0"), "{e}");
        let e = err("[monte_carlo]\nrealisations = 2\nvary = []\n", "");
        assert!(e.contains("monte_carlo.vary = []"), "{e}");
        let e = err("[monte_carlo]\nrealisations = 2\nvary = [\"sun\"]\n", "");
        assert!(e.contains("sun"), "{e}");
        let e = err(
            "[monte_carlo]\nrealisations = 2\n",
            "\"wind.seed\" = [1, 2]\n",
        );
        assert!(e.contains("wind.seed") && e.contains("[axes]"), "{e}");
        let e = err(
            "[monte_carlo]\nrealisations = 2\nvary = [\"wind\", \"wind\"]\n",
            "",
        );
        assert!(e.contains("twice"), "{e}");
        let e = err(
            "[base.wind]\nseed = 2147000000\n[monte_carlo]\nrealisations = 1000\n",
            "",
        );
        assert!(e.contains("does not fit a 32-bit seed"), "{e}");
        let e = err("[monte_carlo]\nrealisation = 2\n", "");
        assert!(e.contains("realisation"), "{e}");
    }

    #[test]
    fn a_range_expands_inclusively() {
        let s = parse("wind.mean_speed = { from = 0, to = 35, step = 5 }\n").unwrap();
        assert_eq!(s.wind_speeds().len(), 8);
        assert_eq!(s.wind_speeds()[7], 35.0);
    }

    #[test]
    fn bad_axes_are_named() {
        let e = format!("{:#}", parse("\"wind.speed\" = [1]\n").unwrap_err());
        assert!(e.contains("unknown axis 'wind.speed'"), "{e}");
        let e = format!("{:#}", parse("\"fleet.lane\" = []\n").unwrap_err());
        assert!(e.contains("axis fleet.lane is empty"), "{e}");
        let e = format!(
            "{:#}",
            parse("\"wind.mean_speed\" = [5, \"fast\"]\n").unwrap_err()
        );
        assert!(
            e.contains("wind.mean_speed") && e.contains("\"fast\""),
            "{e}"
        );
        let e = format!("{:#}", parse("\"fleet.lane\" = [7]\n").unwrap_err());
        assert!(e.contains("fleet.lane = 7"), "{e}");
        let e = format!(
            "{:#}",
            parse("\"fleet.vehicle\" = [\"bus\"]\n").unwrap_err()
        );
        assert!(e.contains("fleet.vehicle = bus"), "{e}");
        let e = format!(
            "{:#}",
            parse("\"fleet.count\" = [10]\n")
                .unwrap()
                .cases()
                .unwrap_err()
        );
        assert!(e.contains("run.assess_vehicle = 15"), "{e}");
    }

    #[test]
    fn an_axis_given_twice_and_a_range_too_long_for_usize_are_errors() {
        let e = format!(
            "{:#}",
            parse("\"wind.mean_speed\" = [1]\nwind.mean_speed = [2]\n").unwrap_err()
        );
        assert!(e.contains("axis wind.mean_speed is given twice"), "{e}");
        // (to - from) / step overflows to infinity: once a wrapped count (an empty axis).
        let e = format!(
            "{:#}",
            parse("wind.mean_speed = { from = -1e308, to = 1e308, step = 1 }\n").unwrap_err()
        );
        assert!(e.contains("the range has inf values"), "{e}");
    }

    #[test]
    fn the_example_sweeps_parse() {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/paper");
        let mut n = 0;
        for entry in std::fs::read_dir(&dir).unwrap() {
            let path = entry.unwrap().path();
            // paper-reported.toml beside them holds the paper's numbers, not a sweep.
            let is_sweep = path.extension().is_some_and(|e| e == "toml")
                && path.file_name().is_some_and(|n| n != "paper-reported.toml");
            if is_sweep {
                let sweep = Sweep::load(&path).unwrap();
                assert!(!sweep.cases().unwrap().is_empty(), "{}", path.display());
                n += 1;
            }
        }
        assert!(n >= 8, "{n} example sweeps");
    }

    /// Sweep-file fragments, valid and hostile, for the property test below; each group is
    /// one key, so that a text holds each at most once, and its fragments of the right TOML
    /// type come first and are picked more often ([`pick`]): else most texts would fail in
    /// the TOML reader and the checks behind it would barely be tried.
    const NAMES: [&str; 3] = ["", "name = \"fig\"\n", "name = 3\n"];
    const ASSESS: [&str; 7] = [
        "",
        "assess = [2]\n",
        "assess = [2, 1, 2]\n",
        "assess = []\n",
        "assess = [0]\n",
        "assess = [99]\n",
        "assess = [-1]\n",
    ];
    const BASES: [&str; 10] = [
        "[base.fleet]\nvehicle = \"light_truck\"\ncount = 30\nspacing = 30.0\nlane = 3\nspeed = 15.0\n",
        "[base.fleet]\nvehicle = \"sedan_car\"\ncount = 1\nspacing = 30.0\nlane = 1\nspeed = 25.0\n[base.run]\nassess_vehicle = 1\nduration = 3.0\n",
        "[base.fleet]\nvehicle = \"light_truck\"\ncount = 10\nspacing = 30.0\nlane = 2\nspeed = 15.0\n[base.run]\nassess_vehicle = 2\n",
        "base = \"../paper-case-study.toml\"\n",
        "[base.fleet]\nvehicle = \"light_truck\"\ncount = 30\nspacing = 30.0\nlane = 9\nspeed = 15.0\n",
        "[base.fleet]\nvehicle = \"light_truck\"\ncount = 30\nspacing = 30.0\nlane = 3\nspeed = 15.0\ncolour = 1\n",
        "base = \"missing.toml\"\n",
        "base = \"fig12-truck-speed.toml\"\n",
        "base = 3\n",
        "",
    ];
    /// Axis keys, each with a value that suits it; the known axes first.
    const AXIS_KEYS: [(&str, &str); 18] = [
        ("\"wind.mean_speed\"", "{ from = 0, to = 35, step = 5 }"),
        ("wind.mean_speed", "[10, 0, 5]"),
        ("\"fleet.vehicle\"", "[\"light_truck\", \"sedan_car\"]"),
        ("fleet.count", "[1, 30]"),
        ("\"fleet.count\"", "[1]"),
        ("\"fleet.lane\"", "[1, 2, 3, 4, 5, 6]"),
        ("fleet.speed", "[15.0, 20.0, 25.0]"),
        ("\"road.class\"", "[\"good\", \"very_poor\"]"),
        ("waves.enabled", "[true, false]"),
        ("\"wind.seed\"", "[2147483647, -2147483648]"),
        ("road.seed", "[1, 2]"),
        ("waves.seed", "7"),
        ("wind.seed", "[3]"),
        ("\"wind.speed\"", "[10]"),
        ("wind", "[10]"),
        ("fleet", "{ count = [1] }"),
        ("\"\"", "[1]"),
        ("x.y.z", "[1]"),
    ];
    /// The known axes of [`AXIS_KEYS`].
    const KNOWN_AXIS_KEYS: usize = 13;
    const AXIS_VALUES: [&str; 41] = [
        "[0, 10, 20]",
        "[10, 0, 5]",
        "{ from = 0, to = 35, step = 5 }",
        "{ from = 0, to = 1e308, step = 1e-300 }",
        "{ from = -1e308, to = 1e308, step = 1 }",
        "{ from = 5, to = 0, step = 1 }",
        "{ from = 0, to = 1, step = 0 }",
        "{ from = 0, to = nan, step = 1 }",
        "{ from = 0, to = 1, step = 1, x = 2 }",
        "{ to = 1, step = 1 }",
        "{ from = \"a\", to = 1, step = 1 }",
        "{ from = 0, to = 35, step = 0.001 }",
        "{}",
        "[]",
        "[1, 1]",
        "[1, 2]",
        "[1, 30]",
        "[0]",
        "[-1]",
        "[4294967296]",
        "[2147483647, -2147483648]",
        "[true, false]",
        "[true]",
        "[\"light_truck\", \"sedan_car\"]",
        "[\"bus\"]",
        "[\"good\", \"very_poor\"]",
        "[\"x\"]",
        "[nan]",
        "[inf]",
        "[-inf]",
        "[1e308]",
        "[1.5]",
        "[15.0, 20.0, 25.0]",
        "[1, 2, 3, 4, 5, 6]",
        "25.0",
        "3",
        "true",
        "\"good\"",
        "[[1]]",
        "[{ a = 1 }]",
        "[1, \"a\"]",
    ];
    const CRITICAL: [&str; 8] = [
        "",
        "[critical]\nrefine = true\ntolerance = 0.25\n",
        "[critical]\ntolerance = 0\n",
        "[critical]\ntolerance = nan\n",
        "[critical]\ntolerance = -1\n",
        "[critical]\nmax_evaluations = -1\n",
        "[critical]\nrefine = 1\n",
        "[critical]\nfoo = 1\n",
    ];

    const MONTE_CARLO: [&str; 9] = [
        "",
        "[monte_carlo]\nrealisations = 3\n",
        "[monte_carlo]\nrealisations = 2\nvary = [\"road\"]\n",
        "[monte_carlo]\nrealisations = 0\n",
        "[monte_carlo]\nrealisations = -1\n",
        "[monte_carlo]\nrealisations = 300000\n",
        "[monte_carlo]\nrealisations = 2\nvary = []\n",
        "[monte_carlo]\nrealisations = 2\nvary = [\"wind\", \"wind\"]\n",
        "[monte_carlo]\nvary = [\"sun\"]\n",
    ];

    /// Mostly one of the first `usual` of `all` fragments, sometimes any.
    fn pick(usual: usize, all: usize) -> impl Strategy<Value = usize> {
        prop_oneof![4 => 0..usual, 1 => 0..all]
    }
    /// Bytes inserted anywhere, to break the structure too.
    const PIECES: [&str; 14] = [
        "\"", "[", "]", "=", "\n", "{", "}", ",", "nan", "-", "1e308", ".", " ", "#",
    ];

    /// What a parsed sweep promises, checked on a parse that succeeded.
    fn check_sweep(sweep: &Sweep) -> std::result::Result<(), TestCaseError> {
        prop_assert!(sweep.base.validate().is_ok());
        for (i, (axis, values)) in sweep.axes.iter().enumerate() {
            prop_assert!(!values.is_empty(), "{:?} is empty", axis);
            prop_assert!(
                sweep.axes[..i].iter().all(|(a, _)| a != axis),
                "{:?} twice",
                axis
            );
            for (k, v) in values.iter().enumerate() {
                prop_assert!(!values[..k].contains(v), "{} twice in {:?}", v, axis);
                let mut s = sweep.base.clone();
                axis.set(&mut s, v);
                prop_assert_eq!(&axis.get(&s), v);
            }
        }
        let winds = sweep.wind_speeds();
        prop_assert!(!winds.is_empty());
        prop_assert!(winds.windows(2).all(|w| w[0] < w[1]), "{:?}", winds);
        prop_assert!(
            winds.iter().all(|u| u.is_finite() && *u >= 0.0),
            "{:?}",
            winds
        );
        prop_assert!(sweep.critical.tolerance.is_finite() && sweep.critical.tolerance > 0.0);
        if let Some(assess) = &sweep.assess {
            prop_assert!(!assess.is_empty() && !assess.contains(&0));
        }
        Ok(())
    }

    /// What a grid promises, checked when [`Sweep::cases`] succeeded.
    fn check_cases(sweep: &Sweep, cases: &[Case]) -> std::result::Result<(), TestCaseError> {
        let product: usize = sweep.axes.iter().map(|(_, v)| v.len()).product();
        let realisations = sweep.monte_carlo.as_ref().map_or(1, |mc| mc.realisations);
        prop_assert_eq!(cases.len(), product * realisations);
        // Every realisation of a grid point differs in each varied seed.
        if let Some(mc) = &sweep.monte_carlo {
            for source in &mc.vary {
                let seeds: std::collections::BTreeSet<String> = cases
                    .iter()
                    .map(|c| source.axis().get(&c.scenario).to_string())
                    .collect();
                prop_assert_eq!(seeds.len(), realisations, "{:?}", source);
            }
        }
        for (n, case) in cases.iter().enumerate() {
            prop_assert!(case.id.starts_with('c'));
            prop_assert!(
                cases[..n].iter().all(|c| c.id != case.id),
                "{} twice",
                case.id
            );
            prop_assert_eq!(case.phase, Phase::Grid);
            let s = &case.scenario;
            prop_assert!(s.validate().is_ok(), "{}", case.id);
            prop_assert!(!case.assess.is_empty());
            prop_assert!(case.assess.windows(2).all(|w| w[0] < w[1]));
            prop_assert_eq!(case.assess.last().copied(), Some(s.run.assess_vehicle));
            prop_assert!(case.assess.iter().all(|v| (1..=s.fleet.count).contains(v)));
            for (axis, values) in &sweep.axes {
                prop_assert!(values.contains(&axis.get(s)), "{}: {:?}", case.id, axis);
            }
        }
        // A case list written to a file reads back as the same cases.
        if let Some(case) = cases.first() {
            let text = toml::to_string(case).expect("a case serialises");
            let back: Case = toml::from_str(&text).expect("and reads back");
            prop_assert_eq!(&back, case);
        }
        Ok(())
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(10_000))]

        /// Issue 12: any sweep text gives a clean error or a sweep whose promises hold (and
        /// its grid a clean error or cases that hold theirs), never a panic.
        #[test]
        fn any_sweep_text_is_a_clean_error_or_a_checked_sweep(
            name in pick(2, NAMES.len()),
            assess in pick(3, ASSESS.len()),
            base in pick(4, BASES.len()),
            keys in prop_oneof![
                4 => proptest::sample::subsequence((0..KNOWN_AXIS_KEYS).collect::<Vec<_>>(), 0..5),
                1 => proptest::sample::subsequence((0..AXIS_KEYS.len()).collect::<Vec<_>>(), 0..5),
            ],
            // Per key: its own value (None), or any of AXIS_VALUES.
            values in proptest::collection::vec(
                proptest::option::weighted(0.25, 0..AXIS_VALUES.len()),
                5,
            ),
            critical in pick(2, CRITICAL.len()),
            monte_carlo in pick(3, MONTE_CARLO.len()),
            edits in proptest::option::weighted(
                0.25,
                proptest::collection::vec((any::<usize>(), 0..PIECES.len()), 1..4),
            ),
        ) {
            let mut text = format!("{}{}{}[axes]\n", NAMES[name], ASSESS[assess], BASES[base]);
            for (&k, v) in keys.iter().zip(&values) {
                let (key, own) = AXIS_KEYS[k];
                let value = v.map_or(own, |v| AXIS_VALUES[v]);
                text.push_str(&format!("{key} = {value}\n"));
            }
            text.push_str(CRITICAL[critical]);
            text.push_str(MONTE_CARLO[monte_carlo]);
            let mut bytes = text.into_bytes();
            for (at, piece) in edits.unwrap_or_default() {
                let at = at % (bytes.len() + 1);
                bytes.splice(at..at, PIECES[piece].bytes());
            }
            let text = String::from_utf8(bytes).expect("ASCII pieces");
            let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/paper");
            match Sweep::parse(&text, &dir) {
                Err(e) => {
                    let message = format!("{e:#}");
                    prop_assert!(!message.is_empty());
                }
                Ok(sweep) => {
                    check_sweep(&sweep)?;
                    let realisations = sweep.monte_carlo.as_ref().map_or(1, |mc| mc.realisations);
                    let product = sweep
                        .axes
                        .iter()
                        .try_fold(realisations, |n, (_, v)| n.checked_mul(v.len()));
                    match product {
                        // Large grids: only that the limit holds (building them is slow).
                        Some(n) if n > 5_000 => {
                            if n > MAX_CASES {
                                prop_assert!(sweep.cases().is_err());
                            }
                        }
                        None => prop_assert!(sweep.cases().is_err()),
                        Some(_) => {
                            if let Ok(cases) = sweep.cases() {
                                check_cases(&sweep, &cases)?;
                            }
                        }
                    }
                }
            }
        }
    }
}
