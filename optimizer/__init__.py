"""The analytic model of the 3R arm and the work-cycle search (NumPy, with a numba-compiled
objective kernel; never imports mujoco).

Modules: errors (InputError, ScenarioError), paper (the published result), params (the arm),
kinematics, profile (the motion models), dynamics (closed-form Lagrange), kernel (the compiled
swarm evaluation), objective (cost and constraints), schema (the scenario fields and their
defaults), scenario (TOML files), swarm (what the swarms share), paper_swarm (the paper's
search and penalty), restart_search (the default search), cma_polish (its CMA-ES polish),
search (the work-cycle search).
"""
