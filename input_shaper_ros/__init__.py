"""Input shaping for bridge cranes: shaper design, vibration measures, streaming convolution."""
