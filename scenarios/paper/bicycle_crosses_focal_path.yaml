# yaml-language-server: $schema=../../dsl/schema/scenario-1.schema.json
# The paper's first counterfactual (Fig. "counterfactual insertion", left): the bicycle's trajectory is moved
# so that it crosses the focal car's recorded path, and the vehicle ahead of the focal car is removed.
version: 1
name: bicycle-crosses-focal-path
description: Nearest bicycle moved onto the focal car's path at 3 s; the vehicle ahead of it removed.
scene: {token: ddc989004eb890ae55b3187e929ab47e_e1e5e821781ef19658655311b68d83a5}
seed: 7
edits:
  - op: modify_trajectory
    agents: {category: vehicle.bicycle, nearest: 1}
    cross_path_of: {agent: focal, at: 3 s}
  - op: remove_agents
    agents: {category: "vehicle.*", ahead_of: focal, same_lane: true, nearest: 1, allow_empty: true}
