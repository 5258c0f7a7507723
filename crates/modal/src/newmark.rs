//! Newmark-beta time integration of uncoupled modal equations
//!
//! ```text
//! q̈_i + 2 ξ_i ω_i q̇_i + ω_i² q_i = f_i(t)        (mass-normalised modes, unit modal mass)
//! ```
//!
//! Newmark (1959), "A method of computation for structural dynamics", J. Eng. Mech. Div.
//! ASCE 85(EM3); written here in the acceleration ("effective mass") form, which is the same
//! scheme as the displacement form of Chopra, *Dynamics of Structures*, Table 5.4.2:
//!
//! ```text
//! predictors  q*  = q_n + h q̇_n + h² (½ − β) q̈_n
//!             q̇*  = q̇_n + h (1 − γ) q̈_n
//! equilibrium q̈_{n+1} = (f_{n+1} − c q̇* − k q*) / (1 + γ h c + β h² k),  c = 2ξω, k = ω²
//! correctors  q_{n+1} = q* + β h² q̈_{n+1},  q̇_{n+1} = q̇* + γ h q̈_{n+1}
//! ```
//!
//! The modal problem is diagonal, so each mode is a scalar update; the per-mode factor
//! `1 / (1 + γ h c + β h² k)` (the inverse effective mass) is recomputed in place whenever
//! the step size changes, so a variable step never allocates.
//!
//! Time convention (INTERFACE.md "Time convention"): the force passed to [`ModalNewmark::step`]
//! is the modal force at the **end** of the step, `t + h`; after the step the state is at
//! `t + h`.
//!
//! Accuracy (average acceleration, β = ¼, γ = ½): for an undamped mode the scheme is an
//! exact rotation of `(ω q, q̇)` by the angle `ω̄ h = 2 atan(ω h / 2)` per step, so energy is
//! conserved and the period is elongated, `T̄ / T = (ω h / 2) / atan(ω h / 2) ≈ 1 + (ω h)² / 12`
//! (Chopra, Dynamics of Structures, §5.5.2, Fig. 5.5.2).

use serde::{Deserialize, Serialize};

use crate::error::{invalid, Error};

/// The two Newmark parameters.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct NewmarkParams {
    /// β: weight of the end-of-step acceleration in the displacement update.
    pub beta: f64,
    /// γ: weight of the end-of-step acceleration in the velocity update.
    pub gamma: f64,
}

impl Default for NewmarkParams {
    fn default() -> Self {
        Self::AVERAGE_ACCELERATION
    }
}

impl NewmarkParams {
    /// Constant average acceleration (trapezoidal rule): β = ¼, γ = ½, unconditionally
    /// stable, no numerical damping (PHYSICS.md §7).
    pub const AVERAGE_ACCELERATION: Self = Self {
        beta: 0.25,
        gamma: 0.5,
    };
    /// Linear acceleration: β = ⅙, γ = ½, stable for ω h ≤ √12 ≈ 3.46.
    pub const LINEAR_ACCELERATION: Self = Self {
        beta: 1.0 / 6.0,
        gamma: 0.5,
    };

    /// Checks the parameters: finite, γ ≥ ½ (γ < ½ gives negative numerical damping, an
    /// unbounded growth), 0 ≤ β ≤ ½.
    pub fn validate(&self) -> Result<(), Error> {
        if !(self.gamma.is_finite() && (0.5..=1.0).contains(&self.gamma)) {
            return Err(invalid(
                "newmark.gamma",
                self.gamma,
                "must lie in [0.5, 1] (gamma < 0.5 is unstable)",
            ));
        }
        if !(self.beta.is_finite() && (0.0..=0.5).contains(&self.beta)) {
            return Err(invalid("newmark.beta", self.beta, "must lie in [0, 0.5]"));
        }
        Ok(())
    }

    /// Whether the scheme is stable for any step: 2β ≥ γ ≥ ½ (Chopra, Dynamics of
    /// Structures, §5.5.1).
    pub fn is_unconditionally_stable(&self) -> bool {
        2.0 * self.beta >= self.gamma && self.gamma >= 0.5
    }

    /// Largest stable `ω h` of an undamped mode: `1 / sqrt(γ/2 − β)` (Chopra, Dynamics of
    /// Structures, eq. 5.5.1); infinite for an unconditionally stable scheme.
    pub fn critical_omega_h(&self) -> f64 {
        if self.is_unconditionally_stable() {
            f64::INFINITY
        } else {
            1.0 / (0.5 * self.gamma - self.beta).sqrt()
        }
    }
}

/// Newmark-beta integrator of `n` uncoupled, mass-normalised modal equations.
#[derive(Debug, Clone)]
pub struct ModalNewmark {
    params: NewmarkParams,
    /// ω_i (rad/s).
    omega: Vec<f64>,
    /// c_i = 2 ξ_i ω_i (1/s).
    damping: Vec<f64>,
    /// k_i = ω_i² (1/s²).
    stiffness: Vec<f64>,
    q: Vec<f64>,
    q_dot: Vec<f64>,
    q_ddot: Vec<f64>,
    time: f64,
    /// Step size the factors below were computed for (NaN before the first step).
    factors_h: f64,
    /// 1 / (1 + γ h c_i + β h² k_i) for `factors_h`.
    inverse_effective_mass: Vec<f64>,
}

impl ModalNewmark {
    /// An integrator at rest at t = 0 for modes of the given natural frequencies (Hz) and
    /// damping ratios.
    pub fn new(
        frequencies_hz: &[f64],
        damping_ratios: &[f64],
        params: NewmarkParams,
    ) -> Result<Self, Error> {
        params.validate()?;
        if frequencies_hz.is_empty() {
            return Err(invalid("frequencies_hz", "[]", "need at least one mode"));
        }
        if damping_ratios.len() != frequencies_hz.len() {
            return Err(invalid(
                "damping_ratios.len()",
                damping_ratios.len(),
                &format!(
                    "must equal the number of frequencies, {}",
                    frequencies_hz.len()
                ),
            ));
        }
        for (i, &f) in frequencies_hz.iter().enumerate() {
            if !(f.is_finite() && f > 0.0) {
                return Err(invalid(
                    format!("frequencies_hz[{i}]"),
                    f,
                    "must be finite and positive",
                ));
            }
        }
        for (i, &xi) in damping_ratios.iter().enumerate() {
            if !(xi.is_finite() && (0.0..1.0).contains(&xi)) {
                return Err(invalid(
                    format!("damping_ratios[{i}]"),
                    xi,
                    "must lie in [0, 1)",
                ));
            }
        }
        let n = frequencies_hz.len();
        let omega: Vec<f64> = frequencies_hz
            .iter()
            .map(|f| 2.0 * std::f64::consts::PI * f)
            .collect();
        let damping = omega
            .iter()
            .zip(damping_ratios)
            .map(|(w, xi)| 2.0 * xi * w)
            .collect();
        let stiffness = omega.iter().map(|w| w * w).collect();
        Ok(Self {
            params,
            omega,
            damping,
            stiffness,
            q: vec![0.0; n],
            q_dot: vec![0.0; n],
            q_ddot: vec![0.0; n],
            time: 0.0,
            factors_h: f64::NAN,
            inverse_effective_mass: vec![0.0; n],
        })
    }

    /// Number of modes.
    pub fn mode_count(&self) -> usize {
        self.q.len()
    }

    /// The Newmark parameters.
    pub fn params(&self) -> NewmarkParams {
        self.params
    }

    /// Natural circular frequencies ω_i (rad/s).
    pub fn omega(&self) -> &[f64] {
        &self.omega
    }

    /// Modal displacements q at [`Self::time`].
    pub fn q(&self) -> &[f64] {
        &self.q
    }

    /// Modal velocities q̇.
    pub fn q_dot(&self) -> &[f64] {
        &self.q_dot
    }

    /// Modal accelerations q̈.
    pub fn q_ddot(&self) -> &[f64] {
        &self.q_ddot
    }

    /// Time of the state (s).
    pub fn time(&self) -> f64 {
        self.time
    }

    /// Total modal energy Σ ½ q̇² + ½ ω² q² (J per unit modal mass).
    pub fn energy(&self) -> f64 {
        self.q
            .iter()
            .zip(&self.q_dot)
            .zip(&self.stiffness)
            .map(|((q, v), k)| 0.5 * v * v + 0.5 * k * q * q)
            .sum()
    }

    /// Sets the state at time `t0` from displacements, velocities and the modal force at
    /// `t0`; the acceleration follows from equilibrium, q̈ = f − c q̇ − k q.
    pub fn set_initial_conditions(
        &mut self,
        t0: f64,
        q0: &[f64],
        q_dot0: &[f64],
        force0: &[f64],
    ) -> Result<(), Error> {
        let n = self.mode_count();
        check_vector("q0", q0, n)?;
        check_vector("q_dot0", q_dot0, n)?;
        check_vector("force0", force0, n)?;
        if !t0.is_finite() {
            return Err(invalid("t0", t0, "must be finite"));
        }
        self.time = t0;
        self.q.copy_from_slice(q0);
        self.q_dot.copy_from_slice(q_dot0);
        for i in 0..n {
            self.q_ddot[i] = force0[i] - self.damping[i] * q_dot0[i] - self.stiffness[i] * q0[i];
        }
        Ok(())
    }

    /// Recomputes the per-mode inverse effective mass for step `h` if it differs from the
    /// last one (no allocation). Errors if `h` is not positive and finite, or exceeds the
    /// stability limit of a conditionally stable scheme.
    fn prepare_step(&mut self, h: f64) -> Result<(), Error> {
        if h.to_bits() == self.factors_h.to_bits() {
            return Ok(());
        }
        if !(h.is_finite() && h > 0.0) {
            return Err(invalid("h", h, "step size must be finite and positive"));
        }
        let limit = self.params.critical_omega_h();
        let omega_max = self.omega.iter().fold(0.0_f64, |a, &b| a.max(b));
        if omega_max * h > limit {
            return Err(invalid(
                "h",
                h,
                &format!(
                    "omega_max h = {} exceeds the stability limit {limit} of this Newmark scheme",
                    omega_max * h
                ),
            ));
        }
        let NewmarkParams { beta, gamma } = self.params;
        for i in 0..self.omega.len() {
            self.inverse_effective_mass[i] =
                1.0 / (1.0 + gamma * h * self.damping[i] + beta * h * h * self.stiffness[i]);
        }
        self.factors_h = h;
        Ok(())
    }

    /// Advances from `t` to `t + h` with the modal force `force` at `t + h`.
    pub fn step(&mut self, h: f64, force: &[f64]) -> Result<(), Error> {
        if force.len() != self.mode_count() {
            return Err(invalid(
                "force.len()",
                force.len(),
                &format!("must equal the number of modes, {}", self.mode_count()),
            ));
        }
        let k = self.begin_step(h)?;
        // The arithmetic of `advance_mode`, over slices of one length so that the loop
        // has no bounds checks and vectorises.
        let n = self.mode_count();
        let (q, v, a) = (
            &mut self.q[..n],
            &mut self.q_dot[..n],
            &mut self.q_ddot[..n],
        );
        let (c, stiffness, m_inv, f) = (
            &self.damping[..n],
            &self.stiffness[..n],
            &self.inverse_effective_mass[..n],
            &force[..n],
        );
        for i in 0..n {
            // Newmark (1959) predictors, equilibrium at t + h, correctors.
            let q_pred = q[i] + k.h * v[i] + k.a1 * a[i];
            let v_pred = v[i] + k.a2 * a[i];
            let a_new = (f[i] - c[i] * v_pred - stiffness[i] * q_pred) * m_inv[i];
            q[i] = q_pred + k.b1 * a_new;
            v[i] = v_pred + k.b2 * a_new;
            a[i] = a_new;
        }
        self.end_step(&k);
        Ok(())
    }

    /// The first part of a step split by mode (the bridge stepper advances each block of
    /// modes as soon as its force is known): validates `h`, updates the factors, and gives
    /// the coefficients for [`Self::advance_mode`]. Every mode must then be advanced once,
    /// and [`Self::end_step`] called.
    pub(crate) fn begin_step(&mut self, h: f64) -> Result<StepCoefficients, Error> {
        self.prepare_step(h)?;
        let NewmarkParams { beta, gamma } = self.params;
        Ok(StepCoefficients {
            h,
            a1: h * h * (0.5 - beta),
            a2: h * (1.0 - gamma),
            b1: beta * h * h,
            b2: gamma * h,
        })
    }

    /// Advances mode `i` with its force `f` at `t + h` (the same arithmetic as the loop of
    /// [`Self::step`]).
    #[inline(always)]
    pub(crate) fn advance_mode(&mut self, k: &StepCoefficients, i: usize, f: f64) {
        let (q, v, a) = (self.q[i], self.q_dot[i], self.q_ddot[i]);
        // Newmark (1959) predictors, equilibrium at t + h, correctors.
        let q_pred = q + k.h * v + k.a1 * a;
        let v_pred = v + k.a2 * a;
        let a_new = (f - self.damping[i] * v_pred - self.stiffness[i] * q_pred)
            * self.inverse_effective_mass[i];
        self.q[i] = q_pred + k.b1 * a_new;
        self.q_dot[i] = v_pred + k.b2 * a_new;
        self.q_ddot[i] = a_new;
    }

    /// Ends a step split by mode ([`Self::begin_step`]).
    pub(crate) fn end_step(&mut self, k: &StepCoefficients) {
        self.time += k.h;
    }

    /// Length of the flat state: q, q̇, q̈ (n each) and the time.
    pub fn state_len(&self) -> usize {
        3 * self.mode_count() + 1
    }

    /// Writes `[q.., q̇.., q̈.., time]` into `out` (length [`Self::state_len`]).
    ///
    /// # Panics
    /// If `out` has the wrong length (a programming error of the caller).
    pub fn write_state(&self, out: &mut [f64]) {
        let n = self.mode_count();
        assert_eq!(out.len(), self.state_len(), "state buffer length");
        out[..n].copy_from_slice(&self.q);
        out[n..2 * n].copy_from_slice(&self.q_dot);
        out[2 * n..3 * n].copy_from_slice(&self.q_ddot);
        out[3 * n] = self.time;
    }

    /// Restores a state written by [`Self::write_state`]; stepping on from it gives
    /// bit-identical results to stepping on from the original.
    pub fn read_state(&mut self, input: &[f64]) -> Result<(), Error> {
        if input.len() != self.state_len() {
            return Err(invalid(
                "state.len()",
                input.len(),
                &format!("must be {}", self.state_len()),
            ));
        }
        if let Some(i) = input.iter().position(|v| !v.is_finite()) {
            return Err(invalid(format!("state[{i}]"), input[i], "must be finite"));
        }
        let n = self.mode_count();
        self.q.copy_from_slice(&input[..n]);
        self.q_dot.copy_from_slice(&input[n..2 * n]);
        self.q_ddot.copy_from_slice(&input[2 * n..3 * n]);
        self.time = input[3 * n];
        Ok(())
    }
}

/// The per-step coefficients of Newmark's predictors and correctors for one `h`.
#[derive(Debug, Clone, Copy)]
pub(crate) struct StepCoefficients {
    h: f64,
    /// h² (½ − β), h (1 − γ): predictors.
    a1: f64,
    a2: f64,
    /// β h², γ h: correctors.
    b1: f64,
    b2: f64,
}

fn check_vector(name: &str, v: &[f64], n: usize) -> Result<(), Error> {
    if v.len() != n {
        return Err(invalid(
            format!("{name}.len()"),
            v.len(),
            &format!("must equal the number of modes, {n}"),
        ));
    }
    if let Some(i) = v.iter().position(|x| !x.is_finite()) {
        return Err(invalid(format!("{name}[{i}]"), v[i], "must be finite"));
    }
    Ok(())
}
