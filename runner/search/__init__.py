"""`xhgp cf search`: a falsification search over a scenario file's sweep parameters (docs/search.md)."""
