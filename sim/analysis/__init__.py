"""Figures from runs and from the paper: summaries, filter consistency, arrival products, error
budgets and DOP, the paper's tables, TOA statistics, plots. Never imports the hosts or the CLI."""
