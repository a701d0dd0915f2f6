"""A made-up Kinect for the nodelet tests: a textured wall 1.5 m in front of the camera, published as
camera/rgb/image_raw (bgr8), camera/depth_registered/image_raw (16UC1 [mm]) and camera/rgb/camera_info, with
faults on request. The texture shifts by a few pixels per frame, so the estimator sees motion."""
import time

import numpy as np
import rospy
from sensor_msgs.msg import CameraInfo, Image

WIDTH, HEIGHT = 640, 480
FX = FY = 525.0
CX, CY = 319.5, 239.5
FRAME_ID = "camera_rgb_optical_frame"


def _texture():
    rng = np.random.RandomState(7)
    blocks = rng.randint(0, 256, size=(HEIGHT // 8 + 2, (WIDTH + 400) // 8 + 2), dtype=np.uint8)
    return np.kron(blocks, np.ones((8, 8), dtype=np.uint8))


class SyntheticCamera:
    def __init__(self):
        self.rgb_pub = rospy.Publisher("camera/rgb/image_raw", Image, queue_size=5)
        self.depth_pub = rospy.Publisher("camera/depth_registered/image_raw", Image, queue_size=5)
        self.info_pub = rospy.Publisher("camera/rgb/camera_info", CameraInfo, queue_size=5)
        self.texture = _texture()
        self.seq = 0

    def wait_for_subscribers(self, timeout=20.0):
        """Waits [s, wall] until the front-end subscribed to colour and depth (it subscribes lazily)."""
        deadline = time.time() + timeout
        while not rospy.is_shutdown() and time.time() < deadline:
            if self.rgb_pub.get_num_connections() > 0 and self.depth_pub.get_num_connections() > 0:
                time.sleep(0.5)  # camera_info is subscribed in the same callback
                return True
            time.sleep(0.05)
        return False

    def info(self, stamp):
        msg = CameraInfo()
        msg.header.stamp, msg.header.frame_id = stamp, FRAME_ID
        msg.width, msg.height = WIDTH, HEIGHT
        msg.distortion_model = "plumb_bob"
        msg.D = [0.0] * 5
        msg.K = [FX, 0.0, CX, 0.0, FY, CY, 0.0, 0.0, 1.0]
        msg.R = [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]
        msg.P = [FX, 0.0, CX, 0.0, 0.0, FY, CY, 0.0, 0.0, 0.0, 1.0, 0.0]
        return msg

    def colour(self, stamp, shift, encoding="bgr8"):
        grey = self.texture[:HEIGHT, shift:shift + WIDTH]
        msg = Image(height=HEIGHT, width=WIDTH, encoding=encoding, is_bigendian=0)
        msg.header.stamp, msg.header.frame_id = stamp, FRAME_ID
        if encoding == "yuv422":
            msg.step, msg.data = WIDTH * 2, np.repeat(grey, 2, axis=1).tobytes()
        else:
            msg.step, msg.data = WIDTH * 3, np.repeat(grey[:, :, None], 3, axis=2).tobytes()
        return msg

    def depth(self, stamp, width=WIDTH, height=HEIGHT, encoding="16UC1", value=1.5):
        msg = Image(height=height, width=width, encoding=encoding, is_bigendian=0)
        msg.header.stamp, msg.header.frame_id = stamp, FRAME_ID
        if encoding == "32FC1":
            msg.step, msg.data = width * 4, np.full((height, width), value, np.float32).tobytes()
        else:
            msg.step = width * 2
            msg.data = np.full((height, width), int(round(value * 1000)), np.uint16).tobytes()
        return msg

    def publish(self, stamp, shift=0, info=True, colour=None, depth=None):
        """Publishes one frame (camera_info first, as drivers do); `colour`/`depth` replace the good images."""
        colour = colour if colour is not None else self.colour(stamp, shift)
        depth = depth if depth is not None else self.depth(stamp)
        for m in (colour, depth):
            m.header.seq = self.seq
        self.seq += 1
        if info:
            self.info_pub.publish(self.info(stamp))
        self.depth_pub.publish(depth)
        self.rgb_pub.publish(colour)
