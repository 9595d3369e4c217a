"""archie_gait: Archie gait generation: footsteps, ZMP preview control (Kajita 2003), swing feet, IK, gait node."""
