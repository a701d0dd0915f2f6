"""Offline tools of kinect_vo that need no ROS: trajectory evaluation against ground truth, TUM-format datasets.

Modules:
  trajectory_metrics  loading TUM trajectories, association, alignment, ATE/RPE and thesis metrics
  evaluate_report     writing metrics.json, report.md and PNG plots of one evaluation
  tum                 associations.txt, odometry.txt and dataset.yaml by the rules of the C++ reader
                      (kinect_vo/tum_dataset.h); writing and deriving datasets
"""
