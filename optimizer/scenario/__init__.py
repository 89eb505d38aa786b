"""A scenario file made a problem: the TOML loaded against the schema (loader), the arm and its task
points (cell).
"""
