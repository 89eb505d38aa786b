"""Studies over the plant: the analytic model against MuJoCo's dynamics (regress), perturbed plants
(robustness), and the validated cell as a dm_env environment (env).
"""
