"""Capture-pose planning: pose plans, error prediction and robot kinematics for reachability."""
