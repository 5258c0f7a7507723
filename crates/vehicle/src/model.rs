//! The vehicle-model trait and the implicit Newmark core the linear models share.

use nalgebra::{DMatrix, SMatrix, SVector};

use crate::aero::BodyLoads;
use crate::error::{invalid, Error};

/// Gravity (m/s^2).
pub const GRAVITY: f64 = 9.81;

/// Wheels (contacts) per vehicle: INTERFACE.md "fleet" gives each vehicle four contacts.
pub const WHEELS: usize = 4;

/// Wheel order as seen by the driver (INTERFACE.md): front-left, front-right, rear-left,
/// rear-right.
pub const WHEEL_NAMES: [&str; WHEELS] = ["front-left", "front-right", "rear-left", "rear-right"];

/// Ground motion under one wheel at one instant, in the vehicle's LOCAL frame (x forward,
/// y left, z up): vertical = deck displacement + road profile, lateral = deck lateral
/// displacement (+ the steering shift of PHYSICS.md 12.4 (B) on the front wheels).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct WheelGround {
    /// Ground height under the wheel (m): Z_b + r(x) of eq. (17).
    pub z: f64,
    /// Its rate (m/s): Z_b' + r'(x) V.
    pub z_rate: f64,
    /// Lateral reference of the lower lateral spring (m, local y).
    pub y: f64,
    /// Its rate (m/s).
    pub y_rate: f64,
}

/// Everything a model needs for one (sub-)step, all at the END of the step.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct StepExcitation {
    pub ground: [WheelGround; WHEELS],
    /// Wind loads at the CG (local frame).
    pub body_loads: BodyLoads,
    /// Extra lateral force on each wheel mass (N, local y): the cornering force of the
    /// steering option (A) of PHYSICS.md 12.4; zero otherwise.
    pub wheel_lateral_force: [f64; WHEELS],
}

/// Body motion in the local frame: `[vertical, lateral, roll, pitch, yaw]`
/// (m, m, rad, rad, rad; rotations right-handed about local x, y, z).
pub type BodyMotion = [f64; 5];

/// Index of each body component in a [`BodyMotion`].
pub mod body {
    pub const VERTICAL: usize = 0;
    pub const LATERAL: usize = 1;
    pub const ROLL: usize = 2;
    pub const PITCH: usize = 3;
    pub const YAW: usize = 4;
}

/// The eight accelerations of paper eq. (19) (PHYSICS.md 2.5), local frame, m/s^2 and rad/s^2.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct ComfortAccelerations {
    pub a_vs: f64,
    pub a_ls: f64,
    pub a_ps: f64,
    pub a_rs: f64,
    pub a_vb: f64,
    pub a_lb: f64,
    pub a_vf: f64,
    pub a_lf: f64,
}

impl ComfortAccelerations {
    /// Eq. (19) per PHYSICS.md 2.5, seat at (d_s ahead, y_s left, h_s above) the CG; the same
    /// offsets for seat, backrest and floor (Table 4 has identical originals), yaw term omitted
    /// as in the paper:
    /// `a_v = Z'' + y_s phi'' - d_s theta''`, `a_l = Y'' - h_s phi''`, `a_p = theta''`, `a_r = phi''`.
    pub fn from_body(acc: &BodyMotion, seat: [f64; 3]) -> Self {
        let [d_s, y_s, h_s] = seat;
        let vertical = acc[body::VERTICAL] + y_s * acc[body::ROLL] - d_s * acc[body::PITCH];
        let lateral = acc[body::LATERAL] - h_s * acc[body::ROLL];
        ComfortAccelerations {
            a_vs: vertical,
            a_ls: lateral,
            a_ps: acc[body::PITCH],
            a_rs: acc[body::ROLL],
            a_vb: vertical,
            a_lb: lateral,
            a_vf: vertical,
            a_lf: lateral,
        }
    }
}

/// What a model reports after a step (values at the end of the step).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct VehicleResponse {
    pub body_displacement: BodyMotion,
    pub body_velocity: BodyMotion,
    pub body_acceleration: BodyMotion,
    pub comfort: ComfortAccelerations,
    /// Vertical contact force ON THE BRIDGE per wheel (N, up positive: a resting vehicle
    /// gives negative values; zero when lifted off).
    pub wheel_force_z: [f64; WHEELS],
    /// Lateral contact force ON THE BRIDGE per wheel (N, LOCAL y).
    pub wheel_force_y: [f64; WHEELS],
    /// Lateral displacement of each wheel (m, local y), for the contact position.
    pub wheel_lateral_displacement: [f64; WHEELS],
    pub wheel_lifted: [bool; WHEELS],
}

/// A vehicle model the fleet can step. Implementations must not allocate in
/// [`VehicleModel::step`].
pub trait VehicleModel: Send + std::fmt::Debug {
    /// Short name of the model ("spatial_13dof", ...).
    fn model_name(&self) -> &'static str;
    /// Number of degrees of freedom.
    fn dof_count(&self) -> usize;
    /// Local `(x, y)` of each wheel's contact point relative to the CG (m), FL, FR, RL, RR.
    fn wheel_positions(&self) -> [[f64; 2]; WHEELS];
    /// Undamped natural frequencies on rigid ground (Hz), ascending.
    fn natural_frequencies_hz(&self) -> Vec<f64>;
    /// Highest natural frequency (Hz), cached: drives the sub-step rule.
    fn highest_frequency_hz(&self) -> f64;
    /// Puts the vehicle at rest in static equilibrium under a steady excitation (ground
    /// heights and lateral references, body loads, wheel forces; rates ignored), all wheels
    /// in contact.
    fn set_static_equilibrium(&mut self, excitation: &StepExcitation);
    /// Advances by `h` with the excitation at the end of the step; writes the response.
    fn step(
        &mut self,
        h: f64,
        excitation: &StepExcitation,
        out: &mut VehicleResponse,
    ) -> Result<(), Error> {
        self.advance(h, excitation)?;
        self.response(excitation, out);
        Ok(())
    }
    /// [`VehicleModel::step`] without writing the response: the fleet's sub-steps before the
    /// last one of a communication step need only [`VehicleModel::driver_state`].
    fn advance(&mut self, h: f64, excitation: &StepExcitation) -> Result<(), Error>;
    /// What the driver model reads (PHYSICS.md 12.4), local frame, equal to the response's
    /// values: `[body lateral displacement, body lateral velocity, body yaw rate]`.
    fn driver_state(&self) -> [f64; 3];
    /// The response of the current state (no stepping) for the given ground.
    fn response(&self, excitation: &StepExcitation, out: &mut VehicleResponse);
    /// Lift-off events per wheel (contact -> air transitions) since construction.
    fn liftoff_events(&self) -> [u64; WHEELS];
    /// Mass, damping, stiffness matrices on rigid ground with all wheels in contact.
    fn matrices(&self) -> (DMatrix<f64>, DMatrix<f64>, DMatrix<f64>);
    /// Length of the flat state.
    fn state_len(&self) -> usize;
    fn write_state(&self, out: &mut [f64]);
    fn read_state(&mut self, input: &[f64]) -> Result<(), Error>;
}

/// A spring-damper from a DOF to the ground (a lower spring of eq. (17)).
#[derive(Debug, Clone, Copy)]
pub(crate) struct GroundSpring {
    pub dof: usize,
    pub wheel: usize,
    pub vertical: bool,
    pub stiffness: f64,
    pub damping: f64,
}

const MASKS: usize = 1 << WHEELS;
const MAX_ACTIVE_SET_ITERATIONS: usize = 6;

/// Linear model `M u'' + C u' + K u = f` (M diagonal) with lower springs that can lose contact,
/// integrated by implicit Newmark-beta, average acceleration (beta = 1/4, gamma = 1/2).
/// The effective matrix `K + 2/h C + 4/h^2 M` is inverted once per step size and per
/// contact pattern (16 patterns), lazily, into preallocated storage.
#[derive(Debug, Clone)]
pub(crate) struct NewmarkCore<const D: usize> {
    pub mass: SVector<f64, D>,
    /// Without the ground springs.
    pub stiffness_free: SMatrix<f64, D, D>,
    pub damping_free: SMatrix<f64, D, D>,
    pub springs: Vec<GroundSpring>,
    /// Index into `springs` of each wheel's vertical and lateral lower spring.
    vertical_spring: [Option<usize>; WHEELS],
    lateral_spring: [Option<usize>; WHEELS],
    pub gravity: SVector<f64, D>,
    pub u: SVector<f64, D>,
    pub v: SVector<f64, D>,
    pub a: SVector<f64, D>,
    pub in_contact: [bool; WHEELS],
    pub liftoff_events: [u64; WHEELS],
    cached_h: f64,
    cache_valid: [bool; MASKS],
    cache: Box<[SMatrix<f64, D, D>; MASKS]>,
}

fn mask_of(contact: &[bool; WHEELS]) -> usize {
    contact
        .iter()
        .enumerate()
        .fold(0, |m, (i, &c)| if c { m | (1 << i) } else { m })
}

impl<const D: usize> NewmarkCore<D> {
    pub fn new(
        mass: SVector<f64, D>,
        stiffness_free: SMatrix<f64, D, D>,
        damping_free: SMatrix<f64, D, D>,
        springs: Vec<GroundSpring>,
        gravity: SVector<f64, D>,
    ) -> Self {
        let find = |w: usize, vertical: bool| {
            springs
                .iter()
                .position(|s| s.wheel == w && s.vertical == vertical)
        };
        let vertical_spring = std::array::from_fn(|w| find(w, true));
        let lateral_spring = std::array::from_fn(|w| find(w, false));
        NewmarkCore {
            mass,
            stiffness_free,
            damping_free,
            springs,
            vertical_spring,
            lateral_spring,
            gravity,
            u: SVector::zeros(),
            v: SVector::zeros(),
            a: SVector::zeros(),
            in_contact: [true; WHEELS],
            liftoff_events: [0; WHEELS],
            cached_h: f64::NAN,
            cache_valid: [false; MASKS],
            cache: Box::new([SMatrix::zeros(); MASKS]),
        }
    }

    /// Stiffness and damping with the ground springs of the wheels in contact.
    pub fn assembled(&self, contact: &[bool; WHEELS]) -> (SMatrix<f64, D, D>, SMatrix<f64, D, D>) {
        let mut k = self.stiffness_free;
        let mut c = self.damping_free;
        for s in &self.springs {
            if contact[s.wheel] {
                k[(s.dof, s.dof)] += s.stiffness;
                c[(s.dof, s.dof)] += s.damping;
            }
        }
        (k, c)
    }

    /// Force vector of the ground springs: sum of `k g + c g'` on the spring DOFs.
    fn add_ground_forces(
        &self,
        contact: &[bool; WHEELS],
        ground: &[WheelGround; WHEELS],
        f: &mut SVector<f64, D>,
    ) {
        for s in &self.springs {
            if contact[s.wheel] {
                let g = &ground[s.wheel];
                let (x, xd) = if s.vertical {
                    (g.z, g.z_rate)
                } else {
                    (g.y, g.y_rate)
                };
                f[s.dof] += s.stiffness * x + s.damping * xd;
            }
        }
    }

    /// Static equilibrium `K u = f_gravity + f_ground + extra` with all wheels in contact.
    pub fn set_static(&mut self, ground: &[WheelGround; WHEELS], extra: &SVector<f64, D>) {
        let contact = [true; WHEELS];
        let (k, _) = self.assembled(&contact);
        let mut f = self.gravity + extra;
        let still: [WheelGround; WHEELS] = std::array::from_fn(|w| WheelGround {
            z_rate: 0.0,
            y_rate: 0.0,
            ..ground[w]
        });
        self.add_ground_forces(&contact, &still, &mut f);
        let inverse =
            invert(&k).expect("stiffness with all wheels on the ground is positive definite");
        self.u = inverse * f;
        self.v = SVector::zeros();
        self.a = SVector::zeros();
        self.in_contact = contact;
    }

    /// Vertical force of wheel `w`'s lower vertical spring on the bridge (up positive) for
    /// a trial state, ignoring contact: `k (Z_s - z_g) + c (Z_s' - z_g')`, eq. (17).
    pub fn wheel_vertical_force(
        &self,
        w: usize,
        u: &SVector<f64, D>,
        v: &SVector<f64, D>,
        ground: &[WheelGround; WHEELS],
    ) -> f64 {
        match self.vertical_spring[w] {
            Some(i) => {
                let s = &self.springs[i];
                s.stiffness * (u[s.dof] - ground[w].z) + s.damping * (v[s.dof] - ground[w].z_rate)
            }
            None => 0.0,
        }
    }

    /// Lateral force of wheel `w`'s lower lateral spring on the bridge (local y).
    pub fn wheel_lateral_force(&self, w: usize, ground: &[WheelGround; WHEELS]) -> f64 {
        match self.lateral_spring[w] {
            Some(i) => {
                let s = &self.springs[i];
                s.stiffness * (self.u[s.dof] - ground[w].y)
                    + s.damping * (self.v[s.dof] - ground[w].y_rate)
            }
            None => 0.0,
        }
    }

    fn effective_inverse(&mut self, mask: usize, h: f64) -> Result<(), Error> {
        if self.cached_h != h {
            self.cached_h = h;
            self.cache_valid = [false; MASKS];
        }
        if !self.cache_valid[mask] {
            let contact: [bool; WHEELS] = std::array::from_fn(|w| mask & (1 << w) != 0);
            let (k, c) = self.assembled(&contact);
            let mut eff = k + c * (2.0 / h);
            for i in 0..D {
                eff[(i, i)] += 4.0 / (h * h) * self.mass[i];
            }
            self.cache[mask] = invert(&eff)
                .ok_or_else(|| invalid("Newmark", "h", h, "effective stiffness is singular"))?;
            self.cache_valid[mask] = true;
        }
        Ok(())
    }

    /// One implicit Newmark step (average acceleration) of length `h` with the ground and
    /// the external force `extra` at the end of the step. Lift-off: a wheel whose lower
    /// vertical spring would pull the deck (tension) loses both lower springs for the step;
    /// the contact pattern is iterated until consistent (active set).
    ///
    /// The right-hand side `f + M (a0 u + a2 v + a) + C (a1 u + v)` is split into the part
    /// without the ground springs, computed once per step, and the ground springs' terms
    /// (diagonal, on the spring DOFs), added per active-set pass: a pass costs one product
    /// with the cached effective inverse.
    pub fn step(
        &mut self,
        h: f64,
        ground: &[WheelGround; WHEELS],
        extra: &SVector<f64, D>,
    ) -> Result<(), Error> {
        if !(h.is_finite() && h > 0.0) {
            return Err(invalid(
                "vehicle step",
                "h",
                h,
                "must be finite and positive",
            ));
        }
        let mut contact = self.in_contact;
        let a0 = 4.0 / (h * h);
        let a2 = 4.0 / h;
        let a1 = 2.0 / h;
        let damp_arg = self.u * a1 + self.v;
        let inertia = self.u * a0 + self.v * a2 + self.a;
        let mut base = self.gravity + extra + self.mass.component_mul(&inertia);
        base.gemv(1.0, &self.damping_free, &damp_arg, 1.0);
        let (mut u1, mut v1, mut acc1) = (self.u, self.v, self.a);
        for _ in 0..MAX_ACTIVE_SET_ITERATIONS {
            let mask = mask_of(&contact);
            self.effective_inverse(mask, h)?;
            // Ground springs in contact: k g + c (g' + a1 u + v) on their DOF (eq. 17).
            let mut rhs = base;
            for s in &self.springs {
                if contact[s.wheel] {
                    let g = &ground[s.wheel];
                    let (x, xd) = if s.vertical {
                        (g.z, g.z_rate)
                    } else {
                        (g.y, g.y_rate)
                    };
                    rhs[s.dof] += s.stiffness * x + s.damping * (xd + damp_arg[s.dof]);
                }
            }
            u1.gemv(1.0, &self.cache[mask], &rhs, 0.0);
            let du = u1 - self.u;
            v1 = du * a1 - self.v;
            acc1 = du * a0 - self.v * a2 - self.a;
            let mut next = contact;
            for (w, c) in next.iter_mut().enumerate() {
                *c = self.wheel_vertical_force(w, &u1, &v1, ground) <= 0.0;
            }
            if next == contact {
                break;
            }
            contact = next;
        }
        for w in 0..WHEELS {
            if self.in_contact[w] && !contact[w] {
                self.liftoff_events[w] += 1;
            }
        }
        self.u = u1;
        self.v = v1;
        self.a = acc1;
        self.in_contact = contact;
        Ok(())
    }

    /// Undamped natural frequencies (Hz) on rigid ground, all wheels in contact:
    /// eigenvalues of M^-1/2 K M^-1/2.
    pub fn natural_frequencies_hz(&self) -> Vec<f64> {
        let (k, _) = self.assembled(&[true; WHEELS]);
        let mut a = DMatrix::<f64>::zeros(D, D);
        for i in 0..D {
            for j in 0..D {
                a[(i, j)] = k[(i, j)] / (self.mass[i] * self.mass[j]).sqrt();
            }
        }
        let eig = nalgebra::SymmetricEigen::new(a);
        let mut f: Vec<f64> = eig
            .eigenvalues
            .iter()
            .map(|&l| l.max(0.0).sqrt() / (2.0 * std::f64::consts::PI))
            .collect();
        f.sort_by(|a, b| a.total_cmp(b));
        f
    }

    pub fn matrices(&self) -> (DMatrix<f64>, DMatrix<f64>, DMatrix<f64>) {
        let (k, c) = self.assembled(&[true; WHEELS]);
        let m = DMatrix::from_diagonal(&nalgebra::DVector::from_iterator(
            D,
            self.mass.iter().copied(),
        ));
        let to_d = |x: &SMatrix<f64, D, D>| DMatrix::from_iterator(D, D, x.iter().copied());
        (m, to_d(&c), to_d(&k))
    }

    /// Flat state: u, v, a (3D), contact flags (4), lift-off events (4).
    pub const fn state_len() -> usize {
        3 * D + 2 * WHEELS
    }

    pub fn write_state(&self, out: &mut [f64]) {
        out[..D].copy_from_slice(self.u.as_slice());
        out[D..2 * D].copy_from_slice(self.v.as_slice());
        out[2 * D..3 * D].copy_from_slice(self.a.as_slice());
        for w in 0..WHEELS {
            out[3 * D + w] = if self.in_contact[w] { 1.0 } else { 0.0 };
            out[3 * D + WHEELS + w] = self.liftoff_events[w] as f64;
        }
    }

    pub fn read_state(&mut self, input: &[f64]) -> Result<(), Error> {
        if input.len() != Self::state_len() {
            return Err(Error::Length {
                what: "vehicle state",
                expected: Self::state_len(),
                got: input.len(),
            });
        }
        if let Some((i, v)) = input.iter().enumerate().find(|(_, v)| !v.is_finite()) {
            return Err(invalid(
                "vehicle state",
                &format!("state[{i}]"),
                v,
                "must be finite",
            ));
        }
        for w in 0..WHEELS {
            let flag = input[3 * D + w];
            if flag != 0.0 && flag != 1.0 {
                return Err(invalid(
                    "vehicle state",
                    &format!("contact flag[{w}]"),
                    flag,
                    "must be 0 or 1",
                ));
            }
            let events = input[3 * D + WHEELS + w];
            if events < 0.0 || events.fract() != 0.0 {
                return Err(invalid(
                    "vehicle state",
                    &format!("lift-off count[{w}]"),
                    events,
                    "must be a non-negative integer",
                ));
            }
        }
        self.u.copy_from_slice(&input[..D]);
        self.v.copy_from_slice(&input[D..2 * D]);
        self.a.copy_from_slice(&input[2 * D..3 * D]);
        for w in 0..WHEELS {
            self.in_contact[w] = input[3 * D + w] == 1.0;
            self.liftoff_events[w] = input[3 * D + WHEELS + w] as u64;
        }
        Ok(())
    }
}

/// Gauss-Jordan inversion with partial pivoting of a small fixed-size matrix (no allocation).
pub(crate) fn invert<const D: usize>(m: &SMatrix<f64, D, D>) -> Option<SMatrix<f64, D, D>> {
    let mut a = *m;
    let mut inv = SMatrix::<f64, D, D>::identity();
    let scale = m.iter().fold(0.0_f64, |s, v| s.max(v.abs()));
    for col in 0..D {
        let mut pivot = col;
        for r in col + 1..D {
            if a[(r, col)].abs() > a[(pivot, col)].abs() {
                pivot = r;
            }
        }
        if a[(pivot, col)].abs() <= 1e-14 * scale {
            return None;
        }
        a.swap_rows(col, pivot);
        inv.swap_rows(col, pivot);
        let p = 1.0 / a[(col, col)];
        for j in 0..D {
            a[(col, j)] *= p;
            inv[(col, j)] *= p;
        }
        for r in 0..D {
            if r != col {
                let factor = a[(r, col)];
                if factor != 0.0 {
                    for j in 0..D {
                        a[(r, j)] -= factor * a[(col, j)];
                        inv[(r, j)] -= factor * inv[(col, j)];
                    }
                }
            }
        }
    }
    Some(inv)
}
