# Two-mode shaper for a crane with a hook block (a double pendulum): SNA-SI with
# A_max = 0.25, I(5 %) = 0.5 at the first mode (0.74 Hz), convolved with ZV at
# the second mode (2.1 Hz). ~/active_shaper and shaper.times/amplitudes show the product.
# ros2 run input_shaper_ros shaper_node --ros-args --params-file $(ros2 pkg prefix input_shaper_ros)/share/input_shaper_ros/config/two_mode_example.yaml
input_shaper:
  ros__parameters:
    shaper:
      method: sna_si
      frequency_hz: 0.74
      damping_ratio: 0.0
      vtol: 0.05
      insensitivity: 0.5
      negative_amplitude: 0.25
      mode2:
        method: zv
        frequency_hz: 2.1
        damping_ratio: 0.0
    publish_rate_hz: 100.0
    input_timeout_s: 0.5
