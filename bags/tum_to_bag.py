#!/usr/bin/env python3
"""Converts a TUM RGB-D directory (associations.txt, rgb/, depth/, dataset.yaml) into a ROS 1 bag that looks like
a Kinect v1 driver's output, for kinect_vo's playback.launch.

Usage: /usr/bin/python3 bags/tum_to_bag.py SRC_DIR OUT.bag [--frames N] [--start I] [--jpeg-quality Q] [--raw]

Topics (all frames in camera_rgb_optical_frame, depth registered to colour; header.seq = frame index; bag time =
header stamp = the TUM stamp of that image):
  camera/rgb/image_raw/compressed               sensor_msgs/CompressedImage, "bgr8; jpeg compressed bgr8"
                                                 (JPEG input files are copied byte for byte, others encoded at Q)
  camera/depth_registered/image_raw/compressedDepth
                                                 sensor_msgs/CompressedImage, "16UC1; compressedDepth png":
                                                 compressed_depth_image_transport's 12-byte header, then a 16-bit
                                                 PNG in millimetres (TUM's raw / depth_scale * 1000, rounded; 0 = none)
  camera/rgb/camera_info                        sensor_msgs/CameraInfo from dataset.yaml (plumb_bob), per frame
  groundtruth/pose                              geometry_msgs/PoseStamped, the motion-capture pose of the camera
                                                 optical frame in frame "world", within the frames' span
With --raw the images are sensor_msgs/Image (bgr8, 16UC1 [mm]) on camera/rgb/image_raw and
camera/depth_registered/image_raw instead (about 1.5 MB per frame).

Also writes OUT.groundtruth.txt (TUM format, the frames' span +- 1 s) beside the bag for kinect_vo_evaluate.
Needs Debian's python3-rosbag (run with /usr/bin/python3).
"""
import argparse
import os
import struct
import sys

import cv2
import numpy as np
import rosbag
import rospy
from geometry_msgs.msg import PoseStamped
from sensor_msgs.msg import CameraInfo, CompressedImage, Image

REPO = os.path.dirname(os.path.dirname(os.path.realpath(__file__)))
try:
    from kinect_vo_tools import tum
except ImportError:  # running from the source tree
    sys.path.insert(0, os.path.join(REPO, "kinect_vo", "src"))
    from kinect_vo_tools import tum

FRAME_ID = "camera_rgb_optical_frame"


def camera_info(info, stamp, seq):
    msg = CameraInfo()
    msg.header.stamp, msg.header.seq, msg.header.frame_id = stamp, seq, FRAME_ID
    msg.width, msg.height = info["width"], info["height"]
    fx, fy, cx, cy = (info[k] for k in ("fx", "fy", "cx", "cy"))
    msg.distortion_model = "plumb_bob"
    msg.D = list(info["distortion"])  # k1 k2 p1 p2 k3
    msg.K = [fx, 0.0, cx, 0.0, fy, cy, 0.0, 0.0, 1.0]
    msg.R = [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]
    msg.P = [fx, 0.0, cx, 0.0, 0.0, fy, cy, 0.0, 0.0, 0.0, 1.0, 0.0]
    return msg


def depth_millimetres(path, scale, invalid):
    raw = cv2.imread(path, cv2.IMREAD_ANYDEPTH)
    if raw is None or raw.dtype != np.uint16:
        sys.exit(f"cannot read 16-bit depth {path}")
    mm = np.round(raw.astype(np.float64) * (1000.0 / scale))
    mm[np.isin(raw, invalid)] = 0
    return np.clip(mm, 0, 65535).astype(np.uint16)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("src")
    parser.add_argument("out")
    parser.add_argument("--frames", type=int, default=0, help="at most this many frames (0: all)")
    parser.add_argument("--start", type=int, default=0, help="first frame index")
    parser.add_argument("--jpeg-quality", type=int, default=92)
    parser.add_argument("--raw", action="store_true", help="sensor_msgs/Image instead of compressed")
    args = parser.parse_args()

    try:
        info = tum.read_dataset_info(args.src)
    except tum.DatasetError as error:
        sys.exit(str(error))
    scale = info["depth_scale"]
    invalid = info["depth_invalid"]
    if not info["depth_registered_to_rgb"]:
        sys.exit("depth is not registered to colour in this dataset: the bag would claim it is")
    rows = tum.read_associations(args.src, strict=True)[args.start:]
    if args.frames > 0:
        rows = rows[: args.frames]
    if not rows:
        sys.exit("no frames")

    size = 0
    with rosbag.Bag(args.out, "w") as bag:
        for seq, (t_rgb, rgb_file, t_depth, depth_file) in enumerate(rows):
            stamp_rgb, stamp_depth = rospy.Time.from_sec(float(t_rgb)), rospy.Time.from_sec(float(t_depth))
            rgb_path, depth_path = os.path.join(args.src, rgb_file), os.path.join(args.src, depth_file)
            mm = depth_millimetres(depth_path, scale, invalid)
            if args.raw:
                bgr = cv2.imread(rgb_path, cv2.IMREAD_COLOR)
                colour = Image(height=bgr.shape[0], width=bgr.shape[1], encoding="bgr8", is_bigendian=0,
                               step=bgr.shape[1] * 3, data=bgr.tobytes())
                depth = Image(height=mm.shape[0], width=mm.shape[1], encoding="16UC1", is_bigendian=0,
                              step=mm.shape[1] * 2, data=mm.tobytes())
                colour_topic, depth_topic = "camera/rgb/image_raw", "camera/depth_registered/image_raw"
            else:
                if rgb_file.lower().endswith((".jpg", ".jpeg")):
                    with open(rgb_path, "rb") as f:
                        jpeg = f.read()
                else:
                    bgr = cv2.imread(rgb_path, cv2.IMREAD_COLOR)
                    if bgr is None:
                        sys.exit(f"cannot read {rgb_path}")
                    jpeg = cv2.imencode(".jpg", bgr, [cv2.IMWRITE_JPEG_QUALITY, args.jpeg_quality])[1].tobytes()
                colour = CompressedImage(format="bgr8; jpeg compressed bgr8", data=jpeg)
                png = cv2.imencode(".png", mm, [cv2.IMWRITE_PNG_COMPRESSION, 9])[1].tobytes()
                # compressed_depth_image_transport's header: int32 format, float32 depth quantisation A, B.
                depth = CompressedImage(format="16UC1; compressedDepth png", data=struct.pack("<iff", 0, 0.0, 0.0) + png)
                colour_topic = "camera/rgb/image_raw/compressed"
                depth_topic = "camera/depth_registered/image_raw/compressedDepth"
            for msg, stamp in ((colour, stamp_rgb), (depth, stamp_depth)):
                msg.header.stamp, msg.header.seq, msg.header.frame_id = stamp, seq, FRAME_ID
            bag.write("camera/rgb/camera_info", camera_info(info, stamp_rgb, seq), stamp_rgb)
            bag.write(depth_topic, depth, stamp_depth)
            bag.write(colour_topic, colour, stamp_rgb)
            size += len(colour.data) + len(depth.data)

        first, last = float(rows[0][0]) - 1.0, float(rows[-1][0]) + 1.0
        gt_name = info.get("groundtruth") or "groundtruth.txt"
        gt_out = os.path.splitext(args.out)[0] + ".groundtruth.txt"
        poses = 0
        with open(os.path.join(args.src, gt_name)) as f, open(gt_out, "w") as g:
            g.write(f"# ground truth of {os.path.basename(os.path.normpath(args.src))} for the frames in "
                    f"{os.path.basename(args.out)}: t tx ty tz qx qy qz qw (camera optical frame in world)\n")
            for line in f:
                fields = line.split()
                if line.startswith("#") or len(fields) < 8 or not first <= float(fields[0]) <= last:
                    continue
                g.write(line if line.endswith("\n") else line + "\n")
                if not float(rows[0][0]) <= float(fields[0]) <= float(rows[-1][0]):
                    continue  # the bag itself spans the frames only, so playback starts with the first frame
                t, tx, ty, tz, qx, qy, qz, qw = (float(v) for v in fields[:8])
                pose = PoseStamped()
                pose.header.stamp, pose.header.frame_id = rospy.Time.from_sec(t), "world"
                pose.pose.position.x, pose.pose.position.y, pose.pose.position.z = tx, ty, tz
                pose.pose.orientation.x, pose.pose.orientation.y = qx, qy
                pose.pose.orientation.z, pose.pose.orientation.w = qz, qw
                bag.write("groundtruth/pose", pose, pose.header.stamp)
                poses += 1
    print(f"wrote {len(rows)} frames ({size / 1e6:.1f} MB of images) and {poses} ground-truth poses to {args.out}; "
          f"ground truth also in {gt_out}")


if __name__ == "__main__":
    main()
