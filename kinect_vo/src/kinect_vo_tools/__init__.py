"""Offline tools of kinect_vo that need no ROS: trajectory evaluation against ground truth.

Modules:
  trajectory_metrics  loading TUM trajectories, association, alignment, ATE/RPE and thesis metrics
  evaluate_report     writing metrics.json, report.md and PNG plots of one evaluation
"""
