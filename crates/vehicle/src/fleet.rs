//! The fleet stepper the fleet FMU wraps (INTERFACE.md "fleet", "Time convention").
//!
//! Each vehicle drives at constant speed along its lane (lanes 1-3 towards +x, 4-6 towards
//! -x), starting on the approach `start_distance` before the bridge entry (x = 0 for lanes
//! 1-3, x = deck length for lanes 4-6). The local frame of a vehicle is x forward, y to the
//! driver's left, z up; for lanes 1-3 it coincides with the global axes, for lanes 4-6
//! local x = -global x and local y = -global y (z shared). All transformations are in
//! [`Fleet::step`]: deck motion in, forces and positions out.
//!
//! Time: inputs to `step(h, ..)` are the values at t + h; the values of the previous step's
//! inputs are the start values. Within a step each vehicle takes `n` implicit Newmark
//! sub-steps, `n = clamp(ceil(h f_max N_p), 1, max_substeps)` with `f_max` its highest
//! natural frequency and `N_p = steps_per_period` (default 12: the average-acceleration
//! period error of the stiffest mode is then at most 2.3 %, PHYSICS.md 2.1). Deck motion
//! and wind are interpolated linearly between start and end values inside the step; the
//! road profile is evaluated at each sub-step's wheel positions.

use serde::{Deserialize, Serialize};
use vbww_layout::BridgeLayout;

use crate::aero::VehicleAero;
use crate::driver::{DriverSpec, SteeringMode};
use crate::error::{invalid, Error};
use crate::model::{
    body, ComfortAccelerations, StepExcitation, VehicleModel, VehicleResponse, WHEELS,
};
use crate::road::{generate_lane_tracks, RoadSpec, RoadTrack};
use crate::spatial::SpatialVehicle;
use crate::spec::{ModelKind, VehicleSpec};
use crate::vertical::VerticalFullCar;

/// One vehicle of the fleet description.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VehicleEntry {
    /// Name of a [`VehicleSpec`] in [`FleetSpec::vehicle_types`].
    pub vehicle_type: String,
    /// Model override; `None` uses the vehicle file's `model`.
    #[serde(default)]
    pub model: Option<ModelKind>,
    /// Lane 1..=6 (INTERFACE.md "Lanes").
    pub lane: usize,
    /// Speed V (m/s), constant, >= 0.
    pub speed: f64,
    /// Distance of the CG before the bridge entry at t = 0 (m); negative = already on the deck.
    pub start_distance: f64,
}

/// Wind on vehicles.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct VehicleWindSpec {
    pub enabled: bool,
    /// Use the relative wind `windU - Y'_body` (aerodynamic damping), PHYSICS.md 2.3.
    pub subtract_body_lateral_velocity: bool,
    /// Add `windW^2` to `U_r^2` (the yaw angle uses the horizontal components only).
    pub include_vertical_wind: bool,
}

impl Default for VehicleWindSpec {
    fn default() -> Self {
        VehicleWindSpec {
            enabled: true,
            subtract_body_lateral_velocity: true,
            include_vertical_wind: true,
        }
    }
}

/// Sub-stepping rule (module docs).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct IntegrationSpec {
    pub steps_per_period: f64,
    pub max_substeps: usize,
}

impl Default for IntegrationSpec {
    fn default() -> Self {
        IntegrationSpec {
            steps_per_period: 12.0,
            max_substeps: 64,
        }
    }
}

/// Everything that defines a fleet.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FleetSpec {
    /// Vehicle types by name; default: the light truck and the sedan of Table 3.
    #[serde(default = "default_vehicle_types")]
    pub vehicle_types: Vec<VehicleSpec>,
    pub vehicles: Vec<VehicleEntry>,
    #[serde(default)]
    pub road: RoadSpec,
    #[serde(default)]
    pub driver: DriverSpec,
    #[serde(default)]
    pub wind: VehicleWindSpec,
    #[serde(default)]
    pub integration: IntegrationSpec,
}

fn default_vehicle_types() -> Vec<VehicleSpec> {
    vec![VehicleSpec::light_truck(), VehicleSpec::sedan_car()]
}

/// Default distance of a platoon's lead vehicle before the bridge (m): it starts on smooth
/// road (ramp 20 m + rough approach 100 m of the default road are ahead of it).
pub const DEFAULT_LEAD_START_DISTANCE: f64 = 150.0;

impl FleetSpec {
    /// `count` vehicles of one type in one lane, `spacing` apart (CG to CG), all at `speed`,
    /// the lead one `lead_start_distance` before the bridge.
    pub fn platoon(
        vehicle_type: &str,
        lane: usize,
        count: usize,
        spacing: f64,
        speed: f64,
        lead_start_distance: f64,
    ) -> Result<Self, Error> {
        if count == 0 {
            return Err(invalid(
                "fleet",
                "count",
                count,
                "need at least one vehicle",
            ));
        }
        let types = default_vehicle_types();
        let length = types
            .iter()
            .find(|t| t.name == vehicle_type)
            .map(|t| t.wheelbase())
            .ok_or_else(|| {
                invalid(
                    "fleet",
                    "vehicle_type",
                    vehicle_type,
                    "unknown vehicle type",
                )
            })?;
        if !(spacing.is_finite() && spacing >= length) {
            return Err(invalid(
                "fleet",
                "spacing",
                spacing,
                &format!("must be at least the vehicle length {length} m"),
            ));
        }
        let vehicles = (0..count)
            .map(|j| VehicleEntry {
                vehicle_type: vehicle_type.to_string(),
                model: None,
                lane,
                speed,
                start_distance: lead_start_distance + j as f64 * spacing,
            })
            .collect();
        let spec = FleetSpec {
            vehicle_types: types,
            vehicles,
            road: RoadSpec::default(),
            driver: DriverSpec::default(),
            wind: VehicleWindSpec::default(),
            integration: IntegrationSpec::default(),
        };
        Ok(spec)
    }

    /// Parses a fleet description (TOML; `vehicle_types` default to the shipped truck and
    /// sedan, `road`, `driver`, `wind`, `integration` to their defaults). Validation against a
    /// layout happens in [`Fleet::new`].
    pub fn from_toml_str(text: &str) -> Result<Self, Error> {
        toml::from_str(text).map_err(|e| Error::Parse {
            message: format!("fleet description: {e}"),
        })
    }

    /// The paper's case study: 30 light trucks, 30 m apart, lane 3, 15 m/s, good road.
    pub fn paper_case_study() -> Self {
        Self::platoon(
            "light_truck",
            3,
            30,
            30.0,
            15.0,
            DEFAULT_LEAD_START_DISTANCE,
        )
        .expect("the case study is valid")
    }

    fn vehicle_type(&self, name: &str) -> Option<&VehicleSpec> {
        self.vehicle_types.iter().find(|t| t.name == name)
    }

    /// Checks the description against the layout; errors name the value.
    pub fn validate(&self, layout: &BridgeLayout) -> Result<(), Error> {
        if self.vehicles.is_empty() {
            return Err(invalid("fleet", "vehicles", 0, "need at least one vehicle"));
        }
        for t in &self.vehicle_types {
            t.validate()?;
        }
        self.road.validate()?;
        self.driver.validate()?;
        let i = &self.integration;
        if !(i.steps_per_period.is_finite() && i.steps_per_period > 0.0) {
            return Err(invalid(
                "integration",
                "steps_per_period",
                i.steps_per_period,
                "must be finite and positive",
            ));
        }
        if i.max_substeps == 0 {
            return Err(invalid(
                "integration",
                "max_substeps",
                0,
                "must be at least 1",
            ));
        }
        for (n, v) in self.vehicles.iter().enumerate() {
            let ctx = format!("vehicle[{}]", n + 1);
            let t = self.vehicle_type(&v.vehicle_type).ok_or_else(|| {
                invalid(
                    &ctx,
                    "vehicle_type",
                    &v.vehicle_type,
                    "unknown vehicle type",
                )
            })?;
            if v.lane == 0 || v.lane > layout.lane_y.len() {
                return Err(invalid(
                    &ctx,
                    "lane",
                    v.lane,
                    &format!("must be 1..={}", layout.lane_y.len()),
                ));
            }
            if !(v.speed.is_finite() && v.speed >= 0.0) {
                return Err(invalid(
                    &ctx,
                    "speed",
                    v.speed,
                    "must be finite and non-negative",
                ));
            }
            if !v.start_distance.is_finite() {
                return Err(invalid(
                    &ctx,
                    "start_distance",
                    v.start_distance,
                    "must be finite",
                ));
            }
            // Two vehicles of one lane closer than a vehicle length overlap.
            for (m, other) in self.vehicles.iter().enumerate().skip(n + 1) {
                if other.lane == v.lane {
                    let gap = (other.start_distance - v.start_distance).abs();
                    let len = t.wheelbase().max(
                        self.vehicle_type(&other.vehicle_type)
                            .map_or(0.0, |o| o.wheelbase()),
                    );
                    if gap < len {
                        return Err(invalid(
                            &ctx,
                            "spacing",
                            gap,
                            &format!(
                                "vehicle[{}] in lane {} is closer than the vehicle length {len} m",
                                m + 1,
                                v.lane
                            ),
                        ));
                    }
                }
            }
        }
        Ok(())
    }
}

/// Deck motion at one contact (global y and z), at the end of the step.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct ContactInput {
    pub v: f64,
    pub w: f64,
    pub vdot: f64,
    pub wdot: f64,
}

/// Wind at one vehicle, at the end of the step.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct VehicleWindInput {
    /// Total along-wind speed (global +y), mean + turbulence (m/s).
    pub wind_u: f64,
    /// Vertical wind (m/s).
    pub wind_w: f64,
}

/// Inputs of one step; `contacts.len() == 4 * vehicles.len()`, contact `4 i + w` is wheel `w`
/// (FL, FR, RL, RR) of vehicle `i` (0-based here, 1-based in FMI names).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct FleetInputs {
    pub contacts: Vec<ContactInput>,
    pub vehicles: Vec<VehicleWindInput>,
}

/// One contact's outputs (global frame; forces ON the bridge).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct ContactOutput {
    pub x: f64,
    pub y: f64,
    pub fy: f64,
    pub fz: f64,
    pub on_deck: bool,
    pub lifted: bool,
    /// Lift-off events (contact -> air transitions) since the start.
    pub liftoff_count: u64,
}

/// One vehicle's outputs.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct VehicleOutput {
    /// CG position (global).
    pub x: f64,
    pub y: f64,
    pub speed: f64,
    pub on_deck: bool,
    /// Eq. (19) accelerations (vehicle axes).
    pub comfort: ComfortAccelerations,
    /// Body centroid accelerations `[vertical, lateral, roll, pitch, yaw]`, vehicle axes
    /// (lateral positive to the driver's left).
    pub body_acceleration: [f64; 5],
    /// Sum of the four wheels' lift-off events.
    pub liftoff_count: u64,
}

#[derive(Debug, Clone, Default, PartialEq)]
pub struct FleetOutputs {
    pub contacts: Vec<ContactOutput>,
    pub vehicles: Vec<VehicleOutput>,
}

#[derive(Debug)]
struct FleetVehicle {
    model: Box<dyn VehicleModel>,
    aero: VehicleAero,
    lane: usize,
    lane_y: f64,
    /// +1 lanes 1-3, -1 lanes 4-6.
    direction: f64,
    speed: f64,
    /// Lane coordinate of the CG at t = 0.
    start_s: f64,
    wheels: [[f64; 2]; WHEELS],
    front_axle_x: f64,
    // State.
    y_delta: f64,
    previous_contacts: [ContactInput; WHEELS],
    excitation: StepExcitation,
    response: VehicleResponse,
}

/// Per-lane data: tracks and where the bridge starts in the lane coordinate.
#[derive(Debug)]
struct Lane {
    tracks: [RoadTrack; 2],
    /// Lane coordinate s of the bridge entry.
    entry_s: f64,
}

/// The fleet: N vehicles, their roads and drivers.
#[derive(Debug)]
pub struct Fleet {
    vehicles: Vec<FleetVehicle>,
    lanes: Vec<Lane>,
    deck_length: f64,
    driver: DriverSpec,
    wind: VehicleWindSpec,
    integration: IntegrationSpec,
    time: f64,
}

/// Values per vehicle in the flat state besides the model's own: y_delta, previous contacts
/// (16), excitation (16 ground + 6 loads + 4 wheel forces). (The wind needs no start-of-step
/// value: the wind loads are sampled once per step, at its end.)
const VEHICLE_EXTRA_STATE: usize = 1 + 4 * WHEELS + 4 * WHEELS + 6 + WHEELS;

impl Fleet {
    /// Builds the fleet: validates the description, generates the lanes' road tracks from
    /// `seed`, puts every vehicle at rest in static equilibrium at its start position.
    pub fn new(spec: &FleetSpec, layout: &BridgeLayout, seed: u64) -> Result<Self, Error> {
        layout
            .validate()
            .map_err(|e| invalid("layout", "layout", e, "invalid bridge layout"))?;
        spec.validate(layout)?;
        let deck_length = layout.deck_length;
        // Lanes: entry at the farthest start + rear overhang + 5 m; smooth before the ramp.
        let mut lanes = Vec::with_capacity(layout.lane_y.len());
        for lane in 1..=layout.lane_y.len() {
            let members: Vec<&VehicleEntry> =
                spec.vehicles.iter().filter(|v| v.lane == lane).collect();
            if members.is_empty() {
                lanes.push(Lane {
                    tracks: [RoadTrack::smooth(), RoadTrack::smooth()],
                    entry_s: 0.0,
                });
                continue;
            }
            let reach = members
                .iter()
                .map(|v| {
                    v.start_distance
                        - spec
                            .vehicle_type(&v.vehicle_type)
                            .map_or(0.0, |t| t.rear_axle_x())
                })
                .fold(0.0_f64, f64::max);
            let entry_s = reach + 5.0;
            let smooth =
                (entry_s - spec.road.ramp_length - spec.road.rough_approach_length).max(0.0);
            let length = entry_s + deck_length + spec.road.exit_length;
            let tracks = generate_lane_tracks(&spec.road, length, smooth, seed, lane as u64)?;
            lanes.push(Lane { tracks, entry_s });
        }
        let mut vehicles = Vec::with_capacity(spec.vehicles.len());
        for entry in &spec.vehicles {
            let t = spec.vehicle_type(&entry.vehicle_type).expect("validated");
            let model: Box<dyn VehicleModel> = match entry.model.unwrap_or(t.model) {
                ModelKind::Spatial13Dof => Box::new(SpatialVehicle::new(t)?),
                ModelKind::Vertical7Dof => Box::new(VerticalFullCar::new(t)?),
            };
            let direction = if entry.lane <= 3 { 1.0 } else { -1.0 };
            let wheels = model.wheel_positions();
            let mut vehicle = FleetVehicle {
                aero: VehicleAero::new(&t.aero, t.body.frontal_area_m2, t.body.cg_height_m),
                lane: entry.lane,
                lane_y: layout.lane_y[entry.lane - 1],
                direction,
                speed: entry.speed,
                start_s: lanes[entry.lane - 1].entry_s - entry.start_distance,
                wheels,
                front_axle_x: t.front_axle_x(),
                model,
                y_delta: 0.0,
                previous_contacts: [ContactInput::default(); WHEELS],
                excitation: StepExcitation::default(),
                response: VehicleResponse::default(),
            };
            // Static equilibrium on the road under the wheels at t = 0.
            let lane = &lanes[entry.lane - 1];
            for w in 0..WHEELS {
                let (r, _) = lane.tracks[w % 2].at(vehicle.start_s + wheels[w][0]);
                vehicle.excitation.ground[w].z = r;
            }
            let excitation = vehicle.excitation;
            vehicle.model.set_static_equilibrium(&excitation);
            vehicle
                .model
                .response(&vehicle.excitation, &mut vehicle.response);
            vehicles.push(vehicle);
        }
        Ok(Fleet {
            vehicles,
            lanes,
            deck_length,
            driver: spec.driver.clone(),
            wind: spec.wind.clone(),
            integration: spec.integration.clone(),
            time: 0.0,
        })
    }

    pub fn vehicle_count(&self) -> usize {
        self.vehicles.len()
    }

    pub fn contact_count(&self) -> usize {
        WHEELS * self.vehicles.len()
    }

    pub fn time(&self) -> f64 {
        self.time
    }

    /// Correctly sized, zeroed inputs.
    pub fn new_inputs(&self) -> FleetInputs {
        FleetInputs {
            contacts: vec![ContactInput::default(); self.contact_count()],
            vehicles: vec![VehicleWindInput::default(); self.vehicle_count()],
        }
    }

    /// Correctly sized outputs holding the current state's values.
    pub fn new_outputs(&self) -> FleetOutputs {
        let mut out = FleetOutputs {
            contacts: vec![ContactOutput::default(); self.contact_count()],
            vehicles: vec![VehicleOutput::default(); self.vehicle_count()],
        };
        self.write_outputs(&mut out).expect("sized here");
        out
    }

    /// The model of vehicle `i` (0-based).
    pub fn model(&self, i: usize) -> &dyn VehicleModel {
        self.vehicles[i].model.as_ref()
    }

    /// Sub-steps vehicle `i` takes in a step of length `h` (module docs).
    pub fn substeps(&self, i: usize, h: f64) -> usize {
        let f = self.vehicles[i].model.highest_frequency_hz();
        ((h * f * self.integration.steps_per_period).ceil() as usize)
            .clamp(1, self.integration.max_substeps)
    }

    /// The road track (0 = driver's left, 1 = right) of a lane (1-based).
    pub fn road_track(&self, lane: usize, side: usize) -> &RoadTrack {
        &self.lanes[lane - 1].tracks[side]
    }

    fn global_x(&self, v: &FleetVehicle, s: f64) -> f64 {
        let along = s - self.lanes[v.lane - 1].entry_s;
        if v.direction > 0.0 {
            along
        } else {
            self.deck_length - along
        }
    }

    /// Advances every vehicle from t to t + h with the inputs at t + h (INTERFACE.md time
    /// convention) and writes the outputs at t + h. Allocation-free.
    pub fn step(
        &mut self,
        h: f64,
        inputs: &FleetInputs,
        outputs: &mut FleetOutputs,
    ) -> Result<(), Error> {
        if !(h.is_finite() && h > 0.0) {
            return Err(invalid("fleet step", "h", h, "must be finite and positive"));
        }
        self.check_sizes(inputs, outputs)?;
        // One pass that vectorises: if every input is finite, so is their sum unless it
        // overflows (a NaN or infinity propagates). Only then are the inputs searched for the
        // value to name (and a finite overflowing set passes, as with a per-value check).
        let sum: f64 = inputs
            .contacts
            .iter()
            .map(|c| (c.v + c.w) + (c.vdot + c.wdot))
            .sum::<f64>()
            + inputs
                .vehicles
                .iter()
                .map(|v| v.wind_u + v.wind_w)
                .sum::<f64>();
        if !sum.is_finite() {
            if let Some(e) = Self::first_bad_input(inputs) {
                return Err(e);
            }
        }
        for i in 0..self.vehicles.len() {
            let n = self.substeps(i, h);
            let contacts: &[ContactInput; WHEELS] = inputs.contacts[WHEELS * i..WHEELS * (i + 1)]
                .try_into()
                .expect("sized");
            self.step_vehicle(i, h, n, contacts, &inputs.vehicles[i])?;
        }
        self.time += h;
        self.write_outputs(outputs)
    }

    fn step_vehicle(
        &mut self,
        i: usize,
        h: f64,
        substeps: usize,
        end: &[ContactInput; WHEELS],
        end_wind: &VehicleWindInput,
    ) -> Result<(), Error> {
        let hs = h / substeps as f64;
        let driver = &self.driver;
        let wind = &self.wind;
        let time = self.time;
        let lane = &self.lanes[self.vehicles[i].lane - 1];
        let v = &mut self.vehicles[i];
        let dir = v.direction;
        let speed = v.speed;
        // Quasi-static wind loads (paper eq. 12), sampled once per communication step like the
        // bridge's wind loads: wind at the end of the step, body velocity at its start
        // (explicit). The sub-steps are there for the stiff tyre modes; the wind field (2 Hz
        // cut-off) varies over 50 steps per period, so per-sub-step sampling bought nothing but
        // an atan2, a sincos and six table look-ups per sub-step.
        v.excitation.body_loads = if wind.enabled {
            let body_lateral_global = dir * v.response.body_velocity[body::LATERAL];
            let relative = if wind.subtract_body_lateral_velocity {
                end_wind.wind_u - body_lateral_global
            } else {
                end_wind.wind_u
            };
            v.aero
                .loads(
                    speed,
                    relative,
                    end_wind.wind_w,
                    wind.include_vertical_wind,
                    dir,
                )
                .0
        } else {
            Default::default()
        };
        // What the driver reads at the start of each sub-step; `v.response` holds the state at
        // the start of the communication step, the model's driver state after each sub-step.
        let [mut body_y, mut body_y_rate, mut yaw_rate] = [
            v.response.body_displacement[body::LATERAL],
            v.response.body_velocity[body::LATERAL],
            v.response.body_velocity[body::YAW],
        ];
        for j in 1..=substeps {
            let tau_start = (j - 1) as f64 / substeps as f64;
            let tau = j as f64 / substeps as f64;
            let lerp = |a: f64, b: f64, t: f64| a + t * (b - a);
            // Driver: deviation of the body from the deck at the start of the sub-step.
            let mut deck_y = 0.0;
            let mut deck_y_rate = 0.0;
            for w in 0..WHEELS {
                deck_y += dir * lerp(v.previous_contacts[w].v, end[w].v, tau_start);
                deck_y_rate += dir * lerp(v.previous_contacts[w].vdot, end[w].vdot, tau_start);
            }
            deck_y /= WHEELS as f64;
            deck_y_rate /= WHEELS as f64;
            let deviation = body_y - deck_y;
            let deviation_rate = body_y_rate - deck_y_rate;
            let delta = driver.steering_angle(deviation, deviation_rate);
            let mut shift_rate = 0.0;
            let mut front_force = 0.0;
            match driver.mode {
                SteeringMode::KinematicShift => {
                    // PHYSICS.md 12.4 (B): y_delta = integral V delta dt, explicit Euler.
                    shift_rate = speed * delta;
                    v.y_delta += hs * shift_rate;
                }
                SteeringMode::CorneringForce => {
                    if driver.enabled && speed > 0.0 {
                        let slip = (deviation_rate + v.front_axle_x * yaw_rate) / speed;
                        front_force = driver.cornering_stiffness * (delta - slip);
                    }
                }
            }
            // Ground under each wheel at the end of the sub-step.
            let s_cg = v.start_s + speed * (time + tau * h);
            let ex = &mut v.excitation;
            for w in 0..WHEELS {
                let (p, e) = (&v.previous_contacts[w], &end[w]);
                let (r, slope) = lane.tracks[w % 2].at(s_cg + v.wheels[w][0]);
                let g = &mut ex.ground[w];
                g.z = lerp(p.w, e.w, tau) + r;
                g.z_rate = lerp(p.wdot, e.wdot, tau) + slope * speed;
                g.y = dir * lerp(p.v, e.v, tau);
                g.y_rate = dir * lerp(p.vdot, e.vdot, tau);
                ex.wheel_lateral_force[w] = 0.0;
                if w < 2 {
                    g.y += v.y_delta;
                    g.y_rate += shift_rate;
                    ex.wheel_lateral_force[w] = front_force;
                }
            }
            if j < substeps {
                // The full response (forces, eq. (19) accelerations) is an output at the end
                // of the communication step only.
                v.model.advance(hs, &v.excitation)?;
                [body_y, body_y_rate, yaw_rate] = v.model.driver_state();
            } else {
                v.model.step(hs, &v.excitation, &mut v.response)?;
            }
        }
        v.previous_contacts = *end;
        Ok(())
    }

    /// The error naming the first non-finite input, if any (the slow path of the check in
    /// [`Fleet::step`]).
    fn first_bad_input(inputs: &FleetInputs) -> Option<Error> {
        for (k, c) in inputs.contacts.iter().enumerate() {
            for (name, value) in [("v", c.v), ("w", c.w), ("vdot", c.vdot), ("wdot", c.wdot)] {
                if !value.is_finite() {
                    return Some(invalid(
                        "fleet step",
                        &format!("contact[{}].{name}", k + 1),
                        value,
                        "must be finite",
                    ));
                }
            }
        }
        for (i, v) in inputs.vehicles.iter().enumerate() {
            for (name, value) in [("windU", v.wind_u), ("windW", v.wind_w)] {
                if !value.is_finite() {
                    return Some(invalid(
                        "fleet step",
                        &format!("vehicle[{}].{name}", i + 1),
                        value,
                        "must be finite",
                    ));
                }
            }
        }
        None
    }

    fn check_sizes(&self, inputs: &FleetInputs, outputs: &FleetOutputs) -> Result<(), Error> {
        let (nc, nv) = (self.contact_count(), self.vehicle_count());
        for (what, got, expected) in [
            ("inputs.contacts", inputs.contacts.len(), nc),
            ("inputs.vehicles", inputs.vehicles.len(), nv),
            ("outputs.contacts", outputs.contacts.len(), nc),
            ("outputs.vehicles", outputs.vehicles.len(), nv),
        ] {
            if got != expected {
                return Err(Error::Length {
                    what,
                    expected,
                    got,
                });
            }
        }
        Ok(())
    }

    /// Writes the outputs of the current state (at the current time).
    pub fn write_outputs(&self, outputs: &mut FleetOutputs) -> Result<(), Error> {
        let (nc, nv) = (self.contact_count(), self.vehicle_count());
        if outputs.contacts.len() != nc || outputs.vehicles.len() != nv {
            return Err(Error::Length {
                what: "outputs",
                expected: nc + nv,
                got: outputs.contacts.len() + outputs.vehicles.len(),
            });
        }
        for (i, v) in self.vehicles.iter().enumerate() {
            let dir = v.direction;
            let s_cg = v.start_s + v.speed * self.time;
            let r = &v.response;
            let events = v.model.liftoff_events();
            let x = self.global_x(v, s_cg);
            outputs.vehicles[i] = VehicleOutput {
                x,
                y: v.lane_y + dir * r.body_displacement[body::LATERAL],
                speed: v.speed,
                on_deck: (0.0..=self.deck_length).contains(&x),
                comfort: r.comfort,
                body_acceleration: r.body_acceleration,
                liftoff_count: events.iter().sum(),
            };
            for w in 0..WHEELS {
                let cx = self.global_x(v, s_cg + v.wheels[w][0]);
                outputs.contacts[WHEELS * i + w] = ContactOutput {
                    x: cx,
                    y: v.lane_y + dir * (v.wheels[w][1] + r.wheel_lateral_displacement[w]),
                    fy: dir * r.wheel_force_y[w],
                    fz: r.wheel_force_z[w],
                    on_deck: (0.0..=self.deck_length).contains(&cx),
                    lifted: r.wheel_lifted[w],
                    liftoff_count: events[w],
                };
            }
        }
        Ok(())
    }

    /// Length of the flat state: time, then per vehicle its model state and the fleet's
    /// per-vehicle state (driver integrator, start-of-step inputs, last excitation).
    pub fn state_len(&self) -> usize {
        1 + self
            .vehicles
            .iter()
            .map(|v| v.model.state_len() + VEHICLE_EXTRA_STATE)
            .sum::<usize>()
    }

    /// Writes the flat state (road profiles are rebuilt from the seed, not stored).
    pub fn write_state(&self, out: &mut [f64]) {
        assert_eq!(out.len(), self.state_len(), "state buffer length");
        out[0] = self.time;
        let mut k = 1;
        for v in &self.vehicles {
            let n = v.model.state_len();
            v.model.write_state(&mut out[k..k + n]);
            k += n;
            let mut put = |x: f64| {
                out[k] = x;
                k += 1;
            };
            put(v.y_delta);
            for c in &v.previous_contacts {
                [c.v, c.w, c.vdot, c.wdot].into_iter().for_each(&mut put);
            }
            for g in &v.excitation.ground {
                [g.z, g.z_rate, g.y, g.y_rate]
                    .into_iter()
                    .for_each(&mut put);
            }
            v.excitation.body_loads.force.into_iter().for_each(&mut put);
            v.excitation
                .body_loads
                .moment
                .into_iter()
                .for_each(&mut put);
            v.excitation
                .wheel_lateral_force
                .into_iter()
                .for_each(&mut put);
        }
    }

    /// Restores a state written by [`Fleet::write_state`] of a fleet built from the same
    /// description.
    pub fn read_state(&mut self, input: &[f64]) -> Result<(), Error> {
        if input.len() != self.state_len() {
            return Err(Error::Length {
                what: "fleet state",
                expected: self.state_len(),
                got: input.len(),
            });
        }
        if let Some((i, x)) = input.iter().enumerate().find(|(_, x)| !x.is_finite()) {
            return Err(invalid(
                "fleet state",
                &format!("state[{i}]"),
                x,
                "must be finite",
            ));
        }
        self.time = input[0];
        let mut k = 1;
        for v in &mut self.vehicles {
            let n = v.model.state_len();
            v.model.read_state(&input[k..k + n])?;
            k += n;
            let mut take = || {
                let x = input[k];
                k += 1;
                x
            };
            v.y_delta = take();
            for c in &mut v.previous_contacts {
                *c = ContactInput {
                    v: take(),
                    w: take(),
                    vdot: take(),
                    wdot: take(),
                };
            }
            for g in &mut v.excitation.ground {
                g.z = take();
                g.z_rate = take();
                g.y = take();
                g.y_rate = take();
            }
            for f in &mut v.excitation.body_loads.force {
                *f = take();
            }
            for m in &mut v.excitation.body_loads.moment {
                *m = take();
            }
            for f in &mut v.excitation.wheel_lateral_force {
                *f = take();
            }
            let excitation = v.excitation;
            v.model.response(&excitation, &mut v.response);
        }
        Ok(())
    }
}
