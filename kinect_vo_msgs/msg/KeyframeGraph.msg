# The back-end's keyframe poses after its latest correction (kinect_vo/backend.h), published by the pose
# estimator whenever a keyframe is added or the corrected poses change. The map server rebuilds the OctoMap from
# its per-keyframe clouds at these poses.
#
# header.stamp: the newest keyframe's stamp; header.frame_id: the corrected (map) frame the poses are in.
std_msgs/Header header
string fixed_frame        # the frame the raw VO poses are in (odom, or map with publish_map_to_odom)
uint64 revision           # +1 whenever the corrected poses change; 0: no correction yet
uint32 segment            # the VO's trajectory segment [-]
int64[] ids               # keyframe ids, ascending
float64[] stamps          # keyframe stamps [s] (the frame each keyframe was made from)
geometry_msgs/Pose[] poses  # corrected camera optical frame of each keyframe in header.frame_id [m]
geometry_msgs/Pose correction  # map_T_fixed of the newest keyframe [m]
int64[] loop_from         # accepted loop edges, as keyframe ids
int64[] loop_to
