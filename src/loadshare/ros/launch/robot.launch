<!--
  loadshare on the real robot: the controller node only; the drivers (Ridgeback, UR10, rq_sensor,
  Hokuyo) run as usual. Needs the generated `loadshare` ROS package on ROS_PACKAGE_PATH
  (python -m loadshare.ros.package DIR, see docs/ros.md), whose loadshare_node runs the interpreter
  that generated it.

  roslaunch loadshare robot.launch [config:=my.yaml]
  Topics are remappable here with <remap from="/front/scan" to="/scan"/> or in the YAML's ros.topics.
-->
<launch>
  <arg name="config" default="$(find loadshare)/config/thing.yaml"/>
  <node pkg="loadshare" type="loadshare_node" name="loadshare_node" output="screen" required="true"
        args="--config $(arg config)"/>
</launch>
