"""centauro_gait: joint CoM/footstep MPC and whole-body IK for the CENTAURO quadruped."""
