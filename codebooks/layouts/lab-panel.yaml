# The lab panel: four LEDs at the corners of a 12 cm x 11 cm rectangle (the paper's controlled
# experiments), clockwise from front-left. Geometry of host/sim/scene.py panel_leds().
# Body frame: x forward (up in the image), y right, z down; origin: the panel centre; metres.
# A rectangle is symmetric under a 180-degree turn: only the LED IDs tell the two poses apart.
layout: lab-panel
description: "lab panel, 12 x 11 cm rectangle"
units: m
frame: body (x forward, y right, z down), origin at the panel centre
leds:
  1: [0.055, -0.06, 0.0]   # front-left
  2: [0.055, 0.06, 0.0]    # front-right
  3: [-0.055, 0.06, 0.0]   # rear-right
  4: [-0.055, -0.06, 0.0]  # rear-left
