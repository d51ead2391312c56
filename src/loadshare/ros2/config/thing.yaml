# loadshare ROS 2 configuration of the Thing (Ridgeback + UR10 + Robotiq FT 300 + Hokuyo UST-10LX).
#
# The same file format as loadshare/ros/config/thing.yaml (ROS 1): ControllerParams keys plus `ros`.
# Topic names follow the ROS 2 drivers: Universal_Robots_ROS2_Driver's forward_velocity_controller
# and scaled_joint_trajectory_controller, cmd_vel at the root. Private topics (`~status`) become the
# node's `~/status`.

rate_hz: 100.0                 # [Hz] control loop (the FT 300 rate)

watchdog:                      # an input older than its timeout stops base and arm (status: stale_input)
  wrench_timeout_s: 0.05
  scan_timeout_s: 0.125
  odometry_timeout_s: 0.1
  joints_timeout_s: 0.05
  future_tolerance_s: 0.01

# obstacle: {scan_ingest: after_commands}   # a cycle's scans after its commands: cmd_vel leaves
#   without their cost, they act one period later (docs/ros.md, "Scan ingest after the commands")
# obstacle: {scan_ingest: worker}   # the same, the ingest in a background thread (docs/ros.md)

ros:
  topics:
    wrench: /robotiq_ft_wrench                                  # FT 300 driver, WrenchStamped
    scan: /front/scan
    rear_scan: ""
    odometry: /odometry/filtered
    joint_states: /joint_states
    cmd_vel: /cmd_vel
    arm_velocity: /forward_velocity_controller/commands          # std_msgs/Float64MultiArray
    arm_trajectory: /scaled_joint_trajectory_controller/joint_trajectory  # trajectory_msgs/JointTrajectory
    arm_action: /scaled_joint_trajectory_controller/follow_joint_trajectory  # control_msgs/FollowJointTrajectory action
    costmap: ~costmap
    f_obs: ~f_obs
    f_ext: ~f_ext
    status: ~status
    diagnostics: /diagnostics
    tare_wrench: ~tare_wrench
    received: ~received
  arm_command: velocity          # velocity | position | action | both
  trigger: timer
  joint_names: [shoulder_pan_joint, shoulder_lift_joint, elbow_joint, wrist_1_joint, wrist_2_joint, wrist_3_joint]
  trajectory_time_from_start_s: 0.01
  tare_window_s: 0.25
  costmap_rate_hz: 5.0
  diagnostics_rate_hz: 1.0
  status_rate_hz: 100.0
  base_frame: base_link
  odom_frame: odom
