# yaml-language-server: $schema=../../dsl/schema/scenario-1.schema.json
# When does the crossing bicycle make the model slow down? The paper's bicycle sample with the time at
# which the bicycle, retimed along its own lane, reaches the focal car's path (0.5 s grid) as the space.
#   xhgp cf search scenarios/search/bicycle-crossing.yaml --budget 24
version: 1
name: bicycle-crossing
description: >-
  The crossing bicycle retimed along its lane to meet the focal car's path at 1-5 s, the vehicle ahead of
  the focal car removed; the focal car should slow for it.
scene: {token: ee66683d3709fa618be05588ae64fd9a_85506ef1ac0c97aa23dff40fe5af19d9}
seed: 7
model_seed: 0
sweep:
  crossing_time: {range: {start: 1.0, stop: 5.0, step: 0.5}}
edits:
  - op: modify_trajectory
    agents: {token: 2451b16fccd7}
    cross_path_of: {agent: focal, at: "${crossing_time} s", method: retime}
  - op: remove_agents
    agents: {category: "vehicle.*", ahead_of: focal, same_lane: true, nearest: 1, allow_empty: true}
expect:
  - name: the focal car slows for the bicycle
    quantity: mean_speed
    at: 3 s
    of: relative_change
    below: -10 %
