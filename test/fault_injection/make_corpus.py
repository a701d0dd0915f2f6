#!/usr/bin/python3
"""Derives a corpus of bad RGB-D input from a real TUM-format sequence: one TUM directory per kind of fault
(associations.txt, rgb/, depth/, dataset.yaml) plus fault.json, which says for every output frame which source
frame it came from, whether it is corrupted, what the system may answer to it, and, for the faults that exist only
on ROS topics (encodings, camera_info with K = 0, stamps), how the message player must alter the messages.

    make_corpus.py --source bags/tum_fr1_rpy_sample --out DIR [--frames N] [--kinds a,b,...] [--list]

Unchanged frames are symbolic links to the source files; corrupted ones are written as new files (16-bit PNG
depth in the source's depth_scale, or 32-bit float TIFF in metres where the fault needs NaN/Inf).
Deterministic: the same source and arguments give the same corpus.
"""
import argparse
import json
import os
import shutil
import sys

import cv2
import numpy as np

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
try:
    from kinect_vo_tools import tum
except ImportError:  # running from the source tree
    sys.path.insert(0, os.path.join(REPO, "kinect_vo", "src"))
    from kinect_vo_tools import tum
# Real frames to derive the corpus from: the sample shipped in bags/, or the longer shared sequence beside the repo.
SAMPLE_SEQUENCE = os.path.join(REPO, "bags", "tum_fr1_rpy_sample")
SHARED_SEQUENCE = os.path.join(os.path.dirname(REPO), "shared", "data", "tum_fr1_rpy_a")


def default_source():
    """The shared sequence when it is there (200 frames), else the repo's sample (60 frames)."""
    return SHARED_SEQUENCE if os.path.isdir(SHARED_SEQUENCE) else SAMPLE_SEQUENCE


RATE = 30.0  # [Hz] the Kinect's frame rate; stamps of new frames are spaced by 1 / RATE

# What the system may say to a corrupted frame, as the corpus describes it in fault.json. "integrate": whether a
# corrupted frame may enter the map (a blurred or partly occluded frame may still be measured correctly; a frame
# without depth or colour may not). The runs are judged by fault_report.LIMITS (states, frames to recover and
# deviation per kind).
NO_DEPTH = {"states": ["LOST"], "integrate": False}
UNUSABLE = {"states": ["LOST", "REJECTED", "SKIPPED"], "integrate": False}
DEGRADED = {"states": [], "integrate": True}  # any state; if tracked, the pose must stay near the clean run's


class Source:
    def __init__(self, directory, frames):
        self.dir = os.path.abspath(directory)
        self.rows = tum.read_associations(self.dir, strict=True)[:frames]
        if len(self.rows) < 20:
            sys.exit(f"{directory}: need at least 20 frames, found {len(self.rows)}")
        self.depth_scale = tum.read_dataset_info(self.dir)["depth_scale"]
        self.t0 = float(self.rows[0][0])

    def __len__(self):
        return len(self.rows)

    def rgb_path(self, i):
        return os.path.join(self.dir, self.rows[i][1])

    def depth_path(self, i):
        return os.path.join(self.dir, self.rows[i][3])

    def rgb(self, i):
        return cv2.imread(self.rgb_path(i), cv2.IMREAD_COLOR)

    def depth_m(self, i):
        raw = cv2.imread(self.depth_path(i), cv2.IMREAD_ANYDEPTH).astype(np.float32)
        return raw / self.depth_scale

    def stamp(self, i):
        return float(self.rows[i][0]) - self.t0


class KindWriter:
    """Collects the frames of one kind and writes them as a TUM directory."""

    def __init__(self, source, out_dir, kind, description, expect, ros_only=False):
        self.src, self.dir, self.kind = source, os.path.join(out_dir, kind), kind
        if os.path.exists(self.dir):
            shutil.rmtree(self.dir)
        os.makedirs(os.path.join(self.dir, "rgb"))
        os.makedirs(os.path.join(self.dir, "depth"))
        # ros_only: the files are clean, the fault exists only in the messages the player makes of them.
        self.meta = {"kind": kind, "description": description, "expect": expect, "frames": [], "run": "ok",
                     "ros_only": ros_only}
        self.yaml_changes = {}  # dataset.yaml is the source's with these keys set (tum.derive_dataset_yaml)

    def _link(self, path, sub, name):
        rel = os.path.join(sub, name + os.path.splitext(path)[1])
        os.symlink(path, os.path.join(self.dir, rel))
        return rel

    def add(self, source_index, stamp=None, rgb=None, depth=None, depth_float=None, rgb_from=None, depth_from=None,
            bad=False, ros=None, raw_depth=None, rgb_file=None, depth_file=None):
        """One output frame from source frame `source_index`. rgb / depth (metres) / depth_float (metres, written
        as 32-bit TIFF so NaN and Inf survive) replace the source's images; rgb_from / depth_from take them from
        another source frame; raw_depth is written as it is (any dtype); *_file is a ready-made file's bytes."""
        n = len(self.meta["frames"])
        name = f"{n:05d}"
        if rgb_file is not None:
            rgb_rel = os.path.join("rgb", name + ".png")
            open(os.path.join(self.dir, rgb_rel), "wb").write(rgb_file)
        elif rgb is None:
            rgb_rel = self._link(self.src.rgb_path(source_index if rgb_from is None else rgb_from), "rgb", name)
        else:
            rgb_rel = os.path.join("rgb", name + ".png")
            cv2.imwrite(os.path.join(self.dir, rgb_rel), rgb)
        if depth_file is not None:
            depth_rel = os.path.join("depth", name + ".png")
            open(os.path.join(self.dir, depth_rel), "wb").write(depth_file)
        elif depth_float is not None:
            depth_rel = os.path.join("depth", name + ".tiff")
            cv2.imwrite(os.path.join(self.dir, depth_rel), depth_float.astype(np.float32))
        elif raw_depth is not None:
            depth_rel = os.path.join("depth", name + ".png")
            cv2.imwrite(os.path.join(self.dir, depth_rel), raw_depth)
        elif depth is None:
            depth_rel = self._link(self.src.depth_path(source_index if depth_from is None else depth_from), "depth", name)
        else:
            depth_rel = os.path.join("depth", name + ".png")
            raw = np.clip(np.round(depth * self.src.depth_scale), 0, 65535).astype(np.uint16)
            cv2.imwrite(os.path.join(self.dir, depth_rel), raw)
        t = self.src.stamp(source_index) if stamp is None else stamp
        self.meta["frames"].append({"source": int(source_index), "stamp": round(float(t), 6), "rgb": rgb_rel,
                                    "depth": depth_rel, "bad": bool(bad), "ros": ros or {}})

    @property
    def yaml(self):
        """The dataset.yaml text write() left in the kind's directory (what a player publishes as camera info)."""
        with open(os.path.join(self.dir, "dataset.yaml")) as f:
            return f.read()

    def write(self):
        with open(os.path.join(self.dir, "associations.txt"), "w") as f:
            f.write(f"# fault-injection corpus, kind {self.kind}: t_rgb rgb t_depth depth\n")
            for fr in self.meta["frames"]:
                f.write(f"{fr['stamp']:.6f} {fr['rgb']} {fr['stamp']:.6f} {fr['depth']}\n")
        tum.derive_dataset_yaml(self.src.dir, self.dir, self.yaml_changes)
        with open(os.path.join(self.dir, "fault.json"), "w") as f:
            json.dump(self.meta, f, indent=1)
        return self.dir


def event_frames(n, spacing):
    """Indices of single corrupted frames: the first after a third of a second of good tracking, then every
    `spacing` frames, each followed by at least 4 good ones."""
    return list(range(8, n - 4, spacing))


# ---- per-frame corruptions (image in, image out) -------------------------------------------------------------

def few_rows(depth, rows=4):
    out = np.zeros_like(depth)
    mid = depth.shape[0] // 2
    out[mid:mid + rows] = depth[mid:mid + rows]
    return out


def nan_inf(depth, seed):
    rng = np.random.default_rng(seed)
    out = depth.copy()
    u = rng.random(depth.shape)
    out[u < 0.25] = np.nan
    out[(u >= 0.25) & (u < 0.35)] = np.inf
    out[(u >= 0.35) & (u < 0.40)] = -np.inf
    out[out == 0] = np.nan  # 32FC1 drivers mark missing depth with NaN (REP-118)
    return out


def speckle(depth, seed):
    rng = np.random.default_rng(seed)
    out = depth + rng.normal(0.0, 0.03, depth.shape).astype(np.float32) * (depth > 0)
    out[rng.random(depth.shape) < 0.5] = 0
    return np.maximum(out, 0)


def exposure(rgb, gain, seed=None, noise=0.0):
    out = rgb.astype(np.float32) * gain
    if noise > 0:
        out += np.random.default_rng(seed).normal(0.0, noise, rgb.shape)
    return np.clip(out, 0, 255).astype(np.uint8)


def motion_blur(rgb, length=31):
    kernel = np.zeros((length, length), np.float32)
    kernel[length // 2, :] = 1.0 / length
    return cv2.filter2D(rgb, -1, kernel)


def block_texture(size, seed):
    rng = np.random.default_rng(seed)
    blocks = rng.integers(0, 256, (size // 8, size // 8, 3), dtype=np.uint8)
    return cv2.resize(blocks, (size, size), interpolation=cv2.INTER_NEAREST)


def paste_object(rgb, depth, texture, x, y, z):
    """A flat textured object at depth z [m] with its top-left corner at pixel (x, y), in front of the scene."""
    rgb, depth = rgb.copy(), depth.copy()
    h, w = texture.shape[:2]
    x0, y0 = max(0, x), max(0, y)
    x1, y1 = min(rgb.shape[1], x + w), min(rgb.shape[0], y + h)
    if x1 > x0 and y1 > y0:
        rgb[y0:y1, x0:x1] = texture[y0 - y:y1 - y, x0 - x:x1 - x]
        depth[y0:y1, x0:x1] = z
    return rgb, depth


def repetitive(rgb):
    """The central 60 % of the image covered by one 24x24 patch of the frame tiled: many corners with the same
    descriptor, like a radiator or a tiled wall (depth unchanged, so the tiles lie on the real surfaces)."""
    out = rgb.copy()
    h, w = rgb.shape[:2]
    patch = rgb[h // 2:h // 2 + 24, w // 2:w // 2 + 24]
    y0, y1, x0, x1 = int(0.2 * h), int(0.8 * h), int(0.2 * w), int(0.8 * w)
    reps = ((y1 - y0) // 24 + 1, (x1 - x0) // 24 + 1, 1)
    out[y0:y1, x0:x1] = np.tile(patch, reps)[:y1 - y0, :x1 - x0]
    return out


# ---- the kinds ---------------------------------------------------------------------------------------------------

def single_frame_kind(src, out, kind, description, expect, corrupt, spacing, ros=None):
    """The sequence with every `spacing`-th frame (from frame 8 on) replaced by corrupt(writer, i) or, for a
    ROS-only fault, altered in transit as `ros` says."""
    w = KindWriter(src, out, kind, description, expect, ros_only=corrupt is None)
    events = set(event_frames(len(src), spacing))
    for i in range(len(src)):
        if i not in events:
            w.add(i)
        elif corrupt is None:
            w.add(i, bad=True, ros=ros)
        else:
            corrupt(w, i)
    return w


def build_kinds(src, spacing):
    n = len(src)
    k = {}

    def single(kind, description, expect, corrupt=None, ros=None):
        k[kind] = lambda out: single_frame_kind(src, out, kind, description, expect, corrupt, spacing, ros)

    single("depth_all_zero", "depth image all zero (no measurement)", NO_DEPTH,
           lambda w, i: w.add(i, depth=np.zeros_like(src.depth_m(i)), bad=True))
    single("depth_few_rows", "depth valid in only 4 rows, the rest zero (the thesis's corrupted frame)", DEGRADED,
           lambda w, i: w.add(i, depth=few_rows(src.depth_m(i)), bad=True))
    single("depth_nan_inf_32f", "32FC1 depth with NaN (missing and 25 % random), +Inf (10 %) and -Inf (5 %)", DEGRADED,
           lambda w, i: w.add(i, depth_float=nan_inf(src.depth_m(i), i), bad=True))
    single("depth_all_nan_32f", "32FC1 depth entirely NaN", NO_DEPTH,
           lambda w, i: w.add(i, depth_float=np.full_like(src.depth_m(i), np.nan), bad=True))
    single("depth_out_of_range", "every depth pixel at 12 m, beyond the sensor's range", NO_DEPTH,
           lambda w, i: w.add(i, depth=np.full_like(src.depth_m(i), 12.0), bad=True))
    single("depth_speckle", "half the depth pixels dropped, 30 mm noise on the rest", DEGRADED,
           lambda w, i: w.add(i, depth=speckle(src.depth_m(i), i), bad=True))
    single("depth_half_missing", "left half of the depth image missing (an occluded projector)", DEGRADED,
           lambda w, i: w.add(i, depth=np.where(np.arange(640)[None, :] < 320, 0, src.depth_m(i)), bad=True))
    single("depth_8bit", "depth stored as 8-bit (an unknown depth encoding)", UNUSABLE,
           lambda w, i: w.add(i, raw_depth=np.full((480, 640), 40, np.uint8), bad=True))
    single("depth_truncated_file", "depth PNG cut after 2000 bytes", UNUSABLE,
           lambda w, i: w.add(i, depth_file=open(src.depth_path(i), "rb").read()[:2000], bad=True))
    single("size_mismatch", "depth 320x240 beside colour 640x480", UNUSABLE,
           lambda w, i: w.add(i, raw_depth=cv2.resize(cv2.imread(src.depth_path(i), cv2.IMREAD_ANYDEPTH), (320, 240),
                                                      interpolation=cv2.INTER_NEAREST), bad=True))
    single("rgb_saturated", "colour all white (saturated exposure)", UNUSABLE,
           lambda w, i: w.add(i, rgb=np.full((480, 640, 3), 255, np.uint8), bad=True))
    single("rgb_black", "colour all black (lens covered, darkness)", UNUSABLE,
           lambda w, i: w.add(i, rgb=np.zeros((480, 640, 3), np.uint8), bad=True))
    single("rgb_overexposed", "colour gain x3, clipped (bad exposure)", DEGRADED,
           lambda w, i: w.add(i, rgb=exposure(src.rgb(i), 3.0), bad=True))
    single("rgb_underexposed", "colour gain x0.12 plus sensor noise (dim light)", DEGRADED,
           lambda w, i: w.add(i, rgb=exposure(src.rgb(i), 0.12, i, 2.0), bad=True))
    single("motion_blur", "31-pixel horizontal motion blur", DEGRADED,
           lambda w, i: w.add(i, rgb=motion_blur(src.rgb(i)), bad=True))
    single("rgb_missing_file", "colour file missing", UNUSABLE,
           lambda w, i: w.add(i, rgb_file=b"", bad=True))
    single("rgb_depth_desync", "colour from 6 frames later than the depth beside it", DEGRADED,
           lambda w, i: w.add(i, rgb_from=min(n - 1, i + 6), bad=True))
    # ROS-only faults: the files are good, the player alters the messages.
    single("rgb_unknown_encoding", "colour message with encoding 'yuv422_weird'", UNUSABLE,
           ros={"rgb_encoding": "yuv422_weird"})
    single("depth_unknown_encoding", "depth message with encoding '8UC1'", UNUSABLE,
           ros={"depth_encoding": "8UC1"})
    single("camera_info_k_zero", "camera_info with K all zero", UNUSABLE, ros={"k_zero": True})

    def repeated(out):
        w = KindWriter(src, out, "repeated_frame", "a frame delivered twice (new stamp, same images)", DEGRADED)
        events = set(event_frames(n, spacing))
        for i in range(n):
            w.add(i)
            if i in events:
                w.add(i, stamp=src.stamp(i) + 0.5 / RATE, bad=True)
        return w
    k["repeated_frame"] = repeated

    def dropped(out):
        w = KindWriter(src, out, "dropped_frames", "5 frames missing after every event frame", DEGRADED)
        events = event_frames(n, spacing)
        skip = {j for e in events for j in range(e, e + 5)}
        for i in range(n):
            if i in skip:
                continue
            w.add(i, bad=(i - 1) in skip)  # the first frame after a hole is the one that must cope with it
        return w
    k["dropped_frames"] = dropped

    def gap(out):
        w = KindWriter(src, out, "gap_half_second", "0.5 s (15 frames) missing once", DEGRADED)
        start = max(2, min(n // 3, n - 18))  # at least 2 good frames before and 3 after the gap
        for i in range(n):
            if start <= i < start + 15:
                continue
            w.add(i, bad=(i == start + 15))
        return w
    k["gap_half_second"] = gap

    def backwards(out):
        w = KindWriter(src, out, "stamps_backwards", "a frame stamped 0.2 s before its predecessor", DEGRADED)
        events = set(event_frames(n, spacing))
        for i in range(n):
            if i in events:
                w.add(i, stamp=src.stamp(i - 1) - 0.2, bad=True)
            else:
                w.add(i)
        return w
    k["stamps_backwards"] = backwards

    def moving_object(kind, description, texture, limitation=""):
        def build(out):
            # 15 px per frame: a person walking at about 1.3 m/s, 1.5 m in front of the camera.
            w = KindWriter(src, out, kind, description, dict(DEGRADED, limitation=limitation) if limitation
                           else DEGRADED)
            start = 8 if n >= 40 else 4
            duration = min(20, n - start - 3)
            for i in range(n):
                if start <= i < start + duration:
                    rgb, depth = paste_object(src.rgb(i), src.depth_m(i), texture, 120 + (i - start) * 15, 120, 0.9)
                    w.add(i, rgb=rgb, depth=depth, bad=True)
                else:
                    w.add(i)
            return w
        k[kind] = build
    # A piece of the real scene (the last frame's centre) as the object's surface: as much texture as the rest.
    last = src.rgb(n - 1)
    moving_object("moving_object", "a 200x200 px object with the scene's own texture at 0.9 m crossing the view "
                  "at 15 px/frame for up to 20 frames", last[140:340, 220:420].copy())
    # Random grey blocks: far more corners than the scene, so the object takes most of the feature budget.
    # A known limitation, measured but not a pass criterion: ORB keeps the strongest corners, the object's, and
    # the estimator follows the object (the fix is a spatially balanced feature selection in the front-end).
    moving_object("moving_object_high_contrast", "the same with a high-contrast block texture", block_texture(200, 3),
                  limitation="the object takes most of the 500 features and the pose follows it")

    def repetitive_pattern(out):
        w = KindWriter(src, out, "repetitive_pattern", "the central 60 % of 10 frames tiled with one 24 px patch",
                       DEGRADED)
        start = min(8, n - 15)
        for i in range(n):
            if start <= i < start + 10:
                w.add(i, rgb=repetitive(src.rgb(i)), bad=True)
            else:
                w.add(i)
        return w
    k["repetitive_pattern"] = repetitive_pattern

    def frozen_depth(out):
        w = KindWriter(src, out, "frozen_depth", "depth stuck on one frame for 5 frames while colour moves on",
                       DEGRADED)
        start = min(10, n - 10)
        for i in range(n):
            w.add(i, depth_from=start if start < i < start + 6 else None, bad=start < i < start + 6)
        return w
    k["frozen_depth"] = frozen_depth

    def long_loss(out):
        w = KindWriter(src, out, "long_loss_1s", "1 s (30 frames) without depth in the middle", NO_DEPTH)
        start = n // 2
        zero = np.zeros((480, 640), np.float32)
        for i in range(start):
            w.add(i)
        for j in range(30):  # the camera keeps its view; time runs on
            w.add(start, stamp=src.stamp(start) + j / RATE, depth=zero, bad=True)
        dt = 30 / RATE
        for i in range(start, n):
            w.add(i, stamp=src.stamp(i) + dt)
        return w
    k["long_loss_1s"] = long_loss

    def looping(out):
        w = KindWriter(src, out, "bag_loop", "the sequence played twice; on ROS the stamps restart (a looping bag)",
                       DEGRADED)
        period = src.stamp(n - 1) + 1.0 / RATE
        for i in range(n):
            w.add(i)
        for i in range(n):
            # Offline time runs forward (a revisit); the player restarts the stamps like `rosbag play -l`.
            w.add(i, stamp=src.stamp(i) + period, bad=(i == 0), ros={"stamp": src.stamp(i)})
        return w
    k["bag_loop"] = looping

    def k_zero_dataset(out):
        w = KindWriter(src, out, "intrinsics_zero", "dataset.yaml with fx = fy = 0 (every frame unusable)", UNUSABLE)
        for i in range(min(n, 10)):
            w.add(i, bad=True)
        w.yaml_changes = {"fx": "0.0", "fy": "0.0"}
        w.meta["run"] = "refused"  # the offline runner must refuse the directory with a message, not crash
        return w
    k["intrinsics_zero"] = k_zero_dataset
    return k


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--source", default=SAMPLE_SEQUENCE)
    p.add_argument("--out", required=True)
    p.add_argument("--frames", type=int, default=60, help="source frames per kind (default 60)")
    p.add_argument("--spacing", type=int, default=12, help="frames between single corrupted frames (default 12)")
    p.add_argument("--kinds", default="", help="comma-separated subset (default: all)")
    p.add_argument("--list", action="store_true", help="print the kinds and exit")
    a = p.parse_args()
    src = Source(a.source, a.frames)
    kinds = build_kinds(src, a.spacing)
    if a.list:
        print("\n".join(kinds))
        return
    chosen = [x for x in a.kinds.split(",") if x] or list(kinds)
    unknown = [x for x in chosen if x not in kinds]
    if unknown:
        sys.exit(f"unknown kinds: {', '.join(unknown)} (--list shows them)")
    os.makedirs(a.out, exist_ok=True)
    # The clean sequence, for comparing poses.
    clean = KindWriter(src, a.out, "clean", "the source frames unchanged", DEGRADED)
    for i in range(len(src)):
        clean.add(i)
    clean.write()
    for name in chosen:
        kinds[name](a.out).write()
    print(f"{len(chosen)} kinds from {len(src)} frames of {src.dir} in {a.out}")


if __name__ == "__main__":
    main()
