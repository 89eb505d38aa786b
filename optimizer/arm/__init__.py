"""The arm: the paper's 3R arm in closed form (params, kinematics, dynamics), a general serial chain
and its recursive Newton-Euler passes (chain, chain_rnea), functions over either (backend), and the
worst case over a box of plants (uncertainty).
"""
