//! The stability verdict of a loop, as a gimbal engineer judges it on the bench: from the time
//! response of the linear loop, which the margins alone cannot settle for these loops.

use crate::gimbal_controller::AxisController;
use crate::simulate::{AxisLoop, AxisSim, SimTiming};

/// Whether the loop of `axis` is stable, judged as a gimbal engineer would on the bench: kick
/// the linear loop (friction, noise, bias and saturation removed; a friction feedforward keeps
/// its viscous term) with a unit rate-error impulse
/// and check that the response dies out: its peak over the last half second of 3 s must be
/// below a tenth of its peak over the first half second. Frequency-domain margins cannot say
/// this alone for these loops: with two integrators a too-high gain leaves the phase crossing
/// above |L| = 1, where the gain margin reads as a safe reduction margin.
pub fn loop_is_stable(axis: &AxisLoop, timing: &SimTiming) -> bool {
    let mut lin = *axis;
    lin.plant.friction.static_nm = 0.0;
    lin.plant.friction.coulomb_nm = 0.0;
    lin.torque_limit_nm = f64::INFINITY;
    lin.gyro.noise_density_rad_s_sqrt_hz = 0.0;
    lin.gyro.bias_rad_s = 0.0;
    // The friction feedforward's linear part (its viscous term) is part of the loop.
    if let Some(f) = lin.remedies.friction_compensation.as_mut() {
        f.coulomb_nm = 0.0;
        f.encoder_resolution_rad = 0.0;
    }
    if let Some(b) = lin.remedies.base_rate_feedforward.as_mut() {
        b.coulomb_nm = 0.0;
    }
    let Ok(mut sim) = AxisSim::new(&lin, timing, 0.0, 0, 0) else {
        return false;
    };
    let mut controller = AxisController::new(&lin, timing.loop_rate_hz);
    let base = vec![0.0; sim.sub_steps() + 1];
    let periods = (3.0 * timing.loop_rate_hz).round() as usize;
    let half = periods / 6;
    let (mut early, mut late) = (0.0f64, 0.0f64);
    for k in 0..periods {
        let kick = if k == 0 { 1.0 } else { 0.0 };
        let joint = sim.state().angle_rad - sim.base_angle_rad();
        let measured = sim.sample_gyro();
        let command = controller.command(kick - measured, measured, joint, measured);
        sim.advance(command, &base);
        let r = sim.state().rate_rad_s.abs();
        if !r.is_finite() {
            return false;
        }
        if k < half {
            early = early.max(r);
        } else if k >= periods - half {
            late = late.max(r);
        }
    }
    early > 0.0 && late < 0.1 * early
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::simulate::tests::{TIMING, pan_loop};

    #[test]
    fn stability_is_judged_from_the_loop_response() {
        let good = pan_loop(true);
        assert!(loop_is_stable(&good, &TIMING));
        // Raising the gain until the delay-limited loop goes unstable; the gain margin alone
        // would call the highest of these safe (phase crossing with |L| > 1).
        let mut verdicts = Vec::new();
        for factor in [0.5, 1.5, 1000.0] {
            let mut l = good;
            l.controller.kp_nm_s_per_rad *= factor;
            verdicts.push(loop_is_stable(&l, &TIMING));
        }
        // 1.5x: crossover near 300 Hz with the phase margin gone (-72°); 1000x: |L| > 1 over
        // the whole sweep, gain margin "infinite".
        assert_eq!(verdicts, [true, false, false]);
    }
}
