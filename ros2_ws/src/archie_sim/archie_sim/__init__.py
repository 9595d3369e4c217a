"""archie_sim: Archie hardware stand-in in pybullet, rosbag2 recorder and replay."""
