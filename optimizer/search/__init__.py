"""The searches over a problem: what the swarms share (swarm), the paper's swarm and penalty
(paper_swarm), the default restarted swarm (restart_search) and its CMA-ES polish (cma_polish), the
entry point (optimize), and the cost-time front over cycle-time caps (pareto).
"""
