"""Helpers the benchmark scripts share: run the offline runner, evaluate its trajectory, summarise seeds.

No ROS; the tools must be on PATH (source the workspace's devel/setup.bash)."""
import json
import os
import shutil
import statistics
import subprocess
import sys
from typing import Dict, List, Sequence, Tuple

SEQUENCES = ["tum_fr1_rpy_a", "7scenes_redkitchen_a"]


def tool(name: str) -> str:
    """Absolute path of a workspace tool; exits with a hint when it is not on PATH."""
    path = shutil.which(name)
    if not path:
        sys.exit(f"{name} not on PATH: source .ws/devel/setup.bash first")
    return path


def run_vo(dataset: str, out: str, config_args: Sequence[str], seed: int, preload: bool = True,
           extra_args: Sequence[str] = ()) -> Dict:
    """Runs kinect_vo_offline and returns its summary.json. config_args: e.g. ['--preset', 'thesis']."""
    cmd = [tool("kinect_vo_offline"), "--dataset", dataset, "--out", out, *config_args, "--seed", str(seed),
           "--quiet", *extra_args]
    if preload:
        cmd.append("--preload")
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)
    with open(os.path.join(out, "summary.json")) as f:
        return json.load(f)


def evaluate(groundtruth: str, out: str) -> Tuple[float, float, float]:
    """ATE RMSE [m], RPE per second translation [m/s] and rotation [deg/s] of out/trajectory.txt."""
    ev = os.path.join(out, "evaluation")
    subprocess.run(["/usr/bin/python3", tool("kinect_vo_evaluate"), groundtruth, os.path.join(out, "trajectory.txt"),
                    "--out", ev, "--no-plots"], check=True, stdout=subprocess.DEVNULL)
    with open(os.path.join(ev, "metrics.json")) as f:
        m = json.load(f)
    return (m["ate_rmse_m"], m["rpe_per_second_translation_rmse_m_per_s"], m["rpe_per_second_rotation_rmse_deg_per_s"])


def mean_and_spread(values: List[float]) -> Tuple[float, float]:
    """Mean and spread (max - min) of seed results."""
    return statistics.mean(values), (max(values) - min(values)) if len(values) > 1 else 0.0


def write_config(path: str, base: str, overrides: Dict[str, Dict]) -> str:
    """Writes a kinect_vo YAML config that starts from a named configuration; returns the path."""
    lines = [f"base: {base}", f"name: {os.path.splitext(os.path.basename(path))[0]}"]
    for section, values in overrides.items():
        inner = ", ".join(f"{k}: {v}" for k, v in values.items())
        lines.append(f"{section}: {{{inner}}}")
    with open(path, "w") as f:
        f.write("\n".join(lines) + "\n")
    return path


def run_runner(dataset: str, out: str, args: Sequence[str]) -> Dict:
    """Runs kinect_vo_offline with exactly `args` (plus --dataset, --out, --quiet); returns its summary.json."""
    subprocess.run([tool("kinect_vo_offline"), "--dataset", dataset, "--out", out, "--quiet", *args], check=True,
                   stdout=subprocess.DEVNULL)
    with open(os.path.join(out, "summary.json")) as f:
        return json.load(f)


def read_csv(path: str) -> List[Dict[str, str]]:
    """Rows of a CSV file with a header line, as dicts of strings."""
    import csv
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def percentile(values: Sequence[float], p: float) -> float:
    """Linear-interpolated percentile (as the runner's summary computes it); 0 for no values."""
    if not values:
        return 0.0
    v = sorted(values)
    pos = p / 100.0 * (len(v) - 1)
    lo = int(pos)
    hi = min(lo + 1, len(v) - 1)
    return v[lo] + (v[hi] - v[lo]) * (pos - lo)


def load_average() -> str:
    """The 1/5/15-minute load averages, for the record beside timing figures."""
    with open("/proc/loadavg") as f:
        return " ".join(f.read().split()[:3])
