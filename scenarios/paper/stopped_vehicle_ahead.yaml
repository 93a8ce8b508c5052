# yaml-language-server: $schema=../../dsl/schema/scenario-1.schema.json
# The paper's second counterfactual: a fictitious vehicle stopped in front of the focal car.
version: 1
name: stopped-vehicle-ahead
description: A car stopped 12 m ahead of the focal car, on its lane.
scene: {token: ddc989004eb890ae55b3187e929ab47e_e1e5e821781ef19658655311b68d83a5}
seed: 7
edits:
  - op: insert_agent
    id: stopped_car
    category: vehicle.car
    placement:
      ahead_of: {agent: focal, distance: 12 m, along: lane}
    motion: {stopped: true}
