# zvd (classic positive shaper, for comparison with the paper's negative ones): 0.74 Hz, zero damping.
# ros2 run input_shaper_ros shaper_node --ros-args --params-file $(ros2 pkg prefix input_shaper_ros)/share/input_shaper_ros/config/zvd.yaml
input_shaper:
  ros__parameters:
    shaper:
      method: zvd
      frequency_hz: 0.74
      damping_ratio: 0.0
      vtol: 0.05
    publish_rate_hz: 100.0
    input_timeout_s: 0.5
