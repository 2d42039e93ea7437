"""The robots' world: arenas, bodies and kinematics, collisions, odometry, gyro, IR, energy."""
