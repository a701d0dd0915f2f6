#pragma once
// Organised point cloud of a frame: one 3D point per pixel.

#include <opencv2/core.hpp>

#include "kinect_vo/camera_model.h"

namespace kinect_vo {

/// Back-projects every pixel of `depth_m` (CV_32FC1 [m], 0 invalid) into `cloud` (CV_32FC3, optical frame
/// [m], NaN for invalid pixels), same size as the depth image. Distortion is ignored (the map's 10 cm voxels
/// are far coarser than the Kinect's lens distortion). Reuses `cloud`'s buffer when it fits.
/// Returns the number of valid points.
int buildOrganisedCloud(const cv::Mat& depth_m, const CameraModel& camera, cv::Mat& cloud);

}  // namespace kinect_vo
