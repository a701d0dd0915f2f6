"""A simulated TurtleBot 2 (Kobuki + Kinect v1) in textured indoor scenes: scripted base trajectories and a
numpy ray caster of axis-aligned boxes that renders what the Kinect on the robot would see.

A test tool (nothing of the product uses it). Everything is plain numpy + OpenCV, no ROS.

Conventions: world frame z up, metres, radians. The base moves in the plane (x, y, theta). The camera is the
colour camera's optical frame (x right, y down, z forward) at the TurtleBot 2 mount of
launch/turtlebot2_kinect.urdf (base_footprint -> base_link -> camera_rgb_frame -> camera_rgb_optical_frame).
Depth images are registered to colour, as the Kinect driver publishes them.
"""

import glob
import math
import os
from dataclasses import dataclass, field
from typing import List, Optional, Sequence, Tuple

import cv2
import numpy as np

WIDTH, HEIGHT = 640, 480
#: Intrinsics of the rendered images. cx, cy are what the Kinect driver derives from the field of view
#: ((w - 1) / 2, (h - 1) / 2), so the camera_info the VO receives is exactly the rendering camera.
FX = FY = 525.0
CX, CY = 0.5 * (WIDTH - 1), 0.5 * (HEIGHT - 1)
FPS = 30.0

#: base_footprint -> camera_rgb_optical_frame of launch/turtlebot2_kinect.urdf: translation [m] of
#: base_joint (0, 0, 0.0102) + camera_rgb_joint (-0.087, -0.0125, 0.287); optical axes in the base frame.
MOUNT_TRANSLATION = np.array([-0.087, -0.0125, 0.0102 + 0.287])
MOUNT_ROTATION = np.array([[0.0, 0.0, 1.0],     # columns: optical x = -base y, optical y = -base z,
                           [-1.0, 0.0, 0.0],    # optical z = base x
                           [0.0, -1.0, 0.0]])
# Kinect v1 depth model. Disparity d = FB / z [px]; the sensor resolves 1/8 px of disparity, so depth steps grow
# with z^2; the disparity noise (DISPARITY_NOISE_PX) with the quantisation gives about 40 mm standard deviation
# at 5 m (METHOD.md: "about 40 mm at 5 m"), i.e. sigma_z ~ 1.5e-3 * z^2.
BASELINE = 0.075                 # [m] projector to IR camera
FB = FX * BASELINE               # [px m]
DISPARITY_STEP_PX = 1.0 / 8.0
DISPARITY_NOISE_PX = 0.05
MIN_RANGE, MAX_RANGE = 0.5, 6.0  # [m] (METHOD.md: reliable 0.7-6 m; nearer than ~0.5 m nothing is measured)
EDGE_JUMP = 0.04                 # relative depth jump between neighbours that makes both pixels invalid [-]
REGISTRATION_BORDER_PX = 8       # registered Kinect depth has no data in the leftmost columns
DROPOUT = 0.002                  # random invalid pixels [-]
RGB_READ_NOISE = 1.5             # [DN] standard deviation of the read noise
RGB_SHOT_NOISE = 0.1             # [DN] shot noise variance per DN of signal (sigma 4.7 DN at 200 DN)


def base_to_camera(x: float, y: float, theta: float) -> np.ndarray:
    """4x4 world -> camera optical frame pose T_world_camera of the base at (x, y, theta)."""
    c, s = math.cos(theta), math.sin(theta)
    r_wb = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    t = np.eye(4)
    t[:3, :3] = r_wb @ MOUNT_ROTATION
    t[:3, 3] = np.array([x, y, 0.0]) + r_wb @ MOUNT_TRANSLATION
    return t


def rotation_to_quaternion(r: np.ndarray) -> Tuple[float, float, float, float]:
    """(qx, qy, qz, qw) of a rotation matrix (Shepperd's method)."""
    tr = np.trace(r)
    if tr > 0.0:
        s = math.sqrt(tr + 1.0) * 2.0
        q = ((r[2, 1] - r[1, 2]) / s, (r[0, 2] - r[2, 0]) / s, (r[1, 0] - r[0, 1]) / s, 0.25 * s)
    elif r[0, 0] > r[1, 1] and r[0, 0] > r[2, 2]:
        s = math.sqrt(1.0 + r[0, 0] - r[1, 1] - r[2, 2]) * 2.0
        q = (0.25 * s, (r[0, 1] + r[1, 0]) / s, (r[0, 2] + r[2, 0]) / s, (r[2, 1] - r[1, 2]) / s)
    elif r[1, 1] > r[2, 2]:
        s = math.sqrt(1.0 + r[1, 1] - r[0, 0] - r[2, 2]) * 2.0
        q = ((r[0, 1] + r[1, 0]) / s, 0.25 * s, (r[1, 2] + r[2, 1]) / s, (r[0, 2] - r[2, 0]) / s)
    else:
        s = math.sqrt(1.0 + r[2, 2] - r[0, 0] - r[1, 1]) * 2.0
        q = ((r[0, 2] + r[2, 0]) / s, (r[1, 2] + r[2, 1]) / s, 0.25 * s, (r[1, 0] - r[0, 1]) / s)
    n = math.sqrt(sum(v * v for v in q))
    return tuple(v / n for v in q)


# ------------------------------------------------------------------------------------------------------------
# Textures from real photographs.

def photo_paths(repo_root: str) -> List[str]:
    """RGB photographs to texture the scene with: the shared data's real Kinect frames (../shared/data beside
    the repository) when present, else the repository's own sample frames (bags/)."""
    shared = os.path.join(os.path.dirname(os.path.abspath(repo_root)), "shared", "data")
    found: List[str] = []
    for pattern in ("tum_fr1_rpy_a/rgb/*.png", "7scenes_redkitchen_a/rgb/*.png", "7scenes_redkitchen_a/rgb/*.jpg",
                    "open3d_rgbd_samples/color/*.jpg", "open3d_rgbd_samples/color/*.png"):
        found += sorted(glob.glob(os.path.join(shared, pattern)))
    if len(found) < 8:
        found = sorted(glob.glob(os.path.join(repo_root, "bags", "tum_fr1_rpy_sample", "rgb", "*")))
    if not found:
        raise RuntimeError("no photographs for textures (neither ../shared/data nor bags/tum_fr1_rpy_sample/rgb)")
    return found


TEXTURE_SIZE = 256  # texels per side of one photo; the texture repeats mirrored, so its period is twice this


def load_textures(paths: Sequence[str], count: int, seed: int) -> np.ndarray:
    """count periodic textures (count, 2S, 2S, 3) float32 in [0, 1] (linear albedo), each a 2 x 2 mosaic of crops of
    four different photos (so a wall repeats only every two tiles, and never as a mirror image), slightly blurred
    against aliasing at a distance."""
    rng = np.random.default_rng(seed)
    # Spread the picks over the photo list (neighbouring video frames look alike).
    picks = np.linspace(0, len(paths) - 1, count * 4 * 2).astype(int)
    rng.shuffle(picks)
    tiles = []
    for index in picks:
        image = cv2.imread(paths[index], cv2.IMREAD_COLOR)
        if image is None:
            continue
        h, w = image.shape[:2]
        side = min(h, w)
        x0 = int(rng.integers(0, w - side + 1))
        y0 = int(rng.integers(0, h - side + 1))
        tile = cv2.resize(image[y0:y0 + side, x0:x0 + side], (TEXTURE_SIZE, TEXTURE_SIZE),
                          interpolation=cv2.INTER_AREA)
        tiles.append(cv2.cvtColor(tile, cv2.COLOR_BGR2RGB).astype(np.float32) / 255.0)
        if len(tiles) == 4 * count:
            break
    if len(tiles) < 4 * count:
        raise RuntimeError(f"only {len(tiles)} readable photographs, need {4 * count}")
    textures = []
    for i in range(count):
        a, b, c, d = tiles[4 * i:4 * i + 4]
        mosaic = np.concatenate([np.concatenate([a, b], axis=1), np.concatenate([c, d], axis=1)], axis=0)
        mosaic = mosaic ** 2.2  # photo (sRGB) -> linear albedo
        padded = np.pad(mosaic, ((4, 4), (4, 4), (0, 0)), mode="wrap")  # periodic: blur across the wrap too
        textures.append(cv2.GaussianBlur(padded, (0, 0), 0.6)[4:-4, 4:-4])
    return np.stack(textures)


# ------------------------------------------------------------------------------------------------------------
# Scenes.

@dataclass
class Box:
    lo: Tuple[float, float, float]
    hi: Tuple[float, float, float]
    texel: float = 0.004      # [m] per texel (one photo covers TEXTURE_SIZE * texel metres)
    tint: Tuple[float, float, float] = (1.0, 1.0, 1.0)
    #: Texture contrast per face (0 x-low, 1 x-high, 2 y-low, 3 y-high, 4 z-low, 5 z-high): 1 the photo as it is,
    #: 0.1 a nearly plain painted surface (the albedo pulled towards its mean). None: 1 everywhere.
    face_contrast: Optional[Tuple[float, ...]] = None
    #: Copy the look (texture, texture offset, texel size, tint, contrast) of another box: index into
    #: [scene.room] + scene.boxes. Texture coordinates are world coordinates, so a copy translated by a multiple
    #: of the texture period (2 * TEXTURE_SIZE * texel) looks exactly the same.
    look_of: Optional[int] = None
    #: With look_of: which face of that box each of this box's six faces copies (None: the same face).
    look_faces: Optional[Tuple[int, int, int, int, int, int]] = None


@dataclass
class Lamp:
    position: Tuple[float, float, float]
    power: float              # irradiance at 1 m facing the lamp [-]
    #: (t_from, t_to, factor): the lamp's power is multiplied by factor between the two scenario times [s].
    switch: Optional[Tuple[float, float, float]] = None
    #: (x_min, x_max): the lamp lights only surfaces in this slab [m]. The ray caster has no shadows; this stands
    #: in for a wall between two rooms (each room's lamps light that room alone). None: everywhere.
    x_range: Optional[Tuple[float, float]] = None


@dataclass
class Scene:
    name: str
    room: Box                 # the camera is inside; its inner faces are the walls, floor and ceiling
    boxes: List[Box]
    lamps: List[Lamp]
    ambient: float = 0.25
    exposure: float = 1.0     # fixed camera gain [-]
    auto_exposure: bool = False
    auto_exposure_target: float = 0.35   # mean linear brightness auto exposure aims for [-]
    auto_exposure_tau: float = 0.6       # [s] time constant of the auto exposure (lags a lighting change)
    texture_seed: int = 1
    #: Exposure time [s] for motion blur: the colour image is smeared along the image motion of the camera's
    #: rotation during the exposure (translation's blur is negligible at these speeds and ranges). 0: none.
    shutter_s: float = 0.0


def living_room() -> Scene:
    """A 7 x 6 x 2.6 m textured room with furniture-sized boxes on every side; one lamp near a wall over-exposes
    it, a dim corner under-exposes."""
    room = Box((0.0, 0.0, 0.0), (7.0, 6.0, 2.6), texel=0.005)
    boxes = [
        Box((0.0, 0.3, 0.0), (0.9, 2.4, 0.85), 0.003, (1.0, 0.9, 0.8)),    # sofa against the west wall
        Box((0.2, 4.0, 0.0), (0.7, 5.8, 1.9), 0.004),                      # bookshelf
        Box((2.5, 5.4, 0.0), (4.3, 6.0, 0.6), 0.003, (0.9, 1.0, 0.9)),     # low cabinet, north wall
        Box((3.0, 5.5, 0.9), (4.0, 5.9, 1.5), 0.0025),                     # a television-sized box on the wall
        Box((6.3, 3.5, 0.0), (7.0, 5.5, 2.0), 0.004, (0.8, 0.8, 1.0)),     # wardrobe, east wall
        Box((6.4, 0.5, 0.0), (7.0, 1.6, 1.1), 0.003),                      # dresser
        Box((4.4, 0.0, 0.0), (5.8, 0.5, 0.75), 0.003, (1.0, 1.0, 0.85)),   # desk, south wall
        Box((4.7, 0.1, 0.75), (5.2, 0.35, 1.15), 0.002),                   # a monitor on it
        Box((1.8, 0.0, 0.0), (2.6, 0.45, 1.3), 0.003),                     # chest of drawers
        Box((5.2, 2.6, 0.0), (5.9, 3.3, 0.45), 0.003, (0.9, 0.85, 0.8)),   # coffee table
    ]
    lamps = [Lamp((6.6, 0.4, 1.8), 1.4), Lamp((3.5, 3.0, 2.5), 2.2)]
    return Scene("living_room", room, boxes, lamps, ambient=0.18, exposure=1.3)


def corridor() -> Scene:
    """A 16 x 2.2 x 2.6 m corridor with door-sized recesses simulated by boxes along the walls and ceiling lights;
    the lights of the far half go off 12 s into the run and auto exposure catches up (mixed lighting)."""
    room = Box((0.0, 0.0, 0.0), (16.0, 2.2, 2.6), texel=0.005)
    boxes = []
    for i, x in enumerate(np.arange(1.5, 15.0, 2.2)):
        side_lo = (float(x), 0.0, 0.0) if i % 2 == 0 else (float(x), 2.0, 0.0)
        side_hi = (float(x) + 0.9, 0.2, 2.0) if i % 2 == 0 else (float(x) + 0.9, 2.2, 2.0)
        boxes.append(Box(side_lo, side_hi, 0.003))                        # doors and cupboards
    boxes.append(Box((6.0, 1.7, 0.0), (6.5, 2.0, 1.1), 0.003))            # a cabinet
    boxes.append(Box((10.0, 0.2, 0.0), (10.6, 0.6, 0.9), 0.003))          # a bin / box
    lamps = [Lamp((float(x), 1.1, 2.5), 0.9, (12.0, 1e9, 0.1) if x > 7.0 else None) for x in np.arange(1.0, 16.0, 2.5)]
    return Scene("corridor", room, boxes, lamps, ambient=0.08, exposure=1.5, auto_exposure=True, texture_seed=2)


def dim_living_room() -> Scene:
    """The living room for the revisit circuit, made hard for the VO: the ceiling lamp dimmed and moved to the
    south-east, so the north-west half lies in the dark (one lamp by the dresser stays bright), the north and
    west walls and the wardrobe plain painted surfaces with little texture, a faint carpet and a plain ceiling
    (the furniture carries most of the texture), and a 12 ms exposure that blurs the colour image while the
    robot turns."""
    base = living_room()
    # Faces: west and north walls nearly plain paint, the floor a faint carpet, the ceiling plain.
    room = Box(base.room.lo, base.room.hi, base.room.texel, face_contrast=(0.08, 1.0, 1.0, 0.08, 0.2, 0.2))
    boxes = list(base.boxes)
    wardrobe = boxes[4]
    boxes[4] = Box(wardrobe.lo, wardrobe.hi, wardrobe.texel, wardrobe.tint, face_contrast=(0.2,) * 6)
    lamps = [Lamp((6.6, 0.4, 1.8), 1.4), Lamp((5.0, 1.5, 2.5), 0.5)]
    return Scene("dim_living_room", room, boxes, lamps, ambient=0.02, exposure=1.3, shutter_s=0.012)


#: The twin rooms' pitch along x [m]: room B is room A moved by this. Two periods of the room's texture
#: (2 * TEXTURE_SIZE * 0.005 m) and a whole number of periods of every furniture texel used (0.005, 0.0025,
#: 0.002 m), so the translated copies are textured exactly alike.
TWIN_PITCH = 5.12
TWIN_ROOM = (4.72, 5.0, 2.6)   # [m] inside of each room (x, y, z); a 0.4 m wall between them
TWIN_DOOR = (2.0, 3.0, 2.0)    # [m] the door in the wall: y from, y to, height


def twin_rooms() -> Scene:
    """Two identical furnished rooms side by side (room A x 0-4.72 m, room B x 5.12-9.84 m), joined by a door
    in the wall between them: the same boxes with the same textures and lamps, so a camera in B sees what it
    saw at the same place in A (perceptual aliasing); only views of the door differ (A's is in its east wall,
    B's in its west wall). The walls between the rooms copy the outer walls' look: A's east wall (the partition's
    west face) is the outer east wall's texture, B's west wall the outer west wall's."""
    width, depth, height = TWIN_ROOM
    room = Box((0.0, 0.0, 0.0), (TWIN_PITCH + width, depth, height), texel=0.005)
    furniture_a = [
        Box((0.0, 0.4, 0.0), (0.85, 2.0, 0.85), 0.0025, (1.0, 0.9, 0.8)),     # sofa, west wall
        Box((0.0, 3.6, 0.0), (0.45, 4.9, 1.9), 0.002),                       # bookshelf
        Box((1.6, 4.5, 0.0), (3.2, 5.0, 0.6), 0.0025, (0.9, 1.0, 0.9)),      # low cabinet, north wall
        Box((2.0, 4.7, 0.9), (2.9, 5.0, 1.5), 0.002),                        # a television on the wall
        Box((1.8, 0.0, 0.0), (2.6, 0.45, 1.3), 0.0025),                      # chest of drawers, south wall
        Box((3.3, 0.0, 0.0), (4.5, 0.5, 0.75), 0.0025, (1.0, 1.0, 0.85)),    # desk
        Box((3.6, 0.1, 0.75), (4.1, 0.35, 1.15), 0.002),                     # a monitor on it
        Box((4.1, 3.8, 0.0), (4.6, 4.4, 1.2), 0.005, (0.85, 0.9, 1.0)),      # a cupboard by the wall
    ]
    n = len(furniture_a)
    furniture_b = [Box((b.lo[0] + TWIN_PITCH, b.lo[1], b.lo[2]), (b.hi[0] + TWIN_PITCH, b.hi[1], b.hi[2]), b.texel,
                       b.tint, look_of=1 + i) for i, b in enumerate(furniture_a)]
    door_lo, door_hi, door_height = TWIN_DOOR
    # The wall's west face (x-low, in room A) looks like the outer east wall (room face 1), its east face like
    # the outer west wall (room face 0); its other faces continue the room's.
    wall_faces = (1, 0, 2, 3, 4, 5)
    wall = [Box((width, 0.0, 0.0), (TWIN_PITCH, door_lo, height), 0.005, look_of=0, look_faces=wall_faces),
            Box((width, door_hi, 0.0), (TWIN_PITCH, depth, height), 0.005, look_of=0, look_faces=wall_faces),
            Box((width, door_lo, door_height), (TWIN_PITCH, door_hi, height), 0.005, look_of=0,
                look_faces=wall_faces)]
    lamps = []
    for shift in (0.0, TWIN_PITCH):
        reach = (shift, shift + width)
        lamps += [Lamp((2.4 + shift, 2.5, 2.5), 1.8, x_range=reach), Lamp((0.6 + shift, 0.6, 1.8), 0.7, x_range=reach)]
    return Scene("twin_rooms", room, furniture_a + furniture_b + wall, lamps, ambient=0.15, exposure=1.3,
                 texture_seed=3)


# ------------------------------------------------------------------------------------------------------------
# Trajectories: the base pose (x, y, theta) as a function of time, driven like the Kobuki with trapezoidal
# velocity profiles within the thesis's speed limits.

@dataclass
class Trajectory:
    times: np.ndarray         # [s], uniformly sampled at `rate`
    poses: np.ndarray         # (N, 3) x, y, theta [m, m, rad], theta unwrapped
    rate: float

    def at(self, t: np.ndarray) -> np.ndarray:
        """Poses at times t (linear interpolation; clamped to the ends)."""
        return np.stack([np.interp(t, self.times, self.poses[:, i]) for i in range(3)], axis=1)


class TrajectoryBuilder:
    """Appends still periods, straight moves and in-place turns, integrated at `rate` Hz."""

    def __init__(self, start: Tuple[float, float, float], rate: float = 1000.0):
        self.rate = rate
        self.poses = [np.array(start, dtype=float)]

    def _append(self, linear: np.ndarray, angular: np.ndarray) -> None:
        dt = 1.0 / self.rate
        x, y, th = self.poses[-1]
        out = []
        for v, w in zip(linear, angular):
            mid = th + 0.5 * w * dt
            x += v * dt * math.cos(mid)
            y += v * dt * math.sin(mid)
            th += w * dt
            out.append((x, y, th))
        self.poses.extend(np.array(out))

    def _profile(self, distance: float, v_max: float, accel: float) -> np.ndarray:
        """Speeds per step of a trapezoidal (or triangular) profile covering |distance| exactly, signed."""
        d = abs(distance)
        if d == 0.0:
            return np.zeros(0)
        v_peak = min(v_max, math.sqrt(d * accel))
        t_ramp = v_peak / accel
        t_cruise = (d - v_peak * t_ramp) / v_peak
        total = 2.0 * t_ramp + t_cruise
        n = max(1, int(math.ceil(total * self.rate)))
        t = (np.arange(n) + 0.5) / self.rate * (total / (n / self.rate))
        v = np.minimum(np.minimum(t / t_ramp, (total - t) / t_ramp), 1.0) * v_peak
        v *= d / (v.sum() / self.rate)  # exact distance after discretisation
        return math.copysign(1.0, distance) * v

    def still(self, seconds: float) -> "TrajectoryBuilder":
        n = int(round(seconds * self.rate))
        self._append(np.zeros(n), np.zeros(n))
        return self

    def straight(self, distance: float, speed: float = 0.4, accel: float = 1.0) -> "TrajectoryBuilder":
        v = self._profile(distance, speed, accel)
        self._append(v, np.zeros_like(v))
        return self

    def turn(self, angle: float, rate: float = 0.5 * math.pi, accel: float = 3.0) -> "TrajectoryBuilder":
        w = self._profile(angle, rate, accel)
        self._append(np.zeros_like(w), w)
        return self

    def build(self) -> Trajectory:
        poses = np.array(self.poses)
        return Trajectory(np.arange(len(poses)) / self.rate, poses, self.rate)


# ------------------------------------------------------------------------------------------------------------
# Rendering.

def _pixel_rays() -> np.ndarray:
    u, v = np.meshgrid(np.arange(WIDTH, dtype=np.float64), np.arange(HEIGHT, dtype=np.float64))
    return np.stack([(u - CX) / FX, (v - CY) / FY, np.ones_like(u)], axis=-1).reshape(-1, 3)


@dataclass
class RenderedView:
    """A noise-free view: linear irradiance-times-albedo colour (H, W, 3) and depth z [m] (0 = no surface)."""
    linear_rgb: np.ndarray
    depth: np.ndarray


class Renderer:
    """Ray casts a Scene from camera poses. Every ray of a frame is one numpy batch; boxes one at a time."""

    def __init__(self, scene: Scene, repo_root: str):
        self.scene = scene
        self.rays_cam = _pixel_rays()                                   # (N, 3), z = 1: ray parameter = depth
        faces = 6 * (len(scene.boxes) + 1)
        self.textures = load_textures(photo_paths(repo_root), min(faces, 24), scene.texture_seed)
        rng = np.random.default_rng(scene.texture_seed + 100)
        # Every face (room faces 0..5, then 6 per box) gets a texture, an offset and the box's texel size and tint.
        # Texture values in 8 bits (sRGB-like, square root of linear), RGB packed into one uint32 per texel.
        encoded = np.round(np.sqrt(self.textures) * 255.0).astype(np.uint32)
        self.packed = (encoded[..., 0] | (encoded[..., 1] << 8) | (encoded[..., 2] << 16)).reshape(-1)
        self.texture_to_linear = np.float32(1.0 / 255.0)
        self.texture_means = self.textures.reshape(len(self.textures), -1, 3).mean(axis=1).astype(np.float32)
        self.face_texture = rng.integers(0, len(self.textures), faces)
        self.face_offset = rng.uniform(0, 2 * TEXTURE_SIZE, (faces, 2))
        all_boxes = [scene.room] + scene.boxes
        self.face_texel = np.repeat([b.texel for b in all_boxes], 6).astype(np.float64)
        self.face_tint = np.repeat(np.array([b.tint for b in all_boxes]), 6, axis=0)
        self.face_contrast = np.ones(faces, np.float32)
        for i, b in enumerate(all_boxes):
            if b.face_contrast is not None:
                self.face_contrast[6 * i:6 * i + 6] = b.face_contrast
        # Copies take their source's look after every random draw, so scenes without copies render as before.
        for i, b in enumerate(all_boxes):
            if b.look_of is None:
                continue
            source_faces = b.look_faces if b.look_faces is not None else tuple(range(6))
            for f, g in enumerate(source_faces):
                src, dst = 6 * b.look_of + g, 6 * i + f
                self.face_texture[dst] = self.face_texture[src]
                self.face_offset[dst] = self.face_offset[src]
                self.face_texel[dst] = self.face_texel[src]
                self.face_tint[dst] = self.face_tint[src]
                self.face_contrast[dst] = self.face_contrast[src]
        self.any_contrast = bool(np.any(self.face_contrast != 1.0))

    def render(self, camera_pose: np.ndarray, time_s: float) -> RenderedView:
        scene = self.scene
        r, origin = camera_pose[:3, :3], camera_pose[:3, 3]
        # Component arrays (not (N, 3)): numpy reduces along a short last axis slowly.
        dirs = [(self.rays_cam @ r[a]).astype(np.float32) for a in range(3)]   # world directions per axis
        inv = [1.0 / np.where(np.abs(d) < 1e-9, np.float32(1e-9), d) for d in dirs]
        n = dirs[0].shape[0]

        def slabs(box):
            lo = [(np.float32(box.lo[a] - origin[a])) * inv[a] for a in range(3)]
            hi = [(np.float32(box.hi[a] - origin[a])) * inv[a] for a in range(3)]
            return [np.minimum(l, h) for l, h in zip(lo, hi)], [np.maximum(l, h) for l, h in zip(lo, hi)]

        # The room: the ray leaves it through the face with the smallest exit distance.
        _, far = slabs(scene.room)
        best_t = np.minimum(np.minimum(far[0], far[1]), far[2])
        axis = np.where(far[0] == best_t, 0, np.where(far[1] == best_t, 1, 2))
        # Face index: axis * 2 + 1 on the high side of the axis.
        best_face = axis * 2 + (np.choose(axis, dirs) > 0)
        for b, box in enumerate(scene.boxes):
            rows, cols = self._footprint(box, camera_pose)
            if rows is None:
                continue
            sub = (rows[:, None] * WIDTH + cols[None, :]).reshape(-1)   # the pixels the box can cover
            lo = [np.float32(box.lo[a] - origin[a]) * inv[a][sub] for a in range(3)]
            hi = [np.float32(box.hi[a] - origin[a]) * inv[a][sub] for a in range(3)]
            near = [np.minimum(l, h) for l, h in zip(lo, hi)]
            t_enter = np.maximum(np.maximum(near[0], near[1]), near[2])
            t_exit = np.minimum(np.minimum(np.maximum(lo[0], hi[0]), np.maximum(lo[1], hi[1])),
                                np.maximum(lo[2], hi[2]))
            hit = (t_enter <= t_exit) & (t_enter > 1e-6) & (t_enter < best_t[sub])
            local = np.flatnonzero(hit)
            if local.size == 0:
                continue
            idx = sub[local]
            te = t_enter[local]
            ax = np.where(near[0][local] == te, 0, np.where(near[1][local] == te, 1, 2))
            best_t[idx] = te
            # Entering through the low side when the ray runs up that axis.
            best_face[idx] = 6 * (b + 1) + ax * 2 + (np.choose(ax, [d[idx] for d in dirs]) < 0)
        points = [np.float32(origin[a]) + best_t * dirs[a] for a in range(3)]
        local_face = best_face % 6
        face_axis = local_face // 2
        # Outward normal of a box face, inward normal of a room face: a signed unit vector along face_axis.
        sign = np.where(local_face % 2 == 1, 1.0, -1.0).astype(np.float32)
        sign = np.where(best_face < 6, -sign, sign)
        # Texture coordinates: the two world coordinates spanning the face.
        u_world = np.where(face_axis == 0, points[1], points[0])
        v_world = np.where(face_axis == 2, points[1], points[2])
        texel = self.face_texel[best_face]
        u = u_world / texel + self.face_offset[best_face, 0]
        v = v_world / texel + self.face_offset[best_face, 1]
        albedo = self._sample(self.face_texture[best_face], u, v)
        if self.any_contrast:
            # Towards the texture's mean albedo (a grey of the same brightness): a plain, low-texture surface.
            contrast = self.face_contrast[best_face][:, None]
            mean = self.texture_means[self.face_texture[best_face]]
            albedo = mean + contrast * (albedo - mean)
        albedo = albedo * self.face_tint[best_face].astype(np.float32)
        # Lambertian lighting from point lamps with inverse-square fall-off, plus ambient.
        irradiance = np.full(n, scene.ambient, np.float32)
        for lamp in scene.lamps:
            power = lamp.power
            if lamp.switch and lamp.switch[0] <= time_s < lamp.switch[1]:
                power *= lamp.switch[2]
            to_lamp = [np.float32(lamp.position[a]) - points[a] for a in range(3)]
            d2 = to_lamp[0] ** 2 + to_lamp[1] ** 2 + to_lamp[2] ** 2
            cos = np.choose(face_axis, to_lamp) * sign / np.sqrt(d2)
            light = np.float32(power) * np.clip(cos, 0.0, None) / np.maximum(d2, 0.05)
            if lamp.x_range is not None:
                # Surfaces exactly on the slab's bounds (the walls between rooms) count as inside.
                light = np.where((points[0] >= lamp.x_range[0] - 1e-3) & (points[0] <= lamp.x_range[1] + 1e-3),
                                 light, np.float32(0.0))
            irradiance += light
        colour = albedo * irradiance[:, None]
        depth = best_t.astype(np.float64)
        return RenderedView(colour.reshape(HEIGHT, WIDTH, 3), depth.reshape(HEIGHT, WIDTH))

    @staticmethod
    def _footprint(box: Box, camera_pose: np.ndarray):
        """Pixel rows and columns a box can cover: the bounding rectangle of its projected corners, or the whole
        image when a corner is behind the camera; (None, None) when it is out of view."""
        corners = np.array([[x, y, z] for x in (box.lo[0], box.hi[0]) for y in (box.lo[1], box.hi[1])
                            for z in (box.lo[2], box.hi[2])])
        local = (corners - camera_pose[:3, 3]) @ camera_pose[:3, :3]   # into the camera frame
        if np.any(local[:, 2] <= 0.05):
            if np.all(local[:, 2] <= 0.0):
                return None, None
            return np.arange(HEIGHT), np.arange(WIDTH)
        u = FX * local[:, 0] / local[:, 2] + CX
        v = FY * local[:, 1] / local[:, 2] + CY
        u0, u1 = max(int(np.floor(u.min())) - 1, 0), min(int(np.ceil(u.max())) + 2, WIDTH)
        v0, v1 = max(int(np.floor(v.min())) - 1, 0), min(int(np.ceil(v.max())) + 2, HEIGHT)
        if u0 >= u1 or v0 >= v1:
            return None, None
        return np.arange(v0, v1), np.arange(u0, u1)

    def _sample(self, texture: np.ndarray, u: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Bilinear lookup in the periodic textures: one gather per corner from RGB packed into uint32."""
        period = 2 * TEXTURE_SIZE
        u0 = np.floor(u)
        v0 = np.floor(v)
        fu = (u - u0).astype(np.float32)
        fv = (v - v0).astype(np.float32)
        iu0 = u0.astype(np.int64) % period
        iv0 = v0.astype(np.int64) % period
        iu1 = (iu0 + 1) % period
        row0 = (texture * period + iv0) * period
        row1 = (texture * period + (iv0 + 1) % period) * period
        weights = ((1 - fu) * (1 - fv), fu * (1 - fv), (1 - fu) * fv, fu * fv)
        out = np.zeros((u.shape[0], 3), np.float32)
        for index, w in zip((row0 + iu0, row0 + iu1, row1 + iu0, row1 + iu1), weights):
            packed = self.packed[index]
            for c in range(3):
                out[:, c] += w * ((packed >> (8 * c)) & 0xFF).astype(np.float32)
        out *= self.texture_to_linear
        return out * out  # back to linear albedo

class KinectModel:
    """Turns noise-free views into Kinect-like frames: 16UC1 depth [mm] with disparity noise and quantisation,
    range limits, invalid edges and dropouts; 8-bit RGB with exposure, clipping, gamma and sensor noise."""

    def __init__(self, scene: Scene, seed: int):
        self.scene = scene
        self.rng = np.random.default_rng(seed)
        self.gain = scene.exposure
        self.last_time: Optional[float] = None

    def depth_mm(self, depth: np.ndarray) -> np.ndarray:
        z = depth
        valid = (z >= MIN_RANGE) & (z <= MAX_RANGE)
        disparity = FB / np.where(valid, z, 1.0)
        disparity = disparity + DISPARITY_NOISE_PX * self.rng.standard_normal(z.shape, dtype=np.float32)
        disparity = np.round(disparity / DISPARITY_STEP_PX) * DISPARITY_STEP_PX
        noisy = FB / disparity
        # Depth edges: where neighbours differ by more than EDGE_JUMP relative, the sensor returns nothing.
        jump = np.zeros(z.shape, dtype=bool)
        dx = np.abs(np.diff(z, axis=1)) > EDGE_JUMP * np.minimum(z[:, 1:], z[:, :-1])
        dy = np.abs(np.diff(z, axis=0)) > EDGE_JUMP * np.minimum(z[1:], z[:-1])
        jump[:, 1:] |= dx
        jump[:, :-1] |= dx
        jump[1:] |= dy
        jump[:-1] |= dy
        jump = cv2.dilate(jump.astype(np.uint8), np.ones((3, 3), np.uint8)).astype(bool)
        valid &= ~jump
        valid &= self.rng.random(z.shape, dtype=np.float32) >= DROPOUT
        valid[:, :REGISTRATION_BORDER_PX] = False
        out = np.where(valid, np.round(noisy * 1000.0), 0.0)
        return np.clip(out, 0, 65535).astype(np.uint16)

    def rgb(self, linear_rgb: np.ndarray, time_s: float, yaw_rate: float = 0.0) -> np.ndarray:
        """yaw_rate [rad/s]: the base's turn rate during the exposure (motion blur when scene.shutter_s > 0)."""
        scene = self.scene
        if scene.shutter_s > 0.0:
            linear_rgb = motion_blur(linear_rgb, yaw_rate * scene.shutter_s)
        if scene.auto_exposure:
            # Auto exposure follows the scene brightness with a lag (a lighting change first mis-exposes).
            wanted = scene.auto_exposure_target / max(float(linear_rgb[::8, ::8].mean()), 1e-3)
            wanted = min(max(wanted, 0.2), 8.0)
            if self.last_time is None:
                self.gain = wanted
            else:
                alpha = 1.0 - math.exp(-max(time_s - self.last_time, 0.0) / scene.auto_exposure_tau)
                self.gain += alpha * (wanted - self.gain)
            self.last_time = time_s
        exposed = linear_rgb * self.gain
        value = np.clip(exposed, 0.0, 1.0) ** (1.0 / 2.2) * 255.0
        noise = self.rng.standard_normal(value.shape, dtype=np.float32)
        value = value + noise * np.sqrt(RGB_READ_NOISE ** 2 + RGB_SHOT_NOISE * value)
        value[exposed >= 1.0] = 255.0   # over-exposed: the pixel is full and reads its maximum, without noise
        return np.clip(np.round(value), 0, 255).astype(np.uint8)


def motion_blur(linear_rgb: np.ndarray, yaw_angle: float) -> np.ndarray:
    """The colour image smeared by a turn of yaw_angle [rad] about the world's vertical (the camera's -y axis)
    during the exposure: a horizontal box filter as long as the image shift FX * angle [px] (exact at the image
    centre, a slight underestimate towards the sides). Blurred in linear light, as the sensor integrates."""
    length = abs(FX * yaw_angle)
    if length < 1.0:
        return linear_rgb
    taps = int(math.ceil(length)) | 1
    kernel = np.ones((1, taps), np.float32)
    # The outer taps weigh the fraction of a pixel the shift covers beyond the whole ones.
    edge = 0.5 * (length - (taps - 2))
    kernel[0, 0] = kernel[0, -1] = max(edge, 0.0)
    kernel /= kernel.sum()
    return cv2.filter2D(linear_rgb.astype(np.float32), -1, kernel, borderType=cv2.BORDER_REPLICATE)
