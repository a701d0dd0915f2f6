"""kinect_vo_offline's map stage on the sample sequence shipped in bags/: the staged run (three threads, nothing
dropped) gives the same trajectory and the same map.bt as the sequential one, map.bt is an OctoMap binary file
(read here with OctoMap's binary format, independently of the code that wrote it), only tracked frames enter
the map, and --no-map writes no map."""
import csv
import json
import os
import shutil
import subprocess
import sys

import cv2
import numpy as np
import pytest

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.realpath(__file__))))
SAMPLE = os.path.join(REPO, "bags", "tum_fr1_rpy_sample")
sys.path.insert(0, os.path.join(REPO, "kinect_vo", "src"))
from kinect_vo_tools import tum  # noqa: E402  (needs the path above)
FRAMES = 30
TRACKED = ("TRACKING", "STATIC", "RECOVERED")


def run(out, *args):
    exe = shutil.which("kinect_vo_offline")
    if exe is None:
        pytest.fail("kinect_vo_offline is not on PATH: source the workspace's devel/setup.bash")
    subprocess.run([exe, "--dataset", SAMPLE, "--out", str(out), "--frames", str(FRAMES), "--quiet", *args],
                   check=True, stdout=subprocess.DEVNULL)
    with open(os.path.join(out, "summary.json")) as f:
        return json.load(f)


def read_octomap_binary(path):
    """Parses an OctoMap .bt file: header (id, size, res) and the tree, 2 bits per child (01 occupied leaf,
    10 free leaf, 11 inner node, 00 unknown), depth first. Returns the header and the node counts."""
    with open(path, "rb") as f:
        data = f.read()
    header, pos = {}, 0
    while True:
        end = data.index(b"\n", pos)
        line = data[pos:end].decode("ascii").strip()
        pos = end + 1
        if line.startswith("#") or not line:
            continue
        if line == "data":
            break
        key, value = line.split(None, 1)
        header[key] = value
    counts = {"occupied": 0, "free": 0, "inner": 1}  # the root

    def node(p, depth):
        assert depth < 16, "tree deeper than OctoMap's 16 levels"
        assert p + 2 <= len(data), "truncated tree"
        bits = data[p] | (data[p + 1] << 8)  # children 0-3 in the first byte, 4-7 in the second
        p += 2
        inner = []
        for child in range(8):
            code = (bits >> (2 * child)) & 3  # bit 2i and bit 2i+1 of the child's byte
            low, high = code & 1, code >> 1
            if (low, high) == (1, 0):
                counts["free"] += 1
            elif (low, high) == (0, 1):
                counts["occupied"] += 1
            elif (low, high) == (1, 1):
                counts["inner"] += 1
                inner.append(child)
        for _ in inner:
            p = node(p, depth + 1)
        return p

    consumed = node(pos, 0)
    return header, counts, consumed == len(data)


def states(out):
    with open(os.path.join(out, "frames.csv"), newline="") as f:
        return [r["state"] for r in csv.DictReader(f)]


def test_staged_map_equals_sequential_and_is_an_octomap(tmp_path):
    staged = run(tmp_path / "staged")
    sequential = run(tmp_path / "sequential", "--sequential")
    assert staged["mode"] == "staged" and sequential["mode"] == "sequential"
    assert staged["frames_dropped"] == 0 and staged["frames_map_dropped"] == 0
    with open(tmp_path / "staged" / "trajectory.txt") as a, open(tmp_path / "sequential" / "trajectory.txt") as b:
        assert a.read() == b.read()
    with open(tmp_path / "staged" / "map.bt", "rb") as a, open(tmp_path / "sequential" / "map.bt", "rb") as b:
        assert a.read() == b.read()

    tracked = sum(s in TRACKED for s in states(tmp_path / "staged"))
    assert tracked > FRAMES // 2
    assert staged["map_frames_inserted"] == tracked  # LOST / REJECTED frames never enter the map
    assert staged["map_frames_inserted"] + staged["map_frames_not_tracked"] == staged["frames_processed"]
    assert staged["map_resolution_m"] == pytest.approx(0.10)
    assert 0 < staged["map_insert_ms_median"] <= staged["map_insert_ms_p95"]

    header, counts, exact = read_octomap_binary(tmp_path / "staged" / "map.bt")
    assert header["id"] == "OcTree"
    assert float(header["res"]) == pytest.approx(0.10)
    assert exact, "the tree does not end where the file does"
    assert int(header["size"]) == counts["inner"] + counts["occupied"] + counts["free"]
    assert counts["occupied"] == staged["map_occupied_leaves"] > 100
    assert counts["free"] == staged["map_free_leaves"]


def test_rejected_frames_stay_out_of_the_map_and_no_map_writes_none(tmp_path):
    # A copy of the sample whose depth at frame 4 is all invalid (the estimator gets it and gives no pose) and
    # whose frame 7 has no depth file (unreadable, never reaches the stages); with --map-resolution 0.2.
    data = tmp_path / "data"
    shutil.copytree(SAMPLE, data)
    rows = tum.read_associations(str(data), strict=True)
    cv2.imwrite(str(data / rows[4][3]), np.zeros((480, 640), np.uint16))
    os.remove(data / rows[7][3])
    out = tmp_path / "coarse"
    exe = shutil.which("kinect_vo_offline")
    subprocess.run([exe, "--dataset", str(data), "--out", str(out), "--frames", "12", "--quiet",
                    "--map-resolution", "0.2"], check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    with open(out / "summary.json") as f:
        coarse = json.load(f)
    assert coarse["frames_skipped"] == 1
    assert states(out)[4] not in TRACKED and coarse["map_frames_not_tracked"] >= 1
    assert coarse["map_frames_inserted"] == sum(s in TRACKED for s in states(out)) == coarse["frames_processed"] - \
        coarse["map_frames_not_tracked"]
    header, counts, exact = read_octomap_binary(out / "map.bt")
    assert float(header["res"]) == pytest.approx(0.2) and exact and counts["occupied"] > 0

    none = run(tmp_path / "none", "--no-map")
    assert none["map"] is False and none["map_frames_inserted"] == 0
    assert not os.path.exists(tmp_path / "none" / "map.bt")
