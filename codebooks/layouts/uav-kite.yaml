# The UAV kite: four LEDs under the hexarotor (the paper's Fig. 6(b): a planar kite, diagonals
# 56 cm and 30 cm). Geometry of host/sim/scene.py kite_leds() with the 15 cm offset under the body
# centre that the simulator applies (host/sim/engine.py World.__init__).
# Body frame: x forward, y right, z down (aerospace); origin: the body centre; metres.
# The long diagonal lies along body x and is cut by the short one at 36 % of its length from the
# rear vertex, so the pattern has no rotational symmetry (the LED IDs resolve it anyway).
layout: uav-kite
description: "hexarotor kite, diagonals 56 x 30 cm, 15 cm under the body centre"
units: m
frame: body (x forward, y right, z down), origin at the body centre
leds:
  1: [0.3192, 0.0, 0.15]     # front
  2: [-0.0392, 0.15, 0.15]   # right
  3: [-0.2408, 0.0, 0.15]    # rear
  4: [-0.0392, -0.15, 0.15]  # left
