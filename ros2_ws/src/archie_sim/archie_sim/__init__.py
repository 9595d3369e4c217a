"""archie_sim: the Archie hardware stand-in (pybullet) behind standard ROS topics, and the clock."""
