#!/usr/bin/env python3
"""Benchmark, one run: our Welch PSD against scipy.signal.welch on the same 10^7 samples with
the same parameters (values compared, speed ratio printed), and the MCAP Imu decoding rate.

Run with benches/run (it builds the release binaries and uses the test venv)."""
import argparse
import json
import pathlib
import subprocess
import tempfile
import time

import numpy as np
import scipy
import scipy.signal

ROOT = pathlib.Path(__file__).resolve().parents[1]
REL = ROOT / "target" / "release"


def best_of(fn, repeats):
    best = float("inf")
    out = None
    for _ in range(repeats):
        t = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t)
    return best, out


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--samples", type=int, default=10_000_000)
    ap.add_argument("--fs", type=float, default=1000.0)
    ap.add_argument("--nperseg", type=int, default=100_000, help="100 s at 1 kHz: 0.01 Hz bins")
    ap.add_argument("--noverlap", type=int, default=50_000)
    ap.add_argument("--window", default="hann")
    ap.add_argument("--detrend", default="constant")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--json", action="store_true")
    a = ap.parse_args()

    rng = np.random.default_rng(20261213)
    x = np.cumsum(rng.standard_normal(a.samples)) * 1e-3
    x += np.sin(2 * np.pi * 49.2 * np.arange(a.samples) / a.fs)
    with tempfile.TemporaryDirectory() as tmp:
        tmp = pathlib.Path(tmp)
        inp, out = tmp / "x.f64", tmp / "p.f64"
        x.astype("<f8").tofile(inp)

        scipy_s, (_, ref) = best_of(lambda: scipy.signal.welch(
            x, fs=a.fs, window=a.window, nperseg=a.nperseg, noverlap=a.noverlap,
            detrend=False if a.detrend == "none" else a.detrend), a.repeats)

        ours_runs = []
        for _ in range(a.repeats):
            r = subprocess.run([REL / "examples" / "welch_file", inp, str(a.fs), str(a.nperseg),
                                str(a.noverlap), a.window, a.detrend, out],
                               check=True, capture_output=True, text=True)
            ours_runs.append(json.loads(r.stdout)["seconds"])
        ours_s = min(ours_runs)
        ours = np.fromfile(out, dtype="<f8")
        lo = 1 if a.detrend == "constant" else 0  # DC is round-off of zero after detrending
        rel = float(np.max(np.abs(ours[lo:] - ref[lo:]) / np.abs(ref[lo:])))

        bag = tmp / "imu.mcap"
        subprocess.run([REL / "eots", "synth", "--duration", "600", "--rate", "1000", "--seed", "1",
                        "--out", bag, "--json"], check=True, capture_output=True)
        r = subprocess.run([REL / "examples" / "decode_rate", bag, str(a.repeats)],
                           check=True, capture_output=True, text=True)
        decode = json.loads(r.stdout)

    result = {
        "psd": {
            "samples": a.samples, "fs_hz": a.fs, "nperseg": a.nperseg, "noverlap": a.noverlap,
            "window": a.window, "detrend": a.detrend, "repeats": a.repeats,
            "scipy_version": scipy.__version__, "numpy_version": np.__version__,
            "scipy_seconds": scipy_s, "eots_seconds": ours_s,
            "speedup": scipy_s / ours_s, "max_relative_difference": rel,
            "equal_within_1e-9": rel < 1e-9,
        },
        "mcap_imu_decode": {**decode, "bag": "eots synth 600 s at 1 kHz (600000 Imu messages, zstd)"},
    }
    if a.json:
        print(json.dumps(result))
        return
    p = result["psd"]
    print(f"Welch PSD, {a.samples} samples, {a.window} nperseg={a.nperseg} noverlap={a.noverlap} "
          f"detrend={a.detrend} (best of {a.repeats})")
    print(f"  scipy {scipy.__version__}: {p['scipy_seconds']*1e3:9.1f} ms")
    print(f"  eots:         {p['eots_seconds']*1e3:9.1f} ms   -> {p['speedup']:.1f}x faster")
    print(f"  max relative difference {rel:.2e} ({'equal' if rel < 1e-9 else 'NOT equal'} within 1e-9)")
    print(f"MCAP Imu decoding: {decode['messages']} messages in {decode['seconds']*1e3:.1f} ms "
          f"= {decode['messages_per_s']/1e6:.2f} M messages/s")


if __name__ == "__main__":
    main()
