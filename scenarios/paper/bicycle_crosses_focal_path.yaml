# yaml-language-server: $schema=../../dsl/schema/scenario-1.schema.json
# The paper's first counterfactual (Fig. "counterfactual insertion", left): a bicycle is made to cross the focal
# car's path. The focal car drives straight through a junction; a bicycle on the crossing road, coming from its
# right, is retimed along its own lane so that it reaches the focal car's recorded path at 2.5 s, when the car
# does. The paper's model reacts to it: its modes slow down.
version: 1
name: bicycle-crosses-focal-path
description: >-
  The bicycle on the crossing road retimed along its own lane to meet the focal car's path at 2.5 s;
  the vehicle ahead of the focal car (if any) removed.
scene: {token: ee66683d3709fa618be05588ae64fd9a_85506ef1ac0c97aa23dff40fe5af19d9}
seed: 7
model_seed: 0
edits:
  - op: modify_trajectory
    agents: {token: 2451b16fccd7}
    cross_path_of: {agent: focal, at: 2.5 s, method: retime}
  - op: remove_agents
    agents: {category: "vehicle.*", ahead_of: focal, same_lane: true, nearest: 1, allow_empty: true}
expect:
  - name: the focal car slows for the bicycle
    quantity: mean_speed
    at: 3 s
    of: relative_change
    below: -10 %
    known_failure: >-
      no shipped checkpoint reacts to the crossing bicycle: the mean speed at 3 s changes by less than the
      noise floor (the default +0.3 %, noise 2 %; xhgp-town +1.3 %, noise 3 %)
  - name: the modes move more than sampling alone moves them
    quantity: mass_moved
    beyond_noise: true
    above: 0 %
    known_failure: >-
      the probability mass moved is within the noise floor of the shipped checkpoints (the default 0.074,
      noise 0.154; xhgp-town 0.101, noise 0.179)
