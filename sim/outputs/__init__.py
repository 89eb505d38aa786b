"""What a run leaves: the console texts (text, validation_text), the figures (plots), the run folder
(rundir), JSON (jsonio) and the reproduction bundle (bundle).
"""
