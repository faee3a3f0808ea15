# um_si shaper as in the paper's bridge-crane experiment: 0.74 Hz, zero damping.
# UM-SI with I(5 %) = 0.5 (paper fig. 14).
# ros2 run input_shaper_ros shaper_node --ros-args --params-file $(ros2 pkg prefix input_shaper_ros)/share/input_shaper_ros/config/um_si.yaml
input_shaper:
  ros__parameters:
    shaper:
      method: um_si
      frequency_hz: 0.74
      damping_ratio: 0.0
      vtol: 0.05
      insensitivity: 0.5
    publish_rate_hz: 100.0
    input_timeout_s: 0.5
