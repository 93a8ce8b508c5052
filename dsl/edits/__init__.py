"""Edit operations; importing this package registers all of them (see registry.py)."""

from dsl.edits import agent_edits, graph_edits, lane_edits, perception_edits  # noqa: F401
