"""Tests of kinect_vo_tools.tum: associations.txt and odometry.txt by the C++ reader's rules, dataset.yaml read,
written and derived in the schema kinect_vo::parseDatasetInfo reads.

Run from the repository root: /usr/bin/python3 -m pytest kinect_vo/test/python -q
"""

import os
import sys

import pytest

TEST_DIR = os.path.dirname(os.path.realpath(__file__))
PACKAGE_DIR = os.path.normpath(os.path.join(TEST_DIR, "..", ".."))
sys.path.insert(0, os.path.join(PACKAGE_DIR, "src"))

from kinect_vo_tools import tum  # noqa: E402  (needs the path above)

REPO_ROOT = os.path.dirname(PACKAGE_DIR)
SAMPLE = os.path.join(REPO_ROOT, "bags", "tum_fr1_rpy_sample")

# formatDatasetInfo's text for the info of TumDatasetWriter.FormatDatasetInfoMatchesThePythonWriter (the same
# literal is in kinect_vo/test/core/TumDatasetWriterTest.cpp): both writers give the same file.
CPP_FORMATTED = (
    'name: "kitchen"\n'
    "frames: 3\n"
    "width: 640\n"
    "height: 480\n"
    "fx: 517.306408\n"
    "fy: 516.469215\n"
    "cx: 318.64304\n"
    "cy: 255\n"
    "distortion: [0.262383, -0.953104, 0, 0.002628, 1.163314]   # k1 k2 p1 p2 k3\n"
    "depth_scale: 5000   # depth PNG value / depth_scale = metres\n"
    "depth_invalid: [0, 65535]\n"
    "depth_registered_to_rgb: false\n"
    "depth_to_rgb: {scale: 0.95, shift_u: -3.5, shift_v: 2}\n"
    'groundtruth: "groundtruth.txt"\n')


def test_associations_follow_the_cpp_rules():
    lines = [
        "# t_rgb rgb_file t_depth depth_file",   # comment
        "",                                      # empty line: a comment too
        "1.000001 rgb/1.png 1.01 depth/1.png",
        "2 rgb/2.png 2 depth/2.png\r",           # a file from Windows
        "3 rgb/3.png 3 depth/3.png # a trailing comment",
        "   ",                                   # white space only: malformed, as in C++
        "4 rgb/4.png 4 depth/4.png extra",       # a fifth field
        "-5 rgb/5.png 5 depth/5.png",            # negative stamp
        "6 rgb/6.png 5e9 depth/6.png",           # beyond what ros::Time holds
        "nan rgb/7.png 7 depth/7.png",           # C++ streams do not read nan
        "8 ../secret.png 8 depth/8.png",         # leaves the dataset
        "9 rgb/9.png 9 /etc/passwd",             # absolute
        "10 rgb/10.png 10",                      # too short
        "1e1 rgb/11.png .5e1 depth/11.png",      # exponents and a leading point are numbers
    ]
    rows, skipped, first = tum.parse_associations(line + "\n" for line in lines)
    assert [r.rgb for r in rows] == ["rgb/1.png", "rgb/2.png", "rgb/3.png", "rgb/11.png"]
    assert skipped == 8
    assert first == "line 6: not 't_rgb rgb_file t_depth depth_file'"
    # Stamps keep their text, so a derived dataset copies them byte for byte; the numbers are there too.
    assert rows[0].t_rgb == "1.000001" and rows[0].rgb_stamp == 1.000001 and rows[0].depth_stamp == 1.01
    assert rows[3].depth_stamp == 5.0
    t_rgb, rgb, t_depth, depth = rows[0]  # unpacks like the old four-field rows
    assert (t_rgb, rgb, t_depth, depth) == ("1.000001", "rgb/1.png", "1.01", "depth/1.png")


def test_the_first_problem_names_the_line_and_the_reason():
    cases = {"-1 a.png 1 b.png": "is negative", "1 a.png 4000000001 b.png": "is beyond 4000000000 s",
             "1 a/../../b.png 1 b.png": "relative to the dataset", "1 a.png 1": "not 't_rgb"}
    for line, reason in cases.items():
        rows, skipped, first = tum.parse_associations(["# header\n", line + "\n"])
        assert rows == [] and skipped == 1
        assert first.startswith("line 2: ") and reason in first, first


def test_safe_relative_paths():
    assert tum.is_safe_relative_path("rgb/1.png")
    assert tum.is_safe_relative_path("rgb/..png")  # a name with dots, not a '..' component
    for bad in ("", "/abs.png", "../x.png", "rgb/../../x.png", "rgb/..", "a\x01b.png", "a\x7fb"):
        assert not tum.is_safe_relative_path(bad), bad


def test_strict_reading_raises_on_a_skipped_line(tmp_path):
    (tmp_path / "associations.txt").write_text("1 rgb/1.png 1 depth/1.png\ngarbage\n")
    assert len(tum.read_associations(str(tmp_path))) == 1
    with pytest.raises(tum.DatasetError, match="line 2"):
        tum.read_associations(str(tmp_path), strict=True)


def test_the_sample_reads_as_the_offline_runner_reads_it():
    rows = tum.read_associations(SAMPLE, strict=True)
    assert len(rows) == 60
    with open(os.path.join(SAMPLE, "associations.txt")) as f:
        naive = [line.split() for line in f if line.strip() and not line.startswith("#")]
    assert [list(r) for r in rows] == naive


def test_associations_write_and_read_back(tmp_path):
    rows = [("1.000000", "rgb/a.png", "1.010000", "depth/a.png"), tum.Association("2", "rgb/b.png", "2", "d/b.png")]
    tum.write_associations(str(tmp_path), rows)
    text = (tmp_path / "associations.txt").read_text()
    assert text == ("# t_rgb rgb_file t_depth depth_file\n1.000000 rgb/a.png 1.010000 depth/a.png\n"
                    "2 rgb/b.png 2 d/b.png\n")
    assert [tuple(r) for r in tum.read_associations(str(tmp_path), strict=True)] == [tuple(r) for r in rows]
    tum.write_associations(str(tmp_path), rows[:1], header="")
    assert (tmp_path / "associations.txt").read_text() == "1.000000 rgb/a.png 1.010000 depth/a.png\n"
    with pytest.raises(ValueError):
        tum.format_associations([("1", "a.png", "1")])


def test_base_odometry_follows_the_cpp_rules():
    lines = ["# t x y theta", "1.0 0.1 0.2 0.3", "1.1 0.2 0.2 0.3 # comment", "1.05 0 0 0", "1.2 nan 0 0",
             "1.3 2e6 0 0", "-1 0 0 0", "1.4 0 0", "1.5 1 2 3"]
    poses, skipped, first = tum.parse_base_odometry(line + "\n" for line in lines)
    assert [p.stamp for p in poses] == [1.0, 1.1, 1.5]
    assert poses[2] == tum.BaseOdometry(1.5, 1.0, 2.0, 3.0)
    assert skipped == 5
    assert first == "line 4: stamp goes back in time"


def test_the_sample_dataset_yaml():
    info = tum.read_dataset_info(SAMPLE)
    assert info["name"] == "tum_fr1_rpy_sample" and info["frames"] == 60
    assert (info["width"], info["height"]) == (640, 480)
    assert info["fx"] == 517.306408 and info["cy"] == 255.313989
    assert info["distortion"] == [0.262383, -0.953104, -0.005358, 0.002628, 1.163314]
    assert info["depth_scale"] == 5000.0 and info["depth_invalid"] == [0]
    assert info["depth_registered_to_rgb"] is True and info["groundtruth"] == "groundtruth.txt"
    assert info["depth_to_rgb"] is None


def test_dataset_yaml_defaults_are_the_cpp_readers():
    info = tum.parse_dataset_info("fx: 500\nfy: 500\ncx: 320\ncy: 240\n")
    assert info["name"] == "" and info["frames"] is None
    assert (info["width"], info["height"]) == (640, 480)
    assert info["distortion"] == [0.0] * 5
    assert info["depth_scale"] == 1000.0 and info["depth_invalid"] == [0]
    assert info["depth_registered_to_rgb"] is True and info["groundtruth"] == "" and info["depth_to_rgb"] is None
    # A short distortion list is padded, as CameraModel's array is.
    assert tum.parse_dataset_info("fx: 500\nfy: 500\ncx: 320\ncy: 240\ndistortion: [0.1]\n")["distortion"] == \
        [0.1, 0.0, 0.0, 0.0, 0.0]


@pytest.mark.parametrize("text, reason", [
    ("fy: 1\ncx: 1\ncy: 1\n", "lacks 'fx'"),
    ("[1, 2]\n", "not a YAML map"),
    ("fx: [\n", "cannot read"),
    ("fx: 0\nfy: 0\ncx: 1\ncy: 1\n", "focal length must be positive"),
    ("fx: 0.5\nfy: 500\ncx: 1\ncy: 1\n", "focal length is absurd"),
    ("fx: 500\nfy: 500\ncx: 5000\ncy: 1\n", "principal point"),
    ("fx: 500\nfy: 500\ncx: 1\ncy: 1\nwidth: 0\n", "camera size must be positive"),
    ("fx: 500\nfy: 500\ncx: 1\ncy: 1\ndistortion: [1, 2, 3, 4, 5, 6]\n", "up to 5 numbers"),
    ("fx: 500\nfy: 500\ncx: 1\ncy: 1\ndistortion: [1e9]\n", "distortion is not finite or absurd"),
    ("fx: 500\nfy: 500\ncx: 1\ncy: 1\ndepth_scale: 0\n", "depth_scale must be positive"),
    ("fx: 500\nfy: 500\ncx: 1\ncy: 1\ndepth_invalid: [0, 70000]\n", "outside 0..65535"),
    ("fx: 500\nfy: 500\ncx: 1\ncy: 1\ndepth_to_rgb: {scale: 3}\n", "scale must be within 0.5..2"),
    ("fx: 500\nfy: 500\ncx: 1\ncy: 1\ndepth_to_rgb: {shift_u: 1e6}\n", "shifts must be finite"),
    ("fx: 500\nfy: 500\ncx: 1\ncy: 1\ngroundtruth: ../gt.txt\n", "not a relative path"),
    ("fx: x\nfy: 500\ncx: 1\ncy: 1\n", "must be a number"),
])
def test_dataset_yaml_is_refused_where_the_cpp_reader_refuses_it(text, reason):
    with pytest.raises(tum.DatasetError, match=reason):
        tum.parse_dataset_info(text)


def cpp_test_info():
    return {"name": "kitchen", "frames": 3, "width": 640, "height": 480, "fx": 517.306408, "fy": 516.469215,
            "cx": 318.643040, "cy": 255.0, "distortion": [0.262383, -0.953104, 0.0, 0.002628, 1.163314],
            "depth_scale": 5000.0, "depth_invalid": [0, 65535], "depth_registered_to_rgb": False,
            "depth_to_rgb": {"scale": 0.95, "shift_u": -3.5, "shift_v": 2.0}, "groundtruth": "groundtruth.txt"}


def test_format_dataset_yaml_is_the_cpp_writers_text():
    assert tum.format_dataset_yaml(cpp_test_info()) == CPP_FORMATTED


def test_dataset_yaml_round_trip(tmp_path):
    info = cpp_test_info()
    info["fx"] = 1.0 / 3.0 * 1000.0  # no short decimal form
    info["distortion"] = [1e-12, -0.5, 0.0, 0.0, 0.25]
    path = tum.write_dataset_yaml(str(tmp_path), info, header=["made by a test", "second line\nno new key"],
                                  comments={"groundtruth": "motion capture"})
    text = open(path).read()
    assert text.startswith("# made by a test\n# second lineno new key\n")
    assert 'groundtruth: "groundtruth.txt"   # motion capture\n' in text
    assert tum.read_dataset_info(str(tmp_path)) == info
    # The sample's own info, written anew, reads back the same.
    sample = tum.read_dataset_info(SAMPLE)
    tum.write_dataset_yaml(str(tmp_path), sample)
    assert tum.read_dataset_info(str(tmp_path)) == sample


def test_a_name_cannot_add_a_key():
    info = cpp_test_info()
    info["name"] = 'lab"\nfx: 1\\\u0085'
    text = tum.format_dataset_yaml(info)
    assert 'name: "labfx: 1"\n' in text
    assert tum.parse_dataset_info(text)["fx"] == 517.306408


def test_derived_dataset_yaml_keeps_the_sources_text(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    tum.derive_dataset_yaml(SAMPLE, str(out), {"frames": 12, "name": "small", "fx": "0.0", "extra": 1.5},
                            footer=["derived by a test"])
    with open(os.path.join(SAMPLE, "dataset.yaml")) as f:
        source = f.read().splitlines()
    derived = (out / "dataset.yaml").read_text().splitlines()
    assert len(derived) == len(source) + 2
    changed = {"frames:": "frames: 12", "name:": "name: small", "fx:": "fx: 0.0"}
    for a, b in zip(source, derived):
        key = next((k for k in changed if a.startswith(k)), None)
        assert b == (changed[key] if key else a)
    assert derived[-2:] == ["extra: 1.5", "# derived by a test"]
    # Unchanged, it is a copy.
    tum.derive_dataset_yaml(SAMPLE, str(out))
    with open(os.path.join(SAMPLE, "dataset.yaml")) as f:
        assert (out / "dataset.yaml").read_text() == f.read()


def test_format_number():
    assert [tum.format_number(v) for v in (525.0, 0.1, 517.306408, 7, -3.0, 1e-12, 1.0 / 3.0)] == \
        ["525", "0.1", "517.306408", "7", "-3", "1e-12", "0.3333333333333333"]
