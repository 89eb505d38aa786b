"""The motion models: each joint's rest-to-rest profile of q, q̇ and q̈ in time (profile).
"""
