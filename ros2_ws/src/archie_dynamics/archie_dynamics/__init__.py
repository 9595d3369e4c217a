"""archie_dynamics: Newton-Euler inverse dynamics of Archie (paper eq. 1-8), ground wrenches, ZMP admissibility, torque node."""
