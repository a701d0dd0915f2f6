# What the pose estimator (kinect_vo/PoseEstimator) made of one frame. One message per feature frame.
#
# header.stamp is the frame's stamp; header.frame_id the fixed frame the pose is expressed in.
std_msgs/Header header

uint8 TRACKING=0    # pose estimated and integrated into the map
uint8 STATIC=1      # pose estimated but below the static gate: the previous pose is held
uint8 LOST=2        # no reliable estimate: the previous pose is held
uint8 RECOVERED=3   # first tracked frame after LOST frames
uint8 REJECTED=4    # the input itself was unusable (see reason): the previous pose is held
uint8 state
string state_name   # TRACKING | STATIC | LOST | RECOVERED | REJECTED (for logs and CSV)
string reason       # why a frame is LOST or REJECTED; empty otherwise

# Trajectory segment [-]: starts at 0, +1 at every reset (service call, stamps going backwards).
uint32 segment
uint32 frame_index      # the feature frame's front-end counter [-]

int32 features      # features with depth [-]
int32 model_size    # landmarks in the local model [-]
int32 matches       # matches surviving the descriptor-distance filter [-]
int32 inliers       # RANSAC inliers [-]
int32 iterations    # RANSAC hypotheses [-]
uint32 landmarks    # landmarks in the map [-]
float32 mask_fraction   # usable depth pixels [0..1]
bool clahe_applied

# Time per stage [ms]: the front-end's four, then the estimator's four; total = their sum.
float32 mask_ms
float32 contrast_ms
float32 cloud_ms
float32 features_ms
float32 local_model_ms
float32 match_ms
float32 ransac_ms
float32 integrate_ms
float32 total_ms

# Frames processed by the estimator since start [-], and frames dropped before reaching it [-]
# (front-end input drops plus gaps in the feature frames), both cumulative over segments.
uint32 frames_processed
uint32 dropped_frames

# The back-end (backend/enabled; all 0 when it is off): keyframes in its graph, loop candidates verified,
# loop edges accepted, candidates rejected (by verification or by the consistency check), the corrected poses'
# revision, and the last loop query's and optimisation's time [ms].
bool keyframe           # this frame became a back-end keyframe
int64 keyframe_id       # the back-end keyframe this frame's corrected pose hangs from (-1: none yet)
uint32 backend_keyframes
uint32 loops_found
uint32 loops_accepted
uint32 loops_rejected
uint64 graph_revision
float32 loop_query_ms
float32 optimise_ms
