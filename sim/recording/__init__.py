"""The Rerun recordings: a run's (run), its search (search) and box of plants (robust), a cost-time
front's (front), their texts, charts, helpers and colours (text, chart, helpers, palette).
"""
