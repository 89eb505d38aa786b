"""The jobs, as functions of their inputs: the analytic commands and validate (commands), the main run
(pipeline) with its robust variant (robust_run), and the cost-time front (pareto).
"""
