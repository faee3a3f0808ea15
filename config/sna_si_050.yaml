# sna_si shaper as in the paper's bridge-crane experiment: 0.74 Hz, zero damping.
# SNA-SI with A_max = 0.5, I(5 %) = 0.5 (paper figs. 15-17).
# ros2 run input_shaper_ros shaper_node --ros-args --params-file $(ros2 pkg prefix input_shaper_ros)/share/input_shaper_ros/config/sna_si_050.yaml
input_shaper:
  ros__parameters:
    shaper:
      method: sna_si
      frequency_hz: 0.74
      damping_ratio: 0.0
      vtol: 0.05
      insensitivity: 0.5
      negative_amplitude: 0.5
    publish_rate_hz: 100.0
    input_timeout_s: 0.5
