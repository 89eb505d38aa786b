"""A cycle replayed under torque control (replay) and judged (checks).
"""
