//! Random stream ids. Every random draw of a run comes from ChaCha8 seeded with `(seed, stream)`;
//! the stream picks what is drawn. Each consumer — `eots synth`, `standardize`'s re-synthesis,
//! `simulate`, `tune`, the `disturbance_source` and `gimbal_plant` nodes — takes its stream from
//! here, so a node drawing one stream draws the bits the in-process simulation draws (lockstep
//! over DDS equals `eots simulate`, bit for bit, because of this table), and [`rng`] makes the
//! generator.

use rand_chacha::ChaCha8Rng;
use rand_chacha::rand_core::SeedableRng;

use crate::gimbal_config::GimbalAxis;
use crate::series::BodyAxis;

/// The generator of stream `stream` of `seed`.
pub fn rng(seed: u64, stream: u64) -> ChaCha8Rng {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(stream);
    rng
}

/// The disturbance (Eq. 3 phases, random-phase lines) about body axis `axis`: 0 roll, 1 pitch,
/// 2 yaw.
pub fn disturbance(axis: BodyAxis) -> u64 {
    axis.index() as u64
}

/// The gyro noise of gimbal axis `axis`: 16 pan, 17 tilt, clear of the disturbance streams.
pub fn gyro_noise(axis: GimbalAxis) -> u64 {
    16 + axis as u64
}

/// The INS attitude error about body axis `axis` (the pointing loop's estimate): 24 roll,
/// 25 pitch, 26 yaw.
pub fn ins_error(axis: BodyAxis) -> u64 {
    24 + axis.index() as u64
}

/// The video tracker's measurement noise on gimbal axis `axis`: 40 pan, 41 tilt.
pub fn tracker_noise(axis: GimbalAxis) -> u64 {
    40 + axis as u64
}

/// The plant variants `eots tune --robust` draws (drawn from its own `--seed`).
pub const ROBUST_VARIANTS: u64 = 32;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_stream_is_distinct() {
        let mut ids: Vec<u64> = BodyAxis::ALL.iter().map(|&a| disturbance(a)).collect();
        ids.extend(GimbalAxis::ALL.iter().map(|&a| gyro_noise(a)));
        ids.extend(BodyAxis::ALL.iter().map(|&a| ins_error(a)));
        ids.extend(GimbalAxis::ALL.iter().map(|&a| tracker_noise(a)));
        ids.push(ROBUST_VARIANTS);
        let n = ids.len();
        ids.sort();
        ids.dedup();
        assert_eq!(ids.len(), n);
        // The ids are part of every recorded seed's meaning: they must never change.
        assert_eq!(ids, [0, 1, 2, 16, 17, 24, 25, 26, 32, 40, 41]);
    }
}
