# A 1 cm step down: the robot starts on a 1 cm platform of 1.0 x 0.7 m about the origin and walks
# off its edge (x = 0.5 m) in its second swing; the r 0.67 m turn comes round and steps back up at
# its end. The robot is not told.
boxes:
  - {x: 0.0, y: 0.0, yaw: 0.0, length: 1.0, width: 0.7, height: 0.01}
slope_deg: {x: 0.0, y: 0.0}
