#pragma once
// The one place where ROS messages become core types and back. Every function reports bad input as a
// reason string (empty on success) and never throws, so a malformed message cannot take the manager down.

#include <string>
#include <vector>

#include <Eigen/Geometry>
#include <geometry_msgs/Pose.h>
#include <geometry_msgs/Transform.h>
#include <kinect_vo_msgs/FeatureFrame.h>
#include <kinect_vo_msgs/KeyframeGraph.h>
#include <kinect_vo_msgs/VoStatus.h>
#include <nav_msgs/Odometry.h>
#include <opencv2/core.hpp>
#include <sensor_msgs/CameraInfo.h>
#include <sensor_msgs/CompressedImage.h>
#include <sensor_msgs/Image.h>
#include <sensor_msgs/PointCloud2.h>
#include <std_msgs/Header.h>
#include <visualization_msgs/MarkerArray.h>

#include "kinect_vo/backend.h"

#include "kinect_vo/feature_frontend.h"
#include "kinect_vo/landmark_io.h"
#include "kinect_vo/tracking_types.h"
#include "kinect_vo/tum_dataset.h"

namespace kinect_vo {
namespace convert {

/// A frame id as tf2 wants it: leading slashes removed ("/camera_link" -> "camera_link"). Every frame id
/// read from a parameter or a message goes through this one function.
std::string normaliseFrameId(const std::string& frame_id);

/// Colour image (bgr8, rgb8, mono8, bgra8, rgba8) -> CV_8UC3 BGR.
/// Shares memory: for bgr8 `bgr` points into `msg`'s data (keep the message alive while using it, never
/// write through it); every other encoding is converted into a new buffer.
std::string colourToBgr(const sensor_msgs::Image& msg, cv::Mat& bgr);

/// Depth image per REP-118 (16UC1 or mono16 [mm], 0 invalid; 32FC1 [m], NaN/Inf/<=0 invalid) -> CV_32FC1
/// metres with 0 for invalid, written into `depth_m` (a copy; its buffer is reused when it fits).
std::string depthToMetres(const sensor_msgs::Image& msg, cv::Mat& depth_m);

/// A JPEG/PNG colour image in a sensor_msgs/CompressedImage -> CV_8UC3 BGR (decoded copy).
std::string compressedColourToBgr(const sensor_msgs::CompressedImage& msg, cv::Mat& bgr);

/// A 16-bit PNG depth image [mm] in a sensor_msgs/CompressedImage -> CV_32FC1 metres (decoded copy). Accepts
/// a plain PNG and compressed_depth_image_transport's "16UC1; compressedDepth" layout (12-byte prefix).
std::string compressedDepthToMetres(const sensor_msgs::CompressedImage& msg, cv::Mat& depth_m);

/// K and D (plumb_bob / rational_polynomial: the first five, k1 k2 p1 p2 k3) and the size -> CameraModel.
/// Refuses sizes of 0 or beyond 16384 px, a K that is not a pinhole matrix and what CameraModel::validate()
/// refuses (zero, non-finite or absurd intrinsics); `camera` is untouched on error.
std::string cameraInfoToModel(const sensor_msgs::CameraInfo& info, CameraModel& camera);

/// CameraModel -> CameraInfo of an unrectified pinhole camera: size, plumb_bob D (k1 k2 p1 p2 k3), K, R = I and
/// P = [K | 0] (a monocular camera). The header is the caller's. cameraInfoToModel() reads it back unchanged.
void modelToCameraInfo(const CameraModel& camera, sensor_msgs::CameraInfo& info);

/// Depth in metres (CV_32FC1, 0 / NaN / Inf / negative = no measurement) -> Image per REP-118:
///   "16UC1": millimetres, rounded to the nearest, 0 = no measurement; a depth beyond 65.535 m cannot be written
///            and becomes 0 as well (a clamped value would claim a wrong distance);
///   "32FC1": metres, bit for bit the input's valid floats (lossless), NaN = no measurement.
/// The header is the caller's. Refuses an empty image, another type or another encoding (reason returned,
/// `out` untouched).
std::string metresToDepthImage(const cv::Mat& depth_m, const std::string& encoding, sensor_msgs::Image& out);

/// Colour (CV_8UC3 BGR) -> Image as "bgr8" (copied as it is) or "rgb8" (channels swapped). The header is the
/// caller's. Refuses an empty image, another type or another encoding (reason returned, `out` untouched).
std::string bgrToImage(const cv::Mat& bgr, const std::string& encoding, sensor_msgs::Image& out);

/// A planar base pose (odometry.txt: x, y [m], theta [rad]) -> Odometry: the pose with z = 0, roll = pitch = 0,
/// and a diagonal covariance that trusts x, y and yaw (1e-3) less than what the floor fixes (1e-6); twist zero.
/// Header and child frame are the caller's.
void baseOdometryToMsg(const BaseOdometry& base, nav_msgs::Odometry& out);

/// Front-end result -> feature frame message (copies keypoints, points, descriptors; header, frame_index and
/// dropped_input are the caller's).
void toMsg(const FrameFeatures& in, kinect_vo_msgs::FeatureFrame& out);

/// Feature frame message -> front-end result (copies into `out`'s reused buffers; `out.cloud` is left empty,
/// the estimator does not need it). A message whose arrays disagree in length, whose camera is not valid,
/// or with a non-finite keypoint or a point without positive depth is refused with the reason.
std::string fromMsg(const kinect_vo_msgs::FeatureFrame& in, FrameFeatures& out);

/// Organised cloud (CV_32FC3 [m], NaN invalid) -> PointCloud2 with float32 x y z (point_step 12), width x height
/// as the image, is_dense false (one copy). The fields come from sensor_msgs' PointCloud2Modifier, so any
/// PointCloud2 reader (iterators, pcl_conversions) finds x y z. Another type gives an empty cloud (0 x 0, the
/// fields still set). Header is the caller's.
void cloudToMsg(const cv::Mat& cloud, sensor_msgs::PointCloud2& out);

/// Landmark positions [m] -> unorganised PointCloud2 (float32 x y z, float32 observations) in the frame
/// `fixed_T_world` maps them into. Header is the caller's.
void landmarksToMsg(const LandmarkMap& map, const Eigen::Isometry3d& fixed_T_world, sensor_msgs::PointCloud2& out);

/// The VoStatus state constant of a core state.
uint8_t stateToMsg(TrackingState state);

/// Per-frame result -> status message (state, reason, counts, stage times); header, segment, frame_index,
/// landmarks, frames_processed and dropped_frames are the caller's.
void toMsg(const FrameResult& in, kinect_vo_msgs::VoStatus& out);

/// The back-end's counters -> the back-end fields of the status (backend_keyframes, loops_found, loops_accepted,
/// loops_rejected, graph_revision, loop_query_ms, optimise_ms; keyframe and keyframe_id are the frame's, the
/// caller's). Counts beyond the fields' range saturate.
void toMsg(const BackendStatus& in, kinect_vo_msgs::VoStatus& out);

/// Corrected keyframe poses -> KeyframeGraph: revision, ids, stamps, poses (the corrected camera optical frames),
/// correction and the accepted loops as loop_from / loop_to. Header, fixed_frame and segment are the caller's.
/// Refuses a snapshot whose arrays disagree in length, whose ids do not ascend, with a non-finite pose or
/// correction, or with a loop between ids it does not hold (reason returned, `out` untouched): nothing publishes
/// NaN.
std::string toMsg(const BackendSnapshot& in, kinect_vo_msgs::KeyframeGraph& out);

/// For rviz (vo/loop_markers): marker "keyframes" (SPHERE_LIST, 3 cm, blue, at each keyframe's corrected camera
/// position) and marker "loops" (LINE_LIST, 1.5 cm wide, yellow, one segment per accepted loop between the two
/// keyframes), both with `header` (the corrected frame). A marker with nothing to show is sent as DELETE, so rviz drops
/// what a previous message showed (after a reset). Keyframes with a non-finite pose and loops that reach one are left
/// out.
void loopMarkersToMsg(const BackendSnapshot& in, const std_msgs::Header& header, visualization_msgs::MarkerArray& out);

/// Pose (e.g. of a PoseStamped) -> isometry. Refuses non-finite values, translations beyond 1000 km and
/// quaternions more than 1 % from unit length (a near-unit one is normalised); `out` is untouched on error.
std::string fromMsg(const geometry_msgs::Pose& in, Eigen::Isometry3d& out);

/// Transform (a TF lookup, e.g. the camera mount) -> isometry, with the same checks as for a pose.
std::string fromMsg(const geometry_msgs::Transform& in, Eigen::Isometry3d& out);

/// Isometry -> pose; a non-finite isometry gives false and leaves `out` unchanged.
bool toMsg(const Eigen::Isometry3d& in, geometry_msgs::Pose& out);

// ---- Camera drivers and viewer images (the Kinect driver nodelet, the front-end's features image) ------------

/// A packed buffer (rows without padding) of `width` x `height` [px] in `encoding` (rgb8, bgr8, mono8, 16UC1,
/// mono16, 32FC1) becomes `out`'s data without a copy (moved), with size, encoding, step and little-endian set;
/// the header is the caller's. A driver copies each device frame once, into `data`, and publishes it as is.
/// Refuses an encoding not listed, a size of 0 or beyond 16384 px and a buffer of the wrong length; `out` and
/// `data` are untouched on error.
std::string packedToImage(std::vector<uint8_t>&& data, uint32_t width, uint32_t height, const std::string& encoding,
                          sensor_msgs::Image& out);

/// For people watching the front-end: the colour image `bgr` (CV_8UC3) with `keypoints` drawn as green circles
/// (radius from the keypoint size) -> bgr8 Image (one copy, drawn in place in the message). Header is the
/// caller's.
std::string featuresImageToMsg(const cv::Mat& bgr, const std::vector<cv::KeyPoint>& keypoints, sensor_msgs::Image& out);

}  // namespace convert
}  // namespace kinect_vo
