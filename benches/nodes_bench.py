"""Node suite benchmark, in one go (run inside a loopback-only network namespace: benches/run
does that):

1. real-time 1 kHz loop across processes for --realtime-s (default 60) s: gimbal_plant (wall
   clock) + our stabilization_controller + disturbance_source (synth, 10 kHz): gyro publish →
   effort received latency p50/p99/max, missed cycles;
2. lockstep steps per second over --lockstep-s simulated seconds (plant, controller, source);
3. both again with the rclpy controller (benches/rclpy_controller.py) in place of ours: the
   baseline, reported as ratios;
4. the default launch (`eots launch`: all five nodes, the recorder writing every loop topic, 20
   simulated s) in lockstep, against its floor from the same run: a ping-pong of two processes
   of our node plumbing with the loop streams' QoS (nodes/examples/ping_pong.rs), one round trip
   being the least a lockstep period costs. Interleaved, --repeats times each (median), so both
   see the same machine; the launch's LOS must equal `eots simulate`'s to the last bit.
"""
import argparse
import json
import os
import pathlib
import shutil
import signal
import subprocess
import sys
import tempfile
import time

ROOT = pathlib.Path(__file__).resolve().parents[1]
REL = ROOT / "target" / "release"


def start(cmd, log, env):
    return subprocess.Popen([str(c) for c in cmd], stdout=subprocess.DEVNULL,
                            stderr=open(log, "w"), env=env)


def stop(procs):
    for p in procs:
        if p.poll() is None:
            p.send_signal(signal.SIGINT)
    for p in procs:
        try:
            p.wait(timeout=10)
        except subprocess.TimeoutExpired:
            p.kill()
            p.wait()


def run_case(tmp, name, lockstep, seconds, controller, env):
    stats = tmp / f"{name}.json"
    sim = ["--ros-args", "-p", f"use_sim_time:={'true' if lockstep else 'false'}"]
    if controller == "rclpy":
        ctl = [sys.executable, ROOT / "benches" / "rclpy_controller.py",
               *(["--lockstep"] if lockstep else [])]
    else:
        ctl = [REL / "stabilization_controller", *sim]
    procs = [start(ctl, tmp / f"{name}.controller.log", env),
             start([REL / "disturbance_source", *sim], tmp / f"{name}.source.log", env)]
    try:
        time.sleep(2.0)  # let discovery settle: the measurement starts with the plant
        plant = subprocess.run(
            [REL / "gimbal_plant", "--ros-args", "-p", f"lockstep:={'true' if lockstep else 'false'}",
             "-p", f"duration_s:={seconds}", "-p", f"stats_path:={stats}"],
            stdout=subprocess.DEVNULL, stderr=open(tmp / f"{name}.plant.log", "w"), env=env,
            timeout=seconds * 20 + 60)
        if plant.returncode != 0:
            raise SystemExit(f"{name}: gimbal_plant exited {plant.returncode}: "
                             + (tmp / f"{name}.plant.log").read_text()[-2000:])
    finally:
        stop(procs)
    return json.loads(stats.read_text())


def ping_pong(tmp, env, seconds):
    """Round trips per second of two ping_pong processes."""
    ex = REL / "examples" / "ping_pong"
    pong = start([ex, "--ros-args", "-p", "role:=pong"], tmp / "pong.log", env)
    try:
        out = subprocess.run([str(ex), "--ros-args", "-p", "role:=ping", "-p",
                              f"duration_s:={seconds}"], env=env, check=True,
                             capture_output=True, text=True, timeout=seconds + 60).stdout
    finally:
        stop([pong])
    return json.loads(out.splitlines()[-1])["round_trips_per_s"]


def default_launch(tmp, env):
    """Steps per second of the default launch, and its LOS summary."""
    out = subprocess.run([str(REL / "eots"), "launch", "--out-dir", str(tmp / "runs"), "--json"],
                         env=env, check=True, capture_output=True, text=True,
                         timeout=600).stdout
    run = json.loads(out)
    if run["outcome"] != "completed":
        raise SystemExit(f"default launch: {run['outcome']}: {run['incidents']}")
    stats = json.loads((pathlib.Path(run["run_dir"]) / "gimbal_plant.stats.0.json").read_text())
    shutil.rmtree(run["run_dir"])
    return stats["steps_per_s"], run["summary"]["axes"]


def launch_vs_ping_pong(tmp, env, repeats):
    sim = json.loads(subprocess.run([str(REL / "eots"), "simulate", "--duration", "20", "--json"],
                                    check=True, capture_output=True, text=True).stdout)
    trips, steps, identical = [], [], True
    for _ in range(repeats):
        trips.append(ping_pong(tmp, env, 5.0))
        rate, axes = default_launch(tmp, env)
        steps.append(rate)
        identical &= all(axes[a][k] == sim["axes"][a][k] for a in ("pan", "tilt")
                         for k in ("los_rms_urad", "los_peak_urad", "los_mean_urad"))
    med = lambda v: sorted(v)[len(v) // 2]
    return {"ping_pong_round_trips_per_s": med(trips), "ping_pong_all": trips,
            "launch_steps_per_s": med(steps), "launch_all": steps,
            "launch_share_of_ping_pong": med(steps) / med(trips),
            "launch_los_equals_simulate": identical, "repeats": repeats}


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--realtime-s", type=float, default=60.0)
    ap.add_argument("--lockstep-s", type=float, default=20.0)
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--only-launch", action="store_true",
                    help="only the default launch against the ping-pong (section 4)")
    a, _ = ap.parse_known_args()  # benches/run passes the Welch benchmark's options too
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST", ROS_DOMAIN_ID="42")
    with tempfile.TemporaryDirectory() as d:
        tmp = pathlib.Path(d)
        res = {"cpus": os.cpu_count()}
        res["default_launch"] = launch_vs_ping_pong(tmp, env, a.repeats)
        if not a.only_launch:
            for ctl in ["eots", "rclpy"]:
                res[f"realtime_{ctl}"] = run_case(tmp, f"rt_{ctl}", False, a.realtime_s, ctl, env)
                res[f"lockstep_{ctl}"] = run_case(tmp, f"ls_{ctl}", True, a.lockstep_s, ctl, env)
            res["lockstep_speedup_vs_rclpy"] = (res["lockstep_eots"]["steps_per_s"]
                                                / res["lockstep_rclpy"]["steps_per_s"])
            res["latency_p50_ratio_rclpy_over_eots"] = (res["realtime_rclpy"]["latency_p50_us"]
                                                        / res["realtime_eots"]["latency_p50_us"])
    if a.json:
        print(json.dumps(res))
        return
    if not a.only_launch:
        print_rest(res, a)
    print_launch(res["default_launch"])


def print_rest(res, a):
    print(f"Real-time 1 kHz loop across processes, {a.realtime_s:.0f} s "
          f"(plant, controller, 10 kHz disturbance source; {os.cpu_count()} CPUs):")
    print(f"  {'controller':<10} {'p50_us':>8} {'p99_us':>8} {'max_us':>9} {'missed':>7} {'late':>6}")
    for ctl in ["eots", "rclpy"]:
        r = res[f"realtime_{ctl}"]
        print(f"  {ctl:<10} {r['latency_p50_us']:>8.0f} {r['latency_p99_us']:>8.0f} "
              f"{r['latency_max_us']:>9.0f} {r['missed_cycles']:>7} {r['late_commands']:>6}")
    print(f"Lockstep, {a.lockstep_s:.0f} simulated s: eots {res['lockstep_eots']['steps_per_s']:.0f} "
          f"steps/s, rclpy controller {res['lockstep_rclpy']['steps_per_s']:.0f} steps/s "
          f"({res['lockstep_speedup_vs_rclpy']:.1f}x)")


def print_launch(d):
    print(f"Default launch in lockstep (5 nodes, recorder on, 20 simulated s), median of "
          f"{d['repeats']}, interleaved with its floor: {d['launch_steps_per_s']:.0f} steps/s; "
          f"ping-pong of two node processes {d['ping_pong_round_trips_per_s']:.0f} round trips/s; "
          f"share {100 * d['launch_share_of_ping_pong']:.0f} %; LOS equal to eots simulate: "
          f"{'yes' if d['launch_los_equals_simulate'] else 'NO'}")
    print(f"  each run: steps/s {', '.join(f'{v:.0f}' for v in d['launch_all'])}; round trips/s "
          f"{', '.join(f'{v:.0f}' for v in d['ping_pong_all'])}")


if __name__ == "__main__":
    main()
