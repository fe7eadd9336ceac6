# A 2-degree slope: the floor tilted about the world y axis, rising 3.5 cm per metre towards +x
# (the straight walk goes uphill; the turn goes up, across and down). The robot is placed level on
# it at the origin and settles; it is not told.
boxes: []
slope_deg: {x: 0.0, y: -2.0}
