"""The compiled swarm evaluations: cost, continuous torque peaks and constraints of a whole swarm at
once, for the 3R closed form (kernel) and for a chain (chain_kernel).
"""
