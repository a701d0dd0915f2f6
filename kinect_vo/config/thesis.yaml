# kinect_vo configuration "thesis", every key of every section (the schema in
# include/kinect_vo/vo_schema.h). kinect_vo_offline --config and the nodelets' config parameter read it; a
# file may also give only some keys, over the named configuration of a `base: default` or `base: thesis` line.
name: thesis
mask:
  min_depth: 0.3                  # double [m]: nearest usable depth (the Kinect v1 sees nothing below 0.5 m)
  max_depth: 6.0                  # double [m]: farthest usable depth (noise about 40 mm at 5 m)
  erode_radius: 2                 # int [px]: erosion of the valid-depth mask: keypoints stay off depth edges
contrast:
  clahe: on                       # string, off | on | auto: CLAHE on the L channel; auto: only while the last frame
                                  #   had fewer than auto_min_features features (true/false read as on/off)
  clip_limit: 3.0                 # double [-]: CLAHE contrast limit (per-tile histogram clip, OpenCV's unit)
  tile_grid: 8                    # int [-]: CLAHE tiles per image side
  auto_min_features: 300          # int [-]: clahe auto: CLAHE while the last frame had fewer features than this
features:
  detector: orb                   # string, orb | akaze | brisk: feature detector and descriptor; also sets the
                                  #   default matching/max_distance
  max_features: 500               # int [-]: feature cap per frame (the strongest responses are kept)
  orb_levels: 8                   # int [-]: ORB pyramid levels
  orb_scale: 1.2                  # double [-]: ORB pyramid scale factor (the estimator scales guided_radius by it)
  orb_fast_threshold: 20          # int [grey levels]: ORB FAST corner threshold
  undistort_keypoints: false      # bool: undistort keypoint pixels before back-projection (TUM fr1: k1 = 0.26)
  balance_cells: 0                # int [-]: spread the keypoints over a grid this many cells wide (0: off, the
                                  #   strongest overall; 8 against strongly textured moving objects,
                                  #   docs/robustness.md)
  balance_oversample: 2.0         # double [-]: with balance_cells: candidates detected per kept feature
matching:
  max_distance: -1                # int [bits]: matches with a larger Hamming distance are dropped; negative: the
                                  #   detector's default (ORB 35, AKAZE 70, BRISK 80)
  guided: false                   # bool: guided matching: compare each feature only with landmarks projected near it
                                  #   by a constant-velocity pose guess
  guided_radius: 30.0             # double [px]: guided search radius around a feature at pyramid level 0
  guided_min_matches: 60          # int [-]: fewer guided matches: match again by brute force
ransac:
  base_size: 7                    # int [-]: correspondences per hypothesis (the thesis tested 5-8 and chose 7)
  inlier_threshold: 0.1           # double [m]: a correspondence is an inlier if |T*src - dst| is below this
  min_iterations: 60              # int [-]: hypotheses before the early stop may trigger
  max_iterations: 1000            # int [-]: hypotheses at most
  min_correspondences: 5          # int [-]: fewer matches: no estimate, LOST
  min_inliers: 5                  # int [-]: fewer inliers in the best hypothesis: no estimate, LOST
  seed: 42                        # int [-]: random seed (runs are reproducible per seed)
  early_stop: running_mean        # string, running_mean | adaptive: running_mean (the thesis): stop when a hypothesis
                                  #   beats the running mean inlier ratio; adaptive: once an all-inlier base was drawn
                                  #   with probability confidence
  confidence: 0.999               # double [-]: early_stop adaptive: probability of having drawn one all-inlier base
refine:
  enabled: false                  # bool: refine the RANSAC pose by Gauss-Newton on noise-weighted reprojection and
                                  #   depth residuals
  iterations: 8                   # int [-]: Gauss-Newton steps at most
  pixel_sigma: 1.0                # double [px]: keypoint position noise at pyramid level 0
  depth_sigma_at_1m: 0.003        # double [m]: depth noise at 1 m; it grows with the depth squared
  huber: 2.0                      # double [-]: residuals beyond this many sigmas count linearly
  inlier_sigmas: 4.0              # double [-]: after refinement, inliers have a normalised residual below this
  estimate_scales: false          # bool: after a first pass, scale the pixel and depth sigmas by robust scales of
                                  #   this frame's residuals (1.4826 x median absolute value, at least 20
                                  #   observations) and refine again
  scale_bound: 4.0                # double [-]: estimate_scales: each factor stays within [1 / this, this]
  scaled_inlier_gate: false       # bool: estimate_scales: judge the inliers after refinement in the measured sigmas
local_model:
  frames: 17                      # int [-]: recent poses the local model is drawn from (1: frame to frame; thesis 17)
  stride: 2                       # int [-]: every stride-th recent pose is used
  depth_weighted_fusion: false    # bool: fuse repeated observations weighted by their inverse depth variance instead
                                  #   of the plain mean
  keyframes: 0                    # int [-]: also use the landmarks of this many keyframes nearest the predicted pose
                                  #   (0: recent poses only)
  keyframe_angle_deg: 10.0        # double [deg]: a pose farther than this and keyframe_distance from every keyframe
                                  #   becomes one
  keyframe_distance: 0.15         # double [m]: the distance limit of the keyframe rule
  cull_stale: false               # bool: forget landmarks no recent pose or keyframe holds (the map then grows with
                                  #   new places, not with time)
  keyframe_radius: 0.0            # double [m]: only keyframes this close to the predicted (while lost: the held) pose
                                  #   join the model (0: no limit)
gate:
  enabled: true                   # bool: static gating: motion below both limits keeps the held pose
  translation: 0.005              # double [m]: static gate translation limit
  rotation_deg: 0.3               # double [deg]: static gate rotation limit
planar:
  enabled: false                  # bool: ground-robot planar mode: z, roll and pitch of the camera stay at the
                                  #   mount's values (base_frame -> camera frame from TF), x, y and yaw follow the
                                  #   measurement
  camera_height: 0.0              # double [m]: optical centre above the floor, used only when no mount is known
                                  #   (offline runner)
  camera_pitch_deg: 0.0           # double [deg]: downward tilt of the optical axis, used only when no mount is known
backend:
  enabled: false                  # bool: the back-end: keyframe pose graph, loop closure and optimisation; the
                                  #   corrected poses go to map
  keyframe_distance: 0.2          # double [m]: a tracked frame this far from the last back-end keyframe becomes one
  keyframe_angle_deg: 15.0        # double [deg]: ... or one turned this far from it
  vocabulary_file: ""             # string: bag-of-words vocabulary for loops by appearance; empty: the package's
                                  #   config/loop_vocabulary.voc
  loop_min_age_s: 5.0             # double [s]: keyframes younger than this are never loop candidates
  loop_min_score: 0.3             # double [-]: normalised appearance score (against the query's predecessor) a
                                  #   candidate needs
  loop_candidates: 3              # int [-]: loop candidates verified per keyframe, by appearance and by pose each
  loop_search_radius: 1.0         # double [m]: older keyframes within this of the corrected pose are pose candidates
  loop_search_angle_deg: 45.0     # double [deg]: ... and turned at most this far from it
  loop_max_baseline: 0.3          # double [m]: a verified loop between keyframes farther apart than this is refused
                                  #   (a wide-baseline match is measured worse than the odometry between them)
  verify_max_distance: 64         # int [bits]: loop verification: Hamming distance a match may have at most
  verify_ratio: 0.9               # double [-]: loop verification: best / second-best distance ratio a match must beat
                                  #   (0: off)
  verify_inlier_threshold: 0.05   # double [m]: loop verification: RANSAC 3D inlier distance
  verify_ransac_iterations: 500   # int [-]: loop verification: RANSAC hypotheses at most
  verify_min_inliers: 25          # int [-]: loop verification: inliers after refinement a loop needs
  verify_min_inlier_ratio: 0.3    # double [-]: loop verification: inliers / matches a loop needs
  verify_seed: 7                  # int [-]: loop verification: RANSAC seed (runs are reproducible)
  local_ba: false                 # bool: local bundle adjustment over the newest keyframes and their landmarks
  local_ba_window: 8              # int [-]: keyframes in the local bundle adjustment
  cloud_voxel: 0.05               # double [m]: voxel of the per-keyframe cloud kept so that the map follows the
                                  #   corrections
  cloud_max_points: 4000          # int [-]: points per keyframe cloud at most (12 bytes each)
