"""The scenario's fields with their defaults, bounds and units (schema), and the paper's published
result (paper): the one home of each.
"""
