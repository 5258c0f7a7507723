//! Quasi-static wind loads on a vehicle (paper eq. (12), PHYSICS.md 2.3).
//!
//! ```text
//! F_S = q C_S(psi) A0   F_L = q C_L(psi) A0   F_D = q C_D(psi) A0
//! M_R = q C_R(psi) A0 h_v   M_P = q C_P(psi) A0 h_v   M_Y = q C_Y(psi) A0 h_v
//! q = 1/2 rho U_r^2,  U_r^2 = V^2 + u_rel^2 (+ w^2),  psi = atan(|u_rel| / V)
//! ```
//! `u_rel` is the horizontal wind component normal to the carriageway relative to the vehicle
//! (global y: wind input `windU` minus the body's lateral velocity when that option is on).
//! The tables cover psi = 0..90 degrees; a wind blowing towards -y gives the mirror image
//! (C_S, C_R, C_Y change sign with the side the wind comes from, C_L, C_D, C_P do not).
//!
//! Signs in the vehicle's local frame (x forward, y left, z up): the side force and the
//! rolling moment act towards the leeward side, so with `s` = +1 when the leeward side is
//! the driver's left (+y local): `Fy = s F_S`, `Mx = -s M_R` (leeward side down), lift
//! `Fz = +F_L`, pitch moment nose-up positive `My = -M_P`, yaw moment nose-to-leeward
//! positive `Mz = s M_Y`. For lanes 1-3 (driving towards +x) local y = global y, so a wind
//! towards +y has `s = +1`; for lanes 4-6 local y = -global y and `s = -1`. Drag `-F_D` is
//! reported in `force[0]` but no model applies it (no longitudinal DOF: the speed is
//! prescribed, the engine balances the drag).

use crate::spec::AeroSpec;

/// Force and moment at the body CG in the vehicle's local frame (N, N m).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct BodyLoads {
    /// `[Fx, Fy, Fz]` local.
    pub force: [f64; 3],
    /// `[Mx, My, Mz]` local, right-handed about the local axes.
    pub moment: [f64; 3],
}

/// Coefficient curves with linear interpolation in the yaw angle.
#[derive(Debug, Clone)]
pub struct AeroCoefficients {
    yaw_rad: Vec<f64>,
    /// `(n - 1) / (last - first)` of `yaw_rad`: first guess of the interval in [`Self::at`].
    inverse_mean_spacing: f64,
    /// Per grid point: `[side, lift, drag, pitch, yaw, roll]`.
    values: Vec<[f64; 6]>,
}

/// Index of each coefficient in [`AeroCoefficients::at`]'s result.
pub mod coefficient {
    pub const SIDE: usize = 0;
    pub const LIFT: usize = 1;
    pub const DRAG: usize = 2;
    pub const PITCH: usize = 3;
    pub const YAW: usize = 4;
    pub const ROLL: usize = 5;
}

impl AeroCoefficients {
    /// From a validated [`AeroSpec`].
    pub fn new(spec: &AeroSpec) -> Self {
        let yaw_rad: Vec<f64> = spec.yaw_angle_deg.iter().map(|d| d.to_radians()).collect();
        let values = (0..spec.yaw_angle_deg.len())
            .map(|i| {
                [
                    spec.side[i],
                    spec.lift[i],
                    spec.drag[i],
                    spec.pitch[i],
                    spec.yaw[i],
                    spec.roll[i],
                ]
            })
            .collect();
        let inverse_mean_spacing = match (yaw_rad.first(), yaw_rad.last()) {
            (Some(&a), Some(&b)) if b > a => (yaw_rad.len() - 1) as f64 / (b - a),
            _ => 0.0,
        };
        AeroCoefficients {
            yaw_rad,
            inverse_mean_spacing,
            values,
        }
    }

    /// `[C_S, C_L, C_D, C_P, C_Y, C_R]` at yaw angle `psi` (rad, clamped to the grid).
    pub fn at(&self, psi: f64) -> [f64; 6] {
        let g = &self.yaw_rad;
        let last = g.len() - 1;
        if psi <= g[0] {
            return self.values[0];
        }
        if psi >= g[last] {
            return self.values[last];
        }
        // First index with g[i] > psi; the interval is [i-1, i]. The shipped tables are
        // uniform (5 degree steps): guess the index from the mean spacing and keep it if it
        // brackets psi (the same interval a search finds), else search.
        let guess = ((psi - g[0]) * self.inverse_mean_spacing) as usize + 1;
        let i = if guess <= last && g[guess - 1] <= psi && psi < g[guess] {
            guess
        } else {
            g.partition_point(|&v| v <= psi)
        };
        let t = (psi - g[i - 1]) / (g[i] - g[i - 1]);
        let (a, b) = (&self.values[i - 1], &self.values[i]);
        let mut out = [0.0; 6];
        for k in 0..6 {
            out[k] = a[k] + t * (b[k] - a[k]);
        }
        out
    }
}

/// A vehicle's aerodynamic data: coefficients, density, reference area and height.
#[derive(Debug, Clone)]
pub struct VehicleAero {
    pub coefficients: AeroCoefficients,
    pub air_density: f64,
    pub frontal_area: f64,
    pub reference_height: f64,
}

impl VehicleAero {
    pub fn new(spec: &AeroSpec, frontal_area: f64, reference_height: f64) -> Self {
        VehicleAero {
            coefficients: AeroCoefficients::new(spec),
            air_density: spec.air_density_kg_per_m3,
            frontal_area,
            reference_height,
        }
    }

    /// Wind loads at the CG in the local frame.
    ///
    /// * `speed` V >= 0 (m/s),
    /// * `lateral_relative_wind` u_rel: horizontal air velocity normal to the carriageway,
    ///   relative to the vehicle, in GLOBAL y (m/s),
    /// * `vertical_wind` w (m/s), entering only the dynamic pressure when `include_vertical`,
    /// * `direction` +1 for lanes 1-3 (local y = global y), -1 for lanes 4-6.
    ///
    /// Returns the loads and the yaw angle psi (rad).
    pub fn loads(
        &self,
        speed: f64,
        lateral_relative_wind: f64,
        vertical_wind: f64,
        include_vertical: bool,
        direction: f64,
    ) -> (BodyLoads, f64) {
        let u = lateral_relative_wind;
        let mut ur2 = speed * speed + u * u;
        if include_vertical {
            ur2 += vertical_wind * vertical_wind;
        }
        if ur2 == 0.0 {
            return (BodyLoads::default(), 0.0);
        }
        // PHYSICS.md 2.3: psi = atan[(U + u) / V], 90 degrees for a vehicle at rest.
        let psi = u.abs().atan2(speed);
        let c = self.coefficients.at(psi);
        let q = 0.5 * self.air_density * ur2;
        let qa = q * self.frontal_area;
        let qah = qa * self.reference_height;
        // Leeward side in local y: sign of the wind's global y component times the lane direction.
        let s = if u >= 0.0 { direction } else { -direction };
        use coefficient::*;
        let loads = BodyLoads {
            force: [-qa * c[DRAG], s * qa * c[SIDE], qa * c[LIFT]],
            moment: [-s * qah * c[ROLL], -qah * c[PITCH], s * qah * c[YAW]],
        };
        (loads, psi)
    }
}
