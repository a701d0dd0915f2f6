<library path="lib/liboctomap_sink_nodelets">
  <class name="octomap_sink/MapServer" type="octomap_sink::MapServerNodelet" base_class_type="nodelet::Nodelet">
    <description>
      Builds an OctoMap from organised clouds (vo/cloud) paired by exact stamp with camera poses
      (vo/camera_pose); publishes octomap_binary, octomap_full, occupied_cells_vis_array and
      projected_map (latched) and offers map_server/save_map, map_server/reset, map_server/get_map.
    </description>
  </class>
</library>
