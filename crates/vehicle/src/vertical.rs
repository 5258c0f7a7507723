//! A reduced 7-DOF "vertical full car": the second model behind [`VehicleModel`].
//!
//! DOFs: `0 Zv`, `1 phi` roll, `2 theta` pitch (nose down positive), `3..=6 Zs_i` wheel
//! vertical (FL, FR, RL, RR). Upper and lower vertical springs and dampers as in the 13-DOF
//! model (same file data). The lateral load path is rigid: the body follows the deck
//! laterally (no lateral or yaw DOF, no lateral tyre compliance), the lateral body load is
//! passed quasi-statically to the wheels, split front/rear by the yaw-moment balance
//! (`F_front = (F_y L2 + M_z) / (L1 + L2)`, `F_rear = (F_y L1 - M_z) / (L1 + L2)`), halved
//! between the wheels of an axle (all on the other wheel if one is lifted off), and its
//! overturning moment about the road, `-h_v F_y`, is applied to the roll DOF (the same
//! static load transfer as the 13-DOF model with z_a = -h_v). Lateral body motion reported
//! is the deck's lateral motion at the wheels (local frame).

use nalgebra::{DMatrix, SMatrix, SVector};

use crate::error::Error;
use crate::kernels::Padded;
use crate::model::{
    ComfortAccelerations, GroundSpring, NewmarkCore, StepExcitation, VehicleModel, VehicleResponse,
    WheelGround, GRAVITY, WHEELS,
};
use crate::spatial::wheel_positions;
use crate::spec::VehicleSpec;

const D: usize = 7;
const ZV: usize = 0;
const ROLL: usize = 1;
const PITCH: usize = 2;
const fn zs(w: usize) -> usize {
    3 + w
}

/// The reduced 7-DOF model.
#[derive(Debug, Clone)]
pub struct VerticalFullCar {
    core: NewmarkCore<D>,
    wheels: [[f64; 2]; WHEELS],
    seat: [f64; 3],
    cg_height: f64,
    highest_frequency_hz: f64,
    /// Lateral motion of the deck at the vehicle (local), for the reported body motion.
    lateral: [f64; 3],
    /// External loads on the DOFs (zero-padded for the Newmark kernels).
    extra: Padded,
}

impl VerticalFullCar {
    pub fn new(spec: &VehicleSpec) -> Result<Self, Error> {
        spec.validate()?;
        let wheels = wheel_positions(spec);
        let s = &spec.suspension;
        let mut mass = SVector::<f64, D>::zeros();
        mass[ZV] = spec.body.mass_kg;
        mass[ROLL] = spec.body.roll_inertia_kgm2;
        mass[PITCH] = spec.body.pitch_inertia_kgm2;
        let mut gravity = SVector::<f64, D>::zeros();
        gravity[ZV] = -spec.body.mass_kg * GRAVITY;
        let mut k = SMatrix::<f64, D, D>::zeros();
        let mut c = SMatrix::<f64, D, D>::zeros();
        let mut springs = Vec::with_capacity(WHEELS);
        for (w, &[x, y]) in wheels.iter().enumerate() {
            let m_s = spec.wheel_mass(w / 2);
            mass[zs(w)] = m_s;
            gravity[zs(w)] = -m_s * GRAVITY;
            let grad = [(ZV, 1.0), (ROLL, y), (PITCH, -x), (zs(w), -1.0)];
            for &(i, gi) in &grad {
                for &(j, gj) in &grad {
                    k[(i, j)] += s.upper_vertical_stiffness_n_per_m * gi * gj;
                    c[(i, j)] += s.upper_vertical_damping_ns_per_m * gi * gj;
                }
            }
            springs.push(GroundSpring {
                dof: zs(w),
                wheel: w,
                vertical: true,
                stiffness: s.lower_vertical_stiffness_n_per_m,
                damping: s.lower_vertical_damping_ns_per_m,
            });
        }
        let core = NewmarkCore::new(mass, k, c, springs, gravity);
        let highest_frequency_hz = core.natural_frequencies_hz().last().copied().unwrap_or(0.0);
        let mut model = VerticalFullCar {
            core,
            wheels,
            seat: [
                spec.seat.ahead_of_cg_m,
                spec.seat.left_of_cg_m,
                spec.seat.above_cg_m,
            ],
            cg_height: spec.body.cg_height_m,
            highest_frequency_hz,
            lateral: [0.0; 3],
            extra: Padded::ZERO,
        };
        model.set_static_equilibrium(&StepExcitation::default());
        Ok(model)
    }

    fn load_vector(&mut self, excitation: &StepExcitation) {
        let loads = &excitation.body_loads;
        self.extra.fill(0.0);
        self.extra[ZV] = loads.force[2];
        // Overturning moment of the lateral load (body load plus wheel forces) about the
        // road (module docs).
        let lateral = loads.force[1] + excitation.wheel_lateral_force.iter().sum::<f64>();
        self.extra[ROLL] = loads.moment[0] - self.cg_height * lateral;
        self.extra[PITCH] = loads.moment[1];
    }

    fn mean_ground_lateral(ground: &[WheelGround; WHEELS]) -> (f64, f64) {
        let y = ground.iter().map(|g| g.y).sum::<f64>() / WHEELS as f64;
        let yd = ground.iter().map(|g| g.y_rate).sum::<f64>() / WHEELS as f64;
        (y, yd)
    }
}

impl VehicleModel for VerticalFullCar {
    fn model_name(&self) -> &'static str {
        "vertical_7dof"
    }
    fn dof_count(&self) -> usize {
        D
    }
    fn wheel_positions(&self) -> [[f64; 2]; WHEELS] {
        self.wheels
    }
    fn natural_frequencies_hz(&self) -> Vec<f64> {
        self.core.natural_frequencies_hz()
    }
    fn highest_frequency_hz(&self) -> f64 {
        self.highest_frequency_hz
    }
    fn set_static_equilibrium(&mut self, excitation: &StepExcitation) {
        self.load_vector(excitation);
        let extra = self.extra;
        self.core.set_static(&excitation.ground, &extra);
        let (y, _) = Self::mean_ground_lateral(&excitation.ground);
        self.lateral = [y, 0.0, 0.0];
    }
    fn advance(&mut self, h: f64, excitation: &StepExcitation) -> Result<(), Error> {
        self.load_vector(excitation);
        self.core.step(h, &excitation.ground, &self.extra)?;
        let (y, yd) = Self::mean_ground_lateral(&excitation.ground);
        self.lateral = [y, yd, (yd - self.lateral[1]) / h];
        Ok(())
    }
    fn driver_state(&self) -> [f64; 3] {
        // The lateral path is rigid and there is no yaw DOF (module docs).
        [self.lateral[0], self.lateral[1], 0.0]
    }
    fn response(&self, excitation: &StepExcitation, out: &mut VehicleResponse) {
        let core = &self.core;
        out.body_displacement = [
            core.u[ZV],
            self.lateral[0],
            core.u[ROLL],
            core.u[PITCH],
            0.0,
        ];
        out.body_velocity = [
            core.v[ZV],
            self.lateral[1],
            core.v[ROLL],
            core.v[PITCH],
            0.0,
        ];
        out.body_acceleration = [
            core.a[ZV],
            self.lateral[2],
            core.a[ROLL],
            core.a[PITCH],
            0.0,
        ];
        out.comfort = ComfortAccelerations::from_body(&out.body_acceleration, self.seat);
        let ground = &excitation.ground;
        let loads = &excitation.body_loads;
        let (xf, xr) = (self.wheels[0][0], self.wheels[2][0]);
        let base = xf - xr;
        let axle_lateral = [
            (loads.force[1] * (-xr) + loads.moment[2]) / base,
            (loads.force[1] * xf - loads.moment[2]) / base,
        ];
        for w in 0..WHEELS {
            let lifted = !core.in_contact[w];
            out.wheel_lifted[w] = lifted;
            out.wheel_lateral_displacement[w] = ground[w].y;
            out.wheel_force_z[w] = if lifted {
                0.0
            } else {
                core.wheel_vertical_force(w, &core.u, &core.v, ground)
                    .min(0.0)
            };
            let partner = w ^ 1;
            let share = match (core.in_contact[w], core.in_contact[partner]) {
                (true, true) => 0.5,
                (true, false) => 1.0,
                _ => 0.0,
            };
            // The vehicle pushes the bridge with its lateral load (plus any wheel force).
            out.wheel_force_y[w] = share * axle_lateral[w / 2]
                + if lifted {
                    0.0
                } else {
                    excitation.wheel_lateral_force[w]
                };
        }
    }
    fn liftoff_events(&self) -> [u64; WHEELS] {
        self.core.liftoff_events
    }
    fn matrices(&self) -> (DMatrix<f64>, DMatrix<f64>, DMatrix<f64>) {
        self.core.matrices()
    }
    fn state_len(&self) -> usize {
        NewmarkCore::<D>::state_len() + 3
    }
    fn write_state(&self, out: &mut [f64]) {
        let n = NewmarkCore::<D>::state_len();
        self.core.write_state(&mut out[..n]);
        out[n..n + 3].copy_from_slice(&self.lateral);
    }
    fn read_state(&mut self, input: &[f64]) -> Result<(), Error> {
        let n = NewmarkCore::<D>::state_len();
        if input.len() != n + 3 {
            return Err(Error::Length {
                what: "vehicle state",
                expected: n + 3,
                got: input.len(),
            });
        }
        self.core.read_state(&input[..n])?;
        self.lateral.copy_from_slice(&input[n..]);
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::trajectory_bits;

    /// The scalar kernels (`pulp::Arch::Scalar`) and the dispatched ones (AVX-512 / AVX2
    /// where the CPU has them) give the same bits, lift-off included.
    #[test]
    fn scalar_and_dispatched_kernels_agree_bit_for_bit() {
        for spec in [VehicleSpec::light_truck(), VehicleSpec::sedan_car()] {
            let mut fast = VerticalFullCar::new(&spec).expect("valid");
            let mut scalar = fast.clone();
            scalar.core.simd = pulp::Arch::Scalar;
            let (a, events) = trajectory_bits(&mut fast);
            let (b, scalar_events) = trajectory_bits(&mut scalar);
            assert!(
                events.iter().any(|&e| e > 0),
                "the wheels lift off: {events:?}"
            );
            assert_eq!(events, scalar_events);
            assert!(a == b, "scalar and dispatched kernels differ");
        }
    }
}
