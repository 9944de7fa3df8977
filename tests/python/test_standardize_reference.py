"""`eots standardize` against an independent numpy/scipy implementation of the paper's §2.2
on the real EuRoC flight: same band edges (3/4 rule), same band powers, same RMS."""
import json

import numpy as np
import scipy.signal

from conftest import run


def reference_bands(x, fs, fmax=100.0, fmin=0.1, ratio=0.75):
    edges = [fmax]
    while fmax * ratio ** len(edges) >= fmin * 0.99:
        edges.append(fmax * ratio ** len(edges))
    edges = np.array([0.0] + edges[::-1])
    mean = x.mean()
    f, p = scipy.signal.periodogram(x - mean, fs=fs, window="boxcar", detrend=False)
    df = f[1] - f[0]
    # Bin k covers [f_k - df/2, f_k + df/2] clipped to [0, fs/2], its mass spread evenly.
    lo = np.clip(f - df / 2, 0, f[-1] if len(x) % 2 == 0 else f[-1] + df / 2)
    hi = np.clip(f + df / 2, 0, f[-1] if len(x) % 2 == 0 else f[-1] + df / 2)
    mass = p * df
    powers = []
    for a, b in zip(edges[:-1], edges[1:]):
        ov = np.clip(np.minimum(hi, b) - np.maximum(lo, a), 0, None)
        band = np.sum(mass * ov / (hi - lo))
        if a == 0.0:
            band += mean**2
        powers.append(band / (b - a))
    return edges, np.array(powers)


def test_euroc_bands_match_independent_reference(eots_bin, shared_data):
    csv = shared_data / "euroc-v1-01-easy" / "imu0.csv"
    r = run([eots_bin, "standardize", csv, "--from", "5", "--to", "140", "--json"])
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    data = np.loadtxt(csv, delimiter=",", comments="#")
    t = (data[:, 0] - data[0, 0]) * 1e-9
    sel = (t >= 5) & (t < 140)
    assert out["samples"] == sel.sum()
    fs = out["sample_rate_hz"]
    for i, axis in enumerate(["roll", "pitch", "yaw"]):
        x = data[sel, 1 + i]
        edges, powers = reference_bands(x, fs)
        bands = out["axes"][axis]["bands"]
        assert len(bands) == 25
        assert np.allclose([b["selected_hz"] for b in bands], edges[1:], rtol=1e-12)
        ours = np.array([b["averaged_power"] for b in bands])
        assert np.allclose(ours, powers, rtol=1e-9, atol=0), np.max(np.abs(ours / powers - 1))
        amp = np.sqrt(powers * np.diff(edges)) * np.sqrt(2)  # Eq. 2
        assert np.allclose([b["amplitude_peak_rad_s"] for b in bands], amp, rtol=1e-9)
        raw = np.sqrt(np.mean(x**2))
        assert abs(out["axes"][axis]["raw_rms_rad_s"] - raw) < 1e-12 * raw
        assert abs(out["axes"][axis]["standardized_rms_rad_s"] / raw - 1) < 0.01
