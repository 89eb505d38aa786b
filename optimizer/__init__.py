"""The analytic model of the 3R arm and the work-cycle search (NumPy only; never imports mujoco).

Modules: params (the arm), kinematics, profile (the S-curve motion), dynamics (closed-form
Lagrange), objective (cost, constraints, penalty), scenario (TOML), pso (the search).
"""
