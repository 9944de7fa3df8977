"""Our Welch PSD equals scipy.signal.welch for every window/detrend/overlap we offer."""
import json

import numpy as np
import pytest
import scipy.signal

from conftest import run


@pytest.mark.parametrize("window", ["boxcar", "hann", "hamming", "blackman"])
@pytest.mark.parametrize("detrend", ["none", "constant"])
@pytest.mark.parametrize("nperseg,noverlap", [(1000, 500), (4096, 3072), (999, 0)])
def test_welch_equals_scipy(welch_bin, tmp_path, window, detrend, nperseg, noverlap):
    rng = np.random.default_rng(1234)
    n = 200_003
    t = np.arange(n) / 500.0
    # Coloured noise plus a bias and a tone: a spectrum with some dynamic range.
    x = np.cumsum(rng.standard_normal(n)) * 0.01 + 0.3 + np.sin(2 * np.pi * 17.3 * t)
    x -= np.convolve(x, np.ones(501) / 501, mode="same")  # keep the random walk bounded
    inp, out = tmp_path / "x.f64", tmp_path / "p.f64"
    x.astype("<f8").tofile(inp)
    r = run([welch_bin, inp, 500.0, nperseg, noverlap, window, detrend, out])
    assert r.returncode == 0, r.stderr
    ours = np.fromfile(out, dtype="<f8")
    _, ref = scipy.signal.welch(x, fs=500.0, window=window, nperseg=nperseg, noverlap=noverlap,
                                detrend=False if detrend == "none" else "constant")
    assert ours.shape == ref.shape
    if detrend == "constant":
        # Mean removed per segment: both DC bins hold only round-off of zero.
        ours, ref = ours[1:], ref[1:]
    rel = np.abs(ours - ref) / np.abs(ref)
    assert rel.max() < 1e-9, rel.max()
    assert json.loads(r.stdout)["segments"] == (n - noverlap) // (nperseg - noverlap)
