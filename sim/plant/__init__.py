"""The MuJoCo plant: an MJCF read and checked (mjcf for the paper's layout, chain_model and chain_mjcf
for any serial chain), the torque-driven model built from the analytic parameters (model,
chain_plant), a Cartesian point solved on MuJoCo's Jacobians (ik), and the scenario's arm read
through them (robot).
"""
