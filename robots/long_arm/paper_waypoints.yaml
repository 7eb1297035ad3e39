# The paper's example (Tyapin & Hovland, Eq. 7): three tool targets, T_end = 12 s, dt = 1 ms.
# Positions are the tool centre point in world axes [m]; quat_wxyz is the tool orientation in
# the world frame, scalar first (0.7071067811865476 = sqrt(1/2)).
#   longarm plan robots/long_arm/paper_waypoints.yaml   (the same as plain `longarm plan`)
duration: 12.0
dt: 0.001
through: false            # the paper's approximating spline (true: pass through every target)
orientation: axis-angle   # the paper's method (or so3)
degree: 4
waypoints:
  - position: [4.0, 0.0, 4.0]     # P1: tool pointing down (pi about y)
    quat_wxyz: [0.0, 0.0, 1.0, 0.0]
  - position: [4.0, 0.0, 6.5]     # P2: pi/2 about y
    quat_wxyz: [0.7071067811865476, 0.0, 0.7071067811865476, 0.0]
  - position: [4.0, 0.0, 14.0]    # P3: pi/2 about x
    quat_wxyz: [0.7071067811865476, 0.7071067811865476, 0.0, 0.0]
