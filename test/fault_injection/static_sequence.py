#!/usr/bin/python3
"""A static RGB-D sequence from one real frame: the camera stands still, every frame is the same view with fresh
sensor noise, so any motion in the estimated trajectory is drift.

Depth noise follows the Kinect v1's model: a Gaussian whose standard deviation grows with the square of the
distance, sigma_z(z) = DEPTH_NOISE_K * z^2, with DEPTH_NOISE_K = 1.6e-3 1/m chosen so that sigma is 40 mm at 5 m,
the figure METHOD.md gives (Khoshelham and Elberink 2012 measured 1.425e-3, i.e. 36 mm at 5 m). On top of that,
2 % of the valid pixels drop out per frame (the speckle that flickers at edges), depth is quantised like the
source's PNGs, and colour gets Gaussian noise of RGB_NOISE grey levels per channel.

    static_sequence.py --source DIR --out DIR [--frames N] [--source-frame I] [--seed S]
    static_drift.py (beside this file) runs the offline runner on it and prints the drift.
"""
import argparse
import math
import os
import shutil
import subprocess
import sys

import cv2
import numpy as np

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
try:
    from kinect_vo_tools import tum
except ImportError:  # running from the source tree
    sys.path.insert(0, os.path.join(REPO, "kinect_vo", "src"))
    from kinect_vo_tools import tum

DEPTH_NOISE_K = 1.6e-3   # [1/m]: sigma_z = K * z^2 [m]
DROPOUT = 0.02           # [-] fraction of valid depth pixels lost per frame
RGB_NOISE = 3.0          # [grey levels] per channel
RATE = 30.0              # [Hz]


def noisy_depth(depth_m, rng):
    valid = depth_m > 0
    out = depth_m + rng.standard_normal(depth_m.shape).astype(np.float32) * (DEPTH_NOISE_K * depth_m ** 2)
    out[rng.random(depth_m.shape) < DROPOUT] = 0.0
    out[~valid] = 0.0
    return np.maximum(out, 0.0)


def make(source, out, frames, source_frame=0, seed=1):
    """Writes the static sequence as a TUM directory at `out`; returns `out`."""
    rows = tum.read_associations(source, strict=True)
    scale = tum.read_dataset_info(source)["depth_scale"]
    rgb = cv2.imread(os.path.join(source, rows[source_frame][1]), cv2.IMREAD_COLOR).astype(np.float32)
    depth = cv2.imread(os.path.join(source, rows[source_frame][3]), cv2.IMREAD_ANYDEPTH).astype(np.float32) / scale
    if os.path.exists(out):
        shutil.rmtree(out)
    os.makedirs(os.path.join(out, "rgb"))
    os.makedirs(os.path.join(out, "depth"))
    tum.derive_dataset_yaml(source, out)
    rng = np.random.default_rng(seed)
    with open(os.path.join(out, "associations.txt"), "w") as assoc:
        assoc.write(f"# static: frame {source_frame} of {os.path.basename(os.path.abspath(source))} re-noised\n")
        for i in range(frames):
            t = i / RATE
            colour = np.clip(rgb + rng.normal(0.0, RGB_NOISE, rgb.shape), 0, 255).astype(np.uint8)
            raw = np.clip(np.round(noisy_depth(depth, rng) * scale), 0, 65535).astype(np.uint16)
            rgb_name, depth_name = f"rgb/{i:05d}.jpg", f"depth/{i:05d}.png"
            cv2.imwrite(os.path.join(out, rgb_name), colour, [cv2.IMWRITE_JPEG_QUALITY, 95])
            cv2.imwrite(os.path.join(out, depth_name), raw, [cv2.IMWRITE_PNG_COMPRESSION, 1])
            assoc.write(f"{t:.6f} {rgb_name} {t:.6f} {depth_name}\n")
    return out


def quaternion_angle_deg(q):
    w = min(1.0, abs(q[3]) / max(1e-12, math.sqrt(sum(x * x for x in q))))
    return math.degrees(2.0 * math.acos(w))


def relative_quaternion(q0, q):
    """q0^-1 q (x y z w): the rotation from the first pose to `q`."""
    x0, y0, z0, w0 = -q0[0], -q0[1], -q0[2], q0[3]
    x, y, z, w = q
    return [w0 * x + x0 * w + y0 * z - z0 * y, w0 * y - x0 * z + y0 * w + z0 * x,
            w0 * z + x0 * y - y0 * x + z0 * w, w0 * w - x0 * x - y0 * y - z0 * z]


def drift(trajectory_path):
    """Largest distance [m] and rotation [deg] of any pose from the first one, and the end pose's. The first pose
    is the camera mount in the fixed frame (the runner's trajectory is in odom), so both are relative to it."""
    poses = [list(map(float, l.split())) for l in open(trajectory_path) if l.strip() and not l.startswith("#")]
    p0 = np.array(poses[0][1:4])
    q0 = poses[0][4:8]
    dist = [float(np.linalg.norm(np.array(p[1:4]) - p0)) for p in poses]
    angle = [quaternion_angle_deg(relative_quaternion(q0, p[4:8])) for p in poses]
    return {"frames": len(poses), "max_translation_m": max(dist), "max_rotation_deg": max(angle),
            "end_translation_m": dist[-1], "end_rotation_deg": angle[-1]}


def run(dataset, out, runner="kinect_vo_offline", seed=1, extra=()):
    subprocess.run([runner, "--dataset", dataset, "--out", out, "--quiet", "--seed", str(seed), *extra], check=True,
                   capture_output=True, text=True)
    return drift(os.path.join(out, "trajectory.txt"))


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--source", required=True)
    p.add_argument("--out", required=True)
    p.add_argument("--frames", type=int, default=3600)
    p.add_argument("--source-frame", type=int, default=0)
    p.add_argument("--seed", type=int, default=1)
    a = p.parse_args()
    make(a.source, a.out, a.frames, a.source_frame, a.seed)
    print(f"{a.frames} frames in {a.out}")


if __name__ == "__main__":
    sys.exit(main())
