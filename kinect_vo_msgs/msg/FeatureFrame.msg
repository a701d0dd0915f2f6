# The features of one RGB-D frame, as the front-end (kinect_vo/FeatureFrontend) hands them to the pose
# estimator. Published as a shared pointer inside one nodelet manager (zero-copy), never changed afterwards.
#
# header.stamp is the colour image's stamp; header.frame_id the camera optical frame the points are in.
std_msgs/Header header

# Front-end output counter [-]: consecutive frames differ by 1, so a gap is a frame dropped between the
# front-end and its consumer.
uint32 frame_index
# Input frames the front-end itself dropped or could not pair since it started [-] (cumulative).
uint32 dropped_input

# Intrinsics of the colour camera that depth is registered to (pinhole + Brown-Conrady).
uint32 width       # [px]
uint32 height      # [px]
float64 fx         # [px]
float64 fy         # [px]
float64 cx         # [px]
float64 cy         # [px]
float64[5] distortion   # k1 k2 p1 p2 k3 [-]; all zero for a rectified image

# Features with a depth measurement; index i is the same feature in keypoints, points and descriptor row i.
Keypoint[] keypoints
geometry_msgs/Point32[] points   # position in the camera optical frame [m] (x right, y down, z forward)
uint32 detected                  # keypoints found before those without depth were dropped [-]

# Binary descriptors, row-major: descriptor_rows x descriptor_cols bytes (ORB: 32 bytes per row).
uint32 descriptor_rows
uint32 descriptor_cols
uint8[] descriptors

# Front-end per-stage timings [ms].
float32 mask_ms
float32 contrast_ms
float32 cloud_ms
float32 features_ms

float32 mask_fraction   # usable depth pixels [0..1]
bool clahe_applied      # CLAHE ran on this frame's L channel

# Empty when the frame is usable. Otherwise why not; rejected = true for bad input (the estimator reports
# REJECTED), false for a scene without usable depth (LOST).
string problem
bool rejected
