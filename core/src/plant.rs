//! One gimbal axis: inertia on a bearing with stick-slip friction, driven by the motor and
//! dragged by the drone's (base's) rotation (paper §2.4, Table 4).
//!
//! The bearing couples gimbal and base through friction of the *relative* rate v = ω − ω_base:
//! viscous `c·v`, Coulomb `F_c·sgn(v)` while slipping, and sticking — gimbal and base turning
//! together — while the torque needed to keep them together stays below the breakaway (static)
//! friction `F_s`. That is Karnopp's model: it holds a stationary gimbal under sub-breakaway
//! torque instead of chattering as a bare `sign()` would. The friction torque is the paper's
//! disturbance torque T_d. The LOS angle is the gimbal's inertial angle.

use serde::{Deserialize, Serialize};

/// Bearing friction between base and gimbal.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Friction {
    /// Breakaway torque F_s, N·m (Table 4 "static friction", Eq. 5).
    pub static_nm: f64,
    /// Kinetic (Coulomb) torque F_c while slipping, N·m (≤ F_s).
    pub coulomb_nm: f64,
    /// Viscous coefficient c, N·m·s/rad (Table 4).
    pub viscous_nm_s_per_rad: f64,
}

/// The mechanics of one axis.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AxisPlant {
    /// Moment of inertia about the axis, kg·m² (Table 4; the paper's "kg.mm²" is a misprint).
    pub inertia_kg_m2: f64,
    pub friction: Friction,
}

/// State of an axis, inertial frame.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct AxisState {
    /// Inertial angle of the gimbal (the LOS angle), rad.
    pub angle_rad: f64,
    /// Inertial rate of the gimbal, rad/s.
    pub rate_rad_s: f64,
    /// True while the bearing sticks (gimbal turning with the base).
    pub stuck: bool,
}

/// What one step did.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct StepReport {
    /// Friction torque on the gimbal at the end of the step, N·m (the disturbance torque T_d).
    pub friction_nm: f64,
}

impl AxisPlant {
    /// Friction torque on the gimbal while slipping at relative rate `v` in direction `sign`.
    fn slip_friction(&self, v: f64, sign: f64) -> f64 {
        -self.friction.viscous_nm_s_per_rad * v - self.friction.coulomb_nm * sign
    }

    /// Advance `dt` seconds; see [`FixedStep::step`]. For loops, build a [`FixedStep`] once.
    pub fn step(
        &self,
        state: &mut AxisState,
        torque_nm: f64,
        base0_rad_s: f64,
        base1_rad_s: f64,
        dt: f64,
    ) -> StepReport {
        FixedStep::new(*self, dt).step(state, torque_nm, base0_rad_s, base1_rad_s)
    }
}

/// An [`AxisPlant`] integrated at a fixed step, with the step's exponential computed once:
/// the simulation takes millions of steps and `exp` would otherwise be a fifth of its time.
#[derive(Debug, Clone, Copy)]
pub struct FixedStep {
    plant: AxisPlant,
    dt: f64,
    /// α = c/J, the viscous decay rate, 1/s.
    alpha: f64,
    /// e^{−α·dt}.
    decay: f64,
    /// Reciprocals and the angle gain (1 − e^{−α·dt})/α, so a step multiplies instead of divides.
    inv_dt: f64,
    inv_j: f64,
    inv_alpha: f64,
    decay_angle_s: f64,
}

impl FixedStep {
    pub fn new(plant: AxisPlant, dt: f64) -> Self {
        let alpha = plant.friction.viscous_nm_s_per_rad / plant.inertia_kg_m2;
        let decay = (-alpha * dt).exp();
        Self {
            plant,
            dt,
            alpha,
            decay,
            inv_dt: 1.0 / dt,
            inv_j: 1.0 / plant.inertia_kg_m2,
            inv_alpha: 1.0 / alpha,
            decay_angle_s: (1.0 - decay) / alpha,
        }
    }

    /// Advance one step with the motor torque held at `torque_nm` and the base rate moving
    /// linearly from `base0_rad_s` to `base1_rad_s`. Both modes are integrated exactly; the only
    /// approximation is that a stick/slip transition takes effect at the end of the step.
    pub fn step(
        &self,
        state: &mut AxisState,
        torque_nm: f64,
        base0_rad_s: f64,
        base1_rad_s: f64,
    ) -> StepReport {
        let (plant, dt, alpha) = (&self.plant, self.dt, self.alpha);
        let j = plant.inertia_kg_m2;
        let base_accel = (base1_rad_s - base0_rad_s) * self.inv_dt;
        // Friction needed for the gimbal to follow the base exactly.
        let hold = j * base_accel - torque_nm;
        if state.stuck {
            if hold.abs() <= plant.friction.static_nm {
                state.angle_rad += 0.5 * (base0_rad_s + base1_rad_s) * dt;
                state.rate_rad_s = base1_rad_s;
                return StepReport { friction_nm: hold };
            }
            state.stuck = false;
        }
        let v0 = state.rate_rad_s - base0_rad_s;
        // Slip direction: that of v, or at breakaway the way the net torque pushes.
        let sign = if v0 != 0.0 {
            v0.signum()
        } else {
            (-hold).signum()
        };
        // Within the step the slip dynamics are linear, ω' = −α ω + α ω_base(t) + u with
        // u = (T − F_c·sign)/J and ω_base linear in t: solved exactly.
        let u = (torque_nm - plant.friction.coulomb_nm * sign) * self.inv_j;
        let w0 = state.rate_rad_s;
        let (w1, angle_step) = if alpha * dt > 1e-12 {
            // ω(t) = p0 + a·t + (ω0 − p0)·e^{−αt}, p0 = ω_base(0) + (u − a)/α.
            let p0 = base0_rad_s + (u - base_accel) * self.inv_alpha;
            let w1 = p0 + base_accel * dt + (w0 - p0) * self.decay;
            let angle = p0 * dt + 0.5 * base_accel * dt * dt + (w0 - p0) * self.decay_angle_s;
            (w1, angle)
        } else {
            // No viscous friction: constant acceleration u.
            (w0 + u * dt, w0 * dt + 0.5 * u * dt * dt)
        };
        state.angle_rad += angle_step;
        state.rate_rad_s = w1;
        let v1 = w1 - base1_rad_s;
        if v1 == 0.0 || v1.signum() != sign {
            // The relative rate reached zero within the step: stick if friction can hold it.
            if hold.abs() <= plant.friction.static_nm {
                state.stuck = true;
                state.rate_rad_s = base1_rad_s;
                return StepReport { friction_nm: hold };
            }
        }
        StepReport {
            friction_nm: plant.slip_friction(v1, v1.signum()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn table4_pan() -> AxisPlant {
        AxisPlant {
            inertia_kg_m2: 0.001670,
            friction: Friction {
                static_nm: 0.00144,
                coulomb_nm: 0.00144,
                viscous_nm_s_per_rad: 0.0017,
            },
        }
    }

    #[test]
    fn stick_slip_holds_a_stationary_gimbal_under_sub_breakaway_torque() {
        let plant = table4_pan();
        let mut s = AxisState {
            stuck: true,
            ..Default::default()
        };
        // 90 % of breakaway, alternating sign every 10 ms, for 1 s at 10 kHz: never moves.
        for i in 0..10_000 {
            let torque = if (i / 100) % 2 == 0 { 0.9 } else { -0.9 } * plant.friction.static_nm;
            let r = plant.step(&mut s, torque, 0.0, 0.0, 1e-4);
            assert!(s.stuck, "step {i}");
            assert!((r.friction_nm + torque).abs() < 1e-15);
        }
        assert_eq!(s.angle_rad, 0.0);
        assert_eq!(s.rate_rad_s, 0.0);
        // Above breakaway it slips, and it accelerates with (T - F_c) / J.
        let torque = 1.5 * plant.friction.static_nm;
        plant.step(&mut s, torque, 0.0, 0.0, 1e-4);
        assert!(!s.stuck);
        let expect = (torque - plant.friction.coulomb_nm) / plant.inertia_kg_m2 * 1e-4;
        assert!(
            (s.rate_rad_s - expect).abs() < 1e-3 * expect,
            "{} vs {expect}",
            s.rate_rad_s
        );
    }

    #[test]
    fn a_stuck_gimbal_turns_with_the_base() {
        let plant = table4_pan();
        let mut s = AxisState {
            stuck: true,
            ..Default::default()
        };
        // A slow base swing needs little torque to follow: the bearing drags the gimbal along.
        let dt = 1e-4;
        let base = |t: f64| 0.05 * (std::f64::consts::TAU * 0.5 * t).sin();
        for i in 0..20_000 {
            let t = i as f64 * dt;
            plant.step(&mut s, 0.0, base(t), base(t + dt), dt);
        }
        assert!(s.stuck);
        assert!((s.rate_rad_s - base(2.0)).abs() < 1e-12);
    }

    #[test]
    fn viscous_only_plant_matches_the_analytic_step_response() {
        // J ω' = T - c ω: ω(t) = T/c (1 - e^{-c t / J}).
        let mut plant = table4_pan();
        plant.friction.static_nm = 0.0;
        plant.friction.coulomb_nm = 0.0;
        let (j, c, torque) = (
            plant.inertia_kg_m2,
            plant.friction.viscous_nm_s_per_rad,
            1e-3,
        );
        let mut s = AxisState::default();
        let dt = 1e-4;
        for _ in 0..20_000 {
            plant.step(&mut s, torque, 0.0, 0.0, dt);
        }
        let t = 2.0;
        let w = torque / c * (1.0 - (-c * t / j).exp());
        let theta = torque / c * (t - j / c * (1.0 - (-c * t / j).exp()));
        assert!((s.rate_rad_s - w).abs() < 1e-9 * w);
        assert!((s.angle_rad - theta).abs() < 1e-9 * theta);
    }
}
