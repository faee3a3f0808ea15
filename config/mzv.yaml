# mzv (Klipper's modified ZV: three positive impulses over 3/4 of a damped period): 0.74 Hz, zero damping.
# ros2 run input_shaper_ros shaper_node --ros-args --params-file $(ros2 pkg prefix input_shaper_ros)/share/input_shaper_ros/config/mzv.yaml
input_shaper:
  ros__parameters:
    shaper:
      method: mzv
      frequency_hz: 0.74
      damping_ratio: 0.0
      vtol: 0.05
    publish_rate_hz: 100.0
    input_timeout_s: 0.5
