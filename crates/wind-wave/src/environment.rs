//! The time-stepping environment unit: wind and wave fields generated at construction, loads
//! on the deck, towers and piles and the wind at the vehicles evaluated per step.
//!
//! Time convention (INTERFACE.md): `step(t_end, inputs, outputs)` receives the structural
//! motion at the END of the step, t_end = t + h, and returns the loads at t_end. The fields
//! are interpolated linearly in time between their samples, so any (varying) step is
//! accepted. Self-excited lag states are advanced from t to t_end by integrating their ODE
//! exactly for a deck rate varying linearly between the rates of the previous call (kept in
//! the state) and the inputs; see [`crate::aero::SelfExcitedModel`].

use crate::aero::{
    DeckSection, DerivativeSource, RationalFit, SelfExcitedModel, TowerSection, MAX_LAGS,
};
use crate::error::{check_len, invalid, non_negative, positive, Error};
use crate::mean_wind::{MeanWind, Roughness};
use crate::waves::{PileGroupGeometry, SeaSampling, WaveField, WaveParams};
use crate::wind_field::{DeckCoherence, FrequencyGrid, WindField, WindFieldSpec, WindPoint};
use vbww_layout::BridgeLayout;

/// The largest mean wind speed at deck level accepted (m/s). The strongest sustained winds
/// recorded are below 100 m/s; far beyond it the spectra and coherences overflow (issue 12:
/// U = 1e300 gave a non-finite cross-spectral matrix).
pub const MAX_MEAN_WIND_SPEED: f64 = 100.0;

/// The longest horizon the fields are generated for (s): one hour of storm, the longest
/// stationary record design codes average wind over. The wind field repeats after
/// 2/Δf = 1000 s anyway (default Δf); the memory is [`Environment::field_bytes_for`] (about
/// 0.57 MB per simulated second for the prototype, 2.1 GB at the limit).
pub const MAX_HORIZON_S: f64 = 3600.0;

/// The most vehicles whose wind the environment reports: the fleet unit's limit
/// (`vbww_vehicle::fleet::MAX_VEHICLES`; this crate does not depend on that one). Each
/// takes three outputs and one input, a few hundred bytes.
pub const MAX_VEHICLE_COUNT: usize = 10_000;

/// What a caller may add to [`MAX_HORIZON_S`] for samples past its stop time (s); the FMU
/// adds two field samples.
pub const HORIZON_MARGIN_S: f64 = 1.0;

/// A byte count for messages: "5.38 GB".
pub fn format_bytes(bytes: f64) -> String {
    let units = ["B", "kB", "MB", "GB", "TB", "PB", "EB"];
    let mut value = bytes;
    let mut unit = 0;
    while value >= 1000.0 && unit + 1 < units.len() {
        value /= 1000.0;
        unit += 1;
    }
    if unit + 1 == units.len() && value >= 1000.0 {
        return format!("{bytes:.3e} B");
    }
    format!("{value:.3} {}", units[unit])
}

/// Where the deck's flutter derivatives come from.
#[derive(Debug, Clone, PartialEq, Default, serde::Serialize, serde::Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum FlutterInput {
    /// Theodorsen flat plate (+ quasi-steady lateral/drag terms).
    #[default]
    FlatPlate,
    /// A CSV table as text (see [`DerivativeSource::from_csv_str`]).
    CsvTable { text: String },
}

/// On/off switches (INTERFACE.md environment parameters).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default)]
pub struct Switches {
    /// Static + buffeting (+ self-excited) wind loads on deck and towers.
    pub wind_on_bridge: bool,
    /// Wind speeds reported to the vehicles (off: zeros).
    pub wind_on_vehicles: bool,
    /// Wave (Morison) loads on the piles (off: zeros; η is still reported).
    pub waves: bool,
    /// Self-excited deck forces (needs `wind_on_bridge`).
    pub self_excited: bool,
}

impl Default for Switches {
    fn default() -> Self {
        Switches {
            wind_on_bridge: true,
            wind_on_vehicles: true,
            waves: true,
            self_excited: true,
        }
    }
}

/// All parameters of the environment. Defaults = the paper's case (U = 10 m/s at deck level).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default)]
pub struct EnvironmentParams {
    /// Mean wind speed U at deck level (m/s) (INTERFACE.md `U`).
    pub mean_wind_speed: f64,
    /// Sea roughness: fixed z0 (default 0.01 m, Fig. 8) or Charnock α0.
    pub roughness: Roughness,
    /// Air density (kg/m³).
    pub air_density: f64,
    /// Davenport coherence decay λ (paper 10).
    pub coherence_decay: f64,
    /// Wind cut-off frequency (Hz) (paper 2).
    pub wind_cutoff_hz: f64,
    /// Frequency interval Δf (Hz) of wind and waves (paper 0.002).
    pub frequency_step_hz: f64,
    pub deck_coherence: DeckCoherence,
    pub wind_seed: u64,
    pub wave_seed: u64,
    pub deck: DeckSection,
    pub tower: TowerSection,
    pub flutter: FlutterInput,
    /// Lag terms of the rational-function approximation (1 or 2).
    pub rfa_lags: usize,
    pub waves: WaveParams,
    pub switches: Switches,
    /// Number of vehicles whose wind is reported.
    pub vehicle_count: usize,
}

impl Default for EnvironmentParams {
    fn default() -> Self {
        EnvironmentParams {
            mean_wind_speed: 10.0,
            roughness: Roughness::default(),
            air_density: 1.225,
            coherence_decay: 10.0,
            wind_cutoff_hz: 2.0,
            frequency_step_hz: 0.002,
            deck_coherence: DeckCoherence::default(),
            wind_seed: 1,
            wave_seed: 2,
            deck: DeckSection::default(),
            tower: TowerSection::default(),
            flutter: FlutterInput::default(),
            rfa_lags: 2,
            waves: WaveParams::default(),
            switches: Switches::default(),
            vehicle_count: 30,
        }
    }
}

impl EnvironmentParams {
    /// Parses parameters from TOML text (missing keys take the defaults).
    pub fn from_toml_str(text: &str) -> Result<Self, Error> {
        toml::from_str(text).map_err(|e| invalid("params (TOML)", "text", &e.to_string()))
    }

    pub fn validate(&self) -> Result<(), Error> {
        non_negative("mean_wind_speed", self.mean_wind_speed)?;
        if self.mean_wind_speed > MAX_MEAN_WIND_SPEED {
            return Err(invalid(
                "mean_wind_speed",
                crate::error::number(self.mean_wind_speed),
                &format!(
                    "allowed 0 to {MAX_MEAN_WIND_SPEED} m/s at deck level (beyond any recorded \
                     sustained wind; the load models are linearised about the mean)"
                ),
            ));
        }
        positive("air_density", self.air_density)?;
        positive("coherence_decay", self.coherence_decay)?;
        if let Roughness::Fixed { z0 } = self.roughness {
            positive("z0", z0)?;
        }
        if let Roughness::Charnock { alpha0 } = self.roughness {
            positive("charnock_alpha0", alpha0)?;
        }
        self.deck.validate()?;
        self.tower.validate()?;
        self.waves.validate()?;
        if !(1..=2).contains(&self.rfa_lags) {
            return Err(invalid("rfa_lags", self.rfa_lags, "must be 1 or 2"));
        }
        if self.vehicle_count > MAX_VEHICLE_COUNT {
            return Err(invalid(
                "vehicle_count",
                self.vehicle_count,
                &format!("allowed 0 to {MAX_VEHICLE_COUNT} (the fleet unit's limit)"),
            ));
        }
        Ok(())
    }
}

/// Inputs at the end of the step (INTERFACE.md "environment"), global frame.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct EnvironmentInputs {
    /// Deck motion at the deck load points: lateral v (+y, m), vertical w (+z, m), rotation
    /// rx (rad, right-handed about +x) and their rates.
    pub deck_v: Vec<f64>,
    pub deck_w: Vec<f64>,
    pub deck_rx: Vec<f64>,
    pub deck_v_dot: Vec<f64>,
    pub deck_w_dot: Vec<f64>,
    pub deck_rx_dot: Vec<f64>,
    /// Pile velocity (m/s) and acceleration (m/s²) along +y at the pile load points
    /// (layout order: foundation-major, levels from z = 0 down).
    pub pile_v_dot: Vec<f64>,
    pub pile_v_ddot: Vec<f64>,
    /// Tower velocity (m/s) along +y at the tower load points (layout order), for the
    /// relative wind of the tower drag (aerodynamic damping).
    pub tower_v_dot: Vec<f64>,
    /// Vehicle reference positions x (m).
    pub vehicle_x: Vec<f64>,
}

impl EnvironmentInputs {
    /// The input of largest magnitude, by its INTERFACE.md name (1-based indices).
    pub fn largest(&self) -> (String, f64) {
        let groups: [(&str, &str, &[f64]); 10] = [
            ("deck", "v", &self.deck_v),
            ("deck", "w", &self.deck_w),
            ("deck", "rx", &self.deck_rx),
            ("deck", "vdot", &self.deck_v_dot),
            ("deck", "wdot", &self.deck_w_dot),
            ("deck", "rxdot", &self.deck_rx_dot),
            ("pile", "vdot", &self.pile_v_dot),
            ("pile", "vddot", &self.pile_v_ddot),
            ("tower", "vdot", &self.tower_v_dot),
            ("vehicle", "x", &self.vehicle_x),
        ];
        let mut best = (String::from("(no inputs)"), 0.0f64);
        for (point, field, values) in groups {
            for (j, &v) in values.iter().enumerate() {
                // A NaN input is the largest of all: it is the one to name.
                if v.is_nan() || v.abs() > best.1.abs() {
                    best = (format!("{point}[{}].{field}", j + 1), v);
                }
            }
        }
        best
    }
}

/// Outputs at the end of the step, global frame, forces ON THE BRIDGE.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct EnvironmentOutputs {
    /// `deck[j].Fy` (N, drag, +y), `.Fz` (N, lift, +z), `.Mx` (N·m, about +x).
    pub deck_fy: Vec<f64>,
    pub deck_fz: Vec<f64>,
    pub deck_mx: Vec<f64>,
    /// `tower[j].Fy` (N).
    pub tower_fy: Vec<f64>,
    /// `pile[j].Fy` (N), whole group at that level.
    pub pile_fy: Vec<f64>,
    /// `vehicle[i].windU` (m/s, mean + u) and `.windW` (m/s).
    pub vehicle_wind_u: Vec<f64>,
    pub vehicle_wind_w: Vec<f64>,
    /// `foundation[f].eta` (m).
    pub foundation_eta: Vec<f64>,
    /// `midspan.windU`, `midspan.windW` (m/s).
    pub midspan_wind_u: f64,
    pub midspan_wind_w: f64,
}

impl EnvironmentOutputs {
    /// The first output that is not finite, by its INTERFACE.md name (1-based indices).
    pub fn first_non_finite(&self) -> Option<(String, f64)> {
        let groups: [(&str, &str, &[f64]); 8] = [
            ("deck", "Fy", &self.deck_fy),
            ("deck", "Fz", &self.deck_fz),
            ("deck", "Mx", &self.deck_mx),
            ("tower", "Fy", &self.tower_fy),
            ("pile", "Fy", &self.pile_fy),
            ("vehicle", "windU", &self.vehicle_wind_u),
            ("vehicle", "windW", &self.vehicle_wind_w),
            ("foundation", "eta", &self.foundation_eta),
        ];
        for (point, field, values) in groups {
            if let Some(j) = values.iter().position(|v| !v.is_finite()) {
                return Some((format!("{point}[{}].{field}", j + 1), values[j]));
            }
        }
        [
            ("midspan.windU", self.midspan_wind_u),
            ("midspan.windW", self.midspan_wind_w),
        ]
        .into_iter()
        .find(|(_, v)| !v.is_finite())
        .map(|(name, v)| (name.to_string(), v))
    }
}

/// The environment unit's physics.
pub struct Environment {
    params: EnvironmentParams,
    wind: MeanWind,
    deck_mean: f64,
    deck_x0: f64,
    deck_spacing: f64,
    deck_tributary: Vec<f64>,
    tower_mean: Vec<f64>,
    /// ½ρ C_Dt W per unit height × tributary height, per tower point.
    tower_factor: Vec<f64>,
    midspan_x: f64,
    horizon: f64,
    wind_field: Option<std::sync::Arc<WindField>>,
    wave_field: Option<std::sync::Arc<WaveField>>,
    pile_levels: usize,
    foundations: usize,
    self_excited: Option<SelfExcitedModel>,
    /// Flat state: [time, deck sections × section state].
    state: Vec<f64>,
    section_state_len: usize,
}

/// The pile group's geometry at the layout's pile load levels (the wave field is sampled
/// there).
fn pile_group_geometry(
    params: &EnvironmentParams,
    layout: &BridgeLayout,
) -> Result<PileGroupGeometry, Error> {
    let levels: Vec<f64> = layout
        .pile_load_points()
        .iter()
        .take(layout.pile_levels)
        .map(|p| p.z)
        .collect();
    PileGroupGeometry::new(
        levels,
        layout.water_depth,
        layout.pile_diameter,
        &layout.piles,
        &params.waves,
    )
}

impl Environment {
    /// Builds the unit for `layout`, generating the fields for [0, horizon] sampled every
    /// `dt` (s) (paper 0.01 s; steps may differ, the fields are interpolated).
    pub fn new(
        params: &EnvironmentParams,
        layout: &BridgeLayout,
        horizon: f64,
        dt: f64,
    ) -> Result<Self, Error> {
        params.validate()?;
        layout
            .validate()
            .map_err(|e| invalid("layout", "BridgeLayout", &e.to_string()))?;
        positive("horizon", horizon)?;
        positive("dt", dt)?;
        positive("water_depth", layout.water_depth)?;
        // Checked before anything is allocated: the tables hold every sample of the horizon
        // (issue 12: stopTime 1e7 aborted allocating 1.7 TB, 1e300 overflowed the count).
        if horizon > MAX_HORIZON_S + HORIZON_MARGIN_S {
            let bytes = Environment::field_bytes_for(params, layout, horizon, dt)?;
            let at_limit = Environment::field_bytes_for(params, layout, MAX_HORIZON_S, dt)?;
            return Err(invalid(
                "horizon",
                crate::error::number(horizon),
                &format!(
                    "allowed up to {MAX_HORIZON_S} s: the wind and wave fields of this horizon \
                     would take {} of memory ({} at the limit)",
                    format_bytes(bytes),
                    format_bytes(at_limit)
                ),
            ));
        }
        let samples = (horizon / dt).ceil() as usize + 1;
        let wind_grid = FrequencyGrid::new(params.wind_cutoff_hz, params.frequency_step_hz, dt)?;
        let deck_points = layout.deck_load_points();
        let towers = layout.tower_load_points();
        let wind = MeanWind::from_speed_at(
            params.mean_wind_speed,
            layout.deck_elevation,
            params.roughness,
        )?;
        let deck_mean = wind.speed_at(layout.deck_elevation);
        let wind_field = if params.mean_wind_speed > 0.0 {
            let spec = WindFieldSpec {
                grid: wind_grid,
                decay: params.coherence_decay,
                deck_scheme: params.deck_coherence,
                seed: params.wind_seed,
            };
            let d: Vec<WindPoint> = deck_points
                .iter()
                .map(|p| WindPoint { x: p.x, z: p.z })
                .collect();
            let t: Vec<WindPoint> = towers
                .iter()
                .map(|p| WindPoint { x: p.x, z: p.z })
                .collect();
            Some(WindField::generate_memoised(&spec, &wind, &d, &t, samples)?)
        } else {
            None
        };
        let u10 = wind.u10();
        let foundations = if layout.piles.is_empty() {
            0
        } else {
            layout.tower_x.len()
        };
        let pile_levels = if foundations > 0 {
            layout.pile_levels
        } else {
            0
        };
        let wave_field = if foundations > 0 && (u10 > 0.0 || params.waves.regular_wave.is_some()) {
            let geometry = pile_group_geometry(params, layout)?;
            Some(WaveField::generate_memoised(
                &params.waves,
                u10,
                geometry,
                foundations,
                SeaSampling {
                    dt,
                    samples,
                    frequency_step_hz: params.frequency_step_hz,
                },
                params.wave_seed,
            )?)
        } else {
            None
        };
        let tower_mean: Vec<f64> = towers.iter().map(|p| wind.speed_at(p.z)).collect();
        let tower_factor: Vec<f64> = towers
            .iter()
            .map(|p| {
                let half = 0.5 * p.tributary_height;
                let width =
                    params.tower.mean_leg_width(p.z - half, p.z + half) * params.tower.legs as f64;
                0.5 * params.air_density * params.tower.drag * width * p.tributary_height
            })
            .collect();
        let self_excited = if deck_mean > 0.0 {
            let source = match &params.flutter {
                FlutterInput::FlatPlate => DerivativeSource::FlatPlate,
                FlutterInput::CsvTable { text } => DerivativeSource::from_csv_str(text)?,
            };
            let fit = RationalFit::fit_memoised(&source, &params.deck, params.rfa_lags)?;
            Some(SelfExcitedModel::new(
                fit,
                &params.deck,
                params.air_density,
                deck_mean,
            ))
        } else {
            None
        };
        let section_state_len = self_excited.as_ref().map_or(0, |m| m.state_len());
        let state = vec![0.0; 1 + deck_points.len() * section_state_len];
        let midspan_x = if layout.tower_x.len() >= 2 {
            0.5 * (layout.tower_x[0] + layout.tower_x[1])
        } else {
            0.5 * layout.deck_length
        };
        Ok(Environment {
            params: params.clone(),
            wind,
            deck_mean,
            deck_x0: deck_points[0].x,
            deck_spacing: layout.deck_spacing(),
            deck_tributary: deck_points.iter().map(|p| p.tributary_length).collect(),
            tower_mean,
            tower_factor,
            midspan_x,
            horizon,
            wind_field,
            wave_field,
            pile_levels,
            foundations,
            self_excited,
            state,
            section_state_len,
        })
    }

    pub fn params(&self) -> &EnvironmentParams {
        &self.params
    }
    pub fn mean_wind(&self) -> &MeanWind {
        &self.wind
    }
    pub fn deck_mean_speed(&self) -> f64 {
        self.deck_mean
    }
    pub fn wind_field(&self) -> Option<&WindField> {
        self.wind_field.as_deref()
    }
    pub fn wave_field(&self) -> Option<&WaveField> {
        self.wave_field.as_deref()
    }
    pub fn self_excited_model(&self) -> Option<&SelfExcitedModel> {
        self.self_excited.as_ref()
    }
    /// The switches (may be changed between steps).
    pub fn switches_mut(&mut self) -> &mut Switches {
        &mut self.params.switches
    }
    /// Time of the last step's end (s).
    pub fn time(&self) -> f64 {
        self.state[0]
    }
    pub fn horizon(&self) -> f64 {
        self.horizon
    }
    /// Bytes the wind and wave sample tables of [`Environment::new`] take for `horizon` (s)
    /// sampled every `dt` (s), computed without allocating them (in f64, so any horizon
    /// gives a number). The tables dominate the unit's memory.
    pub fn field_bytes_for(
        params: &EnvironmentParams,
        layout: &BridgeLayout,
        horizon: f64,
        dt: f64,
    ) -> Result<f64, Error> {
        positive("dt", dt)?;
        let samples = (horizon / dt).ceil() + 1.0;
        let mut columns = 0usize;
        if params.mean_wind_speed > 0.0 {
            columns += 2 * (layout.deck_load_points().len() + layout.tower_load_points().len());
        }
        let sea = params.mean_wind_speed > 0.0 || params.waves.regular_wave.is_some();
        if sea && !layout.piles.is_empty() && layout.pile_levels >= 2 {
            let geometry = pile_group_geometry(params, layout)?;
            let width =
                1 + geometry.levels.len() + geometry.rows_y.len() * geometry.quadrature_len();
            columns += layout.tower_x.len() * (width + width % 2);
        }
        Ok(samples * columns as f64 * std::mem::size_of::<f64>() as f64)
    }

    /// Bytes of the stored wind and wave samples.
    pub fn field_bytes(&self) -> usize {
        self.wind_field.as_ref().map_or(0, |w| w.table().bytes())
            + self.wave_field.as_ref().map_or(0, |w| w.bytes())
    }

    pub fn deck_count(&self) -> usize {
        self.deck_tributary.len()
    }
    pub fn tower_count(&self) -> usize {
        self.tower_mean.len()
    }
    pub fn pile_point_count(&self) -> usize {
        self.pile_levels * self.foundations
    }

    /// Zeroed inputs of the right sizes.
    pub fn inputs(&self) -> EnvironmentInputs {
        let nd = self.deck_count();
        let np = self.pile_point_count();
        EnvironmentInputs {
            deck_v: vec![0.0; nd],
            deck_w: vec![0.0; nd],
            deck_rx: vec![0.0; nd],
            deck_v_dot: vec![0.0; nd],
            deck_w_dot: vec![0.0; nd],
            deck_rx_dot: vec![0.0; nd],
            pile_v_dot: vec![0.0; np],
            pile_v_ddot: vec![0.0; np],
            tower_v_dot: vec![0.0; self.tower_count()],
            vehicle_x: vec![0.0; self.params.vehicle_count],
        }
    }

    /// Zeroed outputs of the right sizes.
    pub fn outputs(&self) -> EnvironmentOutputs {
        let nd = self.deck_count();
        let nv = self.params.vehicle_count;
        EnvironmentOutputs {
            deck_fy: vec![0.0; nd],
            deck_fz: vec![0.0; nd],
            deck_mx: vec![0.0; nd],
            tower_fy: vec![0.0; self.tower_count()],
            pile_fy: vec![0.0; self.pile_point_count()],
            vehicle_wind_u: vec![0.0; nv],
            vehicle_wind_w: vec![0.0; nv],
            foundation_eta: vec![0.0; self.foundations],
            midspan_wind_u: 0.0,
            midspan_wind_w: 0.0,
        }
    }

    fn check_sizes(&self, i: &EnvironmentInputs, o: &EnvironmentOutputs) -> Result<(), Error> {
        let nd = self.deck_count();
        for (n, v) in [
            ("deck_v", &i.deck_v),
            ("deck_w", &i.deck_w),
            ("deck_rx", &i.deck_rx),
            ("deck_v_dot", &i.deck_v_dot),
            ("deck_w_dot", &i.deck_w_dot),
            ("deck_rx_dot", &i.deck_rx_dot),
        ] {
            check_len(n, v.len(), nd)?;
        }
        check_len("pile_v_dot", i.pile_v_dot.len(), self.pile_point_count())?;
        check_len("pile_v_ddot", i.pile_v_ddot.len(), self.pile_point_count())?;
        check_len("tower_v_dot", i.tower_v_dot.len(), self.tower_count())?;
        check_len("vehicle_x", i.vehicle_x.len(), self.params.vehicle_count)?;
        for (n, v) in [
            ("deck_fy", &o.deck_fy),
            ("deck_fz", &o.deck_fz),
            ("deck_mx", &o.deck_mx),
        ] {
            check_len(n, v.len(), nd)?;
        }
        check_len("tower_fy", o.tower_fy.len(), self.tower_count())?;
        check_len("pile_fy", o.pile_fy.len(), self.pile_point_count())?;
        check_len(
            "vehicle_wind_u",
            o.vehicle_wind_u.len(),
            self.params.vehicle_count,
        )?;
        check_len(
            "vehicle_wind_w",
            o.vehicle_wind_w.len(),
            self.params.vehicle_count,
        )?;
        check_len("foundation_eta", o.foundation_eta.len(), self.foundations)?;
        Ok(())
    }

    /// Turbulence (u, w) at deck position x (linear between deck points; clamped at the ends)
    /// at a time location of the wind table.
    fn deck_wind_at(&self, field: &WindField, loc: (usize, f64), x: f64) -> (f64, f64) {
        let n = field.deck_count();
        let tab = field.table();
        let r = ((x - self.deck_x0) / self.deck_spacing).clamp(0.0, (n - 1) as f64);
        let j = (r.floor() as usize).min(n.saturating_sub(2));
        let s = if n > 1 { r - j as f64 } else { 0.0 };
        let j1 = (j + 1).min(n - 1);
        let u = (1.0 - s) * tab.at(loc, field.deck_u_column(j))
            + s * tab.at(loc, field.deck_u_column(j1));
        let w = (1.0 - s) * tab.at(loc, field.deck_w_column(j))
            + s * tab.at(loc, field.deck_w_column(j1));
        (u, w)
    }

    /// Total along-wind speed (mean + u) and vertical wind w at deck position `x` at time `t`
    /// (the wind a vehicle at x feels; zero if there is no wind).
    pub fn wind_at_deck(&self, x: f64, t: f64) -> (f64, f64) {
        match &self.wind_field {
            Some(f) => {
                let (u, w) = self.deck_wind_at(f, f.table().locate(t), x);
                (self.deck_mean + u, w)
            }
            None => (0.0, 0.0),
        }
    }

    /// Advances to `t_end` with the inputs at `t_end` and writes the outputs at `t_end`.
    /// `t_end` must not be before the current time nor beyond the horizon. No allocation.
    pub fn step(
        &mut self,
        t_end: f64,
        inputs: &EnvironmentInputs,
        outputs: &mut EnvironmentOutputs,
    ) -> Result<(), Error> {
        self.check_sizes(inputs, outputs)?;
        let t0 = self.state[0];
        if !t_end.is_finite() || t_end < t0 - 1e-12 {
            return Err(invalid(
                "t_end",
                t_end,
                &format!("must not be before the current time {t0}"),
            ));
        }
        if t_end > self.horizon * (1.0 + 1e-12) + 1e-9 {
            return Err(invalid(
                "t_end",
                t_end,
                &format!("beyond the generated horizon {} s", self.horizon),
            ));
        }
        let h = (t_end - t0).max(0.0);
        let sw = self.params.switches;
        // Deck.
        let nd = self.deck_count();
        let wind_loc = self.wind_field.as_ref().map(|f| f.table().locate(t_end));
        let coef = self
            .self_excited
            .as_ref()
            .map(|m| m.step_coefficients(h))
            .unwrap_or([[0.0; 3]; MAX_LAGS]);
        for j in 0..nd {
            let mut f = [0.0; 3];
            if let (true, Some(field), Some(loc)) = (sw.wind_on_bridge, &self.wind_field, wind_loc)
            {
                let tab = field.table();
                let u = tab.at(loc, field.deck_u_column(j));
                let w = tab.at(loc, field.deck_w_column(j));
                f = self.params.deck.static_buffeting(
                    self.params.air_density,
                    self.deck_mean,
                    u,
                    w,
                );
            }
            if let (true, true, Some(model)) =
                (sw.wind_on_bridge, sw.self_excited, &self.self_excited)
            {
                // Scanlan motions: p = v, h (down) = −w, α (nose-up) = −rx.
                let q = [inputs.deck_v[j], -inputs.deck_w[j], -inputs.deck_rx[j]];
                let qd = [
                    inputs.deck_v_dot[j],
                    -inputs.deck_w_dot[j],
                    -inputs.deck_rx_dot[j],
                ];
                let len = self.section_state_len;
                let st = &mut self.state[1 + j * len..1 + (j + 1) * len];
                let [d, l_down, m_up] = model.advance(st, &coef, h, q, qd);
                f[0] += d;
                f[1] -= l_down;
                f[2] -= m_up;
            }
            let trib = self.deck_tributary[j];
            outputs.deck_fy[j] = f[0] * trib;
            outputs.deck_fz[j] = f[1] * trib;
            outputs.deck_mx[j] = f[2] * trib;
        }
        // Towers: quasi-steady drag on the relative wind, linearised as the deck buffeting is,
        // ½ρ C_Dt W h (U² + 2U (u − ẏ)) = ½ρ C_Dt W h U² (1 + 2(u − ẏ)/U): the −2U ẏ part is
        // the tower's aerodynamic damping (written without dividing by U so U = 0 is fine).
        for (j, out) in outputs.tower_fy.iter_mut().enumerate() {
            *out = 0.0;
            if let (true, Some(field), Some(loc)) = (sw.wind_on_bridge, &self.wind_field, wind_loc)
            {
                let u = field.table().at(loc, field.tower_u_column(j));
                let mean = self.tower_mean[j];
                let relative = u - inputs.tower_v_dot[j];
                *out = self.tower_factor[j] * mean * (mean + 2.0 * relative);
            }
        }
        // Vehicles and mid-span.
        match (&self.wind_field, wind_loc) {
            (Some(field), Some(loc)) => {
                for (i, &x) in inputs.vehicle_x.iter().enumerate() {
                    if sw.wind_on_vehicles {
                        let (u, w) = self.deck_wind_at(field, loc, x);
                        outputs.vehicle_wind_u[i] = self.deck_mean + u;
                        outputs.vehicle_wind_w[i] = w;
                    } else {
                        outputs.vehicle_wind_u[i] = 0.0;
                        outputs.vehicle_wind_w[i] = 0.0;
                    }
                }
                let (u, w) = self.deck_wind_at(field, loc, self.midspan_x);
                outputs.midspan_wind_u = self.deck_mean + u;
                outputs.midspan_wind_w = w;
            }
            _ => {
                outputs.vehicle_wind_u.iter_mut().for_each(|v| *v = 0.0);
                outputs.vehicle_wind_w.iter_mut().for_each(|v| *v = 0.0);
                outputs.midspan_wind_u = 0.0;
                outputs.midspan_wind_w = 0.0;
            }
        }
        // Piles.
        let nl = self.pile_levels;
        for f in 0..self.foundations {
            let range = f * nl..(f + 1) * nl;
            match &self.wave_field {
                Some(waves) => {
                    outputs.foundation_eta[f] = waves.eta(f, t_end);
                    if sw.waves {
                        waves.pile_loads(
                            f,
                            t_end,
                            &inputs.pile_v_dot[range.clone()],
                            &inputs.pile_v_ddot[range.clone()],
                            &mut outputs.pile_fy[range],
                        );
                    } else {
                        outputs.pile_fy[range].iter_mut().for_each(|v| *v = 0.0);
                    }
                }
                None => {
                    outputs.foundation_eta[f] = 0.0;
                    outputs.pile_fy[range].iter_mut().for_each(|v| *v = 0.0);
                }
            }
        }
        if let Some((output, value)) = outputs.first_non_finite() {
            let (largest_input, largest_value) = inputs.largest();
            return Err(Error::NonFiniteOutput {
                output,
                value,
                largest_input,
                largest_value,
            });
        }
        self.state[0] = t_end;
        Ok(())
    }

    /// Length of the flat state: time + per deck point (3 motions × lags + 3 last rates).
    pub fn state_len(&self) -> usize {
        self.state.len()
    }

    /// Copies the state into `out`, which should have length [`Self::state_len`] (a buffer of
    /// another length receives the common prefix only). Layout: `[time, then per deck point
    /// j: ψ[motion p, h, α][lag], last rates (ṗ/B, ḣ/B, α̇)]`.
    pub fn write_state(&self, out: &mut [f64]) {
        let n = out.len().min(self.state.len());
        out[..n].copy_from_slice(&self.state[..n]);
    }

    /// Restores a state written by [`Self::write_state`] of an environment built from the same
    /// parameters (the fields are rebuilt from parameters + seed, they are not state).
    pub fn read_state(&mut self, input: &[f64]) -> Result<(), Error> {
        check_len("state", input.len(), self.state.len())?;
        if let Some((i, v)) = input.iter().enumerate().find(|(_, v)| !v.is_finite()) {
            return Err(invalid(&format!("state[{i}]"), v, "must be finite"));
        }
        if input[0] < 0.0 || input[0] > self.horizon * (1.0 + 1e-12) + 1e-9 {
            return Err(invalid("state[0] (time)", input[0], "outside [0, horizon]"));
        }
        self.state.copy_from_slice(input);
        Ok(())
    }
}
