"""The command line: flags, exit statuses and the console script (cli, entry). Only this layer knows
them.
"""
