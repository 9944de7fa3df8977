#!/usr/bin/env python3
"""The disturbance-rejection comparison of docs/remedies.md (issue 14, item 5): the paper gimbal
(launch_configs/paper.yaml) with each remedy alone and the best combination, with a MEMS, a
fibre-optic class and an ideal gyro, 10 seeds each, from `eots simulate --json`.

    docs/remedies.py                      # prints the tables (markdown)
    docs/remedies.py --out docs/remedies.md
    EOTS_BIN=target/release/eots docs/remedies.py --seeds 3 --duration 20

Each row is a config made from paper.yaml by text edits (printed with --show-configs); each run
is `eots simulate --config C --seed S --duration D --json` (the seed sets the disturbance phases
and the gyro noise), with `--no-pointing-loop` in the rate-loop block. Figures are the mean over
the seeds, with the worst seed in brackets where it matters (the jitter).
"""
import argparse
import concurrent.futures
import json
import os
import pathlib
import statistics
import subprocess
import sys
import tempfile

ROOT = pathlib.Path(__file__).resolve().parents[1]
EOTS = os.environ.get("EOTS_BIN", str(ROOT / "target" / "debug" / "eots"))
PAPER = (ROOT / "launch_configs" / "paper.yaml").read_text().replace(
    "profile: profiles/paper.yaml",
    f"profile: {ROOT / 'launch_configs' / 'profiles' / 'paper.yaml'}")

GYROS = {
    # name: (noise density rad/s/sqrt(Hz), bandwidth Hz)
    "MEMS (paper.yaml)": (1.4e-4, 400.0),
    "FOG class": (3.0e-6, 1000.0),
    "ideal": (0.0, None),
}
TRUE_COULOMB_NM, TRUE_VISCOUS = 0.00144, 0.0017   # paper.yaml, both axes
TRUE_INERTIA = {"pan": 0.001670, "tilt": 0.000622}  # paper.yaml (Table 4), kg m^2
ENCODER_RAD = 6.283185307179586 / 2**20           # a 20-bit encoder


def with_gyro(text, noise, bandwidth):
    text = text.replace("noise_density_rad_s_sqrt_hz: 1.4e-4", f"noise_density_rad_s_sqrt_hz: {noise}")
    if bandwidth is None:
        return text.replace("bandwidth_hz: 400.0", "bandwidth_hz: null")
    return text.replace("bandwidth_hz: 400.0", f"bandwidth_hz: {bandwidth}")


def friction_ff(text, scale):
    block = (f"  remedies:\n    friction_compensation:\n      coulomb_nm: {scale * TRUE_COULOMB_NM}\n"
             f"      viscous_nm_s_per_rad: {scale * TRUE_VISCOUS}\n      smoothing_rad_s: 0.002\n"
             f"      encoder_resolution_rad: {ENCODER_RAD}\n")
    text = text.replace("tilt:\n  base_axis: pitch", block + "tilt:\n  base_axis: pitch")
    return text.rstrip("\n") + "\n" + block


def base_rate_ff(text, scale):
    """Friction feedforward on the gyros' relative rate (payload gyro less the drone's IMU)."""
    block = (f"  remedies:\n    base_rate_feedforward:\n      coulomb_nm: {scale * TRUE_COULOMB_NM}\n"
             f"      viscous_nm_s_per_rad: {scale * TRUE_VISCOUS}\n      smoothing_rad_s: 0.002\n")
    text = text.replace("tilt:\n  base_axis: pitch", block + "tilt:\n  base_axis: pitch")
    return text.rstrip("\n") + "\n" + block


def observer(text, q_hz, scale):
    """A disturbance observer on the gyro, its nominal plant `scale` x the true one."""
    def block(inertia):
        return (f"  remedies:\n    disturbance_observer:\n      inertia_kg_m2: {scale * inertia}\n"
                f"      viscous_nm_s_per_rad: {scale * TRUE_VISCOUS}\n      q_hz: {q_hz}\n"
                f"      delay_samples: 1\n")
    text = text.replace("tilt:\n  base_axis: pitch", block(TRUE_INERTIA["pan"]) + "tilt:\n  base_axis: pitch")
    return text.rstrip("\n") + "\n" + block(TRUE_INERTIA["tilt"])


def isolator(text, hz=5.0, damping=0.5):
    return text.replace("pan:\n  base_axis: yaw",
                        f"isolator:\n  natural_hz: {hz}\n  damping: {damping}\npan:\n  base_axis: yaw")


def loop_rate(text, rate_hz, kp_scale):
    """The loop at rate_hz (plant 10x), the proportional gains scaled (the corners kept)."""
    return (text.replace("loop_rate_hz: 1000.0", f"loop_rate_hz: {rate_hz}")
            .replace("plant_rate_hz: 10000.0", f"plant_rate_hz: {10 * rate_hz}")
            .replace("kp_nm_s_per_rad: 0.27", f"kp_nm_s_per_rad: {0.27 * kp_scale}")
            .replace("kp_nm_s_per_rad: 0.116", f"kp_nm_s_per_rad: {0.116 * kp_scale}"))


# (label, edit, rate loops alone?)
VARIANTS = [
    ("rate loops alone (the paper's loop)", lambda t: t, True),
    ("friction feedforward, true model", lambda t: friction_ff(t, 1.0), True),
    ("friction feedforward, model -30 %", lambda t: friction_ff(t, 0.7), True),
    ("friction feedforward, model +30 %", lambda t: friction_ff(t, 1.3), True),
    ("base-rate feedforward, true model", lambda t: base_rate_ff(t, 1.0), True),
    ("base-rate feedforward, model -30 %", lambda t: base_rate_ff(t, 0.7), True),
    ("base-rate feedforward, model +30 %", lambda t: base_rate_ff(t, 1.3), True),
    ("disturbance observer, Q 20 Hz, true model", lambda t: observer(t, 20.0, 1.0), True),
    ("isolator 5 Hz, damping 0.5", isolator, True),
    ("2 kHz loop, kp x1.8", lambda t: loop_rate(t, 2000.0, 1.8), True),
    ("4 kHz loop, kp x3", lambda t: loop_rate(t, 4000.0, 3.0), True),
    ("4 kHz, kp x3 + feedforward -30 %", lambda t: friction_ff(loop_rate(t, 4000.0, 3.0), 0.7), True),
    ("4 kHz, kp x3 + feedforward, true model (paper_remedies.yaml)",
     lambda t: friction_ff(loop_rate(t, 4000.0, 3.0), 1.0), True),
    ("4 kHz, kp x3 + feedforward +30 %", lambda t: friction_ff(loop_rate(t, 4000.0, 3.0), 1.3), True),
    ("4 kHz, kp x3 + disturbance observer Q 100 Hz, model -30 %",
     lambda t: observer(loop_rate(t, 4000.0, 3.0), 100.0, 0.7), True),
    ("4 kHz, kp x3 + disturbance observer Q 100 Hz, true model",
     lambda t: observer(loop_rate(t, 4000.0, 3.0), 100.0, 1.0), True),
    ("4 kHz, kp x3 + disturbance observer Q 100 Hz, model +30 %",
     lambda t: observer(loop_rate(t, 4000.0, 3.0), 100.0, 1.3), True),
    ("4 kHz, kp x3 + base-rate feedforward +30 %",
     lambda t: base_rate_ff(loop_rate(t, 4000.0, 3.0), 1.3), True),
    ("paper.yaml as shipped (5 Hz pointing loop)", lambda t: t, False),
    ("pointing loop + 4 kHz, kp x3 + feedforward +30 %",
     lambda t: friction_ff(loop_rate(t, 4000.0, 3.0), 1.3), False),
]


def run(config_path, seed, duration_s, rate_loops_only):
    cmd = [EOTS, "simulate", "--config", str(config_path), "--seed", str(seed),
           "--duration", str(duration_s), "--json"]
    if rate_loops_only:
        cmd.append("--no-pointing-loop")
    r = subprocess.run(cmd, capture_output=True, text=True)
    if r.returncode != 0:
        sys.exit(f"{' '.join(cmd)}: {r.stderr.strip()}")
    return json.loads(r.stdout)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=10)
    ap.add_argument("--duration", type=float, default=30.0, help="simulated s per run (5 s settle)")
    ap.add_argument("--out", type=pathlib.Path)
    ap.add_argument("--show-configs", action="store_true")
    args = ap.parse_args()
    seeds = list(range(1, args.seeds + 1))
    tmp = pathlib.Path(tempfile.mkdtemp(prefix="eots-remedies-"))
    jobs = {}
    with concurrent.futures.ThreadPoolExecutor(max_workers=os.cpu_count() or 2) as pool:
        for g, (noise, bw) in GYROS.items():
            for i, (label, edit, alone) in enumerate(VARIANTS):
                text = edit(with_gyro(PAPER, noise, bw))
                path = tmp / f"{list(GYROS).index(g)}_{i}.yaml"
                path.write_text(text)
                if args.show_configs:
                    print(f"# {g}: {label}\n{text}")
                for s in seeds:
                    jobs[(g, label, s)] = pool.submit(run, path, s, args.duration, alone)
    lines = [f"Measured by `docs/remedies.py` (`eots simulate`, {args.duration:g} s after 5 s of "
             f"settling, seeds {seeds[0]}-{seeds[-1]}; mean over the seeds, the worst seed's "
             "jitter in brackets). LOS wideband: RMS about the mean, all frequencies; jitter: "
             "above 1 Hz; margins of the rate loop (the pointing loop's own beside them where it "
             "is on). The paper's Table 5: pan 46, tilt 107 µrad.", ""]
    for g in GYROS:
        lines += [f"### {g} gyro", "",
                  "| loop | pan wideband µrad | pan jitter µrad | tilt wideband µrad | "
                  "tilt jitter µrad | torque RMS pan / tilt mN·m | GM pan / tilt dB | "
                  "PM pan / tilt ° |",
                  "|---|---:|---:|---:|---:|---:|---:|---:|"]
        for label, _, _ in VARIANTS:
            runs = [jobs[(g, label, s)].result() for s in seeds]

            def mean(axis, key):
                return statistics.mean(r["axes"][axis][key] for r in runs)

            def worst(axis, key):
                return max(r["axes"][axis][key] for r in runs)

            a0 = runs[0]["axes"]
            margins = (f"{a0['pan']['gain_margin_db']:.1f} / {a0['tilt']['gain_margin_db']:.1f}",
                       f"{a0['pan']['phase_margin_deg']:.0f} / {a0['tilt']['phase_margin_deg']:.0f}")
            lines.append(
                f"| {label} | {mean('pan', 'los_rms_wideband_urad'):.1f} | "
                f"{mean('pan', 'los_jitter_urad'):.2f} ({worst('pan', 'los_jitter_urad'):.2f}) | "
                f"{mean('tilt', 'los_rms_wideband_urad'):.1f} | "
                f"{mean('tilt', 'los_jitter_urad'):.2f} ({worst('tilt', 'los_jitter_urad'):.2f}) | "
                f"{1e3 * mean('pan', 'torque_rms_nm'):.2f} / {1e3 * mean('tilt', 'torque_rms_nm'):.2f} | "
                f"{margins[0]} | {margins[1]} |")
        lines.append("")
    text = "\n".join(lines)
    if args.out:
        args.out.write_text(text + "\n")
    print(text)


if __name__ == "__main__":
    main()
