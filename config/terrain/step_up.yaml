# A 1 cm step up under one footstep of each test walk (the robot is not told): a box of 0.36 x 0.22 m
# (the sole, 0.24 x 0.14 m, with 6 cm and 4 cm to spare) under the right foot's second foothold of
# the 2 km/h r 0.67 m right turn (its third swing) and under the same foothold of the straight walk.
# The foot lands on it 1 cm early and stands on it for one single support.
boxes:
  - {x: 0.592, y: -0.615, yaw: -1.478, length: 0.36, width: 0.22, height: 0.01}
  - {x: 0.99, y: -0.075, yaw: 0.0, length: 0.36, width: 0.22, height: 0.01}
slope_deg: {x: 0.0, y: 0.0}
