# Parameters of the nodelet octomap_sink/MapServer (all private: load this file into the nodelet's
# namespace, e.g. <rosparam file="$(find octomap_sink)/config/map_server.yaml" command="load"/>
# inside its <node>). Values below are the defaults.
#
# Inputs (relative, remappable): vo/cloud (sensor_msgs/PointCloud2, organised, float32 x y z in the
# camera optical frame, NaN = no return) and vo/camera_pose (geometry_msgs/PoseStamped, that optical
# frame's pose in the fixed frame). They are paired by exact stamp; a cloud without a pose of its
# stamp (a frame the pose estimator did not track) is never inserted.
# Bad input (a cloud whose sizes, steps or offsets do not fit its data, non-float or non-consecutive x y z, a
# pose with a non-finite value or a quaternion whose norm is more than 0.01 from 1, a sensor outside the map's
# extent of +-32767 voxels per axis) is refused with a throttled warning naming the reason, counted in the
# diagnostics, and the next good pair is inserted. Points outside the map's extent or non-finite are skipped.
# Outputs (latched, rebuilt at most once per publish_period while subscribed): octomap_binary and
# octomap_full (kinect_vo_msgs/Octomap), occupied_cells_vis_array (visualization_msgs/MarkerArray),
# projected_map (nav_msgs/OccupancyGrid); map_server/frame_taken (std_msgs/Header, not latched): the stamp of each
# synchronised pair once inserted, refused or dropped (what a lock-step player waits for). Services:
# map_server/save_map, map_server/reset, map_server/get_map.
#
# The map follows the back-end: vo/keyframe_graph (kinect_vo_msgs/KeyframeGraph; the pose estimator's back-end
# publishes it when a keyframe is added or its corrected poses change). Every inserted frame's cloud is kept
# voxel-filtered (keyframes/*) for keyframes/ring_seconds; the clouds of the frames the graph names as keyframes
# (matched by stamp, whether the graph comes before or after the frame) are kept for good (at most
# keyframes/max_points x 12 bytes each; the graph names every keyframe, so clouds of keyframes it drops are
# forgotten). When the graph's revision changes (its poses moved), the map is rebuilt from the keyframe clouds at
# the corrected poses in a background thread at nice 19, and swapped in whole; frames that went into the map while
# it was rebuilt are re-inserted from their kept clouds at the new correction, so none is lost. A newer revision
# cancels a rebuild still running (at most 3 times in a row, then it is let finish). A rebuilt map holds only
# keyframe clouds, so it also replaces a map loaded from map_file. The first graph's revision is the baseline (no
# rebuild). A graph whose arrays disagree in length, with a non-finite or non-rotation pose, ids not strictly
# ascending, no header.frame_id, or a fixed_frame other than frame_id is ignored with a throttled warning.
# Frames: with a keyframe graph the map, its outputs and save_map's file are in the graph's header.frame_id (the
# corrected frame, map) and each live frame goes in at the graph's correction (map_T_fixed) x its vo/camera_pose;
# without one, in frame_id as before. map_server/save_map (and save_on_shutdown) write, once a graph came, the map
# rebuilt synchronously from the keyframe clouds at the latest graph's poses (deterministic: what
# kinect_vo_offline --backend on writes for the same frames), not the live map; otherwise the live map.
# map_server/reset forgets the keyframe clouds and the graph too.

# ---- map (sensor model); checked together, on a bad value all of them fall back to the defaults ----
resolution: 0.10          # double [m]: edge of a leaf voxel; a map_file's own resolution wins
max_range: 5.0            # double [m]: longer rays only clear space up to here, no hit; <= 0: no limit (then a ray
                          # costs its length in voxels, up to the map's extent: keep a limit on a robot)
min_range: 0.3            # double [m]: nearer points are dropped (Kinect v1 is unreliable below ~0.5 m)
prob_hit: 0.7             # double [-], (0.5, 1): occupancy probability given a hit; live (dynamic_reconfigure)
prob_miss: 0.4            # double [-], (0, 0.5): occupancy probability given a pass; live (dynamic_reconfigure)
clamping_thres_min: 0.12  # double [-], (0, 0.5): lower clamp of a voxel's probability
clamping_thres_max: 0.97  # double [-], (0.5, 1): upper clamp of a voxel's probability
discretize: true          # bool: snap end points to voxel centres and cast one ray per end voxel (faster)
downsample: true          # bool: keep one point per map voxel before ray casting

# ---- frames ----
frame_id: odom            # string: fixed frame (z up, REP-105 odom or map) of vo/camera_pose and of the keyframe graph's
                          # fixed_frame; poses in another frame are skipped; outputs are in it until a keyframe graph
                          # arrives, then in the graph's header.frame_id
sensor_frame_id: ""       # string: if set, clouds in another frame are skipped; empty: any

# ---- input ----
queue_size: 5             # int [messages]: subscriber and ExactTime synchroniser queue

# ---- keyframe clouds and the rebuild (checked together, on a bad value all three fall back to the defaults) ----
keyframes:
  voxel: 0.05             # double [m], >= 0.001: voxel of the kept clouds, one point (the first) per cube in the camera
                          # frame; the back-end's backend/cloud_voxel, so kinect_vo_offline --backend on keeps the same
  max_points: 4000        # int [points], >= 1: points per kept cloud at most, spread over the image (12 bytes each:
                          # 48 kB, so 10,000 keyframes take ~460 MiB); the back-end's backend/cloud_max_points
  ring_seconds: 3.0       # double [s], > 0: recent frames' clouds are kept this long by stamp, so a keyframe named
                          # after its frame went into the map finds its cloud (and one named before waits this long
                          # for it); 3 s at 30 Hz is ~90 clouds, ~4 MiB at most
rebuild:
  enabled: true           # bool: rebuild the map in the background when the keyframe graph's poses move; false: the
                          # live map stays as inserted (keyframe clouds are still kept and save_map still rebuilds)

# ---- outputs ----
publish_period: 1.0       # double [s]: outputs are rebuilt at most this often, only while subscribed and when the map changed
projected_min_z: 0.1      # double [m], fixed frame: lowest voxel centre that counts in projected_map (leaves out the floor); live
projected_max_z: 2.0      # double [m], fixed frame: highest voxel centre that counts in projected_map (leaves out the ceiling); live

# ---- files (.bt: occupancy only; .ot: full probabilities; "~/" is expanded) ----
output_directory: ""      # string: the only directory the map server writes into: map_server/save_map and
                          # save_on_shutdown paths are relative to it, and a path that resolves outside it
                          # ("..", an absolute path elsewhere, a symlink leading out) is refused with the reason.
                          # Created if missing. Empty: $ROS_HOME/kinect_vo (~/.ros/kinect_vo without ROS_HOME),
                          # the VO nodelet's default too; the launch files' out argument sets it.
map_file: ""              # string: map loaded at start (read from anywhere; relative: the nodelet manager's working
                          # directory, ROS_HOME under roslaunch); if unreadable or malformed, an error is logged
                          # and the map starts empty
save_on_shutdown: ""      # string: the map is written here (atomically, inside output_directory) when the nodelet
                          # is destroyed; empty: off

# ---- debugging ----
debug:
  publish_addresses: false  # bool: publish the address of every received cloud (kinect_vo_msgs/MessageAddress on
                            # map_server/debug/received_address) so a test can prove zero-copy inside one manager
