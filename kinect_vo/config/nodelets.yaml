# Parameters of the kinect_vo nodelets, all private (~), with their defaults. launch/pipeline.launch loads this
# file in the launch namespace, so each top-level key is the name the nodelet is loaded under there.
# Commented-out keys are unset by default (the value shown is what the code then uses).
# Topics are relative (remap them); frame ids never start with '/'.

feature_frontend:                 # kinect_vo/FeatureFrontend
  # Inputs (subscribed only while vo/feature_frame or vo/cloud has a subscriber):
  #   raw:        camera/rgb/image_raw (bgr8 | rgb8 | mono8 | bgra8 | rgba8),
  #               camera/depth_registered/image_raw (16UC1 or mono16 [mm], 0 invalid; 32FC1 [m], NaN invalid)
  #   compressed: camera/rgb/image_raw/compressed (JPEG/PNG), camera/depth_registered/image_raw/compressedDepth
  #               (16-bit PNG [mm], plain or compressed_depth_image_transport layout)
  #   camera/rgb/camera_info (the newest one is used for each frame; none yet: the frame is REJECTED)
  # Outputs: vo/feature_frame (kinect_vo_msgs/FeatureFrame, zero-copy in the manager),
  #          vo/cloud (sensor_msgs/PointCloud2, organised, camera optical frame, same stamp; only while subscribed)
  #          vo/features_image (sensor_msgs/Image bgr8, the colour image with the features drawn; only while subscribed)
  image_transport: raw            # string, raw | compressed: which image topics to subscribe
  queue_size: 2                   # int [messages]: subscriber and ApproximateTime queue (the workers take only the newest pair)
  workers: 2                      # int [-], 1..8: frames processed in parallel (published in arrival order); 2 lets
                                  #   the front-end keep up with 30 Hz on 2 cores, 1 saves memory
  opencv_threads: -1              # int [-]: cv::setNumThreads for the whole manager process; -1: leave OpenCV's default
  frame_id: ""                    # string: optical frame of the outputs; empty: the colour image's frame_id
                                  #   (camera_rgb_optical_frame if that is empty too)
  config: default                 # string: VO configuration, "default", "thesis" or a YAML file (loadVoConfig schema)
                                  #   (a file is read over "default" unless it says base: NAME, as kinect_vo_offline --config)
  # Overrides of that configuration: any key of config/default.yaml as <section>/<key> (an unknown key in a
  # section's namespace, a wrong type or an invalid value is an error: logged, and the nodelet runs "default").
  # The keys the front-end reads, with the default configuration's values; "(live)" ones are also in
  # dynamic_reconfigure (cfg/FeatureFrontend.cfg), under the name given:
  # --- generated from the schema (include/kinect_vo/vo_schema.h): kinect_vo_config --write-docs kinect_vo/config
  # mask/min_depth: 0.3           # double [m]: nearest usable depth (the Kinect v1 sees nothing below 0.5 m) (live)
  # mask/max_depth: 6.0           # double [m]: farthest usable depth (noise about 40 mm at 5 m) (live)
  # mask/erode_radius: 2          # int [px]: erosion of the valid-depth mask: keypoints stay off depth edges
  # contrast/clahe: "on"          # string, off | on | auto: CLAHE on the L channel; auto: only while the last frame
  #                               #   had fewer than auto_min_features features (true/false read as on/off) (live)
  # contrast/clip_limit: 3.0      # double [-]: CLAHE contrast limit (per-tile histogram clip, OpenCV's unit) (live)
  # contrast/tile_grid: 8         # int [-]: CLAHE tiles per image side
  # contrast/auto_min_features: 300 # int [-]: clahe auto: CLAHE while the last frame had fewer features than this
  # features/detector: "orb"      # string, orb | akaze | brisk: feature detector and descriptor; also sets the
  #                               #   default matching/max_distance
  # features/max_features: 500    # int [-]: feature cap per frame (the strongest responses are kept) (live)
  # features/orb_levels: 4        # int [-]: ORB pyramid levels
  # features/orb_scale: 1.2       # double [-]: ORB pyramid scale factor (the estimator scales guided_radius by it)
  # features/orb_fast_threshold: 20 # int [grey levels]: ORB FAST corner threshold (live)
  # features/undistort_keypoints: true # bool: undistort keypoint pixels before back-projection (TUM fr1: k1 = 0.26)
  # features/balance_cells: 0     # int [-]: spread the keypoints over a grid this many cells wide (0: off, the
  #                               #   strongest overall; 8 against strongly textured moving objects,
  #                               #   docs/robustness.md)
  # features/balance_oversample: 2.0 # double [-]: with balance_cells: candidates detected per kept feature
  # --- end of the generated list ---
  debug/publish_addresses: false  # bool: publish the address of every published feature frame on
                                  #   vo/debug/published_address (kinect_vo_msgs/MessageAddress), for the zero-copy test
  diagnostics/min_rate: 5.0       # double [Hz]: vo/feature_frame slower than this is a diagnostics warning
  diagnostics/max_rate: 60.0      # double [Hz]: faster than this is a warning
  diagnostics/max_delay: 1.0      # double [s]: feature frames older than this (vs ROS time) are a warning

pose_estimator:                   # kinect_vo/PoseEstimator
  # Input: vo/feature_frame (queue 1: a frame arriving while one is processed replaces the waiting one; the gap
  #   in frame_index is counted in vo/status dropped_frames).
  # Outputs: TF (see below), vo/odometry (nav_msgs/Odometry, pose in the fixed frame, twist in base_frame,
  #   covariance diagonal), vo/path (nav_msgs/Path of base_frame; with the back-end the corrected path, in
  #   map_frame, re-expressed whenever the back-end's corrections change), vo/status (kinect_vo_msgs/VoStatus, every
  #   frame; the back-end's fields at its end), vo/landmarks (sensor_msgs/PointCloud2 in the fixed frame),
  #   vo/camera_pose (geometry_msgs/PoseStamped of the camera optical frame in the fixed frame; only
  #   TRACKING/STATIC/RECOVERED).
  #   With the back-end (config backend/enabled; on in "default", off in "thesis"): vo/keyframe_graph
  #   (kinect_vo_msgs/KeyframeGraph, latched: the corrected keyframe poses in map_frame, the correction and the
  #   accepted loops; on every new keyframe and every new revision) and vo/loop_markers
  #   (visualization_msgs/MarkerArray in map_frame: "keyframes" SPHERE_LIST at the corrected keyframe positions,
  #   "loops" LINE_LIST of the accepted loop edges; only while subscribed), diagnostics "back-end" (keyframes,
  #   loops found / accepted / rejected, optimisations, revision, queue).
  #   REP-105 with the back-end: odom stays continuous and map -> odom carries the correction. Handheld
  #   (publish_map_to_odom false) the estimator publishes odom_frame -> base_frame (the raw VO) and map_frame ->
  #   odom_frame = the correction; with a base (publish_map_to_odom true) map_frame -> odom_frame = corrected
  #   map_T_base * (the base's odom -> base_frame)^-1, and vo/odometry and vo/landmarks (in map, the fixed frame)
  #   are corrected too, so they agree with TF. vo/camera_pose is always the raw VO in the fixed frame (the map
  #   server applies vo/keyframe_graph's correction).
  # Services: vo/reset (std_srvs/Trigger), vo/save_trajectory and vo/save_landmarks (kinect_vo_msgs/SaveFile).
  #   vo/save_trajectory DIR/NAME.EXT writes the trajectory there (with the back-end the corrected one, each pose
  #   re-expressed relative to its keyframe at the keyframe's corrected pose, in map_frame) and beside it
  #   DIR/NAME_vo.EXT (the raw odometry in the fixed frame) and, with the back-end, the pose graph in g2o's text
  #   format DIR/pose_graph.g2o (VERTEX_SE3:QUAT / EDGE_SE3:QUAT) and its pose-to-landmark references
  #   DIR/pose_graph_landmarks.txt ("id stamp landmark_id ..." per keyframe); for a NAME other than "trajectory"
  #   those two are DIR/NAME_pose_graph.g2o and DIR/NAME_pose_graph_landmarks.txt. Every file must resolve inside
  #   output_directory; the back-end's queue is emptied first.
  odom_frame: odom                # string: odometry frame
  map_frame: map                  # string: map frame: the fixed frame with publish_map_to_odom, and the corrected
                                  #   frame of the back-end (vo/path, vo/keyframe_graph, vo/loop_markers, map -> odom)
  base_frame: base_footprint      # string: robot base; the camera mount base_frame -> camera frame comes from TF (URDF)
  publish_tf: true                # bool: publish the transform below
  publish_map_to_odom: false      # bool: false: publish odom_frame -> base_frame (no base running; fixed frame = odom);
                                  #   true: a base owns odom -> base_frame, publish map_frame -> odom_frame (fixed frame = map)
  mount_timeout: 5.0              # double [s, wall]: wait this long for base_frame -> camera frame in TF, then use identity
                                  #   (frames meanwhile are REJECTED "waiting for the transform")
  odom_wait: 0.1                  # double [s, wall]: with publish_map_to_odom, wait this long for the base's odom ->
                                  #   base_frame at the frame's stamp, then use the newest one (warning)
  covariance/position: 1.0e-4     # double [m^2]: pose variance of x, y, z while tracking
  covariance/orientation: 1.0e-4  # double [rad^2]: pose variance of roll, pitch, yaw while tracking
  covariance/recovered_factor: 100.0  # double [-]: variances times this on a RECOVERED frame
  covariance/lost: 1.0e6          # double [m^2 | rad^2]: every variance while LOST, REJECTED or not initialised
  landmarks/publish_rate: 1.0     # double [Hz, stamp time]: vo/landmarks at most this often, only while subscribed
  landmarks/pcd_binary: true      # bool: vo/save_landmarks writes DATA binary (false: ascii)
  path/publish_rate: 2.0          # double [Hz, stamp time]: vo/path at most this often, only while subscribed
  path/max_poses: 10000           # int [-]: vo/path keeps the newest this many poses
  loop_markers/publish_rate: 1.0  # double [Hz, wall]: with the back-end, vo/loop_markers at most this often, only while
                                  #   subscribed; also how often vo/keyframe_graph and vo/path catch up with what the
                                  #   back-end's thread did between frames (<= 0: no markers,
                                  #   the rest at 1 Hz)
  backend/inline: false           # bool: with the back-end, process each keyframe (loop query, verification,
                                  #   optimisation) inside the frame's callback instead of on the back-end's own
                                  #   lower-priority thread: deterministic, for the lock-step mode (dataset.launch
                                  #   lockstep:=true sets it), where the graph then equals kinect_vo_offline
                                  #   --sequential; live runs keep it false so the VO never waits for the back-end
  trajectory/max_poses: 1000000   # int [-]: poses kept for vo/save_trajectory (64 B each: 64 MB, 9.3 h at 30 Hz);
                                  #   beyond it the oldest are dropped (logged, and noted in the saved header)
  # Memory that still grows with time: the landmark map keeps one pose record per frame (~160 B; keyframes keep
  # their observations). Measured with kinect_vo_offline --loops 40 --no-map on bags/tum_fr1_rpy_sample (2400
  # frames, rss.csv): +0.39 KB per frame, i.e. ~42 MB per hour at 30 Hz (was 2.2 KB per frame, 231 MB per hour,
  # before culled poses freed their observations); the landmarks themselves level off (~18k here). vo/reset
  # frees all of it.
  output_directory: ""            # string: vo/save_trajectory and vo/save_landmarks write only inside this directory
                                  #   (created if missing; relative request paths are relative to it); a path that
                                  #   resolves outside it ('..', a symlink, an absolute path elsewhere) is refused.
                                  #   "": $ROS_HOME/kinect_vo (~/.ros/kinect_vo without ROS_HOME); the launch files'
                                  #   out argument sets it
  landmark_map_file: ""           # string: PCD written by vo/save_landmarks (descriptors beside it, .desc) to localise
                                  #   in at start; the fixed frame is then that map's frame
  landmark_map/relocalise_frames: 90  # int [-]: frames without a match in the loaded map before starting afresh
  config: default                 # string: VO configuration, "default", "thesis" or a YAML file (loadVoConfig schema)
                                  #   (a file is read over "default" unless it says base: NAME, as kinect_vo_offline --config)
  # Overrides of that configuration: any key of config/default.yaml as <section>/<key> (an unknown key in a
  # section's namespace, a wrong type or an invalid value is an error: logged, and the nodelet runs "default").
  # Give the front-end and the estimator the same configuration: features/detector sets the default
  # matching/max_distance, features/orb_scale the guided search. The keys the estimator reads, with the default
  # configuration's values; "(live)" ones are also in dynamic_reconfigure (cfg/PoseEstimator.cfg), under the name
  # given (a live change rebuilds the estimator: its landmark map restarts, the published pose continues):
  # --- generated from the schema (include/kinect_vo/vo_schema.h): kinect_vo_config --write-docs kinect_vo/config
  # features/detector: "orb"      # string, orb | akaze | brisk: feature detector and descriptor; also sets the
  #                               #   default matching/max_distance
  # features/orb_scale: 1.2       # double [-]: ORB pyramid scale factor (the estimator scales guided_radius by it)
  # matching/max_distance: -1     # int [bits]: matches with a larger Hamming distance are dropped; negative: the
  #                               #   detector's default (ORB 35, AKAZE 70, BRISK 80) (live)
  # matching/guided: true         # bool: guided matching: compare each feature only with landmarks projected near it
  #                               #   by a constant-velocity pose guess
  # matching/guided_radius: 30.0  # double [px]: guided search radius around a feature at pyramid level 0
  # matching/guided_min_matches: 60 # int [-]: fewer guided matches: match again by brute force
  # ransac/base_size: 7           # int [-]: correspondences per hypothesis (the thesis tested 5-8 and chose 7)
  # ransac/inlier_threshold: 0.1  # double [m]: a correspondence is an inlier if |T*src - dst| is below this (live)
  # ransac/min_iterations: 20     # int [-]: hypotheses before the early stop may trigger (live)
  # ransac/max_iterations: 1000   # int [-]: hypotheses at most (live)
  # ransac/min_correspondences: 5 # int [-]: fewer matches: no estimate, LOST
  # ransac/min_inliers: 5         # int [-]: fewer inliers in the best hypothesis: no estimate, LOST (live)
  # ransac/seed: 42               # int [-]: random seed (runs are reproducible per seed)
  # ransac/early_stop: "adaptive" # string, running_mean | adaptive: running_mean (the thesis): stop when a hypothesis
  #                               #   beats the running mean inlier ratio; adaptive: once an all-inlier base was drawn
  #                               #   with probability confidence
  # ransac/confidence: 0.999      # double [-]: early_stop adaptive: probability of having drawn one all-inlier base
  # refine/enabled: true          # bool: refine the RANSAC pose by Gauss-Newton on noise-weighted reprojection and
  #                               #   depth residuals
  # refine/iterations: 8          # int [-]: Gauss-Newton steps at most
  # refine/pixel_sigma: 1.0       # double [px]: keypoint position noise at pyramid level 0
  # refine/depth_sigma_at_1m: 0.003 # double [m]: depth noise at 1 m; it grows with the depth squared
  # refine/huber: 2.0             # double [-]: residuals beyond this many sigmas count linearly
  # refine/inlier_sigmas: 4.0     # double [-]: after refinement, inliers have a normalised residual below this
  # refine/estimate_scales: false # bool: after a first pass, scale the pixel and depth sigmas by robust scales of
  #                               #   this frame's residuals (1.4826 x median absolute value, at least 20
  #                               #   observations) and refine again
  # refine/scale_bound: 4.0       # double [-]: estimate_scales: each factor stays within [1 / this, this]
  # refine/scaled_inlier_gate: false # bool: estimate_scales: judge the inliers after refinement in the measured
  #                                  #   sigmas
  # local_model/frames: 17        # int [-]: recent poses the local model is drawn from (1: frame to frame; thesis 17)
  # local_model/stride: 2         # int [-]: every stride-th recent pose is used
  # local_model/depth_weighted_fusion: true # bool: fuse repeated observations weighted by their inverse depth
  #                                         #   variance instead of the plain mean
  # local_model/keyframes: 6      # int [-]: also use the landmarks of this many keyframes nearest the predicted pose
  #                               #   (0: recent poses only)
  # local_model/keyframe_angle_deg: 10.0 # double [deg]: a pose farther than this and keyframe_distance from every
  #                                      #   keyframe becomes one
  # local_model/keyframe_distance: 0.15 # double [m]: the distance limit of the keyframe rule
  # local_model/cull_stale: true  # bool: forget landmarks no recent pose or keyframe holds (the map then grows with
  #                               #   new places, not with time)
  # local_model/keyframe_radius: 2.0 # double [m]: only keyframes this close to the predicted (while lost: the held)
  #                                  #   pose join the model (0: no limit)
  # gate/enabled: true            # bool: static gating: motion below both limits keeps the held pose (live:
  #                               #   gate_enabled)
  # gate/translation: 0.005       # double [m]: static gate translation limit (live: gate_translation)
  # gate/rotation_deg: 0.3        # double [deg]: static gate rotation limit (live: gate_rotation_deg)
  # planar/enabled: false         # bool: ground-robot planar mode: z, roll and pitch of the camera stay at the
  #                               #   mount's values (base_frame -> camera frame from TF), x, y and yaw follow the
  #                               #   measurement
  # planar/camera_height: 0.0     # double [m]: optical centre above the floor, used only when no mount is known
  #                               #   (offline runner)
  # planar/camera_pitch_deg: 0.0  # double [deg]: downward tilt of the optical axis, used only when no mount is known
  # backend/enabled: true         # bool: the back-end: keyframe pose graph, loop closure and optimisation; the
  #                               #   corrected poses go to map
  # backend/keyframe_distance: 0.2 # double [m]: a tracked frame this far from the last back-end keyframe becomes one
  # backend/keyframe_angle_deg: 10.0 # double [deg]: ... or one turned this far from it
  # backend/vocabulary_file: ""   # string: bag-of-words vocabulary for loops by appearance; empty: the package's
  #                               #   config/loop_vocabulary.voc
  # backend/loop_min_age_s: 3.0   # double [s]: keyframes younger than this are never loop candidates
  # backend/loop_min_score: 0.3   # double [-]: normalised appearance score (against the query's predecessor) a
  #                               #   candidate needs
  # backend/loop_candidates: 3    # int [-]: loop candidates verified per keyframe, by appearance and by pose each
  # backend/loop_search_radius: 1.0 # double [m]: older keyframes within this of the corrected pose are pose
  #                                 #   candidates
  # backend/loop_search_angle_deg: 45.0 # double [deg]: ... and turned at most this far from it
  # backend/loop_max_baseline: 0.3 # double [m]: a verified loop between keyframes farther apart than this is refused
  #                                #   (a wide-baseline match is measured worse than the odometry between them)
  # backend/verify_max_distance: 64 # int [bits]: loop verification: Hamming distance a match may have at most
  # backend/verify_ratio: 0.9     # double [-]: loop verification: best / second-best distance ratio a match must beat
  #                               #   (0: off)
  # backend/verify_inlier_threshold: 0.05 # double [m]: loop verification: RANSAC 3D inlier distance
  # backend/verify_ransac_iterations: 500 # int [-]: loop verification: RANSAC hypotheses at most
  # backend/verify_min_inliers: 20 # int [-]: loop verification: inliers after refinement a loop needs
  # backend/verify_min_inlier_ratio: 0.2 # double [-]: loop verification: inliers / matches a loop needs
  # backend/verify_seed: 7        # int [-]: loop verification: RANSAC seed (runs are reproducible)
  # backend/local_ba: false       # bool: local bundle adjustment over the newest keyframes and their landmarks
  # backend/local_ba_window: 8    # int [-]: keyframes in the local bundle adjustment
  # backend/cloud_voxel: 0.05     # double [m]: voxel of the per-keyframe cloud kept so that the map follows the
  #                               #   corrections
  # backend/cloud_max_points: 4000 # int [-]: points per keyframe cloud at most (12 bytes each)
  # --- end of the generated list ---
  base_motion_prior: true         # bool: with publish_map_to_odom (a base owns odom_frame -> base_frame), the base's
                                  #   motion since the previous frame, through the mount, moves the pose on frames the
                                  #   camera cannot measure (LOST, REJECTED) instead of holding it; tracked frames
                                  #   ignore it
  debug/publish_addresses: false  # bool: publish the address of every received feature frame on vo/debug/received_address
  diagnostics/min_rate: 5.0       # double [Hz]: vo/odometry slower than this is a diagnostics warning
  diagnostics/max_rate: 60.0      # double [Hz]: faster than this is a warning
  diagnostics/max_delay: 1.0      # double [s]: odometry older than this (vs ROS time) is a warning

dataset_player:                   # kinect_vo/DatasetPlayer
  # Outputs: camera/rgb/image_raw, camera/depth_registered/image_raw, camera/rgb/camera_info, base_odom
  #   (nav_msgs/Odometry from odometry.txt "t x y theta" [s m m rad], when the directory has one), player/done
  #   (std_msgs/Bool, latched: false while playing, true at the end), /clock (with publish_clock).
  # dataset: ""                   # string, required: TUM-format directory with associations.txt and dataset.yaml
  rate: 30.0                      # double [Hz, wall]: frames per second (the simulated sensor rate)
  start: 0                        # int [-]: first frame index
  end: -1                         # int [-]: one past the last frame index; -1: to the end
  loop: false                     # bool: start over at the end; stamps keep increasing (a revisit, not a reset)
  loop_count: 0                   # int [-]: passes to play with loop (0: until shut down)
  stamps: dataset                 # string, dataset | now: dataset stamps (+ stamp_offset, + one pass length per loop)
                                  #   or ros::Time::now()
  stamp_offset: 0.0               # double [s]: added to dataset stamps
  publish_clock: false            # bool: publish /clock from the stamps (set /use_sim_time true), like rosbag play --clock
  frame_id: camera_rgb_optical_frame  # string: frame of the images and camera_info (depth is registered to colour)
  colour_encoding: bgr8           # string, bgr8 | rgb8
  depth_encoding: 16UC1           # string, 16UC1 [mm] | 32FC1 [m, NaN invalid]
  preload: false                  # bool: decode every frame before playing (steady rate; ~1.5 MB per frame)
  wait_for_subscribers: true      # bool: start once colour and depth have subscribers
  start_delay: 0.0                # double [s, wall]: wait this long before the first frame
  shutdown_when_done: false       # bool: shut the manager down at the end (only when nothing else must be saved)
  odometry/frame_id: odom         # string: frame of base_odom
  odometry/child_frame_id: base_footprint  # string: child frame of base_odom
  odometry/publish_tf: false      # bool: also publish odom -> base_footprint from odometry.txt (then run the estimator
                                  #   with publish_map_to_odom: true)
  lockstep: false                 # bool: the next frame only when the last one is through the graph: its vo/status
                                  #   arrived and, for a tracked frame, lockstep_map_topic acknowledged it (rate becomes
                                  #   a ceiling); nothing drops. Use depth_encoding 32FC1: then the graph's input equals
                                  #   kinect_vo_offline's, bit for bit
  lockstep_timeout: 10.0          # double [s, wall]: a frame not through by then is reported (warning, count in the
                                  #   done line) and the next one goes
  lockstep_startup_timeout: 60.0  # double [s, wall]: longest wait before the first frame for the graph to be ready
                                  #   (vo/status published, every lockstep_ready_topics subscribed, the mount)
  lockstep_map_topic: ""          # string: std_msgs/Header per frame the map took (stamp = the cloud's); "": no map
                                  #   wait; nobody publishing it: no map wait either, with a warning
  lockstep_mount_frame: base_footprint  # string: before the first frame, wait until this player's TF has it ->
                                  #   frame_id (the estimator refuses frames until it knows the camera mount); "": no wait
  lockstep_mount_wait: 5.0        # double [s, wall]: at most this long (robot_state_publisher may have latched the
                                  #   transform before the player listened; the estimator then has it already)
  lockstep_ready_topics: [vo/feature_frame]  # list of strings: topics that must have a subscriber (per the master;
                                  #   for vo/status one besides this player) before the first frame
