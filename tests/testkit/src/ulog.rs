//! Small PX4 ULog files built in memory, for the readers' tests.

/// The PX4 ULog format line of `sensor_combined` as this tool reads it.
pub const SENSOR_COMBINED_FORMAT: &str = "sensor_combined:uint64_t timestamp;float[3] gyro_rad;";

/// One ULog message: u16 size, u8 type, payload.
fn ulog_message(out: &mut Vec<u8>, kind: u8, payload: &[u8]) {
    out.extend((payload.len() as u16).to_le_bytes());
    out.push(kind);
    out.extend(payload);
}

/// A PX4 ULog (version 1: file header, flag bits, a format definition `format`, its
/// subscription, then `n` data messages at `rate_hz`). `sample(i)` gives the data payload
/// after the message id (for [`SENSOR_COMBINED_FORMAT`]: u64 timestamp µs, three f32).
pub fn ulog_bytes(format: &str, n: usize, sample: impl Fn(usize) -> Vec<u8>) -> Vec<u8> {
    let mut out = b"ULog\x01\x12\x35".to_vec();
    out.push(1); // version
    out.extend(0u64.to_le_bytes()); // start time, µs
    ulog_message(&mut out, b'B', &[0u8; 40]); // flag bits: no incompatible flags, no appendix
    ulog_message(&mut out, b'F', format.as_bytes());
    let name = format.split(':').next().unwrap_or_default();
    let mut add = vec![0u8]; // multi_id
    add.extend(0u16.to_le_bytes()); // msg_id
    add.extend(name.as_bytes());
    ulog_message(&mut out, b'A', &add);
    for i in 0..n {
        let mut data = 0u16.to_le_bytes().to_vec();
        data.extend(sample(i));
        ulog_message(&mut out, b'D', &data);
    }
    out
}

/// A `sensor_combined` sample payload: timestamp µs and gyro_rad.
pub fn sensor_combined(t_us: u64, xyz: [f32; 3]) -> Vec<u8> {
    let mut p = t_us.to_le_bytes().to_vec();
    for v in xyz {
        p.extend(v.to_le_bytes());
    }
    p
}
