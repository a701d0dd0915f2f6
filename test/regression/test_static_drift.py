"""Static drift: 300 frames (10 s) of one real frame of the sample sequence re-noised with the Kinect's depth
noise model (sigma growing with distance squared) and colour noise, through kinect_vo_offline. The pose must stay
within 1 mm and 0.1 deg of where it started; with the static gate off, the same frames do move the pose (so the
check measures the gate, not an estimator that cannot move). The 2-minute (3600-frame) version:
test/fault_injection/static_drift.py."""
import os
import shutil
import sys

import pytest

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.realpath(__file__))))
sys.path.insert(0, os.path.join(REPO, "test", "fault_injection"))
import static_sequence  # noqa: E402

SAMPLE = os.path.join(REPO, "bags", "tum_fr1_rpy_sample")
FRAMES = 300


@pytest.fixture(scope="module")
def static_dir(tmp_path_factory):
    if shutil.which("kinect_vo_offline") is None:
        pytest.fail("kinect_vo_offline is not on PATH: source the workspace's devel/setup.bash")
    return static_sequence.make(SAMPLE, str(tmp_path_factory.mktemp("static") / "data"), FRAMES)


def test_a_still_camera_does_not_drift(static_dir, tmp_path):
    d = static_sequence.run(static_dir, str(tmp_path / "out"))
    assert d["frames"] == FRAMES
    assert d["max_translation_m"] < 0.001, d
    assert d["max_rotation_deg"] < 0.1, d


def test_without_the_gate_the_noise_moves_the_pose(static_dir, tmp_path):
    config = tmp_path / "no_gate.yaml"
    config.write_text("base: default\ngate: {enabled: false}\n")
    d = static_sequence.run(static_dir, str(tmp_path / "out"), extra=("--config", str(config)))
    assert d["max_translation_m"] > 1e-5 or d["max_rotation_deg"] > 1e-4, d
