"""Seeing the robot: the robot state publisher (/tf, /tf_static), the Foxglove bridge, the
video of a run, and `archie_topic` (topic inspection without the ros2 CLI)."""
