# yaml-language-server: $schema=../../dsl/schema/scenario-1.schema.json
# The paper's Table 3, agents: history frames of agents interacting with the focal agent masked at random.
version: 1
extends: base.yaml
name: agent-recall-sweep
sweep:
  recall: {range: {start: 0.2, stop: 1.0, step: 0.2}}
edits:
  - op: agent_recall
    recall: ${recall}
