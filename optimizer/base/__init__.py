"""What every layer of the analytic side shares: the typed errors that name a field (errors), the
names of x's entries and of the constraints (names), and the one guard for every file the tool
reads (files).
"""
