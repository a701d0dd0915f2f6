#!/usr/bin/env python3
"""Builds the sample sequence shipped in bags/ from a TUM RGB-D directory (CC BY 4.0 data only).

Usage: /usr/bin/python3 bags/make_sample.py SRC_DIR OUT_DIR [--frames N] [--jpeg-quality Q]

Depth PNGs are copied byte for byte (lossless, 16-bit, 1/5000 m); colour is re-encoded as JPEG to keep the
repository small. associations.txt, rgb.txt, depth.txt, the ground truth covering the frames (plus 1 s of
margin) and dataset.yaml are written; dataset.yaml is the source's with the frame count updated.
"""
import argparse
import os
import shutil
import sys

import cv2

REPO = os.path.dirname(os.path.dirname(os.path.realpath(__file__)))
try:
    from kinect_vo_tools import tum
except ImportError:  # running from the source tree
    sys.path.insert(0, os.path.join(REPO, "kinect_vo", "src"))
    from kinect_vo_tools import tum


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("src")
    parser.add_argument("out")
    parser.add_argument("--frames", type=int, default=120)
    parser.add_argument("--jpeg-quality", type=int, default=92)
    args = parser.parse_args()

    rows = tum.read_associations(args.src, strict=True)[: args.frames]
    if not rows:
        sys.exit("no frames in " + args.src)
    os.makedirs(os.path.join(args.out, "rgb"), exist_ok=True)
    os.makedirs(os.path.join(args.out, "depth"), exist_ok=True)
    out_rows = []
    for t_rgb, rgb, t_depth, depth in rows:
        image = cv2.imread(os.path.join(args.src, rgb), cv2.IMREAD_COLOR)
        if image is None:
            sys.exit("cannot read " + rgb)
        rgb_out = "rgb/" + os.path.splitext(os.path.basename(rgb))[0] + ".jpg"
        cv2.imwrite(os.path.join(args.out, rgb_out), image, [cv2.IMWRITE_JPEG_QUALITY, args.jpeg_quality])
        shutil.copyfile(os.path.join(args.src, depth), os.path.join(args.out, depth))
        out_rows.append((t_rgb, rgb_out, t_depth, depth))

    tum.write_associations(args.out, out_rows)
    with open(os.path.join(args.out, "rgb.txt"), "w") as f:
        f.write("# timestamp filename\n")
        f.writelines(f"{r[0]} {r[1]}\n" for r in out_rows)
    with open(os.path.join(args.out, "depth.txt"), "w") as f:
        f.write("# timestamp filename\n")
        f.writelines(f"{r[2]} {r[3]}\n" for r in out_rows)

    first, last = float(out_rows[0][0]) - 1.0, float(out_rows[-1][0]) + 1.0
    with open(os.path.join(args.src, "groundtruth.txt")) as f, open(os.path.join(args.out, "groundtruth.txt"), "w") as g:
        for line in f:
            if line.startswith("#"):
                g.write(line)
            elif line.strip() and first <= float(line.split()[0]) <= last:
                g.write(line)

    tum.derive_dataset_yaml(args.src, args.out,
                            {"frames": len(out_rows), "name": os.path.basename(os.path.normpath(args.out))},
                            [f"colour re-encoded as JPEG (quality {args.jpeg_quality}) by bags/make_sample.py; "
                             "depth unchanged"])
    print(f"wrote {len(out_rows)} frames to {args.out}")


if __name__ == "__main__":
    main()
