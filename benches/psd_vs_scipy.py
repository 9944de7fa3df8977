#!/usr/bin/env python3
"""Benchmark, one run: our Welch PSD against scipy.signal.welch on the same 10^7 samples with
the same parameters (values compared, speed ratio printed), and the MCAP Imu decoding rate.

Run with benches/run (it builds the release binaries and uses the test venv)."""
import argparse
import json
import os
import pathlib
import shutil
import subprocess
import sys
import tempfile
import time

import numpy as np
import scipy
import scipy.signal

ROOT = pathlib.Path(__file__).resolve().parents[1]
REL = ROOT / "target" / "release"


ROSBAGS_INFO = """
import json, sys
from rosbags.highlevel import AnyReader
with AnyReader([__import__("pathlib").Path(sys.argv[1])]) as r:
    print(json.dumps({"message_count": r.message_count, "start_ns": r.start_time,
                      "end_ns": r.end_time,
                      "topics": {c.topic: c.msgcount for c in r.connections}}))
"""


def median_of(cmd, repeats):
    """Median wall time of `cmd` in a fresh process each time (what a user waits), s, and the
    last run's stdout."""
    times, out = [], None
    for _ in range(repeats):
        t = time.perf_counter()
        out = subprocess.run(cmd, check=True, capture_output=True, text=True).stdout
        times.append(time.perf_counter() - t)
    return sorted(times)[len(times) // 2], out


def peak_rss_mib(cmd):
    """Peak resident memory of one run of `cmd`, MiB (GNU time's %M), or None without it."""
    gnu_time = shutil.which("time") and pathlib.Path("/usr/bin/time")
    if not gnu_time or not gnu_time.exists():
        return None
    r = subprocess.run([gnu_time, "-f", "%M", *map(str, cmd)], check=True,
                       capture_output=True, text=True)
    return int(r.stderr.strip().splitlines()[-1]) / 1024


def standardize_bench(hour, repeats):
    """`eots standardize` of the hour bag against benches/standardize_peer.py (rosbags and
    scipy, the same computation), fresh processes, the band amplitudes compared."""
    ours_cmd = [REL / "eots", "standardize", hour, "--json"]
    peer_cmd = [sys.executable, ROOT / "benches" / "standardize_peer.py", hour]
    ours_s, ours = median_of(ours_cmd, repeats)
    peer_s, peer = median_of(peer_cmd, repeats)
    ours, peer = json.loads(ours), json.loads(peer)
    diff = max(abs(a - b["amplitude_peak_rad_s"]) / abs(b["amplitude_peak_rad_s"])
               for axis in ("roll", "pitch", "yaw")
               for a, b in zip(peer["axes"][axis]["amplitude_peak_rad_s"],
                               ours["axes"][axis]["bands"]))
    return {"eots_standardize_s": ours_s, "rosbags_scipy_s": peer_s,
            "speedup_vs_rosbags_scipy": peer_s / ours_s,
            "eots_peak_mib": peak_rss_mib(ours_cmd), "rosbags_scipy_peak_mib": peak_rss_mib(peer_cmd),
            "max_relative_difference_of_band_amplitudes": diff}


def bag_info_bench(tmp, repeats):
    # `eots info` on a one-hour 1 kHz Imu bag (3.6 M messages) against rosbags' reader, each
    # in a fresh process: from the MCAP summary, and with --verify (every chunk read and
    # its CRC checked).
    hour = tmp / "hour.mcap"
    subprocess.run([REL / "eots", "synth", "--duration", "3600", "--rate", "1000", "--seed",
                    "1", "--out", hour, "--json"], check=True, capture_output=True)
    ours_s, ours = median_of([REL / "eots", "info", hour, "--json"], repeats)
    verify_s, verified = median_of([REL / "eots", "info", hour, "--verify", "--json"],
                                   repeats)
    rosbags_s, theirs = median_of([sys.executable, "-c", ROSBAGS_INFO, hour], repeats)
    ours, verified, theirs = json.loads(ours), json.loads(verified), json.loads(theirs)
    info = {
        "standardize": standardize_bench(hour, repeats),
        "bag": "eots synth 3600 s at 1 kHz (zstd)", "bytes": hour.stat().st_size,
        "messages": ours["message_count"], "repeats": repeats,
        "eots_info_s": ours_s, "eots_info_verify_s": verify_s, "rosbags_s": rosbags_s,
        "speedup_vs_rosbags": rosbags_s / ours_s,
        "same_counts": (ours["message_count"] == theirs["message_count"]
                        == verified["message_count"]
                        and ours["start_ns"] == theirs["start_ns"] == verified["start_ns"]
                        # rosbags' end_time is one past the last message's log time
                        and ours["end_ns"] == theirs["end_ns"] - 1 == verified["end_ns"]),
    }
    return info


def median_time(fn, repeats):
    """Median wall time of `fn()` over `repeats` calls, s, and its last result."""
    times, out = [], None
    for _ in range(repeats):
        t = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t)
    return sorted(times)[len(times) // 2], out


def ours_welch(cmd, repeats):
    """Median of the first call's and of the warm (second) call's time of our Welch, each run
    a fresh welch_file process."""
    runs = [json.loads(subprocess.run(cmd, check=True, capture_output=True, text=True).stdout)
            for _ in range(repeats)]
    med = lambda k: sorted(r[k] for r in runs)[len(runs) // 2]
    return med("seconds"), med("warm_seconds")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--samples", type=int, default=10_000_000)
    ap.add_argument("--fs", type=float, default=1000.0)
    ap.add_argument("--nperseg", type=int, nargs="+", default=[100_000, 16_384, 4_096],
                    help="segment lengths to compare (100000 = 100 s at 1 kHz: 0.01 Hz bins); "
                         "each with 50 %% overlap")
    ap.add_argument("--window", default="hann")
    ap.add_argument("--detrend", default="constant")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--only", choices=["bag-info"],
                    help="run only this part (the full run takes minutes: scipy's lsim)")
    a = ap.parse_args()
    if a.only == "bag-info":
        with tempfile.TemporaryDirectory() as tmp:
            info = bag_info_bench(pathlib.Path(tmp), a.repeats)
        print(json.dumps(info) if a.json else print_bag_info(info))
        return

    rng = np.random.default_rng(20261213)
    x = np.cumsum(rng.standard_normal(a.samples)) * 1e-3
    x += np.sin(2 * np.pi * 49.2 * np.arange(a.samples) / a.fs)
    with tempfile.TemporaryDirectory() as tmp:
        tmp = pathlib.Path(tmp)
        inp, out = tmp / "x.f64", tmp / "p.f64"
        x.astype("<f8").tofile(inp)
        psd = []
        for nperseg in a.nperseg:
            noverlap = nperseg // 2
            welch = lambda: scipy.signal.welch(
                x, fs=a.fs, window=a.window, nperseg=nperseg, noverlap=noverlap,
                detrend=False if a.detrend == "none" else a.detrend)
            scipy_s, (_, ref) = median_time(welch, a.repeats)
            # scipy with as many FFT workers as we use threads (its default is one).
            with scipy.fft.set_workers(2):
                scipy2_s, _ = median_time(welch, a.repeats)
            cmd = [REL / "examples" / "welch_file", inp, str(a.fs), str(nperseg), str(noverlap),
                   a.window, a.detrend, out]
            ours_s, ours_warm_s = ours_welch(cmd, a.repeats)
            # Ours on one core (the thread count follows the process's CPU affinity).
            ours1_s, ours1_warm_s = ours_welch(["taskset", "-c", "0", *cmd], a.repeats)
            ours = np.fromfile(out, dtype="<f8")
            lo = 1 if a.detrend == "constant" else 0  # DC is round-off of zero after detrending
            rel = float(np.max(np.abs(ours[lo:] - ref[lo:]) / np.abs(ref[lo:])))
            psd.append({
                "samples": a.samples, "fs_hz": a.fs, "nperseg": nperseg, "noverlap": noverlap,
                "window": a.window, "detrend": a.detrend, "repeats": a.repeats,
                "scipy_seconds": scipy_s, "scipy_2_workers_seconds": scipy2_s,
                "eots_seconds": ours_s, "eots_warm_seconds": ours_warm_s,
                "eots_1_thread_seconds": ours1_s, "eots_1_thread_warm_seconds": ours1_warm_s,
                "speedup_2_vs_2": scipy2_s / ours_s, "speedup_1_vs_1": scipy_s / ours1_s,
                "max_relative_difference": rel, "equal_within_1e-9": rel < 1e-9,
            })

        bag = tmp / "imu.mcap"
        subprocess.run([REL / "eots", "synth", "--duration", "600", "--rate", "1000", "--seed", "1",
                        "--out", bag, "--json"], check=True, capture_output=True)
        r = subprocess.run([REL / "examples" / "decode_rate", bag, str(a.repeats)],
                           check=True, capture_output=True, text=True)
        decode = json.loads(r.stdout)

        info = bag_info_bench(tmp, a.repeats)

    # Stabilization loop speed; and the same duration of the linear disturbance response
    # (continuous θ/ω_base of the paper config, viscous friction only) by scipy.signal.lsim.
    sim_duration_s = 600
    r = subprocess.run([REL / "examples" / "sim_speed", ROOT / "launch_configs" / "paper.yaml",
                        str(sim_duration_s), str(a.repeats)],
                       check=True, capture_output=True, text=True)
    sim = json.loads(r.stdout)
    bode = json.loads(subprocess.run([REL / "eots", "bode", "--json"], check=True,
                                     capture_output=True, text=True).stdout)
    t = np.arange(int(sim_duration_s * 10_000) + 1) / 10_000.0
    u = 0.05 * np.sin(2 * np.pi * 3.0 * t)
    def lsim_two_axes():
        for axis in ["pan", "tilt"]:
            c = bode["axes"][axis]["controllers"]["pi_lpf_lead"]
            tf = scipy.signal.lti(np.array(c["num"]) * 0.0017, c["den"])
            scipy.signal.lsim(tf, u, t)
    lsim_s, _ = median_time(lsim_two_axes, a.repeats)
    sim["scipy_lsim_linear_two_axes_s"] = lsim_s
    sim["eots_loop_vs_lsim"] = lsim_s / sim["loop_s"]
    # The fast Python route for the same linear response: the transfer function Tustin-
    # discretized at the plant rate and run by lfilter (a recursion in C).
    def lfilter_two_axes():
        for axis in ["pan", "tilt"]:
            c = bode["axes"][axis]["controllers"]["pi_lpf_lead"]
            b, a_, _ = scipy.signal.cont2discrete((np.array(c["num"]) * 0.0017, c["den"]),
                                                  1e-4, method="bilinear")
            scipy.signal.lfilter(np.ravel(b), a_, u)
    lfilter_s, _ = median_time(lfilter_two_axes, a.repeats)
    sim["scipy_lfilter_linear_two_axes_s"] = lfilter_s
    sim["eots_loop_vs_lfilter"] = lfilter_s / sim["loop_s"]
    # What a user waits for at the command line, fresh processes: the whole run of 600 s
    # (config, synthesis, both axes, summary), and the tuning of both axes.
    paper = ROOT / "launch_configs" / "paper.yaml"
    sim["eots_simulate_600_s"], _ = median_of(
        [REL / "eots", "simulate", "--config", paper, "--duration", "600", "--json"], a.repeats)
    sim["eots_tune_s"], _ = median_of([REL / "eots", "tune", "--config", paper, "--json"],
                                      a.repeats)

    result = {
        "scipy_version": scipy.__version__, "numpy_version": np.__version__,
        "cpus": os.cpu_count(), "psd": psd, "simulation": sim,
        "mcap_imu_decode": {**decode, "bag": "eots synth 600 s at 1 kHz (600000 Imu messages, zstd)"},
        "bag_info": info,
    }
    if a.json:
        print(json.dumps(result))
        return
    print(f"Welch PSD of the same {a.samples} samples, {a.window}, 50 % overlap, "
          f"detrend={a.detrend}, median of {a.repeats}; scipy {scipy.__version__} with 1 and 2 "
          f"FFT workers, eots on 1 core and on {os.cpu_count()} (first call of a fresh process, "
          f"warm second call in brackets)")
    print(f"  {'nperseg':>8}  {'scipy_1_ms':>10}  {'eots_1_ms':>16}  {'1v1':>5}  {'scipy_2_ms':>10}"
          f"  {'eots_2_ms':>16}  {'2v2':>5}  max_rel_diff")
    for p in psd:
        print(f"  {p['nperseg']:>8}  {p['scipy_seconds']*1e3:>10.1f}  "
              f"{p['eots_1_thread_seconds']*1e3:>7.1f} ({p['eots_1_thread_warm_seconds']*1e3:>6.1f})"
              f"  {p['speedup_1_vs_1']:>4.1f}x  {p['scipy_2_workers_seconds']*1e3:>10.1f}  "
              f"{p['eots_seconds']*1e3:>7.1f} ({p['eots_warm_seconds']*1e3:>6.1f})  "
              f"{p['speedup_2_vs_2']:>4.1f}x  {p['max_relative_difference']:.1e}"
              f"{'' if p['equal_within_1e-9'] else '  NOT EQUAL within 1e-9'}")
    print(f"Two-axis stabilization loop (1 kHz control, 10 kHz stick-slip plant), "
          f"{sim['duration_s']} s, best of {a.repeats}: "
          f"{sim['loop_s']*1e3:.0f} ms = {sim['loop_realtime_factor']:.0f}x real time; with the "
          f"Eq. 3 synthesis of both base rates at 10 kHz ({sim['synthesis_s']*1e3:.0f} ms) "
          f"{sim['with_synthesis_realtime_factor']:.0f}x; scipy.signal.lsim of "
          f"the linear response alone: {lsim_s*1e3:.0f} ms ({sim['eots_loop_vs_lsim']:.1f}x our loop), "
          f"scipy.signal.lfilter of it Tustin-discretized: {lfilter_s*1e3:.0f} ms "
          f"({sim['eots_loop_vs_lfilter']:.2f}x our nonlinear loop)")
    print(f"Commands, median of {a.repeats} fresh processes: eots simulate --duration 600 "
          f"{sim['eots_simulate_600_s']:.2f} s, eots tune {sim['eots_tune_s']:.2f} s (paper.yaml)")
    print(f"MCAP Imu decoding: {decode['messages']} messages in {decode['seconds']*1e3:.1f} ms "
          f"= {decode['messages_per_s']/1e6:.2f} M messages/s")
    print(print_bag_info(info))


def print_bag_info(info):
    st = info["standardize"]
    mib = lambda v: "?" if v is None else f"{v:.0f} MiB"
    return (f"Bag listing of a 1-hour 1 kHz Imu bag ({info['messages']} messages, "
            f"{info['bytes']/1e6:.0f} MB), median of {info['repeats']} fresh processes: eots info "
            f"{info['eots_info_s']*1e3:.1f} ms, rosbags' AnyReader {info['rosbags_s']*1e3:.0f} ms "
            f"({info['speedup_vs_rosbags']:.1f}x); eots info --verify "
            f"{info['eots_info_verify_s']*1e3:.0f} ms"
            f"{'' if info['same_counts'] else '  COUNTS DIFFER'}\n"
            f"Standardize of that bag, median of {info['repeats']} fresh processes: eots "
            f"standardize {st['eots_standardize_s']:.2f} s (peak {mib(st['eots_peak_mib'])}), "
            f"rosbags + scipy (benches/standardize_peer.py) {st['rosbags_scipy_s']:.1f} s (peak "
            f"{mib(st['rosbags_scipy_peak_mib'])}): {st['speedup_vs_rosbags_scipy']:.0f}x; band "
            f"amplitudes equal within {st['max_relative_difference_of_band_amplitudes']:.0e}")


if __name__ == "__main__":
    main()
