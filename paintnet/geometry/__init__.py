"""Pose maths and the reversible normalisation."""
