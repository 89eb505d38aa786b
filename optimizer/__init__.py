"""The analytic model of the 3R arm and the work-cycle search (NumPy, with a numba-compiled
objective kernel; never imports mujoco).

Modules: params (the arm), kinematics, profile (the motion models), dynamics (closed-form
Lagrange), _kernel (the compiled swarm evaluation), objective (cost and constraints), scenario
(TOML), pso (the swarms and the paper's penalty), search (the work-cycle search).
"""
