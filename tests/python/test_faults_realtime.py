"""Faults around a running real-time suite, as a drone crew would cause them (issue 10), each
measured against a fault-free run of the same launch config made in this module:

(a) an extra reliable subscriber of /gimbal/gyro -- one of ours, one rclpy -- SIGKILLed mid-run:
    the gyro keeps flowing to everyone else and the LOS is unchanged;
(b) the controller SIGKILLed and restarted: no slew, no command at the limit, LOS back in 1 s;
(c) the recorder SIGKILLed and restarted: nothing recorded before the kill is lost;
(d) the launcher SIGKILLed: every node gone within 2 s, their files finished;
(e) a full disk: the recording stops with one line, stabilization runs to the end, and the run
    report is complete or the run fails loudly;
(f) `eots identify --live` SIGKILLed mid-experiment on a gimbal it did not start: its nodes stop,
    the last command is zero torque, the bag is finished;
(g) the shipped paper.yaml, whose pointing loop holds the LOS from the encoders and the INS: in
    real time as well as `eots simulate` does, and through a controller restart without a slew.

Every run lasts long enough after its fault to see a stall that starts late: a dead reliable
reader used to stall the gyro 8.2 s after the kill, until its lease expired (20 s for rclpy,
50 s for a RustDDS peer). Each prints the figures it measured (pytest -s shows them).
"""
import json
import os
import pathlib
import shutil
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

from nodes_helpers import ROOT, _DIE_WITH_US, eots_bin, node_bin

pytestmark = [pytest.mark.slow, pytest.mark.usefixtures("isolated_netns")]

ROBUST_CONFIG = pathlib.Path(__file__).resolve().parent / "data" / "robust_gimbal.yaml"
TORQUE_LIMIT_NM = 0.5  # both axes of robust_gimbal.yaml
# This VM now and then does not run the SCHED_FIFO loop for 50-100 ms, in fault-free runs too
# (seen in full CI runs: a 92 ms silence of both plant inputs at once). A silence shorter than
# this is such a hiccup, reported, not counted; the stall these tests exist for lasts seconds.
HICCUP_MS = 250.0
DURATION_S = 30.0
# Faults start here (wall s after the launcher started): the loop has settled by then.
FAULT_AT_S = 7.0
# Window the LOS is compared over: from the fault to the end.
SETTLE_S = 5.0


def launch_config(tmp, *, recorder_restart=False, bag_dir=None, gimbal_config=ROBUST_CONFIG):
    """The repository's real-time launch config on the delay-tolerant gimbal (or
    `gimbal_config`), the loop nodes under SCHED_FIFO (as on a gimbal computer), optionally a
    restartable recorder and a bag folder of its own."""
    text = (ROOT / "launch_configs" / "realtime_launch.yaml").read_text()
    text = text.replace("gimbal_config: paper.yaml", f"gimbal_config: {gimbal_config}")
    for exe in ("stabilization_controller", "gimbal_plant"):
        old = f"  - executable: {exe}\n    restart: on-failure\n    max_restarts: 3\n"
        assert old in text, exe
        text = text.replace(old, old + "    parameters:\n      realtime_priority: 50\n")
    old = "  - executable: los_analyzer\n    restart: never\n"
    text = text.replace(old, old + f"    parameters:\n      settle_s: {SETTLE_S}\n")
    if recorder_restart:
        topics = "[/gimbal/gyro, /gimbal/joint_states, /gimbal/effort_command, /gimbal/los_error]"
        text += ("  - executable: recorder\n    restart: on-failure\n    max_restarts: 3\n"
                 f"    parameters:\n      topics: {topics}\n")
    if bag_dir is not None:
        text = text.replace("  out_dir: ../bags\n", f"  out_dir: ../bags\n  bag_dir: {bag_dir}\n")
        assert "bag_dir" in text
    path = pathlib.Path(tmp) / "launch.yaml"
    path.write_text(text)
    return path


class Launch:
    """`eots launch CONFIG --json` in the background; `finish()` gives (rc, report, stderr)."""

    def __init__(self, cfg, out_dir, domain_id, duration_s=DURATION_S, prefix=()):
        env = dict(os.environ, ROS_DOMAIN_ID=str(domain_id),
                   ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
        self.out_dir = pathlib.Path(out_dir)
        self.out_dir.mkdir(parents=True, exist_ok=True)
        self.stderr_path = self.out_dir / "launch.stderr"
        self.stdout_path = self.out_dir / "launch.stdout"
        with open(self.stdout_path, "wb") as out, open(self.stderr_path, "wb") as err:
            self.proc = subprocess.Popen(
                [*_DIE_WITH_US, *prefix, str(eots_bin()), "launch", str(cfg), "--duration",
                 str(duration_s), "--out-dir", str(self.out_dir), "--json"],
                stdin=subprocess.DEVNULL, stdout=out, stderr=err, env=env,
                start_new_session=True)
        self.t0 = time.time()

    def sleep_until(self, t_s):
        time.sleep(max(0.0, self.t0 + t_s - time.time()))

    def children(self):
        """{comm: pid} of the launcher's children (comm is truncated to 15 characters)."""
        return children_of(self.launcher_pid())

    def launcher_pid(self):
        # With setpriv or unshare in front, the launcher is the exec'd process itself or its
        # only child.
        kids = children_of(self.proc.pid)
        return kids.get("eots", self.proc.pid)

    def kill_child(self, comm):
        deadline = time.time() + 20
        while time.time() < deadline:
            pid = self.children().get(comm)
            if pid:
                t = time.time()
                os.kill(pid, signal.SIGKILL)
                return t
            time.sleep(0.05)
        raise AssertionError(f"no {comm} child of the launcher: {self.children()}")

    def finish(self, timeout=DURATION_S + 90):
        try:
            rc = self.proc.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            raise AssertionError(f"eots launch still running after {timeout} s:\n"
                                 f"{self.stderr()[-4000:]}")
        out = self.stdout_path.read_text()
        report = json.loads(out) if out.strip() else None
        return rc, report, self.stderr()

    def stderr(self):
        return self.stderr_path.read_text(errors="replace")


def children_of(parent):
    out = {}
    for entry in pathlib.Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            stat = (entry / "stat").read_text()
        except OSError:
            continue
        comm = stat[stat.index("(") + 1:stat.rindex(")")]
        ppid = int(stat[stat.rindex(")") + 2:].split()[1])
        if ppid == parent:
            out[comm] = int(entry.name)
    return out


def pid_alive(pid):
    try:
        stat = pathlib.Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return False
    return stat[stat.rindex(")") + 2] != "Z"


def bag_files(report):
    """The bag's storage files in the order metadata.yaml lists them."""
    import yaml

    folder = pathlib.Path(report["bag_files"][0]).parent
    meta = yaml.safe_load((folder / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    return [folder / f for f in meta["relative_file_paths"]], meta


def messages(files, topic=None):
    """(topic, log_time ns, publish_time ns, data bytes) of every message in `files`."""
    out = []
    for f in files:
        with open(f, "rb") as fh:
            for schema, channel, msg in make_reader(fh).iter_messages(
                    topics=None if topic is None else [topic]):
                out.append((channel.topic, msg.log_time, msg.publish_time, bytes(msg.data)))
    return out


def decoded(files, topic):
    """(log_time s, decoded message) of `topic`, in log-time order."""
    dec = DecoderFactory()
    out = []
    for f in files:
        with open(f, "rb") as fh:
            for schema, channel, msg in make_reader(fh).iter_messages(topics=[topic]):
                d = dec.decoder_for(channel.message_encoding, schema)
                out.append((msg.log_time * 1e-9, d(msg.data)))
    out.sort(key=lambda x: x[0])
    return out


def max_gap_s(times, t_from, t_to):
    t = np.asarray([x for x in times if t_from <= x <= t_to])
    assert len(t) > 100, f"only {len(t)} samples in [{t_from}, {t_to}]"
    return float(np.max(np.diff(t)))


def los_rms(report):
    return {a: report["summary"]["axes"][a]["los_rms_urad"] for a in ("pan", "tilt")}


def windowed_rms_urad(times, values, t_from, t_to, window_s=0.5, trend_degree=2):
    """(window start, RMS µrad) of the LOS angle in each `window_s` window of [t_from, t_to],
    about its polynomial trend of `trend_degree` (None: about zero)."""
    t = np.asarray(times)
    v = np.asarray(values)
    out = []
    start = t_from
    while start + window_s <= t_to:
        m = (t >= start) & (t < start + window_s)
        if m.sum() > 50:
            tt = t[m] - start
            trend = 0.0 if trend_degree is None else np.polyval(
                np.polyfit(tt, v[m], trend_degree), tt)
            out.append((start, float(np.sqrt(np.mean((v[m] - trend) ** 2)) * 1e6)))
        start += window_s
    return out


def windowed_jitter_urad(times, values, t_from, t_to, window_s=0.5):
    """The LOS jitter in each `window_s` window, its quadratic trend removed (what a tracker
    would hold): jitter as it is at that moment, not smeared by a high-pass filter's memory of
    an earlier transient."""
    return windowed_rms_urad(times, values, t_from, t_to, window_s, trend_degree=2)


def controller_gaps(report, t0):
    """The gyro as the controller (SCHED_FIFO) took it: (start s after t0, length ms) of every gap
    over 5 ms, and the largest gap, from its stats file. The bag shows the stream as the
    recorder (normal priority) got it, which a loaded machine delays by itself."""
    run_dir = pathlib.Path(report["run_dir"])
    stats = json.loads((run_dir / "stabilization_controller.stats.0.json").read_text())
    gaps = [(g["ended_at_unix_s"] - g["length_ms"] * 1e-3 - t0, g["length_ms"])
            for g in stats["gyro_gaps"]]
    return gaps, stats["largest_gyro_gap_ms"]


def largest_in(gaps, t_from, t_to, below_ms=5.0):
    """The largest listed gap starting in [t_from, t_to], ms; gaps under 5 ms are not listed."""
    return max([ms for s, ms in gaps if t_from <= s <= t_to], default=below_ms)


def host_stalls(report, t0):
    """(start, end) s after t0 of every time the plant or the controller itself did not run
    (plant periods started late, controller loop pauses): a loaded or preempted machine, which a
    subscriber cannot cause. The stall this file tests for stops the gyro while both run."""
    run_dir = pathlib.Path(report["run_dir"])
    out = []
    for f in run_dir.glob("gimbal_plant.stats.*.json"):
        for o in json.loads(f.read_text()).get("overruns", []):
            out.append((o["at_unix_s"] - o["late_ms"] * 1e-3 - t0, o["at_unix_s"] - t0))
    for f in run_dir.glob("stabilization_controller.stats.*.json"):
        for p in json.loads(f.read_text()).get("pauses", []):
            out.append((p["ended_at_unix_s"] - p["length_ms"] * 1e-3 - t0,
                        p["ended_at_unix_s"] - t0))
    return out


def explained(start, length_ms, stalls):
    """Whether a silence [start, start + length] is a stall of the plant or controller itself:
    one of them did not run for at least 70 % of it, overlapping it. (The stall this file tests
    for lasts seconds while both run, late by a few ms at most.)"""
    end = start + length_ms * 1e-3
    return any(s <= end + 0.02 and e >= start - 0.02 and (e - s) * 1e3 >= 0.7 * length_ms
               for s, e in stalls)


def loop_faults(report, t0=None):
    """The loop faults of a run, with `t0` leaving out an effort outage the plant or controller
    caused by not running (see host_stalls)."""
    faults = recorded_faults(report)
    if t0 is None:
        return faults
    stalls = host_stalls(report, t0)
    plant = pathlib.Path(report["run_dir"]) / "gimbal_plant.stats.0.json"
    excused = set()
    if plant.is_file():
        for o in json.loads(plant.read_text())["outages"]:
            silent_ms = o["silent_ms"] + 1e3 * (o["lasted_s"] or 0.0)
            if o["stream"] == "effort_command" and (silent_ms < HICCUP_MS or explained(
                    o["at_unix_s"] - o["silent_ms"] * 1e-3 - t0, silent_ms, stalls)):
                excused.add(f"watchdog: no effort command for {o['silent_ms']:.1f} ms")
    kept = [i for i in faults
            if not (i["node"] == "gimbal_plant" and any(i["what"].startswith(e) for e in excused))]
    for i in faults:
        if i not in kept:
            print(f"\n  excused, the machine stalled the loop's own processes: {i['what']}")
    return kept


def recorded_faults(report):
    """The faults of a run that concern the loop: everything but samples the recorder missed (a
    recorder at normal priority on a loaded 2-core machine may lose a few; that is the bag's
    fault, reported, not the loop's)."""
    return [i for i in report["incidents"]
            if i["fault"] and not (i["node"] == "recorder" and "never arrived" in i["what"])]


class Windows(list):
    """The 0.5 s jitter values of a stretch, µrad; printed as their count only."""

    def __repr__(self):
        return f"<{len(self)} windows>"


def jitter_summary(files, t0, t_from, t_to):
    """Median and largest 0.5 s LOS jitter per axis over [t_from, t_to], µrad. The median is
    the LOS as it runs; a real-time run's overall RMS is too often set by one hiccup of a loaded
    machine to compare two runs by it."""
    los = decoded(files, "/gimbal/los_error")
    lt = [t - t0 for t, _ in los]
    out = {}
    for axis in ("pan", "tilt"):
        w = [j for _, j in windowed_jitter_urad(lt, [getattr(m, f"{axis}_rad") for _, m in los],
                                                t_from, t_to)]
        assert len(w) >= 4, f"{axis}: only {len(w)} LOS windows in [{t_from}, {t_to}]"
        out[axis] = {"median": float(np.median(w)), "max": float(np.max(w)),
                     "windows": Windows(w)}
    return out


def assert_jitter_close(got, ref, what, tolerance=0.2):
    """The median 0.5 s jitter after a fault within `tolerance` of the fault-free run's median,
    or at most what the fault-free run itself shows as a median over as many windows: the 90th
    percentile of its rolling medians of that length. On this 2-core VM a median over 4
    windows (2 s) varies by more than 20 % within one fault-free run, and from one run to the
    next (tilt: 79.9 and 84.3 µrad fault-free, 103.7 and 104.7 µrad after faults whose other
    checks all passed, in CI); a loop that did not recover (a slew, an open loop) is tens of
    times the fault-free jitter."""
    for axis in ("pan", "tilt"):
        g, r = got[axis]["median"], ref[axis]["median"]
        n = len(got[axis]["windows"])
        w = ref[axis]["windows"]
        rolling = [float(np.median(w[k:k + n])) for k in range(0, max(1, len(w) - n + 1))]
        r90 = float(np.percentile(rolling, 90))
        bound = max((1 + tolerance) * r, r90)
        assert g <= bound, (
            f"{what}: {axis} LOS jitter median {g:.1f} µrad over {n} windows; fault-free "
            f"median {r:.1f}, 90th percentile of its {n}-window medians {r90:.1f} µrad")


def assert_loop_closed(rc, report, stderr, what, t0=None):
    assert report is not None, f"{what}: no report on stdout (rc {rc}):\n{stderr[-4000:]}"
    faults = loop_faults(report, t0)
    assert report["outcome"] in ("completed", "degraded") and not faults, (
        f"{what}: rc {rc}, outcome {report['outcome']}, faults {faults}\n{stderr[-3000:]}")
    lost = [i["what"] for i in report["incidents"] if i["fault"] and i not in recorded_faults(report)]
    if lost:
        print(f"\n{what}: the recorder lost samples: {lost}")


def stamps_s(files, topic, t0):
    """Header stamps of `topic` (the plant's publish times, wall clock), s after t0."""
    return [m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec - t0
            for _, m in decoded(files, topic)]


@pytest.fixture(scope="module")
def baseline(tmp_path_factory):
    """The fault-free run every fault is compared with."""
    from nodes_helpers import next_domain_id

    tmp = tmp_path_factory.mktemp("baseline")
    run = Launch(launch_config(tmp), tmp / "runs", next_domain_id())
    rc, report, stderr = run.finish()
    assert_loop_closed(rc, report, stderr, "fault-free run", run.t0)
    files, _ = bag_files(report)
    t0 = run.t0
    gyro_t = stamps_s(files, "/gimbal/gyro", t0)
    effort_t = [m[1] * 1e-9 - t0 for m in messages(files, "/gimbal/effort_command")]
    gyro = decoded(files, "/gimbal/gyro")
    b = {
        "report": report,
        "gyro_gap_s": max_gap_s(gyro_t, FAULT_AT_S, DURATION_S - 1.0),
        "effort_gap_s": max_gap_s(effort_t, FAULT_AT_S, DURATION_S - 1.0),
        "max_rate_rad_s": max(max(abs(m.angular_velocity.z), abs(m.angular_velocity.y))
                              for _, m in gyro),
        "jitter": jitter_summary(files, t0, SETTLE_S, DURATION_S - 1.0),
    }
    gaps, _ = controller_gaps(report, t0)
    stalls = host_stalls(report, t0)
    gaps = [(s, ms) for s, ms in gaps if not explained(s, ms, stalls)]
    b["controller_gap_ms"] = largest_in(gaps, FAULT_AT_S - 3.0, DURATION_S - 1.0)
    print(f"\nfault-free run: LOS {los_rms(report)} µrad (analyzer), 0.5 s jitter "
          f"{b['jitter']} µrad, largest gyro gap at the controller "
          f"{b['controller_gap_ms']:.1f} ms (in the bag: stamps {b['gyro_gap_s'] * 1e3:.1f} ms, "
          f"effort arrivals {b['effort_gap_s'] * 1e3:.1f} ms), largest payload rate "
          f"{b['max_rate_rad_s']:.4f} rad/s")
    return b


def rclpy_process(domain_id, script, log):
    """`script` run by this Python (rclpy) in a process of its own on `domain_id`, loopback
    discovery, dying with us."""
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain_id),
               ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    return subprocess.Popen([*_DIE_WITH_US, sys.executable, "-c", script], env=env,
                            stdout=log, stderr=subprocess.STDOUT, start_new_session=True)


def rclpy_subscriber(domain_id, log):
    """A plain rclpy subscriber of /gimbal/gyro with the default (reliable) QoS, in its own
    process, as `ros2 topic echo` would be."""
    script = (
        "import rclpy\n"
        "from sensor_msgs.msg import Imu\n"
        "rclpy.init()\n"
        "n = rclpy.create_node('gyro_echo')\n"
        "count = [0]\n"
        "def cb(m):\n"
        "    count[0] += 1\n"
        "    if count[0] == 1: print('first sample', flush=True)\n"
        "n.create_subscription(Imu, '/gimbal/gyro', cb, 10)\n"
        "rclpy.spin(n)\n")
    return rclpy_process(domain_id, script, log)


def our_subscriber(domain_id, path, log):
    """A second recorder of /gimbal/gyro under another node name: one of our reliable readers."""
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain_id),
               ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    return subprocess.Popen(
        [*_DIE_WITH_US, str(node_bin("recorder")), "--ros-args", "-r", "__node:=stray_recorder",
         "-p", "topics:=[/gimbal/gyro]", "-p", f"path:={path}"],
        env=env, stdout=log, stderr=subprocess.STDOUT, start_new_session=True)


# ---- (a) ----

@pytest.mark.parametrize("kind", ["ours", "rclpy"])
def test_a_dead_reliable_subscriber_does_not_stall_the_gyro(tmp_path, ros_domain_id, baseline,
                                                              kind):
    run = Launch(launch_config(tmp_path), tmp_path / "runs", ros_domain_id)
    run.sleep_until(FAULT_AT_S - 4.0)
    with open(tmp_path / "stray.log", "wb") as log:
        stray = (our_subscriber(ros_domain_id, tmp_path / "stray" / "x.mcap", log)
                 if kind == "ours" else rclpy_subscriber(ros_domain_id, log))
        run.sleep_until(FAULT_AT_S)
        # Killed once it takes part: matched and receiving (rclpy takes a while to import).
        deadline = time.time() + 15
        while time.time() < deadline and kind == "rclpy" and \
                "first sample" not in (tmp_path / "stray.log").read_text():
            time.sleep(0.05)
        assert stray.poll() is None, (tmp_path / "stray.log").read_text()
        killed = time.time() - run.t0
        stray.kill()
        stray.wait()
    assert killed < DURATION_S - 12.0, f"the subscriber was killed only at {killed:.1f} s"
    rc, report, stderr = run.finish()
    stray_log = (tmp_path / "stray.log").read_text(errors="replace")
    if kind == "rclpy":
        assert "first sample" in stray_log, f"the rclpy subscriber got no gyro:\n{stray_log}"
    assert_loop_closed(rc, report, stderr, f"run with a killed {kind} subscriber", run.t0)
    files, _ = bag_files(report)
    gyro_t = stamps_s(files, "/gimbal/gyro", run.t0)
    bag_gap = max_gap_s(gyro_t, killed, DURATION_S - 1.0)
    gaps, _ = controller_gaps(report, run.t0)
    # A gap the plant or controller caused by not running itself (a host hiccup, seen in
    # fault-free runs here too) says nothing about the subscriber; it is printed, not counted.
    stalls = host_stalls(report, run.t0)
    excused = [ms for s, ms in gaps if explained(s, ms, stalls)]
    if excused:
        print(f"\n  {len(excused)} gyro gaps (largest {max(excused):.1f} ms) were the plant or "
              "controller not running, not counted")
    gaps = [(s, ms) for s, ms in gaps if not explained(s, ms, stalls)]
    after = largest_in(gaps, killed, DURATION_S - 1.0)
    # Fault-free: this run before the kill, and the fault-free run.
    ok = max(baseline["controller_gap_ms"], largest_in(gaps, FAULT_AT_S - 3.0, killed))
    jitter = jitter_summary(files, run.t0, killed, DURATION_S - 1.0)
    print(f"\n{kind} subscriber killed at {killed:.2f} s: largest gyro gap at the controller "
          f"after it {after:.1f} ms (fault-free {ok:.1f} ms; in the bag {bag_gap * 1e3:.1f} ms), "
          f"0.5 s LOS jitter after it {jitter} µrad (fault-free {baseline['jitter']}), analyzer "
          f"LOS {los_rms(report)} µrad (fault-free {los_rms(baseline['report'])})")
    # Fault-free runs here show gaps of 9-35 ms from one run to the next, and now and then a
    # hiccup of the machine of up to ~100 ms, so one fault-free run is no bound on the next
    # one's: the bound is that fault-free gap or a hiccup, whichever is longer, + 10 ms. The
    # stall this tests for lasts seconds (10.9 s before the fix).
    bound = max(ok, HICCUP_MS) + 10.0
    assert after <= bound, f"the gyro stalled {after:.1f} ms at the controller (bound {bound})"
    assert_jitter_close(jitter, baseline["jitter"], f"after the {kind} subscriber died")


# ---- (b) ----

def test_b_restarted_controller_does_not_slew_the_gimbal(tmp_path, ros_domain_id, baseline):
    run = Launch(launch_config(tmp_path), tmp_path / "runs", ros_domain_id)
    run.sleep_until(FAULT_AT_S)
    killed = run.kill_child("stabilization_c") - run.t0
    rc, report, stderr = run.finish()
    assert report is not None, stderr[-4000:]
    # The kill is a fault, the restart a note; the run is degraded, not failed.
    assert report["outcome"] == "degraded" and rc != 0, (rc, report["outcome"], stderr[-3000:])
    whats = [i["what"] for i in report["incidents"]]
    assert any("restarted (1 of 3)" in w for w in whats), whats
    files, _ = bag_files(report)
    efforts = decoded(files, "/gimbal/effort_command")
    # When the restarted controller's commands came back, as the plant's watchdog saw it.
    plant = json.loads((pathlib.Path(report["run_dir"]) / "gimbal_plant.stats.0.json").read_text())
    outage = [o for o in plant["outages"] if o["stream"] == "effort_command"
              and o["at_unix_s"] - run.t0 > killed - 0.1]
    assert outage and outage[0]["lasted_s"] is not None, plant["outages"]
    silent = outage[0]["silent_ms"] * 1e-3 + outage[0]["lasted_s"]
    restarted = outage[0]["at_unix_s"] + outage[0]["lasted_s"] - run.t0
    peak_u = max(max(abs(x) for x in m.data) for _, m in efforts)
    gyro = decoded(files, "/gimbal/gyro")
    peak_rate = max(max(abs(m.angular_velocity.z), abs(m.angular_velocity.y)) for _, m in gyro)
    jitter = jitter_summary(files, run.t0, restarted + 1.0, DURATION_S - 1.0)
    first_s = jitter_summary(files, run.t0, restarted + 1.0, restarted + 3.0)
    ref = baseline["jitter"]
    print(f"\ncontroller killed at {killed:.2f} s, no command for {silent * 1e3:.0f} ms, the "
          f"restarted one's first at {restarted:.2f} s; largest payload rate {peak_rate:.4f} "
          f"rad/s (fault-free {baseline['max_rate_rad_s']:.4f}); largest command "
          f"{peak_u:.4f} N·m (limit {TORQUE_LIMIT_NM}); 0.5 s LOS jitter from 1 s after the "
          f"restart {jitter}, its first 2 s {first_s} µrad (fault-free {ref})")
    assert silent > 0.05, f"no outage after the kill? {silent * 1e3:.0f} ms"
    assert peak_rate <= baseline["max_rate_rad_s"] + 0.5, f"slewed at {peak_rate} rad/s"
    assert peak_u < TORQUE_LIMIT_NM * (1 - 1e-9), f"a command reached the limit: {peak_u}"
    assert_jitter_close(jitter, ref, "after the restart")
    # Back within 1 s: the 2 s after that at the fault-free jitter. Measured (4 restarts): the
    # first 0.5 s window after the restart is 5-25x the fault-free jitter, the next one up to
    # 1.7x, from 1 s on the windows are the fault-free ones. A median of 4 windows scatters
    # +-15 % within a fault-free run and its median +-10 % from run to run, so 20 % (or the
    # 90th percentile) fails a recovered loop one run in five. 50 % (~3 sigma of that) failed
    # once in CI too (pan 52.9 against 33.6 µrad, tilt 1.34x, the long stretch within 20 %, the
    # transient's rate 0.072 rad/s against 0.054 in the measured restarts: a slower recovery on
    # a loaded VM, docs/faults.md). 2x still fails a loop in its transient, slewing or open,
    # which is 5-25x the fault-free jitter.
    assert_jitter_close(first_s, ref, "1-3 s after the restart", tolerance=1.0)


# ---- (c) ----

def test_c_restarted_recorder_keeps_what_was_recorded(tmp_path, ros_domain_id):
    run = Launch(launch_config(tmp_path, recorder_restart=True), tmp_path / "runs",
                 ros_domain_id, duration_s=20.0)
    run.sleep_until(FAULT_AT_S)
    # The launcher is held while its recorder dies, so the file is copied as the kill left it,
    # before any restart could touch it.
    launcher = run.launcher_pid()
    os.kill(launcher, signal.SIGSTOP)
    try:
        recorder = children_of(launcher)["recorder"]
        os.kill(recorder, signal.SIGKILL)
        deadline = time.time() + 5
        while pid_alive(recorder) and time.time() < deadline:
            time.sleep(0.01)
        partials = sorted(pathlib.Path(tmp_path / "runs").glob("run-*/*.mcap.partial"))
        assert len(partials) == 1, partials
        snapshot = tmp_path / "snapshot.partial"
        shutil.copy(partials[0], snapshot)
    finally:
        os.kill(launcher, signal.SIGCONT)
    rc, report, stderr = run.finish()
    assert report is not None, stderr[-4000:]
    whats = [i["what"] for i in report["incidents"]]
    assert any("restarted (1 of 3)" in w for w in whats), whats
    # What the kill left, as `eots bag recover` saves it: every complete chunk.
    saved = tmp_path / "at-kill.mcap"
    r = subprocess.run([str(eots_bin()), "bag", "recover", str(snapshot), "--out", str(saved),
                        "--json"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    before = messages([saved])
    files, meta = bag_files(report)
    final = set(messages(files))
    missing = [m for m in before if m not in final]
    print(f"\nrecorder killed at {FAULT_AT_S} s: {len(before)} messages in its file then, "
          f"{len(missing)} of them missing at the end; the bag has {len(files)} files "
          f"({[f.name for f in files]}), {len(final)} messages")
    assert len(before) > 1000, len(before)
    assert not missing, f"{len(missing)} recorded messages lost, first {missing[0][:3]}"
    assert len(files) >= 2, "the restarted recorder went on in a new file"
    assert meta["message_count"] == sum(1 for _ in messages(files)), meta["message_count"]
    # And it recorded after the restart too.
    last = max(m[1] for m in final) * 1e-9 - run.t0
    assert last > 15.0, f"nothing recorded after {last:.1f} s"


# ---- (d) ----

def test_d_killed_launcher_takes_its_nodes_along(tmp_path, ros_domain_id):
    run = Launch(launch_config(tmp_path), tmp_path / "runs", ros_domain_id)
    run.sleep_until(FAULT_AT_S)
    launcher = run.launcher_pid()
    nodes = children_of(launcher)
    assert {"gimbal_plant", "recorder", "los_analyzer"} <= set(nodes), nodes
    os.kill(launcher, signal.SIGKILL)
    t_kill = time.time()
    gone_at = {}
    while time.time() < t_kill + 10 and len(gone_at) < len(nodes):
        for comm, pid in nodes.items():
            if comm not in gone_at and not pid_alive(pid):
                gone_at[comm] = time.time() - t_kill
        time.sleep(0.01)
    run.proc.wait(10)
    print(f"\nlauncher SIGKILLed: nodes gone after (s) {gone_at}")
    assert set(gone_at) == set(nodes), f"still running 10 s later: {set(nodes) - set(gone_at)}"
    assert max(gone_at.values()) <= 2.0, gone_at
    run_dir = next(pathlib.Path(tmp_path / "runs").glob("run-*"))
    # Their files are finished: the bag complete (summary and metadata), the plant's stats.
    assert (run_dir / "run.mcap").is_file(), sorted(p.name for p in run_dir.iterdir())
    assert not list(run_dir.glob("*.partial")), sorted(p.name for p in run_dir.iterdir())
    with open(run_dir / "run.mcap", "rb") as fh:
        summary = make_reader(fh).get_summary()
    assert summary is not None and summary.statistics.message_count > 1000
    assert (run_dir / "metadata.yaml").is_file()
    assert (run_dir / "gimbal_plant.stats.json").is_file()
    assert (run_dir / "summary.json").is_file()


def test_d_hangup_stops_the_suite_cleanly(tmp_path, ros_domain_id):
    """A closed terminal or a dropped ssh session (SIGHUP) is a clean stop, like Ctrl-C."""
    run = Launch(launch_config(tmp_path), tmp_path / "runs", ros_domain_id)
    run.sleep_until(FAULT_AT_S)
    launcher = run.launcher_pid()
    nodes = children_of(launcher)
    os.kill(launcher, signal.SIGHUP)
    rc, report, stderr = run.finish(timeout=30)
    print(f"\nSIGHUP: rc {rc}, outcome {report and report['outcome']}")
    assert rc == 0 and report["outcome"] == "interrupted", (rc, stderr[-3000:])
    assert not [c for c, pid in nodes.items() if pid_alive(pid)], "nodes outlived the launcher"
    run_dir = pathlib.Path(report["run_dir"])
    assert json.loads((run_dir / "launch.json").read_text()) == report
    assert report["bag_files"] == [str(run_dir / "run.mcap")], report["bag_files"]


# ---- (e) ----

def tmpfs_prefix(mount_point, size):
    """Runs the command in a mount namespace of its own with a `size` tmpfs at mount_point."""
    pathlib.Path(mount_point).mkdir(parents=True, exist_ok=True)
    flags = "-m" if os.geteuid() == 0 else "-rm"
    return ("unshare", flags, "--", "sh", "-c",
            f'mount -t tmpfs -o size={size} tmpfs "{mount_point}" && exec "$@"', "sh")


def test_e_full_bag_disk_stops_the_recording_not_the_loop(tmp_path, ros_domain_id):
    disk = tmp_path / "small-disk"
    cfg = launch_config(tmp_path, bag_dir=disk)
    run = Launch(cfg, tmp_path / "runs", ros_domain_id, duration_s=20.0,
                 prefix=tmpfs_prefix(disk, "768k"))
    rc, report, stderr = run.finish()
    assert report is not None, stderr[-4000:]
    faults = [i for i in report["incidents"] if i["fault"]]
    print(f"\nbag on a 768 KiB disk: rc {rc}, outcome {report['outcome']}, faults "
          f"{[(round(i['t_s'], 2), i['node'], i['what']) for i in faults]}")
    assert rc != 0 and report["outcome"] == "degraded", (rc, report["outcome"])
    assert any(i["node"] == "recorder" and "No space left on device" in i["what"]
               for i in faults), faults
    assert any("recording stopped; the loop runs on" in i["what"] for i in faults), faults
    # Only the recording was hurt: the loop never opened and ran to the end.
    others = [i for i in loop_faults(report, run.t0) if i["node"] != "recorder"]
    assert not others, others
    samples = report["summary"]["axes"]["pan"]["samples"]
    assert samples >= (20.0 - SETTLE_S - 1.5) * 1000, samples
    # One line says why the launcher exits non-zero; launch.json is the report, complete.
    last = stderr.strip().splitlines()[-1]
    assert "the run completed with" in last and "fault" in last, last
    kept = json.loads((pathlib.Path(report["run_dir"]) / "launch.json").read_text())
    assert kept == report


def test_e_full_run_disk_fails_the_run_loudly(tmp_path, ros_domain_id):
    disk = tmp_path / "runs"
    run = Launch(launch_config(tmp_path), disk, ros_domain_id, duration_s=15.0,
                 prefix=tmpfs_prefix(disk, "512k"))
    rc, report, stderr = run.finish()
    last = stderr.strip().splitlines()[-1] if stderr.strip() else ""
    print(f"\nrun folder on a 512 KiB disk: rc {rc}, last line: {last}")
    assert rc != 0, "a run whose folder filled up exited 0"
    assert report is not None, "the report must still reach stdout"
    assert "No space left on device" in stderr, stderr[-3000:]
    assert last.startswith("eots: error:") or "error" in last, last


# ---- (f) ----

def effort_logger(domain_id, path, log):
    """An rclpy subscriber of /gimbal/effort_command (reliable, as a gimbal driver would read
    it) writing each command's arrival time and torques to `path`."""
    script = (
        "import sys, time, rclpy\n"
        "from std_msgs.msg import Float64MultiArray\n"
        "rclpy.init()\n"
        "n = rclpy.create_node('effort_log')\n"
        f"out = open({str(path)!r}, 'w', buffering=1)\n"
        "def cb(m):\n"
        "    out.write(f'{time.time():.6f} ' + ' '.join(repr(v) for v in m.data) + '\\n')\n"
        "n.create_subscription(Float64MultiArray, '/gimbal/effort_command', cb, 1000)\n"
        "print('subscribed', flush=True)\n"
        "rclpy.spin(n)\n")
    return rclpy_process(domain_id, script, log)


def test_f_killed_identify_live_leaves_the_gimbal_at_zero_torque(tmp_path, ros_domain_id):
    """`eots identify --live` against a gimbal it did not start (a real-time gimbal_plant here,
    a real gimbal's driver in the field) SIGKILLed in the middle of its sine tests: the identifier
    and recorder it started stop within 2 s, the last command on the topic is zero torque and
    none follows it for 10 s, and the experiment's bag is finished with what was recorded."""
    env = dict(os.environ, ROS_DOMAIN_ID=str(ros_domain_id),
               ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    efforts = tmp_path / "efforts.txt"
    with open(tmp_path / "plant.log", "w") as plant_log, \
            open(tmp_path / "logger.log", "w") as logger_log:
        plant = subprocess.Popen(
            [*_DIE_WITH_US, str(node_bin("gimbal_plant")), "--ros-args", "-p",
             "base_at_rest:=true", "-p", "duration_s:=60"],
            env=env, stdout=plant_log, stderr=subprocess.STDOUT, start_new_session=True)
        logger = effort_logger(ros_domain_id, efforts, logger_log)
        try:
            deadline = time.time() + 20
            while "subscribed" not in (tmp_path / "logger.log").read_text():
                assert time.time() < deadline, "the rclpy effort logger did not start"
                time.sleep(0.1)
            with open(tmp_path / "identify.log", "w") as id_log:
                ident = subprocess.Popen(
                    [*_DIE_WITH_US, str(eots_bin()), "identify", "--live", "--axis", "pan",
                     "--out", str(tmp_path / "id.yaml")],
                    env=env, stdout=id_log, stderr=subprocess.STDOUT, start_new_session=True)
                # 2 s at rest, about 4 s of ramps: the sines run from about 6-7 s to 17 s.
                t0 = time.time()
                time.sleep(10.0)
                nodes = children_of(ident.pid)
                assert {"identifier", "recorder"} <= set(nodes), nodes
                os.kill(ident.pid, signal.SIGKILL)
                t_kill = time.time()
                ident.wait(5)
            gone_at = {}
            while time.time() < t_kill + 10 and len(gone_at) < len(nodes):
                for comm, pid in nodes.items():
                    if comm not in gone_at and not pid_alive(pid):
                        gone_at[comm] = time.time() - t_kill
                time.sleep(0.01)
            # Watch the topic long enough to see a command that comes late.
            time.sleep(max(0.0, t_kill + 10.0 - time.time()))
        finally:
            for p in (logger, plant):
                p.send_signal(signal.SIGINT)
            for p in (logger, plant):
                try:
                    p.wait(10)
                except subprocess.TimeoutExpired:
                    p.kill()
    rows = [line.split() for line in efforts.read_text().splitlines() if line.strip()]
    times = np.array([float(r[0]) for r in rows])
    pan = np.array([float(r[1]) for r in rows])
    before = pan[times < t_kill]
    after = times[times > t_kill + max(gone_at.values(), default=0.0)]
    print(f"\nidentify --live SIGKILLed {t_kill - t0:.1f} s in: nodes gone after (s) {gone_at}; "
          f"{len(rows)} commands seen, the last {rows[-1][1:]} at kill + {times[-1] - t_kill:.3f} s; "
          f"largest pan torque before the kill {np.abs(before).max():.4g} N·m")
    assert set(gone_at) == set(nodes), f"still running 10 s later: {set(nodes) - set(gone_at)}"
    assert max(gone_at.values()) <= 2.0, gone_at
    assert np.abs(before).max() > 1e-3, "the kill came before the experiment drove the axis"
    assert [float(v) for v in rows[-1][1:]] == [0.0, 0.0], rows[-5:]
    assert len(after) == 0, f"{len(after)} commands after the identifier was gone"
    # The recorder finished the bag (SIGTERM from the kernel): readable, with the experiment.
    bag = tmp_path / "id_experiment"
    assert not list(bag.glob("*.partial")), sorted(p.name for p in bag.iterdir())
    with open(bag / "experiment.mcap", "rb") as fh:
        summary = make_reader(fh).get_summary()
    assert summary is not None and summary.statistics.message_count > 10_000
    result = json.loads((tmp_path / "id_logs" / "identifier.json").read_text())
    assert "stopped by a signal during sine test" in result["aborted"]["reason"], result
    assert not (tmp_path / "id.yaml").exists()


# ---- (g) ----

def test_g_the_pointing_loop_holds_the_los_in_real_time_and_through_a_restart(tmp_path,
                                                                              ros_domain_id):
    # What `eots simulate` gives for the shipped config: the whole pointing error per axis.
    sim = json.loads(subprocess.run(
        [str(eots_bin()), "simulate", "--config", str(ROOT / "launch_configs" / "paper.yaml"),
         "--duration", "10", "--json"], check=True, capture_output=True, text=True).stdout)
    expected = {a: sim["axes"][a]["los_rms_urad"] for a in ("pan", "tilt")}
    kill_at_s = 14.0
    run = Launch(launch_config(tmp_path, gimbal_config=ROOT / "launch_configs" / "paper.yaml"),
                 tmp_path / "runs",
                 ros_domain_id, duration_s=26.0)
    run.sleep_until(kill_at_s)
    killed = run.kill_child("stabilization_c") - run.t0
    rc, report, stderr = run.finish(timeout=26.0 + 90)
    assert report is not None, stderr[-4000:]
    assert report["summary"]["pointing_loop"] is True, report["summary"]
    files, _ = bag_files(report)
    los = decoded(files, "/gimbal/los_error")
    lt = np.asarray([t - run.t0 for t, _ in los])
    plant = json.loads((pathlib.Path(report["run_dir"]) / "gimbal_plant.stats.0.json").read_text())
    outage = [o for o in plant["outages"] if o["stream"] == "effort_command"
              and o["at_unix_s"] - run.t0 > killed - 0.1]
    assert outage and outage[0]["lasted_s"] is not None, plant["outages"]
    restarted = outage[0]["at_unix_s"] + outage[0]["lasted_s"] - run.t0
    gyro = decoded(files, "/gimbal/gyro")
    # The payload's rate after the restart: a controller that took the INS angle it began
    # integrating at its restart as the drone's angle since t = 0 slewed the LOS by that angle.
    after = [max(abs(m.angular_velocity.z), abs(m.angular_velocity.y))
             for t, m in gyro if t - run.t0 > restarted]
    before = [max(abs(m.angular_velocity.z), abs(m.angular_velocity.y))
              for t, m in gyro if SETTLE_S < t - run.t0 < killed]
    figures = {}
    for axis in ("pan", "tilt"):
        v = np.asarray([getattr(m, f"{axis}_rad") for _, m in los])
        # The whole error (about zero: the pointing loop holds the LOS at its command).
        fault_free = [e for _, e in windowed_rms_urad(lt, v, SETTLE_S, killed - 0.5,
                                                      window_s=1.0, trend_degree=None)]
        held = (lt > restarted + 1.0) & (lt < 25.0)
        steady = v[held] - v[held].mean()
        figures[axis] = {
            "median_1s_error_urad": float(np.median(fault_free)),
            "mean_urad": float(v[(lt > SETTLE_S) & (lt < killed - 0.5)].mean() * 1e6),
            "after_restart_rms_about_its_mean_urad": float(np.sqrt(np.mean(steady ** 2)) * 1e6),
        }
    print(f"\nreal-time pointing loop (paper.yaml): {figures}; `eots simulate` whole error "
          f"{expected} µrad; controller killed at {killed:.2f} s, back at {restarted:.2f} s; "
          f"largest payload rate before {max(before):.4f}, after {max(after):.4f} rad/s")
    for axis, f in figures.items():
        # As the simulation: the plant's base turns by the stamped rates the INS integrates.
        # Measured: median 1.0-1.06x the simulation's, mean within 1.1 µrad (3 runs); before
        # the plant followed the stamps, 391 / 3285 µrad whole error (mean 259 / 3203), and a
        # source whose first samples came late left a 14 / 44 µrad mean.
        assert f["median_1s_error_urad"] <= 1.25 * expected[axis], (axis, f, expected)
        assert abs(f["mean_urad"]) <= 0.25 * expected[axis], (axis, f, expected)
        # Held where the restarted loop found it: no slow slew in progress after 1 s (measured
        # 1.0-1.05x the simulation's whole error about its new mean).
        assert f["after_restart_rms_about_its_mean_urad"] <= 1.5 * expected[axis], (axis, f)
    # Measured 0.06-0.13 rad/s in the restart's transient; a restarted controller that took its
    # INS angle for the drone's angle since t = 0 slewed the LOS 80 mrad at 1.5 rad/s.
    assert max(after) <= 0.5, f"slewed at {max(after)} rad/s"
