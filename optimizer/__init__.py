"""The analytic model of a serial arm and the work-cycle search (NumPy, with numba-compiled
objective kernels; never imports mujoco).

One folder per layer, each importing only those below it (pyproject.toml's import-linter
contracts): ``base`` (errors, x's names, the file guard) <- ``motion`` (the motion models) <-
``config`` (the scenario schema, the paper's result) <- ``arm`` (the 3R closed form, a general
chain, the box of plants) <- ``kernels`` (the compiled swarm evaluations) <- ``problem`` (cost and
constraints) <- ``scenario`` (a TOML file made a problem) <- ``search`` (the searches and the
cost-time front).
"""
