# loadshare ROS configuration of the Thing (Ridgeback + UR10 + Robotiq FT 300 + Hokuyo UST-10LX).
#
# Every top-level key except `ros` is loadshare.params.ControllerParams in its YAML form (the same
# keys as `loadshare run --params`): add `admittance:`, `costmap:`, `obstacle:`, ... here to change
# them; missing keys keep the thesis defaults. Both loadshare_node and loadshare_sim_node read this file.

rate_hz: 100.0                 # [Hz] control loop (the FT 300 rate)

watchdog:                      # an input older than its timeout stops base and arm (status: stale_input)
  wrench_timeout_s: 0.05       # [s] 5 periods of the 100 Hz FT 300
  scan_timeout_s: 0.125        # [s] 5 periods of the 40 Hz UST-10LX
  odometry_timeout_s: 0.1      # [s] 5 periods of the 50 Hz Ridgeback odometry
  joints_timeout_s: 0.05       # [s] ~6 periods of the 125 Hz UR joint states
  future_tolerance_s: 0.01     # [s] a stamp further ahead of the ROS clock is invalid

# obstacle: {scan_ingest: after_commands}   # a cycle's scans after its commands: cmd_vel leaves
#   without their cost, they act one period later (docs/ros.md, "Scan ingest after the commands")
# obstacle: {scan_ingest: worker}   # the same, the ingest in a background thread (docs/ros.md)

ros:
  topics:
    wrench: /robotiq_ft_wrench                                   # robotiq_ft_sensor rq_sensor
    scan: /front/scan                                            # Ridgeback front Hokuyo
    rear_scan: ""                                                # e.g. /rear/scan ('' = none)
    odometry: /odometry/filtered                                 # Ridgeback robot_localization EKF
    joint_states: /joint_states
    cmd_vel: /ridgeback/cmd_vel
    arm_velocity: /ur10/joint_group_vel_controller/command        # std_msgs/Float64MultiArray
    arm_trajectory: /ur10/scaled_pos_joint_traj_controller/command  # trajectory_msgs/JointTrajectory
    arm_action: /ur10/scaled_pos_joint_traj_controller/follow_joint_trajectory  # control_msgs action
    costmap: ~costmap
    f_obs: ~f_obs
    f_ext: ~f_ext
    status: ~status
    diagnostics: /diagnostics
    tare_wrench: ~tare_wrench      # in: "tare with this reading" (WrenchStamped)
    received: ~received            # out, use_sim_time only: per-message receipts for lock-step
  arm_command: velocity          # velocity | position | action | both
  trigger: timer                 # timer | wrench (wall clock only; with use_sim_time: /clock ticks)
  joint_names: [shoulder_pan_joint, shoulder_lift_joint, elbow_joint, wrist_1_joint, wrist_2_joint, wrist_3_joint]
  trajectory_time_from_start_s: 0.01   # [s] streamed JointTrajectory point
  tare_window_s: 0.25            # [s] ~tare averages the wrench readings of this window
  costmap_rate_hz: 5.0           # [Hz] ~costmap (0 = never)
  diagnostics_rate_hz: 1.0       # [Hz] /diagnostics (0 = never)
  status_rate_hz: 100.0          # [Hz] ~status at most this often while it stays the same (a change: in its cycle; 0 = every cycle)
  base_frame: base_link
  odom_frame: odom
