# yaml-language-server: $schema=../../dsl/schema/scenario-1.schema.json
# The paper's third counterfactual: a vehicle inserted in the roundabout, ahead of the focal car, driving slowly.
version: 1
name: vehicle-in-roundabout
description: A car on the focal car's recorded path 2 s ahead, driving at 3 m/s.
scene: {token: 3d3d51e1c205dbdcbc0744e0bf1d153b_f91db2e566335846a9389b6b84ce2f42}
seed: 7
model_seed: 0
edits:
  - op: insert_agent
    id: slow_car
    category: vehicle.car
    placement:
      on_path_of: {agent: focal, at: 2 s}
    motion: {constant_speed: 3 m/s}
expect:
  - name: the predictions slow down behind the slow car
    quantity: mean_speed
    at: 6 s
    of: relative_change
    below: -10 %
    beyond_noise: true
    known_failure: >-
      the default checkpoint hardly changes its speed behind the slow car
      (+1.8 % at 6 s, noise 7.5 %); xhgp-town predicts the focal car faster,
      not slower (+17 % at 6 s)
  - name: changes speed the way the re-simulated traffic does
    # SUMO keeps the inserted car at 3 m/s at most and the focal car slows behind it (6.85 -> 2.67 m/s at
    # 6 s): the re-simulation keeps an inserted moving car's declared speed as its top speed, so the focal
    # car's slowing is the slow car's (docs/experiments/2026-12-20-slow-car-fix.md).
    quantity: speed_change_agrees_with_simulation
    at: 6 s
    known_failure: >-
      the default checkpoint predicts 3.11 -> 3.16 m/s at 6 s behind the slow car and xhgp-town 4.48 -> 5.26
      m/s, while the re-simulated car slows (6.85 -> 2.67 m/s)
