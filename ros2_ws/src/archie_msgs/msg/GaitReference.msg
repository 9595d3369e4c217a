# One control tick of the planned walk: gait_node -> torque_node (and the recorder).
# Everything the torque node needs for one tick is in this one message.
# Joint arrays are in the model joint order (joint_names), SI units;
# poses, twists, accelerations and points are in the `world` frame.

# support_phase values
uint8 PHASE_DOUBLE_SUPPORT=0
uint8 PHASE_LEFT_STANCE=1
uint8 PHASE_RIGHT_STANCE=2

std_msgs/Header header            # stamp = tick time k*dt; frame_id = world
uint8 support_phase               # one of the PHASE_* constants
string[] joint_names              # model joint order; the arrays below follow it
float64[] position                # planned joint positions (rad)
float64[] velocity                # planned joint velocities (rad/s)
float64[] acceleration            # planned joint accelerations (rad/s^2)
geometry_msgs/Pose pelvis_pose    # planned pelvis pose in world
geometry_msgs/Twist pelvis_twist  # planned pelvis velocity in world (m/s, rad/s)
geometry_msgs/Accel pelvis_accel  # planned pelvis acceleration in world (m/s^2, rad/s^2)
geometry_msgs/Point com           # planned whole-body centre of mass in world (m)
geometry_msgs/Point zmp           # planned zero-moment point in world (m, z = ground)
