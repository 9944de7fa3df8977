"""The discrete loop margins `eots bode` reports, recomputed independently with scipy: Tustin
controller by scipy.signal.bilinear, ZOH plant by scipy.signal.cont2discrete, gyro filter,
one-sample delay, crossings by brentq."""
import json

import numpy as np
import pytest
import scipy.optimize
import scipy.signal
import yaml

from conftest import ROOT, run


def controller_tf(c):
    wi, wb = 2 * np.pi * c["integrator_hz"], 2 * np.pi * c["boost_hz"]
    wz, wp = 2 * np.pi * c["lead_zero_hz"], 2 * np.pi * c["lead_pole_hz"]
    num, den = np.array([c["kp_nm_s_per_rad"]]), np.array([1.0])
    shape = c["shape"]
    if shape != "p":
        num, den = np.polymul(num, [1, wi]), np.polymul(den, [1, 0])
    if shape in ("pi_lpf", "pi_lpf_lead"):
        num, den = np.polymul(num, [1, wb]), np.polymul(den, [1, 0])
    if shape in ("pi_lead", "pi_lpf_lead"):
        num, den = np.polymul(num, [1 / wz, 1]), np.polymul(den, [1 / wp, 1])
    return num, den


def loop_response(cfg, axis, f):
    a = cfg[axis]
    fs, dt = cfg["loop_rate_hz"], 1.0 / cfg["loop_rate_hz"]
    z = np.exp(1j * 2 * np.pi * f * dt)
    cn, cd = scipy.signal.bilinear(*controller_tf(a["controller"]), fs=fs)
    j, c = a["plant"]["inertia_kg_m2"], a["plant"]["friction"]["viscous_nm_s_per_rad"]
    pn, pd, _ = scipy.signal.cont2discrete(([1.0], [j, c]), dt, method="zoh")
    pn = np.atleast_1d(np.squeeze(pn))
    q = np.exp(-2 * np.pi * a["gyro"]["bandwidth_hz"] * dt)
    gyro = (1 - q) * z / (z - q)
    # bilinear and cont2discrete give equal-length coefficient lists in powers of z^-1, so the
    # ratio of the two polynomials evaluated in z is the transfer function.
    def ev(num, den):
        assert len(num) == len(den)
        return np.polyval(num, z) / np.polyval(den, z)

    return ev(cn, cd) * ev(pn, pd) * gyro * z ** (-cfg["delay_samples"])


@pytest.mark.parametrize("axis", ["pan", "tilt"])
def test_discrete_margins_match_an_independent_computation(eots_bin, axis):
    cfg = yaml.safe_load((ROOT / "launch_configs" / "paper.yaml").read_text())
    r = run([eots_bin, "bode", "--axis", axis, "--json"])
    assert r.returncode == 0, r.stderr
    ours = json.loads(r.stdout)["axes"][axis]["controllers"]["pi_lpf_lead"]

    f = np.logspace(-3, np.log10(0.499 * cfg["loop_rate_hz"]), 20000)
    L = loop_response(cfg, axis, f)
    mag = np.abs(L)
    i = np.nonzero(np.diff(np.sign(mag - 1)))[0][0]
    fc = scipy.optimize.brentq(lambda x: abs(loop_response(cfg, axis, x)) - 1, f[i], f[i + 1], xtol=1e-12)
    pm = np.degrees(np.angle(loop_response(cfg, axis, fc))) + 180.0
    pm = (pm + 180.0) % 360.0 - 180.0
    # Gain margin: −180° crossings (mod 360) where |L| < 1.
    phase = np.unwrap(np.angle(L))
    k = np.floor((phase + np.pi) / (2 * np.pi))
    gms = []
    for j in np.nonzero(np.diff(k))[0]:
        target = -np.pi + 2 * np.pi * max(k[j], k[j + 1])
        base, a0 = phase[j], np.angle(L[j])
        g = lambda x: base + np.angle(loop_response(cfg, axis, x) / np.exp(1j * a0)) - target
        fp = scipy.optimize.brentq(g, f[j], f[j + 1], xtol=1e-12)
        gm = -20 * np.log10(abs(loop_response(cfg, axis, fp)))
        if gm > 0:
            gms.append(gm)
    assert abs(ours["crossover_hz"] - fc) < 1e-6 * fc
    assert abs(ours["phase_margin_deg"] - pm) < 1e-6
    assert abs(ours["gain_margin_db"] - min(gms)) < 1e-6
