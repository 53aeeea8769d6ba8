"""Whole-body inverse kinematics of CENTAURO (extra ``robot``: Pinocchio, example-robot-data)."""
