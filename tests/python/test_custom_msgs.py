"""eots_msgs from Python as a ROS 2 user gets it: the types `msgs/build-python-types` builds with
colcon from PyPI wheels (tests/run runs it into target/test-venv, cached in target/eots-msgs-py/),
used by real rclpy against the running node suite.

- The RIHS01 hashes of the colcon build (share/eots_msgs/msg/*.json), and those the generated
  type support announces, equal the TYPE_HASH constants of msgs/src/*.rs.
- An rclpy subscriber with the generated types receives `gimbal/los_error`, `los/statistics` and
  `los/psd` from a lockstep run of the suite, and each message is what it must be, in the units of
  msgs/msg/*.msg: the LOS error equals `eots simulate` of the same config and seed sample for
  sample (rad); each statistics frame equals the window RMS/peak/mean recomputed from that
  stream; each PSD frame is scipy's Welch estimate of the same window (rad^2/Hz, its bin grid).
- The same subscriber with types of the same names and the same wire size but another layout
  (fields swapped: a mutant package built by the same script) fails each of those checks, so
  the checks notice when what our nodes publish does not match the generated types.

The subscriber runs in its own process, from a shell that sources the line the script printed
(what a user does); it is this file run with `--probe`, by the interpreter of this test.

EOTS_MSGS_PY=DIR: the install base to test (default target/eots-msgs-py/install; it must have
been built for this interpreter's venv). EOTS_SKIP_CUSTOM_MSGS=1 skips these tests, loudly, when
the types could not be built (no PyPI); without it a missing build fails them.
"""
import json
import math
import os
import pathlib
import re
import select
import shutil
import subprocess
import sys
import time

ROOT = pathlib.Path(__file__).resolve().parents[2]
INSTALL = pathlib.Path(os.environ.get("EOTS_MSGS_PY", ROOT / "target" / "eots-msgs-py" / "install"))
MUTANT_INSTALL = ROOT / "target" / "eots-msgs-py" / "mutant" / "install"
SCRIPT = ROOT / "msgs" / "build-python-types"
TYPES = ("LosError", "LosStatistics", "PsdFrame")
TOPICS = {  # topic: generated type
    "/gimbal/los_error": "LosError",
    "/los/statistics": "LosStatistics",
    "/los/psd": "PsdFrame",
}

# The lockstep run: the paper config (embedded default), seed 1, as `eots simulate`.
DURATION_S = 6.0            # > the config's settle_s (5 s), which `eots simulate` requires
RATE_HZ = 1000.0            # its loop rate: one LOS error sample per period
WINDOW = 1000               # los_analyzer window_s (1 s) at that rate
PUBLISH_PERIOD_NS = 500_000_000     # los_analyzer publish_rate_hz 2, in data time
PSD_SEGMENT = 512           # los_analyzer psd_segment_length

# Same names, same wire layout, different meaning: a subscriber whose types differ from the
# publisher's in a way no transport check sees (each swap also changes the type hash).
MUTATIONS = {
    "LosError.msg": ("pan_rad", "tilt_rad"),
    "LosStatistics.msg": ("los_rms_rad", "los_peak_rad"),
    "PsdFrame.msg": ("frequency_hz", "psd_rad2_per_hz"),
}


# ---------------------------------------------------------------- the probe (its own process)

def _probe_main(argv):
    """Subscribe the three topics with the generated types; print READY once the analyzer's
    publishers are matched; on STOP (or EOF) on stdin, drain, then write every message and what
    the graph says about the publishers as JSON to --out. Needs only rclpy and eots_msgs."""
    import argparse

    ap = argparse.ArgumentParser()
    ap.add_argument("--probe", action="store_true")
    ap.add_argument("--domain", type=int, required=True)
    ap.add_argument("--out", required=True)
    ap.add_argument("--name", default="probe")
    args = ap.parse_args(argv)

    with open("/proc/self/net/dev") as f:
        ifaces = sorted(line.split(":", 1)[0].strip() for line in f.read().splitlines()[2:])
    if ifaces != ["lo"]:
        print(f"probe: refusing to open DDS outside a loopback-only namespace ({ifaces})",
              file=sys.stderr)
        return 3

    import rclpy
    from rclpy.context import Context
    from rclpy.event_handler import SubscriptionEventCallbacks
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    import eots_msgs.msg

    def plain(v):
        if hasattr(v, "get_fields_and_field_types"):
            return {f: plain(getattr(v, f)) for f in v.get_fields_and_field_types()}
        if isinstance(v, (str, bytes, int, float, bool)) or v is None:
            return v
        return [plain(x) for x in v]  # sequences: array.array, list, numpy

    ctx = Context()
    rclpy.init(context=ctx, domain_id=args.domain)
    node = rclpy.create_node(f"eots_custom_msgs_{args.name}", context=ctx)
    executor = SingleThreadedExecutor(context=ctx)
    executor.add_node(node)
    got = {t: [] for t in TOPICS}
    matched = {t: 0 for t in TOPICS}
    last_rx = [time.monotonic()]
    subs = []
    for topic, type_name in TOPICS.items():
        msg_type = getattr(eots_msgs.msg, type_name)
        if topic == "/gimbal/los_error":
            # A loop stream: transient local in lockstep, so a late joiner gets every period.
            qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=20000,
                             reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)
        else:
            qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000,
                             reliability=ReliabilityPolicy.RELIABLE)

        def on_msg(m, topic=topic):
            got[topic].append(plain(m))
            last_rx[0] = time.monotonic()

        def on_matched(info, topic=topic):
            matched[topic] = info.current_count

        subs.append(node.create_subscription(
            msg_type, topic, on_msg, qos,
            event_callbacks=SubscriptionEventCallbacks(matched=on_matched)))
    # What the generated type support announces for each type: publishers on topics of our own.
    own = {t: node.create_publisher(getattr(eots_msgs.msg, t), f"/probe_types/{args.name}/{t}",
                                    1) for t in TYPES}
    publishers = {t: set() for t in TOPICS}  # (node, type, hash) of every publisher seen

    def look_at_graph():
        for topic in TOPICS:
            for i in node.get_publishers_info_by_topic(topic):
                publishers[topic].add((i.node_name, i.topic_type, str(i.topic_type_hash)))

    ready = stop = False
    deadline = time.monotonic() + 600
    next_look = 0.0
    while not stop and time.monotonic() < deadline:
        executor.spin_once(timeout_sec=0.005)
        if time.monotonic() >= next_look:
            look_at_graph()
            next_look = time.monotonic() + 0.25
        if not ready and matched["/los/statistics"] and matched["/los/psd"]:
            print("READY", flush=True)
            ready = True
        if select.select([sys.stdin], [], [], 0)[0]:
            line = sys.stdin.readline()
            stop = line == "" or line.strip() == "STOP"
    # Drain: until nothing has arrived for 0.5 s (at most 20 s).
    drain_end = time.monotonic() + 20
    while time.monotonic() < drain_end and time.monotonic() - last_rx[0] < 0.5:
        executor.spin_once(timeout_sec=0.01)

    generated = {}
    for t, pub in own.items():
        infos = node.get_publishers_info_by_topic(pub.topic_name)
        generated[f"eots_msgs/msg/{t}"] = [str(i.topic_type_hash) for i in infos]
    layout = {t: getattr(eots_msgs.msg, t).get_fields_and_field_types() for t in TYPES}
    out = {"messages": got, "publishers": {
               t: [{"node": n, "type": ty, "hash": h} for n, ty, h in sorted(s)]
               for t, s in publishers.items()},
           "generated_hashes": generated, "layout": layout,
           "module": eots_msgs.msg.__file__, "timed_out": not stop}
    pathlib.Path(args.out).write_text(json.dumps(out))
    executor.shutdown(timeout_sec=2.0)
    node.destroy_node()
    rclpy.try_shutdown(context=ctx)
    return 0


def build_mutant_types(venv):
    """Builds the mutant package (MUTATIONS applied to a copy of msgs/) with the script into
    `venv`, cached under target/eots-msgs-py/mutant; returns the install base, or the error."""
    src = ROOT / "target" / "eots-msgs-py" / "mutant" / "src"
    (src / "msg").mkdir(parents=True, exist_ok=True)
    for name in ("package.xml", "CMakeLists.txt"):
        _write_if_changed(src / name, (ROOT / "msgs" / name).read_text())
    for msg in sorted((ROOT / "msgs" / "msg").glob("*.msg")):
        text = msg.read_text()
        if msg.name in MUTATIONS:
            text = _swap_fields(text, *MUTATIONS[msg.name])
        _write_if_changed(src / "msg" / msg.name, text)
    try:
        r = subprocess.run([sys.executable, SCRIPT, "--venv", venv, "--install-base",
                            MUTANT_INSTALL, "--package-dir", src],
                           capture_output=True, text=True, timeout=900)
    except subprocess.TimeoutExpired:
        return "building the mutant types took more than 900 s"
    if r.returncode != 0:
        return f"building the mutant types failed ({r.returncode}):\n{r.stderr[-4000:]}"
    return MUTANT_INSTALL


def _write_if_changed(path, text):
    if not path.is_file() or path.read_text() != text:
        path.write_text(text)


def _swap_fields(text, a, b):
    """Swap the declaration lines of fields a and b of a .msg text."""
    lines = text.splitlines(keepends=True)
    idx = {}
    for i, line in enumerate(lines):
        parts = line.split("#", 1)[0].split()
        if len(parts) >= 2 and parts[1] in (a, b):
            idx[parts[1]] = i
    assert set(idx) == {a, b}, f"fields {a}, {b} not both declared in:\n{text}"
    lines[idx[a]], lines[idx[b]] = lines[idx[b]], lines[idx[a]]
    return "".join(lines)


if __name__ == "__main__":
    if sys.argv[1:] == ["--build-mutant"]:
        # tests/run, beside the cargo build: the fixture then finds it cached.
        built = build_mutant_types(sys.prefix)
        print(built)
        sys.exit(0 if isinstance(built, pathlib.Path) else 1)
    sys.exit(_probe_main(sys.argv[1:]))


# ---------------------------------------------------------------- the tests

import numpy as np  # noqa: E402  (the probe above must run without them)
import pytest  # noqa: E402
from scipy import signal  # noqa: E402

from nodes_helpers import Nodes, next_domain_id, require_isolated_netns  # noqa: E402

_DIE_WITH_US = ("setpriv", "--pdeathsig", "TERM", "--") if shutil.which("setpriv") else ()


def _unavailable(why):
    """Types not built: fail loudly, or skip loudly when EOTS_SKIP_CUSTOM_MSGS=1 says so."""
    if os.environ.get("EOTS_SKIP_CUSTOM_MSGS") == "1":
        sys.stderr.write(f"\n!!!! SKIPPED: eots_msgs Python types: {why} !!!!\n")
        pytest.skip(f"eots_msgs Python types unavailable: {why}")
    pytest.fail(f"eots_msgs Python types unavailable: {why}. Build them with "
                f"`msgs/build-python-types --venv {sys.prefix}` (tests/run does, with PyPI "
                "reachable), or set EOTS_SKIP_CUSTOM_MSGS=1 to skip these tests")


def _check_install(install):
    """Problems with an install base of the script, or None."""
    env_file = install / "python-env.sh"
    if not env_file.is_file():
        return f"{env_file} not found (msgs/build-python-types did not run, or failed)"
    share = install / "eots_msgs" / "share" / "eots_msgs" / "msg"
    missing = [t for t in TYPES if not (share / f"{t}.json").is_file()]
    if missing:
        return f"{share} lacks the type descriptions of {missing}"
    stamp = install / ".build-python-types.json"
    try:
        venv = json.loads(stamp.read_text())["venv"]
    except (OSError, ValueError, KeyError) as e:
        return f"{stamp} unreadable ({e})"
    if pathlib.Path(venv).resolve() != pathlib.Path(sys.prefix).resolve():
        return (f"{install} was built for the venv {venv}, these tests run in {sys.prefix} "
                "(the probe runs with this interpreter)")
    return None


@pytest.fixture(scope="module")
def python_types():
    why = _check_install(INSTALL)
    if why:
        _unavailable(why)
    return INSTALL


@pytest.fixture(scope="module")
def mutant_types(python_types):
    """The mutant package (MUTATIONS applied to a copy of msgs/), built by the same script into
    the same venv; cached like the real one (tests/run builds it beside the cargo build). Returns
    the install base, or the build's error."""
    return build_mutant_types(sys.prefix)


def _pins(path):
    """{name: version} of the `name[extra]==version` lines of a requirements file."""
    out = {}
    for line in path.read_text().splitlines():
        m = re.match(r"\s*([A-Za-z0-9_.-]+)(?:\[[^\]]*\])?==([^\s#;]+)", line)
        if m:
            out[m.group(1).lower().replace("_", "-")] = m.group(2)
    return out


def test_the_types_are_built_with_the_test_venvs_pins():
    """msgs/build-python-types installs into the test venv: pins that differ between its list
    and tests/python/requirements.txt would make each reinstall the other's version."""
    tests = _pins(pathlib.Path(__file__).with_name("requirements.txt"))
    script = _pins(ROOT / "msgs" / "tools" / "python-types-requirements.txt")
    assert "ros-jazzy-rclpy" in script and "ros-jazzy-rclpy" in tests
    differ = {n: (tests[n], script[n]) for n in sorted(tests.keys() & script.keys())
              if tests[n] != script[n]}
    assert not differ, f"(tests/python/requirements.txt, the script's) pins differ: {differ}"


# ---- RIHS01 hashes: colcon's build vs our Rust constants

def rust_type_hashes():
    """{type name: TYPE_HASH} of every message type in msgs/src/*.rs, read from the source: each
    `const TYPE_NAME` with the `const TYPE_HASH` that follows it in the same impl."""
    pattern = re.compile(
        r'const TYPE_NAME: &(?:\'static )?str = "([a-z0-9_]+/msg/[A-Za-z0-9]+)";'
        r'((?:(?!const TYPE_NAME).)*?)'
        r'const TYPE_HASH: &(?:\'static )?str =\s*"(RIHS01_[0-9a-f]{64})"', re.S)
    out = {}
    for rs in sorted((ROOT / "msgs" / "src").glob("*.rs")):
        text = rs.read_text()
        found = pattern.findall(text)
        n_names = len(re.findall(r'const TYPE_NAME: &(?:\'static )?str = "', text))
        assert len(found) == n_names, (
            f"{rs}: {n_names} TYPE_NAME constants but {len(found)} with a TYPE_HASH after them: "
            "the source layout changed, update rust_type_hashes()")
        for name, _, h in found:
            assert name not in out, f"{name} has two TYPE_HASH constants"
            out[name] = h
    return out


def test_rust_hash_constants_are_found():
    ours = rust_type_hashes()
    for t in TYPES:
        assert f"eots_msgs/msg/{t}" in ours, f"no TYPE_HASH for eots_msgs/msg/{t}: {sorted(ours)}"
    assert "std_msgs/msg/Header" in ours and "builtin_interfaces/msg/Time" in ours


def test_colcon_type_hashes_equal_the_rust_constants(python_types):
    ours = rust_type_hashes()
    share = python_types / "eots_msgs" / "share" / "eots_msgs" / "msg"
    msg_files = sorted(p.stem for p in (ROOT / "msgs" / "msg").glob("*.msg"))
    built = sorted(p.stem for p in share.glob("*.json"))
    assert built == msg_files, f"colcon built {built}, msgs/msg has {msg_files}"
    wrong, compared = [], 0
    for stem in built:
        generated = json.loads((share / f"{stem}.json").read_text())
        top = generated["type_hashes"][0]
        assert top["type_name"] == f"eots_msgs/msg/{stem}", top
        # The type itself and every dependency we also define (std_msgs/Header, Time).
        for entry in generated["type_hashes"]:
            name, h = entry["type_name"], entry["hash_string"]
            if name.startswith("eots_msgs/") and name not in ours:
                wrong.append(f"{name}: no Rust constant (colcon: {h})")
            elif name in ours:
                compared += 1
                if ours[name] != h:
                    wrong.append(f"{name}: colcon {h}, msgs/src {ours[name]}")
    assert not wrong, ("RIHS01 hashes of the colcon build differ from ours (recompute with "
                       "msgs/tools/type_hashes.py):\n  " + "\n  ".join(wrong))
    print(f"\n{compared} RIHS01 hashes of {len(built)} generated type descriptions equal ours")


# ---- the suite seen through the generated types

class Probe:
    """The subscriber process, started from a shell that sources `install`'s python-env.sh."""

    def __init__(self, label, install, domain_id, log_dir):
        self.label = label
        self.out = log_dir / f"probe-{label}.json"
        self.stderr_path = log_dir / f"probe-{label}.stderr"
        env = dict(os.environ, ROS_DOMAIN_ID=str(domain_id))
        env.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
        env.pop("ROS_LOCALHOST_ONLY", None)
        self.argv = [*_DIE_WITH_US, "bash", "-c", '. "$1" && shift && exec "$@"', "probe",
                     str(install / "python-env.sh"), sys.executable, __file__, "--probe",
                     "--domain", str(domain_id), "--out", str(self.out), "--name", label]
        with open(self.stderr_path, "wb") as err:
            self.proc = subprocess.Popen(self.argv, stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                         stderr=err, env=env, start_new_session=True)

    def report(self):
        rc = self.proc.poll()
        text = self.stderr_path.read_text(errors="replace").strip()[-3000:]
        return (f"---- probe {self.label} ({'running' if rc is None else f'exit code {rc}'}): "
                f"{' '.join(self.argv)}\nstderr:\n{text or '(empty)'}")

    def wait_ready(self, timeout, nodes):
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            nodes.assert_running("while the probe waited for the analyzer")
            if self.proc.poll() is not None:
                raise AssertionError(f"probe {self.label} exited before READY\n{self.report()}")
            if select.select([self.proc.stdout], [], [], 0.1)[0]:
                line = self.proc.stdout.readline().decode(errors="replace").strip()
                if line == "READY":
                    return
        raise AssertionError(f"probe {self.label}: the analyzer's los/statistics and los/psd "
                             f"publishers not matched within {timeout} s\n{self.report()}")

    def finish(self, timeout=60):
        try:
            self.proc.stdin.write(b"STOP\n")
            self.proc.stdin.close()
        except BrokenPipeError:
            pass
        try:
            rc = self.proc.wait(timeout)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait(5)
            raise AssertionError(f"probe {self.label} did not finish in {timeout} s\n"
                                 f"{self.report()}")
        if rc != 0 or not self.out.is_file():
            raise AssertionError(f"probe {self.label} failed\n{self.report()}")
        return json.loads(self.out.read_text())

    def kill(self):
        if self.proc.poll() is None:
            self.proc.kill()
            self.proc.wait(5)


def _simulated_los(log_dir, eots_bin):
    """`eots simulate` of the run the suite makes in lockstep: {"t_ns", "pan", "tilt"}."""
    csv = log_dir / "simulate.csv"
    r = subprocess.run([str(eots_bin), "simulate", "--duration", str(DURATION_S),
                        "--out", str(csv)], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, f"eots simulate failed ({r.returncode}):\n{r.stderr}"
    data = np.genfromtxt(csv, delimiter=",", names=True)
    return {"t_ns": np.round(data["t_s"] * 1e9).astype(np.int64),
            "pan": data["pan_los_rad"], "tilt": data["tilt_los_rad"]}


@pytest.fixture(scope="module")
def suite_run(tmp_path_factory, python_types, mutant_types, eots_bin):
    """One lockstep run of the suite (analyzer on the true LOS, controller, source, plant),
    received by a probe with the generated types and one with the mutant types."""
    require_isolated_netns()
    log_dir = tmp_path_factory.mktemp("custom_msgs")
    sim = _simulated_los(log_dir, eots_bin)
    domain = next_domain_id()
    installs = {"real": python_types}
    if isinstance(mutant_types, pathlib.Path):
        installs["mutant"] = mutant_types
    probes = {}
    t0 = time.monotonic()
    with Nodes(log_dir, domain) as nodes:
        try:
            analyzer = nodes.start("los_analyzer", "-p", f"duration_s:={DURATION_S}",
                                   "-p", "use_sim_time:=true",
                                   "-p", f"summary_path:={log_dir / 'summary.json'}")
            controller = nodes.start("stabilization_controller", "-p", "use_sim_time:=true")
            source = nodes.start("disturbance_source", "-p", "use_sim_time:=true")
            for label, install in installs.items():
                probes[label] = Probe(label, install, domain, log_dir)
            for p in probes.values():
                p.wait_ready(60.0, nodes)
            # The probes matched the analyzer's writers; give the writers as long to match them
            # (the statistics are volatile: a frame published before that is not delivered).
            time.sleep(1.0)
            nodes.assert_running("before the plant started")
            plant = nodes.start("gimbal_plant", "-p", "lockstep:=true",
                                "-p", f"duration_s:={DURATION_S}")
            rc = plant.wait(180)
            assert rc == 0, f"lockstep plant: exit code {rc} (None: still running after 180 s)"
            rc = analyzer.wait(60)
            assert rc == 0, f"analyzer: exit code {rc} (None: no exit 60 s after the plant)"
            for p in (controller, source):
                rc = p.stop()
                assert rc == 0, f"{p.label} exited with {rc} on SIGINT"
            dumps = {label: p.finish() for label, p in probes.items()}
        except AssertionError as e:
            raise AssertionError("\n".join([str(e), *(p.report() for p in probes.values())]))
        finally:
            for p in probes.values():
                p.kill()
    print(f"\nlockstep run of {DURATION_S} s received through the generated types in "
          f"{time.monotonic() - t0:.1f} s: " + ", ".join(
              f"{t} {len(dumps['real']['messages'][t])}" for t in TOPICS))
    return {"sim": sim, "dumps": dumps, "mutant_error": None if "mutant" in dumps
            else mutant_types, "log_dir": log_dir}


def _los_stream(dump):
    """The received LOS error as arrays, checked only for shape (check_los_error checks more)."""
    msgs = dump["messages"]["/gimbal/los_error"]
    assert msgs, "no gimbal/los_error message arrived"
    t = np.array([m["header"]["stamp"]["sec"] * 1_000_000_000 + m["header"]["stamp"]["nanosec"]
                  for m in msgs], dtype=np.int64)
    return {"t_ns": t, "pan": np.array([m["pan_rad"] for m in msgs], dtype=float),
            "tilt": np.array([m["tilt_rad"] for m in msgs], dtype=float)}


def check_los_error(dump, sim):
    """gimbal/los_error: every period once, 1 ms apart, finite, in rad, and equal to the LOS of
    `eots simulate` (the lockstep run is that simulation, bit for bit)."""
    los = _los_stream(dump)
    n = len(los["t_ns"])
    assert n == len(sim["t_ns"]), (
        f"{n} LOS error messages, the {DURATION_S} s run has {len(sim['t_ns'])} periods "
        "(a transient local reader must get every one)")
    steps = np.diff(los["t_ns"])
    assert np.all(steps == 1_000_000), (
        f"stamps not 1 ms apart: steps from {steps.min()} to {steps.max()} ns")
    for axis in ("pan", "tilt"):
        v = los[axis]
        assert np.all(np.isfinite(v)), f"{axis}_rad: non-finite values"
        assert np.max(np.abs(v)) < 0.01, (
            f"{axis}_rad up to {np.max(np.abs(v)):.4g}: not a LOS error in rad (µrad?)")
        assert np.max(np.abs(v)) > 1e-6, f"{axis}_rad all (nearly) zero"
        ref = sim[axis]
        bad = ~np.isclose(v, ref, rtol=1e-12, atol=1e-18)
        assert not bad.any(), (
            f"{axis}_rad differs from `eots simulate` in {bad.sum()} of {n} samples, first at "
            f"sample {np.argmax(bad)}: {v[bad][0]!r} vs {ref[bad][0]!r}")
    return los


def _window_at(los, axis, stamp_ns):
    """The analyzer's window for a frame stamped stamp_ns: the WINDOW samples up to it."""
    j = np.searchsorted(los["t_ns"], stamp_ns)
    assert j < len(los["t_ns"]) and los["t_ns"][j] == stamp_ns, (
        f"frame stamped {stamp_ns} ns, which is no LOS sample's stamp")
    return los[axis][max(0, j + 1 - WINDOW):j + 1], los[axis][:j + 1]


def _frames(dump, topic, min_per_axis):
    msgs = dump["messages"][topic]
    axes = sorted({m["axis"] for m in msgs})
    assert axes == ["pan", "tilt"], f"{topic}: axis values {axes}, expected pan and tilt"
    out = {}
    for axis in axes:
        frames = [m for m in msgs if m["axis"] == axis]
        assert len(frames) >= min_per_axis, (
            f"{topic}: {len(frames)} {axis} frames, expected at least {min_per_axis} "
            f"({DURATION_S} s at 2 per s)")
        stamps = [m["header"]["stamp"]["sec"] * 1_000_000_000 + m["header"]["stamp"]["nanosec"]
                  for m in frames]
        assert stamps == sorted(set(stamps)), f"{topic} {axis}: stamps not increasing"
        d = np.diff(stamps)
        assert np.all(d % PUBLISH_PERIOD_NS == 0) and np.all(d > 0), (
            f"{topic} {axis}: frames {sorted(set(d.tolist()))} ns apart, expected multiples of "
            f"{PUBLISH_PERIOD_NS} (publish_rate_hz 2 in data time)")
        out[axis] = list(zip(stamps, frames))
    return out


def check_statistics(dump, los):
    """los/statistics: per axis every 0.5 s of data, the window's figures in rad as the .msg
    documents them, equal to a recomputation from the LOS error stream."""
    n_checked = 0
    for axis, frames in _frames(dump, "/los/statistics", 8).items():
        for stamp, m in frames:
            w, since_start = _window_at(los, axis, stamp)
            mean = w.mean()
            expected = {
                "window_s": len(w) / RATE_HZ,
                "los_rms_rad": math.sqrt(np.mean((w - mean) ** 2)),
                "los_peak_rad": float(np.max(np.abs(w - mean))),
                "los_mean_rad": mean,
                "los_rms_since_start_rad": float(np.std(since_start)),
            }
            for field in expected:
                assert isinstance(m[field], float) and math.isfinite(m[field]), (
                    f"{axis} at {stamp} ns: {field} = {m[field]!r}")
            assert m["sample_count"] == len(w), (
                f"{axis} at {stamp} ns: sample_count {m['sample_count']}, window has {len(w)}")
            assert m["gap_count"] == 0 and m["rejected_count"] == 0, (
                f"{axis} at {stamp} ns: gap_count {m['gap_count']}, rejected_count "
                f"{m['rejected_count']} in a clean lockstep run")
            assert 0.0 <= m["los_rms_rad"] <= m["los_peak_rad"] < 0.01, (
                f"{axis} at {stamp} ns: rms {m['los_rms_rad']}, peak {m['los_peak_rad']}: not "
                "0 <= rms <= peak < 0.01 rad")
            for field, want in expected.items():
                got = m[field]
                assert math.isclose(got, want, rel_tol=1e-7, abs_tol=1e-15), (
                    f"{axis} at {stamp} ns: {field} = {got!r}, recomputed from the LOS error "
                    f"stream {want!r}")
            n_checked += 1
    return n_checked


def check_psd(dump, los):
    """los/psd: per axis every 0.5 s of data once the window holds 8 samples, the one-sided
    Welch PSD (Hann, half overlap, constant detrend) of the window in rad^2/Hz on the bin grid
    the .msg documents, equal to scipy.signal.welch of the same samples."""
    n_checked = 0
    for axis, frames in _frames(dump, "/los/psd", 6).items():
        for stamp, m in frames:
            w, _ = _window_at(los, axis, stamp)
            seg = m["segment_length"]
            assert seg == min(PSD_SEGMENT, len(w)), (
                f"{axis} at {stamp} ns: segment_length {seg}, window {len(w)} samples")
            bins = seg // 2 + 1
            f, p = np.array(m["frequency_hz"], float), np.array(m["psd_rad2_per_hz"], float)
            assert len(f) == bins and len(p) == bins, (
                f"{axis} at {stamp} ns: {len(f)} frequencies and {len(p)} densities, "
                f"segment_length / 2 + 1 = {bins}")
            assert m["sample_rate_hz"] == RATE_HZ, f"sample_rate_hz {m['sample_rate_hz']}"
            df = m["frequency_resolution_hz"]
            assert math.isclose(df, RATE_HZ / seg, rel_tol=1e-12), (
                f"frequency_resolution_hz {df}, sample_rate_hz / segment_length = {RATE_HZ / seg}")
            assert np.allclose(f, np.arange(bins) * df, rtol=1e-12, atol=1e-12), (
                f"{axis} at {stamp} ns: frequency_hz is not k * frequency_resolution_hz: "
                f"{f[:4]} ... {f[-2:]}")
            assert np.all(np.isfinite(p)) and np.all(p >= 0), (
                f"{axis} at {stamp} ns: densities not finite and non-negative")
            step = seg - seg // 2
            assert m["segments_averaged"] == (len(w) - seg) // step + 1, (
                f"{axis} at {stamp} ns: segments_averaged {m['segments_averaged']} for "
                f"{len(w)} samples in segments of {seg}, overlap {seg // 2}")
            _, ref = signal.welch(w, fs=RATE_HZ, window="hann", nperseg=seg,
                                  noverlap=seg // 2, detrend="constant", scaling="density")
            assert np.allclose(p, ref, rtol=1e-6, atol=1e-9 * ref.max()), (
                f"{axis} at {stamp} ns: psd_rad2_per_hz differs from scipy's Welch PSD of the "
                f"window: largest ratio {np.max(p / np.maximum(ref, 1e-300)):.4g}, "
                f"smallest {np.min(p / np.maximum(ref, 1e-300)):.4g}")
            n_checked += 1
    return n_checked


@pytest.mark.slow
def test_los_error_through_the_generated_type(suite_run):
    check_los_error(suite_run["dumps"]["real"], suite_run["sim"])


@pytest.mark.slow
def test_los_statistics_through_the_generated_type(suite_run):
    los = check_los_error(suite_run["dumps"]["real"], suite_run["sim"])
    n = check_statistics(suite_run["dumps"]["real"], los)
    print(f"\n{n} LosStatistics frames equal the recomputation from the LOS error")


@pytest.mark.slow
def test_los_psd_through_the_generated_type(suite_run):
    los = check_los_error(suite_run["dumps"]["real"], suite_run["sim"])
    n = check_psd(suite_run["dumps"]["real"], los)
    print(f"\n{n} PsdFrame frames equal scipy's Welch PSD of their window")


@pytest.mark.slow
def test_the_suite_publishes_the_generated_types(suite_run):
    """The graph agrees: our nodes publish each topic under the generated type's name, and the
    generated type support announces our hashes. Our nodes' own announced hash, once they
    announce one (issue 11, item 4), must be the same."""
    ours = rust_type_hashes()
    dump = suite_run["dumps"]["real"]
    for name, hashes in dump["generated_hashes"].items():
        assert hashes == [ours[name]], (
            f"the generated type support of {name} announces {hashes}, msgs/src has {ours[name]}")
    notes = []
    for topic, type_name in TOPICS.items():
        pubs = dump["publishers"][topic]  # every publisher the probe saw during the run
        assert pubs, f"the probe saw no publisher of {topic}"
        for p in pubs:
            assert p["type"] == f"eots_msgs/msg/{type_name}", f"{topic}: {p}"
            if "INVALID" in p["hash"] or not p["hash"].startswith("RIHS01_"):
                notes.append(f"{topic} ({p['node']}): {p['hash']}")
            else:
                assert p["hash"] == ours[f"eots_msgs/msg/{type_name}"], f"{topic}: {p}"
    if notes:
        print("\nnote: publishers announcing no type hash: " + "; ".join(notes))


@pytest.mark.slow
def test_incompatible_python_types_are_noticed(suite_run):
    """The negative control: types of the same names and wire size with fields swapped. Each
    topic's check must fail on what that subscriber received, or it would not notice a
    publisher whose type does not match the generated one."""
    if suite_run["mutant_error"]:
        pytest.fail(suite_run["mutant_error"])
    dumps, sim = suite_run["dumps"], suite_run["sim"]
    mutant = dumps["mutant"]
    def field_order(dump):
        return {t: list(fields) for t, fields in dump["layout"].items()}

    assert field_order(mutant) != field_order(dumps["real"]), "the mutant types are not mutated"
    ours = rust_type_hashes()
    for name, hashes in mutant["generated_hashes"].items():
        assert hashes != [ours[name]], f"mutant {name} has our hash {hashes}"
    good_los = check_los_error(dumps["real"], sim)
    checks = {
        "/gimbal/los_error": lambda: check_los_error(mutant, sim),
        "/los/statistics": lambda: check_statistics(mutant, good_los),
        "/los/psd": lambda: check_psd(mutant, good_los),
    }
    for topic, check in checks.items():
        assert mutant["messages"][topic], f"the mutant subscriber received no {topic}"
        try:
            check()
        except AssertionError as e:
            print(f"\n{topic} with mutant types: caught: {str(e).splitlines()[0]}")
        else:
            raise AssertionError(f"{topic}: the check passed on messages read with types whose "
                                 f"fields are swapped ({MUTATIONS}): it cannot tell a wrong type")
