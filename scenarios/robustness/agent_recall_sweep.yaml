# yaml-language-server: $schema=../../dsl/schema/scenario-1.schema.json
# The paper's Table 3, agents: history frames of agents interacting with the focal agent masked at random.
# The paper finds that dynamic agents matter far less than lanes.
version: 1
extends: base.yaml
name: agent-recall-sweep
sweep:
  recall: {range: {start: 0.2, stop: 1.0, step: 0.2}}
edits:
  - op: agent_recall
    recall: ${recall}
expect:
  - name: missing agent frames barely move the routes (the paper's Table 3)
    quantity: route_change
    at_most: 10 %
  - name: nor the accuracy
    quantity: min_ade
    k: 10
    of: relative_change
    between: [-20 %, 20 %]
