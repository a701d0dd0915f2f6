"""Helpers of the MapServer rostests: a synthetic organised depth cloud of a wall and a floor, camera
poses, and a reader of OctoMap's binary tree stream (to count leaves without octomap bindings)."""
import math
import struct

from geometry_msgs.msg import PoseStamped
from sensor_msgs.msg import PointCloud2, PointField

WIDTH, HEIGHT = 64, 48        # [px]
FX = FY = 50.0                # [px]: ~65 x 51 deg field of view
CX, CY = (WIDTH - 1) / 2.0, (HEIGHT - 1) / 2.0
CAMERA_Z = 0.6                # [m] height of the camera in the fixed frame
WALL_X = 2.05                 # [m] the wall is the plane x = WALL_X for |y| <= WALL_HALF_WIDTH
WALL_HALF_WIDTH = 1.0         # [m]
WALL_TOP = 1.5                # [m]
FLOOR_Z = 0.02                # [m] the floor plane, below projected_min_z (0.1 m)

# Columns: the optical frame's x (right), y (down), z (forward) in the z-up fixed frame, camera
# looking along +x.
WORLD_R_OPTICAL = ((0.0, 0.0, 1.0),
                   (-1.0, 0.0, 0.0),
                   (0.0, -1.0, 0.0))
# The same rotation as a quaternion (x, y, z, w).
OPTICAL_QUATERNION = (-0.5, 0.5, -0.5, 0.5)


def _hit(origin, direction, wall_x):
    """Range factor t of the first surface along origin + t * direction, or None."""
    best = None
    if direction[0] > 1e-9:
        t = (wall_x - origin[0]) / direction[0]
        y, z = origin[1] + t * direction[1], origin[2] + t * direction[2]
        if abs(y) <= WALL_HALF_WIDTH and FLOOR_Z <= z <= WALL_TOP:
            best = t
    if direction[2] < -1e-9:
        t = (FLOOR_Z - origin[2]) / direction[2]
        x = origin[0] + t * direction[0]
        if x < wall_x and (best is None or t < best):
            best = t
    return best


def make_cloud(stamp, position, frame_id='camera_depth_optical_frame', wall_x=WALL_X, point_step=16):
    """Organised cloud (float32 x y z, padded to point_step bytes) seen by a camera at `position`
    [m] looking along +x; pixels that see nothing are NaN."""
    nan = float('nan')
    data = bytearray()
    pad = b'\0' * (point_step - 12)
    for v in range(HEIGHT):
        for u in range(WIDTH):
            d = ((u - CX) / FX, (v - CY) / FY, 1.0)  # optical ray, z = 1
            world = tuple(sum(WORLD_R_OPTICAL[r][c] * d[c] for c in range(3)) for r in range(3))
            t = _hit(position, world, wall_x)
            point = (nan, nan, nan) if t is None else (t * d[0], t * d[1], t * d[2])
            data += struct.pack('<fff', *point) + pad
    cloud = PointCloud2()
    cloud.header.stamp = stamp
    cloud.header.frame_id = frame_id
    cloud.height, cloud.width = HEIGHT, WIDTH
    cloud.fields = [PointField(name=n, offset=4 * i, datatype=PointField.FLOAT32, count=1)
                    for i, n in enumerate('xyz')]
    cloud.is_bigendian = False
    cloud.point_step = point_step
    cloud.row_step = point_step * WIDTH
    cloud.data = bytes(data)
    cloud.is_dense = False
    return cloud


def make_pose(stamp, position, frame_id='odom'):
    pose = PoseStamped()
    pose.header.stamp = stamp
    pose.header.frame_id = frame_id
    pose.pose.position.x, pose.pose.position.y, pose.pose.position.z = position
    q = pose.pose.orientation
    q.x, q.y, q.z, q.w = OPTICAL_QUATERNION
    return pose


def camera_position(i):
    """Camera positions of the test frames: a slow sideways move at CAMERA_Z."""
    return (0.0, 0.05 * i, CAMERA_Z)


def to_bytes(int8_data):
    """int8[] of a message (a sequence of signed ints in rospy) -> bytes."""
    if isinstance(int8_data, (bytes, bytearray)):
        return bytes(int8_data)
    return bytes(b & 0xff for b in int8_data)


def count_binary_leaves(stream):
    """(occupied, free) leaves of an OctoMap binary tree stream. Each node is two bytes, two bits
    per child 0..7 (low bits first): 01 occupied leaf, 10 free leaf, 11 inner node, 00 unknown;
    the inner children follow depth first, in child order."""
    if not stream:
        return 0, 0
    counts = [0, 0]
    position = [0]

    def read_node():
        if position[0] + 2 > len(stream):
            raise ValueError('truncated binary octree stream')
        bits = stream[position[0]] | (stream[position[0] + 1] << 8)
        position[0] += 2
        inner = []
        for child in range(8):
            code = (bits >> (2 * child)) & 3
            if code == 3:
                inner.append(child)
            elif code == 2:
                counts[0] += 1   # bit 2i+1 alone: occupied
            elif code == 1:
                counts[1] += 1   # bit 2i alone: free
        for _ in inner:
            read_node()

    read_node()
    if position[0] != len(stream):
        raise ValueError('%d bytes after the binary octree stream' % (len(stream) - position[0]))
    return counts[0], counts[1]


def read_bt_file(path):
    """(first header line, resolution [m], tree stream bytes) of a .bt file."""
    with open(path, 'rb') as f:
        content = f.read()
    first_line = content.split(b'\n', 1)[0].decode('ascii', 'replace')
    header_end = content.index(b'\ndata\n')
    resolution = None
    for line in content[:header_end].split(b'\n'):
        if line.startswith(b'res '):
            resolution = float(line.split()[1])
    return first_line, resolution, content[header_end + len(b'\ndata\n'):]


def grid_cell(grid, x, y):
    """Value of the OccupancyGrid cell holding (x, y) [m], or None outside the grid."""
    info = grid.info
    i = int(math.floor((x - info.origin.position.x) / info.resolution))
    j = int(math.floor((y - info.origin.position.y) / info.resolution))
    if 0 <= i < info.width and 0 <= j < info.height:
        return grid.data[j * info.width + i]
    return None


def occupied_boxes(stream, resolution):
    """Occupied leaves of an OctoMap binary tree stream as ((x, y, z) centre [m], edge [m]) in the map frame.
    The root covers keys 0 .. 65535 per axis (key 32768 is the voxel at [0, resolution)); child i of a node takes
    the upper half in x when bit 0 of i is set, in y for bit 1, in z for bit 2 (OctoMap's computeChildIdx)."""
    boxes = []
    if not stream:
        return boxes
    position = [0]

    def read_node(origin, size):
        bits = stream[position[0]] | (stream[position[0] + 1] << 8)
        position[0] += 2
        half = size // 2
        inner = []
        for child in range(8):
            code = (bits >> (2 * child)) & 3
            child_origin = (origin[0] + (child & 1) * half, origin[1] + ((child >> 1) & 1) * half,
                            origin[2] + ((child >> 2) & 1) * half)
            if code == 3:
                inner.append(child_origin)
            elif code == 2:
                centre = tuple((k - 32768 + half / 2.0) * resolution for k in child_origin)
                boxes.append((centre, half * resolution))
        for child_origin in inner:
            read_node(child_origin, half)

    read_node((0, 0, 0), 65536)
    return boxes
