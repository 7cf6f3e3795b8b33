"""Diagram builders: rigs, corner, front axle, co-simulation baseline."""
