"""The validation harness: everything that touches MuJoCo or Rerun. It depends on
:mod:`workcycle.optimizer`, never the other way round.

From the bottom up, each module importing only those below it: ``mjcf`` (is an MJCF the paper's
chain, and which arm it describes) and ``model`` (a plant's MuJoCo model); ``replay`` (the
torque-controlled simulation); ``checks`` (the verdict on a replay); ``regress``,
``robustness`` (perturbed plants) and ``env`` (the cell as a dm_env environment); then the
outputs (``validation_text``, recordings, figures), the jobs and the command line.
"""
