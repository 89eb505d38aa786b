"""The compiled swarm evaluations: cost, continuous torque peaks and constraints of a whole swarm at
once. One skeleton (skeleton) takes the torque block of a back end: the 3R closed form
(closed_form) or a chain's recursive Newton-Euler passes (chain).
"""
