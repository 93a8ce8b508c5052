# yaml-language-server: $schema=../../dsl/schema/scenario-1.schema.json
# The paper's second counterfactual: a fictitious vehicle stopped in front of the focal car. The paper's model
# slows down behind it.
version: 1
name: stopped-vehicle-ahead
description: A car stopped 12 m ahead of the focal car, on its lane.
scene: {token: ddc989004eb890ae55b3187e929ab47e_e1e5e821781ef19658655311b68d83a5}
seed: 7
model_seed: 0
edits:
  - op: insert_agent
    id: stopped_car
    category: vehicle.car
    placement:
      ahead_of: {agent: focal, distance: 12 m, along: lane}
    motion: {stopped: true}
expect:
  - name: the predictions slow down
    quantity: mean_speed
    at: 6 s
    of: relative_change
    below: -30 %
    beyond_noise: true
  - name: most modes are slower than their factual match at 6 s
    quantity: slower_modes
    at: 6 s
    at_least: 6
    known_failure: >-
      only 4 of the 10 matched modes of the default are 0.5 m/s or more slower at 6 s (noise 3; its mean speed
      falls 81 %); xhgp-town's 5 of 10 (its mean speed falls 75 %)
  - name: stopping gains probability
    quantity: manoeuvre_probability
    manoeuvre: stop
    of: change
    above: 20 %
    beyond_noise: true
  - name: no likely mode drives through the stopped car
    quantity: clearance
    agents: {token: stopped_car}
    min_probability: 10 %
    at_least: 0.5 m
    # holds for the default (its likely modes 0.87 m clear of the car's box)
    known_failure: >-
      xhgp-town slows down but its most probable modes still end inside the stopped car's box; the physics
      baselines read the focal agent's history only
    known_failure_for: [xhgp-town, physics-cv, physics-oracle]
  - name: slows down as the re-simulated traffic does
    quantity: speed_change_agrees_with_simulation
    at: 6 s
  - name: the counterfactual prediction is closer to the re-simulated future than the factual one
    quantity: simulated_min_ade
    k: 5
    of: change
    below: 0 m
