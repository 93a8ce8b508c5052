"""Studies over a split (`xhgp cf study`, `cf faithfulness`, `cf training-data`): workers, executors, the
result store, aggregation with bootstrap intervals, reports."""
