"""The default tolerances of ``workcycle regress`` (:func:`workcycle.sim.analysis.regress.regress`),
in a module of their own so that the command line's help shows them without loading MuJoCo.
"""

__all__ = ["MASS_TOLERANCE", "RELATIVE_TOLERANCE", "TORQUE_TOLERANCE"]

#: Default tolerance on torques [N·m]: both sides are exact, so only round-off separates them.
TORQUE_TOLERANCE = 1e-9
#: Default tolerance on mass-matrix entries [kg·m²], round-off as well.
MASS_TOLERANCE = 1e-12
#: A joint whose largest difference exceeds the absolute tolerance still agrees when that is
#: within this fraction of its largest magnitude: round-off of torques of 100 N·m and more,
#: summed over a chain of many bodies, reaches 1e-9 N·m; 1e-12 is a few thousand ulps.
RELATIVE_TOLERANCE = 1e-12
