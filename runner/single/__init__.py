"""Single runs (`xhgp cf run`): a scenario file -> RunResult -> expectations, reports, figures, goldens."""
