"""A work-cycle problem: its cost and named constraints for n joints (objective).
"""
