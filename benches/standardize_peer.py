#!/usr/bin/env python3
"""The Python peer of `eots standardize` for benches/psd_vs_scipy.py: the same computation with
the libraries a gimbal engineer would reach for, rosbags to read the bag and scipy for the PSD.

    standardize_peer.py BAG.mcap [--topic /imu]

Reads every sensor_msgs/msg/Imu of the topic (rosbags' AnyReader, deserialize per message),
takes the header stamps, checks the record is uniform, and per body axis computes what
`eots standardize` does with its defaults: the periodogram (one boxcar segment over the whole
record, one-sided density) of the record less its mean, the power of each band of the paper's
3/4 rule (edges 100 * 0.75^k Hz down to 0.1 Hz, and 0) as the PSD integrated over the band (each
bin a cell of one resolution, cut at the band edges), the mean's power booked to the band at
0 Hz, then Eq. 1-2 (averaged power, peak amplitude). Prints JSON: per axis the band amplitudes
and the RMS they carry. Peak memory (ru_maxrss) goes to stderr.
"""
import argparse
import json
import pathlib
import resource
import sys

import numpy as np
import scipy.signal
from rosbags.highlevel import AnyReader


def band_edges(fmax_hz=100.0, fmin_hz=0.1, ratio=0.75, tolerance=1e-9):
    edges = [fmax_hz]
    k = 1
    while fmax_hz * ratio**k >= fmin_hz * (1.0 - tolerance):
        edges.append(fmax_hz * ratio**k)
        k += 1
    return [0.0] + edges[::-1]


def integrate(f, psd, df, lo, hi):
    """The PSD integrated over (lo, hi], each bin the cell [f - df/2, f + df/2] (the first cut
    at 0, the last at the Nyquist frequency when there is a Nyquist bin)."""
    a = np.maximum(f - df / 2, 0.0)
    b = np.minimum(f + df / 2, f[-1])
    overlap = np.clip(np.minimum(b, hi) - np.maximum(a, lo), 0.0, None)
    return float(np.sum(psd * df * overlap / (b - a)))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("bag", type=pathlib.Path)
    ap.add_argument("--topic", default="/imu")
    a = ap.parse_args()
    stamps, rates = [], []
    with AnyReader([a.bag]) as reader:
        conns = [c for c in reader.connections if c.topic == a.topic]
        for conn, _, raw in reader.messages(connections=conns):
            msg = reader.deserialize(raw, conn.msgtype)
            s, w = msg.header.stamp, msg.angular_velocity
            stamps.append(s.sec * 10**9 + s.nanosec)
            rates.append((w.x, w.y, w.z))
    t = np.array(stamps, dtype=np.int64)
    x = np.array(rates)
    order = np.argsort(t, kind="stable")
    t, x = t[order], x[order]
    dt = np.diff(t)
    if dt.min() <= 0 or dt.max() > 1.5 * np.median(dt):
        raise SystemExit("the record is not uniform: resampling is not part of this peer")
    fs = 1e9 / np.median(dt)
    edges = band_edges()
    out = {"samples": len(t), "sample_rate_hz": fs, "axes": {}}
    for i, axis in enumerate(["roll", "pitch", "yaw"]):
        v = x[:, i]
        mean = v.mean()
        f, psd = scipy.signal.periodogram(v - mean, fs=fs, window="boxcar", detrend=False,
                                          scaling="density")
        df = f[1] - f[0]
        amplitudes = []
        for lo, hi in zip(edges[:-1], edges[1:]):
            power = integrate(f, psd, df, lo, hi) + (mean * mean if lo == 0.0 else 0.0)
            averaged = power / (hi - lo)
            amplitudes.append(np.sqrt(averaged * (hi - lo)) * np.sqrt(2.0))
        amplitudes = np.array(amplitudes)
        out["axes"][axis] = {"amplitude_peak_rad_s": amplitudes.tolist(),
                             "band_rms_rad_s": float(np.sqrt(np.sum(amplitudes**2) / 2))}
    print(json.dumps(out))
    print(f"peak_rss_kib {resource.getrusage(resource.RUSAGE_SELF).ru_maxrss}", file=sys.stderr)


if __name__ == "__main__":
    main()
