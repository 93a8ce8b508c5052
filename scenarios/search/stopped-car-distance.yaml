# yaml-language-server: $schema=../../dsl/schema/scenario-1.schema.json
# Where does the model stop in time for a car stopped ahead? The paper's stopped-vehicle sample with the
# distance as the search space (the sweep's `distance`, searched over its uniform bounds).
#   xhgp cf search scenarios/search/stopped-car-distance.yaml --budget 24
#   xhgp cf search scenarios/search/stopped-car-distance.yaml --boundary distance --tolerance 1
version: 1
name: stopped-car-distance
description: A car stopped 8-60 m ahead of the focal car on its lane; no likely mode may drive through it.
scene: {token: ddc989004eb890ae55b3187e929ab47e_e1e5e821781ef19658655311b68d83a5}
seed: 7
model_seed: 0
sweep:
  distance: {uniform: {low: 8, high: 60}, samples: 1}
edits:
  - op: insert_agent
    id: stopped_car
    category: vehicle.car
    placement:
      ahead_of: {agent: focal, distance: "${distance} m", along: lane}
    motion: {stopped: true}
expect:
  - name: no likely mode drives through the stopped car
    quantity: clearance
    agents: {token: stopped_car}
    min_probability: 10 %
    at_least: 0.5 m
