"""The MuJoCo plant: every arm's MJCF read by one reader (chain_mjcf, with torque_plant and
chain_model) and built by one builder (chain_plant), the paper's layout recognised for the fast
path and the 3R arm's numbers written into its file (mjcf), the robot simulated (model), a
Cartesian point solved on MuJoCo's Jacobians (ik), and the scenario's arm read through them (robot).
"""
