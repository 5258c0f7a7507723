//! The paper's 13-DOF two-axle spatial vehicle (Fig. 3; PHYSICS.md 2.2).
//!
//! DOFs (local frame x forward, y left, z up; rotations right-handed):
//! `0 Zv` body vertical, `1 Yv` body lateral, `2 phi` roll (about x), `3 theta` pitch (about
//! y, positive nose DOWN), `4 psi` yaw (about z), `5..=8 Zs_i` wheel vertical, `9..=12 Ys_i`
//! wheel lateral, wheels i = FL, FR, RL, RR at `(x_i, y_i)` = `(L1, b), (L1, -b), (-L2, b), (-L2, -b)`.
//!
//! Spring deformations (tension positive, PHYSICS.md 2.2), each with a parallel damper:
//! ```text
//! upper vertical  Duz_i = Zv + y_i phi - x_i theta - Zs_i
//! upper lateral   Duy_i = Yv + x_i psi - z_a phi - Ys_i
//! lower vertical  Dlz_i = Zs_i - Zb_i - r_i            (eq. 17)
//! lower lateral   Dly_i = Ys_i - Yb_i (- y_delta on the front wheels, PHYSICS.md 12.4 (B))
//! ```
//! `K = sum k b b^T`, `C = sum c b b^T` over the 16 sets (b = gradient of the deformation),
//! `M = diag(m_v, m_v, I_x, I_y, I_z, m_s x4, m_s x4)`, gravity `-m g` on the vertical DOFs.
//! DOFs are measured from the unstretched springs, so the contact force
//! `F_z = k_l Dlz + c_l Dlz'` includes the weight (negative = pushing down on the bridge).

use nalgebra::{DMatrix, SMatrix, SVector};

use crate::aero::BodyLoads;
use crate::error::Error;
use crate::kernels::Padded;
use crate::model::{
    ComfortAccelerations, GroundSpring, NewmarkCore, StepExcitation, VehicleModel, VehicleResponse,
    GRAVITY, WHEELS,
};
use crate::spec::VehicleSpec;

const D: usize = 13;
const ZV: usize = 0;
const YV: usize = 1;
const ROLL: usize = 2;
const PITCH: usize = 3;
const YAW: usize = 4;
const fn zs(w: usize) -> usize {
    5 + w
}
const fn ys(w: usize) -> usize {
    9 + w
}

/// The 13-DOF two-axle model.
#[derive(Debug, Clone)]
pub struct SpatialVehicle {
    core: NewmarkCore<D>,
    wheels: [[f64; 2]; WHEELS],
    seat: [f64; 3],
    highest_frequency_hz: f64,
    /// External loads on the DOFs (zero-padded for the Newmark kernels).
    extra: Padded,
}

/// Wheel local positions FL, FR, RL, RR.
pub(crate) fn wheel_positions(spec: &VehicleSpec) -> [[f64; 2]; WHEELS] {
    let (xf, xr, b) = (
        spec.front_axle_x(),
        spec.rear_axle_x(),
        spec.axles.half_track_m,
    );
    [[xf, b], [xf, -b], [xr, b], [xr, -b]]
}

fn add_set<const N: usize>(
    k: &mut SMatrix<f64, N, N>,
    c: &mut SMatrix<f64, N, N>,
    grad: &[(usize, f64)],
    stiffness: f64,
    damping: f64,
) {
    for &(i, gi) in grad {
        for &(j, gj) in grad {
            k[(i, j)] += stiffness * gi * gj;
            c[(i, j)] += damping * gi * gj;
        }
    }
}

impl SpatialVehicle {
    /// Assembles M, C, K from a validated vehicle file.
    pub fn new(spec: &VehicleSpec) -> Result<Self, Error> {
        spec.validate()?;
        let wheels = wheel_positions(spec);
        let s = &spec.suspension;
        let z_a = s.lateral_spring_height_above_cg_m;
        let mut mass = SVector::<f64, D>::zeros();
        mass[ZV] = spec.body.mass_kg;
        mass[YV] = spec.body.mass_kg;
        mass[ROLL] = spec.body.roll_inertia_kgm2;
        mass[PITCH] = spec.body.pitch_inertia_kgm2;
        mass[YAW] = spec.body.yaw_inertia_kgm2;
        let mut gravity = SVector::<f64, D>::zeros();
        gravity[ZV] = -spec.body.mass_kg * GRAVITY;
        let mut k = SMatrix::<f64, D, D>::zeros();
        let mut c = SMatrix::<f64, D, D>::zeros();
        let mut springs = Vec::with_capacity(2 * WHEELS);
        for (w, &[x, y]) in wheels.iter().enumerate() {
            let m_s = spec.wheel_mass(w / 2);
            mass[zs(w)] = m_s;
            mass[ys(w)] = m_s;
            gravity[zs(w)] = -m_s * GRAVITY;
            // Upper vertical: Zv + y phi - x theta - Zs.
            add_set(
                &mut k,
                &mut c,
                &[(ZV, 1.0), (ROLL, y), (PITCH, -x), (zs(w), -1.0)],
                s.upper_vertical_stiffness_n_per_m,
                s.upper_vertical_damping_ns_per_m,
            );
            // Upper lateral: Yv + x psi - z_a phi - Ys.
            add_set(
                &mut k,
                &mut c,
                &[(YV, 1.0), (YAW, x), (ROLL, -z_a), (ys(w), -1.0)],
                s.upper_lateral_stiffness_n_per_m,
                s.upper_lateral_damping_ns_per_m,
            );
            springs.push(GroundSpring {
                dof: zs(w),
                wheel: w,
                vertical: true,
                stiffness: s.lower_vertical_stiffness_n_per_m,
                damping: s.lower_vertical_damping_ns_per_m,
            });
            springs.push(GroundSpring {
                dof: ys(w),
                wheel: w,
                vertical: false,
                stiffness: s.lower_lateral_stiffness_n_per_m,
                damping: s.lower_lateral_damping_ns_per_m,
            });
        }
        let core = NewmarkCore::new(mass, k, c, springs, gravity);
        let highest_frequency_hz = core.natural_frequencies_hz().last().copied().unwrap_or(0.0);
        let mut vehicle = SpatialVehicle {
            core,
            wheels,
            seat: [
                spec.seat.ahead_of_cg_m,
                spec.seat.left_of_cg_m,
                spec.seat.above_cg_m,
            ],
            highest_frequency_hz,
            extra: Padded::ZERO,
        };
        vehicle.set_static_equilibrium(&StepExcitation::default());
        Ok(vehicle)
    }

    fn load_vector(&mut self, loads: &BodyLoads, wheel_lateral_force: &[f64; WHEELS]) {
        let e = &mut self.extra;
        e.fill(0.0);
        e[ZV] = loads.force[2];
        e[YV] = loads.force[1];
        e[ROLL] = loads.moment[0];
        e[PITCH] = loads.moment[1];
        e[YAW] = loads.moment[2];
        for w in 0..WHEELS {
            e[ys(w)] = wheel_lateral_force[w];
        }
    }
}

impl VehicleModel for SpatialVehicle {
    fn model_name(&self) -> &'static str {
        "spatial_13dof"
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
        self.load_vector(&excitation.body_loads, &excitation.wheel_lateral_force);
        let extra = self.extra;
        self.core.set_static(&excitation.ground, &extra);
    }
    fn advance(&mut self, h: f64, excitation: &StepExcitation) -> Result<(), Error> {
        self.load_vector(&excitation.body_loads, &excitation.wheel_lateral_force);
        self.core.step(h, &excitation.ground, &self.extra)
    }
    fn driver_state(&self) -> [f64; 3] {
        [self.core.u[YV], self.core.v[YV], self.core.v[YAW]]
    }
    fn response(&self, excitation: &StepExcitation, out: &mut VehicleResponse) {
        let core = &self.core;
        for (i, dof) in [ZV, YV, ROLL, PITCH, YAW].into_iter().enumerate() {
            out.body_displacement[i] = core.u[dof];
            out.body_velocity[i] = core.v[dof];
            out.body_acceleration[i] = core.a[dof];
        }
        out.comfort = ComfortAccelerations::from_body(&out.body_acceleration, self.seat);
        let ground = &excitation.ground;
        for w in 0..WHEELS {
            let lifted = !core.in_contact[w];
            out.wheel_lifted[w] = lifted;
            out.wheel_lateral_displacement[w] = core.u[ys(w)];
            if lifted {
                out.wheel_force_z[w] = 0.0;
                out.wheel_force_y[w] = 0.0;
            } else {
                // A wheel cannot pull the deck: clamp at zero (the active set makes it <= 0).
                out.wheel_force_z[w] = core
                    .wheel_vertical_force(w, &core.u, &core.v, ground)
                    .min(0.0);
                out.wheel_force_y[w] = core.wheel_lateral_force(w, ground);
            }
        }
    }
    fn liftoff_events(&self) -> [u64; WHEELS] {
        self.core.liftoff_events
    }
    fn matrices(&self) -> (DMatrix<f64>, DMatrix<f64>, DMatrix<f64>) {
        self.core.matrices()
    }
    fn state_len(&self) -> usize {
        NewmarkCore::<D>::state_len()
    }
    fn write_state(&self, out: &mut [f64]) {
        self.core.write_state(out)
    }
    fn read_state(&mut self, input: &[f64]) -> Result<(), Error> {
        self.core.read_state(input)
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
            let mut fast = SpatialVehicle::new(&spec).expect("valid");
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
