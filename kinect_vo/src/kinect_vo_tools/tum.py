"""The TUM-format RGB-D directory in Python: associations.txt, odometry.txt and dataset.yaml.

The same rules as the C++ module (kinect_vo/tum_dataset.h), so a script sees the frames that
kinect_vo_offline and the DatasetPlayer see:
  - index files: '#' lines and empty lines are comments, a trailing '\\r' is dropped; any other line
    must be exactly "t_rgb rgb_file t_depth depth_file" (odometry.txt: "t x y theta"), optionally
    followed by a '#' comment; stamps finite, >= 0 and at most MAX_STAMP; image paths relative without
    '..'; odometry finite, within 1e6 m and rad and in stamp order. Other lines are skipped and counted.
  - dataset.yaml: the keys parseDatasetInfo reads (DATASET_KEYS), checked as it checks them.
Stamps keep their text (Association.t_rgb, .t_depth), so a derived dataset copies them byte for byte.

Trajectories and ground truth (t tx ty tz qx qy qz qw) are read by trajectory_metrics.load_tum_trajectory.
"""

import math
import os
import re
from typing import Dict, Iterable, List, NamedTuple, Optional, Sequence, Tuple

import yaml

# The latest stamp a dataset may carry [s] (kinect_vo::kMaxDatasetStamp: ros::Time holds unsigned 32-bit
# seconds, and a player adds loops and offsets on top).
MAX_STAMP = 4.0e9
# The largest image side accepted [px] (CameraModel::kMaxSide).
MAX_SIDE = 16384
# What a fresh dataset's associations.txt starts with.
ASSOCIATIONS_HEADER = "# t_rgb rgb_file t_depth depth_file"
# dataset.yaml's keys in the order formatDatasetInfo writes them ('frames' is informative: no reader needs it).
DATASET_KEYS = ("name", "frames", "width", "height", "fx", "fy", "cx", "cy", "distortion", "depth_scale",
                "depth_invalid", "depth_registered_to_rgb", "depth_to_rgb", "groundtruth")

# A decimal number as a C++ stream reads one whole (no inf, nan, hex or digit separators).
_NUMBER = re.compile(r"[+-]?(\d+\.?\d*|\.\d+)([eE][+-]?\d+)?\Z")


class Association(NamedTuple):
    """One line of associations.txt; stamps as written [s] (text), files relative to the directory."""
    t_rgb: str
    rgb: str
    t_depth: str
    depth: str

    @property
    def rgb_stamp(self) -> float:
        return float(self.t_rgb)

    @property
    def depth_stamp(self) -> float:
        return float(self.t_depth)


class BaseOdometry(NamedTuple):
    """One line of odometry.txt: the base's planar pose at a frame's colour stamp."""
    stamp: float  # [s]
    x: float      # [m]
    y: float      # [m]
    theta: float  # [rad]


class DatasetError(ValueError):
    """A dataset file that cannot be used, with the reason (as the C++ reader words it)."""


def is_safe_relative_path(path: str) -> bool:
    """Relative, without a '..' component and without control characters (a lexical check)."""
    if not path or path[0] == "/":
        return False
    if any(ord(c) < 0x20 or ord(c) == 0x7F for c in path):
        return False
    return ".." not in path.split("/")


def _stamp_problem(text: str) -> Optional[str]:
    if not _NUMBER.match(text):
        return "malformed"
    t = float(text)
    if not math.isfinite(t):
        return "stamp is not finite"
    if t < 0.0:
        return f"stamp {t:f} is negative"
    if t > MAX_STAMP:
        return f"stamp {t:f} is beyond {int(MAX_STAMP)} s"
    return None


def _index_lines(lines: Iterable[str], fields: int):
    """(line number, the line's fields) of every line that is not a comment; the fields list is None when the
    line does not hold exactly `fields` fields (plus an optional '#' comment)."""
    for number, line in enumerate(lines, 1):
        line = line.rstrip("\n")
        if line.endswith("\r"):
            line = line[:-1]
        if not line or line[0] == "#":
            continue
        parts = line.split()
        if len(parts) > fields and parts[fields].startswith("#"):
            parts = parts[:fields]
        yield number, (parts if len(parts) == fields else None)


def parse_associations(lines: Iterable[str]) -> Tuple[List[Association], int, str]:
    """The associations of associations.txt's lines, the count of lines skipped and the first one's reason
    ("line N: why"; empty when none was), as kinect_vo::parseAssociations."""
    rows, skipped, first = [], 0, ""
    for number, parts in _index_lines(lines, 4):
        why = None
        if parts is None or any(_stamp_problem(parts[i]) == "malformed" for i in (0, 2)):
            why = "not 't_rgb rgb_file t_depth depth_file'"
        else:
            why = _stamp_problem(parts[0]) or _stamp_problem(parts[2])
            if why is None and not (is_safe_relative_path(parts[1]) and is_safe_relative_path(parts[3])):
                why = "image paths must be relative to the dataset without '..'"
        if why is None:
            rows.append(Association(*parts))
        else:
            skipped += 1
            first = first or f"line {number}: {why}"
    return rows, skipped, first


def read_associations(path: str, strict: bool = False) -> List[Association]:
    """The frames of an associations.txt file (or of the directory `path` holding one). Lines the C++ reader
    would skip are skipped; with strict=True the first one raises DatasetError instead."""
    if os.path.isdir(path):
        path = os.path.join(path, "associations.txt")
    with open(path) as f:
        rows, skipped, first = parse_associations(f)
    if strict and skipped:
        raise DatasetError(f"{path}: {skipped} malformed line(s), first {first}")
    return rows


def format_associations(rows: Iterable[Sequence[str]], header: str = ASSOCIATIONS_HEADER) -> str:
    """associations.txt's text: the header comment line, then one "t_rgb rgb_file t_depth depth_file" line per
    row (its four fields as text, e.g. an Association or a tuple of formatted stamps and names)."""
    if header and not header.startswith("#"):
        header = "# " + header
    out = [header + "\n"] if header else []
    for row in rows:
        if len(row) != 4:
            raise ValueError(f"an association has 4 fields, not {len(row)}: {row!r}")
        out.append(" ".join(str(v) for v in row) + "\n")
    return "".join(out)


def write_associations(path: str, rows: Iterable[Sequence[str]], header: str = ASSOCIATIONS_HEADER) -> None:
    """Writes associations.txt (a directory `path` gets one inside); see format_associations."""
    if os.path.isdir(path):
        path = os.path.join(path, "associations.txt")
    with open(path, "w") as f:
        f.write(format_associations(rows, header))


def parse_base_odometry(lines: Iterable[str]) -> Tuple[List[BaseOdometry], int, str]:
    """odometry.txt's poses, the count of lines skipped and the first one's reason, as
    kinect_vo::parseBaseOdometry."""
    poses, skipped, first = [], 0, ""
    for number, parts in _index_lines(lines, 4):
        if parts is None or not all(_NUMBER.match(p) for p in parts):
            why = "not 't x y theta'"
        else:
            stamp, x, y, theta = (float(p) for p in parts)
            why = _stamp_problem(parts[0])
            if why is None and not all(math.isfinite(v) and abs(v) <= 1e6 for v in (x, y, theta)):
                why = "pose is not finite or absurd (beyond 1e6 m or rad)"
            if why is None and poses and stamp < poses[-1].stamp:
                why = "stamp goes back in time"
        if why is None:
            poses.append(BaseOdometry(stamp, x, y, theta))
        else:
            skipped += 1
            first = first or f"line {number}: {why}"
    return poses, skipped, first


def read_base_odometry(path: str) -> List[BaseOdometry]:
    """The poses of an odometry.txt file (or of the directory `path` holding one); bad lines skipped."""
    if os.path.isdir(path):
        path = os.path.join(path, "odometry.txt")
    with open(path) as f:
        return parse_base_odometry(f)[0]


# ---- dataset.yaml ------------------------------------------------------------------------------------------

def _number(value, key: str, where: str) -> float:
    # PyYAML (YAML 1.1) reads "1e-12" as a string, yaml-cpp's as<double>() reads it as a number: so does this.
    if isinstance(value, str) and _NUMBER.match(value.strip()):
        return float(value)
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise DatasetError(f"'{where}': '{key}' must be a number, not {value!r}")
    return float(value)


def _integer(value, key: str, where: str) -> int:
    if isinstance(value, str) and re.match(r"[+-]?\d+\Z", value.strip()):
        return int(value)
    if isinstance(value, bool) or not isinstance(value, int):
        raise DatasetError(f"'{where}': '{key}' must be an integer, not {value!r}")
    return value


def _camera_problem(w: int, h: int, fx: float, fy: float, cx: float, cy: float, distortion) -> Optional[str]:
    """CameraModel::validate()'s checks."""
    if w <= 0 or h <= 0:
        return "camera size must be positive"
    if w > MAX_SIDE or h > MAX_SIDE:
        return f"camera size {w}x{h} exceeds {MAX_SIDE} px per side"
    if not (math.isfinite(fx) and math.isfinite(fy)) or fx <= 0.0 or fy <= 0.0:
        return f"camera focal length must be positive and finite (got fx={fx}, fy={fy})"
    side = max(w, h)
    if fx < 1.0 or fy < 1.0 or fx > 100.0 * side or fy > 100.0 * side:
        return f"camera focal length is absurd for a {w}x{h} image (fx={fx}, fy={fy})"
    if not (math.isfinite(cx) and math.isfinite(cy)):
        return "camera principal point is not finite"
    if cx < -w or cx > 2.0 * w or cy < -h or cy > 2.0 * h:
        return f"camera principal point ({cx}, {cy}) lies far outside the image"
    if any(not math.isfinite(d) or abs(d) > 1000.0 for d in distortion):
        return "camera distortion is not finite or absurd (|d| > 1000)"
    return None


def parse_dataset_info(text: str, path: str = "dataset.yaml") -> Dict:
    """dataset.yaml's text -> a dict of every key of DATASET_KEYS with the C++ reader's defaults filled in:
    name '', width 640, height 480, distortion five zeros, depth_scale 1000.0, depth_invalid [0] (always a
    list), depth_registered_to_rgb True, depth_to_rgb None or {scale, shift_u, shift_v}, groundtruth '',
    frames None when absent. Raises DatasetError with the reason where kinect_vo::parseDatasetInfo refuses."""
    try:
        root = yaml.safe_load(text)
    except yaml.YAMLError as error:
        raise DatasetError(f"cannot read '{path}': {error}") from error
    if not isinstance(root, dict):
        raise DatasetError(f"'{path}' is not a YAML map")
    for key in ("fx", "fy", "cx", "cy"):
        if key not in root:
            raise DatasetError(f"'{path}' lacks '{key}'")
    info = {"name": str(root["name"]) if root.get("name") is not None else "",
            "frames": _integer(root["frames"], "frames", path) if root.get("frames") is not None else None,
            "width": _integer(root.get("width", 640), "width", path),
            "height": _integer(root.get("height", 480), "height", path)}
    for key in ("fx", "fy", "cx", "cy"):
        info[key] = _number(root[key], key, path)
    distortion = root.get("distortion", [])
    if not isinstance(distortion, list) or len(distortion) > 5:
        raise DatasetError(f"'{path}': distortion must be a list of up to 5 numbers")
    info["distortion"] = [_number(d, "distortion", path) for d in distortion] + [0.0] * (5 - len(distortion))
    info["depth_scale"] = _number(root.get("depth_scale", 1000.0), "depth_scale", path)
    invalid = root.get("depth_invalid", 0)
    invalid = [_integer(v, "depth_invalid", path) for v in (invalid if isinstance(invalid, list) else [invalid])]
    if len(invalid) > 65536:
        raise DatasetError(f"'{path}': depth_invalid lists more values than a 16-bit image has")
    for v in invalid:
        if not 0 <= v <= 65535:
            raise DatasetError(f"'{path}': depth_invalid value {v} is outside 0..65535")
    info["depth_invalid"] = invalid
    registered = root.get("depth_registered_to_rgb", True)
    if not isinstance(registered, bool):
        raise DatasetError(f"'{path}': depth_registered_to_rgb must be true or false")
    info["depth_registered_to_rgb"] = registered
    info["groundtruth"] = str(root["groundtruth"]) if root.get("groundtruth") is not None else ""
    info["depth_to_rgb"] = None
    if "depth_to_rgb" in root:
        mapping = root["depth_to_rgb"] or {}
        if not isinstance(mapping, dict):
            raise DatasetError(f"'{path}': depth_to_rgb must be a map {{scale, shift_u, shift_v}}")
        m = {"scale": _number(mapping.get("scale", 1.0), "depth_to_rgb/scale", path),
             "shift_u": _number(mapping.get("shift_u", 0.0), "depth_to_rgb/shift_u", path),
             "shift_v": _number(mapping.get("shift_v", 0.0), "depth_to_rgb/shift_v", path)}
        if not 0.5 < m["scale"] < 2.0:
            raise DatasetError(f"'{path}': depth_to_rgb/scale must be within 0.5..2")
        if not (abs(m["shift_u"]) <= MAX_SIDE and abs(m["shift_v"]) <= MAX_SIDE):
            raise DatasetError(f"'{path}': depth_to_rgb shifts must be finite and within the image")
        info["depth_to_rgb"] = m
    problem = _camera_problem(info["width"], info["height"], info["fx"], info["fy"], info["cx"], info["cy"],
                              info["distortion"])
    if problem:
        raise DatasetError(f"'{path}': {problem}")
    if not (0.0 < info["depth_scale"] <= 1e6):
        raise DatasetError(f"'{path}': depth_scale must be positive and finite (raw units per metre, at most 1e6)")
    if info["groundtruth"] and not is_safe_relative_path(info["groundtruth"]):
        raise DatasetError(f"'{path}': groundtruth '{info['groundtruth']}' is not a relative path without '..'")
    return info


def read_dataset_info(path: str) -> Dict:
    """parse_dataset_info of a dataset.yaml file (or of the directory `path` holding one)."""
    if os.path.isdir(path):
        path = os.path.join(path, "dataset.yaml")
    try:
        with open(path) as f:
            text = f.read()
    except OSError as error:
        raise DatasetError(f"cannot read '{path}': {error}") from error
    return parse_dataset_info(text, path)


def format_number(value) -> str:
    """A number as formatDatasetInfo writes it: the shortest text that reads back as the same double, without
    a trailing '.0' ("525", "0.1", "517.306408")."""
    if isinstance(value, bool):
        raise ValueError(f"not a number: {value!r}")
    if isinstance(value, int):
        return str(value)
    value = float(value)
    if value.is_integer() and abs(value) < 1e16:
        return str(int(value))
    return repr(value)


def _one_line(text: str) -> str:
    """`text` without control characters (C0, DEL, C1, as octomap_sink::withoutControlCharacters): a comment or
    a value stays on its line."""
    return "".join(c for c in str(text) if not (ord(c) < 0x20 or 0x7F <= ord(c) <= 0x9F))


def _safe_name(text: str) -> str:
    """What formatDatasetInfo keeps of a name: no control characters, quotes or backslashes."""
    return "".join(c for c in _one_line(text) if c not in "'\"\\")


def format_dataset_yaml(info: Dict, header: Sequence[str] = (), comments: Optional[Dict[str, str]] = None) -> str:
    """dataset.yaml's text for `info` (keys of DATASET_KEYS; parse_dataset_info's result is fine) in
    kinect_vo::formatDatasetInfo's layout: `header` lines as comments first, then the keys in DATASET_KEYS'
    order, each with its comment from `comments` (distortion and depth_scale have one by default, as in C++);
    depth_to_rgb and groundtruth only when set. parse_dataset_info reads it back to the same values."""
    notes = {"distortion": "k1 k2 p1 p2 k3", "depth_scale": "depth PNG value / depth_scale = metres"}
    notes.update(comments or {})
    values = {"name": f'"{_safe_name(info.get("name", ""))}"',
              "frames": str(int(info["frames"] if info.get("frames") is not None else 0)),
              "width": str(int(info.get("width", 640))), "height": str(int(info.get("height", 480)))}
    for key in ("fx", "fy", "cx", "cy"):
        values[key] = format_number(info[key])
    distortion = list(info.get("distortion") or []) + [0.0] * 5
    values["distortion"] = "[" + ", ".join(format_number(d) for d in distortion[:5]) + "]"
    values["depth_scale"] = format_number(info.get("depth_scale", 1000.0))
    invalid = info.get("depth_invalid", 0)
    invalid = invalid if isinstance(invalid, (list, tuple)) else [invalid]
    values["depth_invalid"] = str(int(invalid[0])) if len(invalid) == 1 else \
        "[" + ", ".join(str(int(v)) for v in invalid) + "]"
    values["depth_registered_to_rgb"] = "true" if info.get("depth_registered_to_rgb", True) else "false"
    mapping = info.get("depth_to_rgb")
    if mapping:
        values["depth_to_rgb"] = "{scale: %s, shift_u: %s, shift_v: %s}" % tuple(
            format_number(mapping.get(k, d)) for k, d in (("scale", 1.0), ("shift_u", 0.0), ("shift_v", 0.0)))
    if info.get("groundtruth"):
        values["groundtruth"] = f'"{_safe_name(info["groundtruth"])}"'
    out = ["# " + _one_line(line) + "\n" for line in header]
    for key in DATASET_KEYS:
        if key in values:
            note = notes.get(key)
            out.append(f"{key}: {values[key]}" + (f"   # {_one_line(note)}" if note else "") + "\n")
    return "".join(out)


def write_dataset_yaml(directory: str, info: Dict, header: Sequence[str] = (),
                       comments: Optional[Dict[str, str]] = None) -> str:
    """Writes `directory`/dataset.yaml (format_dataset_yaml); returns its path."""
    path = os.path.join(directory, "dataset.yaml")
    with open(path, "w") as f:
        f.write(format_dataset_yaml(info, header, comments))
    return path


def derive_dataset_yaml(source_dir: str, out_dir: str, changes: Optional[Dict] = None,
                        footer: Sequence[str] = ()) -> None:
    """Writes out_dir/dataset.yaml as source_dir's with the keys in `changes` set (each "key: value" line
    replaced whole, its comment too; keys the source lacks are added at the end) and `footer` lines appended as
    comments: a dataset derived from another keeps the source's text (comments, number spelling) otherwise.
    Values are written as given when they are strings (e.g. "0.0" for a corpus that must be refused), else in
    format_number's form. Not checked: a fault corpus writes files the readers refuse."""
    changes = dict(changes or {})
    with open(os.path.join(source_dir, "dataset.yaml")) as f:
        lines = f.read().splitlines(keepends=True)

    def spelled(value) -> str:
        return value if isinstance(value, str) else format_number(value)

    out = []
    for line in lines:
        key = line.split(":", 1)[0] if ":" in line and not line.startswith(("#", " ", "\t")) else None
        if key in changes:
            out.append(f"{key}: {spelled(changes.pop(key))}\n")
        else:
            out.append(line if line.endswith("\n") else line + "\n")
    out.extend(f"{key}: {spelled(value)}\n" for key, value in changes.items())
    out.extend("# " + _one_line(line) + "\n" for line in footer)
    with open(os.path.join(out_dir, "dataset.yaml"), "w") as f:
        f.write("".join(out))
