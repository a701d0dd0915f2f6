#!/usr/bin/python3
"""Static drift over 2 minutes of simulated time (3600 frames at 30 Hz): one real frame re-noised per frame
(static_sequence.py: Kinect depth noise sigma_z = 1.6e-3 * z^2 m, 2 % dropout, colour noise 3 grey levels),
through kinect_vo_offline with the default configuration, then with the static gate off for comparison.

    source <ws>/devel/setup.bash
    test/fault_injection/static_drift.py [--frames 3600] [--source DIR] [--source-frame I] [--work DIR]

Prints the largest translation [mm] and rotation [deg] of any pose from the first. Needs about 2 GB in --work
(default: a temporary directory, removed at the end)."""
import argparse
import os
import sys
import tempfile
import shutil

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.dirname(os.path.dirname(HERE))
sys.path.insert(0, HERE)
import make_corpus  # noqa: E402
import static_sequence  # noqa: E402



def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--source", default=make_corpus.default_source())
    p.add_argument("--source-frame", type=int, default=0)
    p.add_argument("--frames", type=int, default=3600)
    p.add_argument("--work", default="")
    a = p.parse_args()
    work = a.work or tempfile.mkdtemp(prefix="static_drift_")
    data = static_sequence.make(a.source, os.path.join(work, "data"), a.frames, a.source_frame)
    gated = static_sequence.run(data, os.path.join(work, "out_default"))
    config = os.path.join(work, "no_gate.yaml")
    with open(config, "w") as f:
        f.write("base: default\ngate: {enabled: false}\n")
    ungated = static_sequence.run(data, os.path.join(work, "out_no_gate"), extra=("--config", config))
    print(f"source {os.path.relpath(a.source, REPO)} frame {a.source_frame}, {a.frames} frames "
          f"({a.frames / static_sequence.RATE:.0f} s at {static_sequence.RATE:.0f} Hz)")
    print("| configuration | max translation [mm] | max rotation [deg] | end translation [mm] | end rotation [deg] |")
    print("|---|---|---|---|---|")
    for name, d in (("default (static gate on)", gated), ("default, gate off", ungated)):
        print(f"| {name} | {1000 * d['max_translation_m']:.3f} | {d['max_rotation_deg']:.4f} | "
              f"{1000 * d['end_translation_m']:.3f} | {d['end_rotation_deg']:.4f} |")
    ok = gated["max_translation_m"] < 0.001 and gated["max_rotation_deg"] < 0.1
    print("PASS: < 1 mm and < 0.1 deg" if ok else "FAIL: the still camera drifted")
    if not a.work:
        shutil.rmtree(work, ignore_errors=True)
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
