//! The monolithic reference (DESIGN.md "Monolithic reference"): environment, fleet and
//! bridge from the physics crates, stepped together in one process without FMI, with the
//! fleet–bridge interaction iterated to round-off every step. The co-simulation's error
//! against it is then measured, not assumed (`tests/against_cosim.rs`).
//!
//! Each step follows the co-simulation's data flow (INTERFACE.md time convention): the
//! environment first, with the bridge motion and vehicle positions at the start of the
//! step (explicit, as the master runs it); then the fleet and the bridge, both taking
//! their inputs at the end of the step, solved together by fixed-point iteration with
//! under-relaxation on the deck motion at the wheels until it changes by less than
//! round-off (`1e-13` of its magnitude).
#![forbid(unsafe_code)]

use vbww_layout::BridgeLayout;
use vbww_modal::{
    BridgeDynamics, BridgeInputs, BridgeOutputs, BridgeParams, InitialState, ModalBasis,
};
use vbww_vehicle::{Fleet, FleetInputs, FleetOutputs, FleetSpec};
use vbww_wind_wave::{Environment, EnvironmentInputs, EnvironmentOutputs, EnvironmentParams};

#[derive(Debug, thiserror::Error)]
pub enum Error {
    #[error("environment: {0}")]
    Environment(#[from] vbww_wind_wave::Error),
    #[error("fleet: {0}")]
    Fleet(#[from] vbww_vehicle::Error),
    #[error("bridge: {0}")]
    Bridge(#[from] vbww_modal::Error),
    #[error("t = {time} s: the fleet-bridge iteration did not reach round-off in {iterations} iterations (change {change:e})")]
    NotConverged {
        time: f64,
        iterations: usize,
        change: f64,
    },
}

/// The three subsystems and their coupling buffers.
pub struct Monolithic {
    pub environment: Environment,
    pub fleet: Fleet,
    pub bridge: BridgeDynamics,
    env_in: EnvironmentInputs,
    pub env_out: EnvironmentOutputs,
    fleet_in: FleetInputs,
    pub fleet_out: FleetOutputs,
    bridge_in: BridgeInputs,
    pub bridge_out: BridgeOutputs,
    fleet_state: Vec<f64>,
    bridge_state: Vec<f64>,
    guess: Vec<f64>,
    time: f64,
    /// Relaxation factor of the fixed-point iteration.
    pub omega: f64,
    pub max_iterations: usize,
}

/// Start position of contacts that are not yet given (off the deck), as the units' start values.
const OFF_DECK: f64 = -1.0e3;

impl Monolithic {
    /// Builds and initialises the system as the three units do at `fmi2ExitInitializationMode`
    /// (inputs at their start values: deck at rest, no loads, vehicles off the deck).
    pub fn new(
        env_params: &EnvironmentParams,
        fleet_spec: &FleetSpec,
        fleet_seed: u64,
        basis: &ModalBasis,
        layout: &BridgeLayout,
        horizon: f64,
    ) -> Result<Monolithic, Error> {
        let dt = 0.01;
        let mut environment = Environment::new(env_params, layout, horizon + 2.0 * dt, dt)?;
        let fleet = Fleet::new(fleet_spec, layout, fleet_seed)?;
        let contacts = fleet.contact_count();
        let mut bridge = BridgeDynamics::new(basis, layout, &BridgeParams::default(), contacts)?;
        let mut env_in = environment.inputs();
        env_in.vehicle_x.iter_mut().for_each(|x| *x = OFF_DECK);
        let mut env_out = environment.outputs();
        environment.step(0.0, &env_in, &mut env_out)?;
        let fleet_in = fleet.new_inputs();
        let mut fleet_out = fleet.new_outputs();
        fleet.write_outputs(&mut fleet_out)?;
        let mut bridge_in = bridge.inputs();
        bridge_in.contact_x.iter_mut().for_each(|x| *x = OFF_DECK);
        let mut bridge_out = bridge.outputs();
        bridge.initialize(0.0, &bridge_in, InitialState::Static, &mut bridge_out)?;
        Ok(Monolithic {
            fleet_state: vec![0.0; fleet.state_len()],
            bridge_state: vec![0.0; bridge.state_len()],
            guess: vec![0.0; 4 * contacts],
            environment,
            fleet,
            bridge,
            env_in,
            env_out,
            fleet_in,
            fleet_out,
            bridge_in,
            bridge_out,
            time: 0.0,
            omega: 0.5,
            max_iterations: 500,
        })
    }

    pub fn time(&self) -> f64 {
        self.time
    }

    /// One step of `h`; returns the number of fleet–bridge passes.
    pub fn step(&mut self, h: f64) -> Result<usize, Error> {
        let t_end = self.time + h;
        // Environment, explicit: motion and positions from the start of the step.
        let b = &self.bridge_out;
        let e = &mut self.env_in;
        e.deck_v.copy_from_slice(&b.deck_v);
        e.deck_w.copy_from_slice(&b.deck_w);
        e.deck_rx.copy_from_slice(&b.deck_rx);
        e.deck_v_dot.copy_from_slice(&b.deck_vdot);
        e.deck_w_dot.copy_from_slice(&b.deck_wdot);
        e.deck_rx_dot.copy_from_slice(&b.deck_rxdot);
        e.pile_v_dot.copy_from_slice(&b.pile_vdot);
        e.pile_v_ddot.copy_from_slice(&b.pile_vddot);
        e.tower_v_dot.copy_from_slice(&b.tower_vdot);
        for (x, v) in e.vehicle_x.iter_mut().zip(&self.fleet_out.vehicles) {
            *x = v.x;
        }
        self.environment
            .step(t_end, &self.env_in, &mut self.env_out)?;
        for (w, (u, vw)) in self.fleet_in.vehicles.iter_mut().zip(
            self.env_out
                .vehicle_wind_u
                .iter()
                .zip(&self.env_out.vehicle_wind_w),
        ) {
            w.wind_u = *u;
            w.wind_w = *vw;
        }
        let bi = &mut self.bridge_in;
        bi.deck_fy.copy_from_slice(&self.env_out.deck_fy);
        bi.deck_fz.copy_from_slice(&self.env_out.deck_fz);
        bi.deck_mx.copy_from_slice(&self.env_out.deck_mx);
        bi.tower_fy.copy_from_slice(&self.env_out.tower_fy);
        bi.pile_fy.copy_from_slice(&self.env_out.pile_fy);

        // Fleet and bridge together: fixed point on the deck motion at the wheels,
        // predicted by its value at the start of the step.
        self.fleet.write_state(&mut self.fleet_state);
        self.bridge.write_state(&mut self.bridge_state);
        Self::pack_motion(&self.bridge_out, &mut self.guess);
        let mut change = f64::INFINITY;
        for pass in 1..=self.max_iterations {
            self.fleet.read_state(&self.fleet_state)?;
            self.bridge.read_state(&self.bridge_state)?;
            for (k, c) in self.fleet_in.contacts.iter_mut().enumerate() {
                c.v = self.guess[4 * k];
                c.w = self.guess[4 * k + 1];
                c.vdot = self.guess[4 * k + 2];
                c.wdot = self.guess[4 * k + 3];
            }
            self.fleet.step(h, &self.fleet_in, &mut self.fleet_out)?;
            for (k, c) in self.fleet_out.contacts.iter().enumerate() {
                self.bridge_in.contact_x[k] = c.x;
                self.bridge_in.contact_y[k] = c.y;
                self.bridge_in.contact_fy[k] = c.fy;
                self.bridge_in.contact_fz[k] = c.fz;
            }
            self.bridge.step(h, &self.bridge_in, &mut self.bridge_out)?;
            let (mut diff, mut size) = (0.0f64, 0.0f64);
            for k in 0..self.guess.len() / 4 {
                let new = [
                    self.bridge_out.contact_v[k],
                    self.bridge_out.contact_w[k],
                    self.bridge_out.contact_vdot[k],
                    self.bridge_out.contact_wdot[k],
                ];
                for (d, n) in new.iter().enumerate() {
                    let g = &mut self.guess[4 * k + d];
                    diff = diff.max((n - *g).abs());
                    size = size.max(n.abs());
                    *g += self.omega * (n - *g);
                }
            }
            change = diff;
            if diff <= 1e-13 * size + 1e-300 {
                self.time = t_end;
                return Ok(pass);
            }
        }
        Err(Error::NotConverged {
            time: t_end,
            iterations: self.max_iterations,
            change,
        })
    }

    fn pack_motion(b: &BridgeOutputs, out: &mut [f64]) {
        for k in 0..out.len() / 4 {
            out[4 * k] = b.contact_v[k];
            out[4 * k + 1] = b.contact_w[k];
            out[4 * k + 2] = b.contact_vdot[k];
            out[4 * k + 3] = b.contact_wdot[k];
        }
    }
}
