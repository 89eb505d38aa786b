"""The validation harness: MuJoCo model, torque-controlled replay, checks, Rerun recordings and
the ``workcycle`` command line. It depends on :mod:`optimizer`, never the other way round."""
