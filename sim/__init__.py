"""The validation harness: everything that touches MuJoCo or Rerun. It depends on
:mod:`workcycle.optimizer`, never the other way round.

One folder per layer, each importing only those below it (pyproject.toml's import-linter
contracts): ``plant`` (MJCF readers and the MuJoCo model) <- ``validate`` (replay and checks) <-
``analysis`` (regress, perturbed plants, the dm_env environment) <- ``recording`` (Rerun) <-
``outputs`` (texts, figures, the run folder) <- ``jobs`` <- ``app`` (the command line). The
screenshot tool (``python -m workcycle.sim.screenshot``) stands alone.
"""
