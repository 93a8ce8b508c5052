# yaml-language-server: $schema=../../dsl/schema/scenario-1.schema.json
# The paper's third counterfactual: a vehicle inserted in the roundabout, ahead of the focal car, driving slowly.
version: 1
name: vehicle-in-roundabout
description: A car on the focal car's recorded path 2 s ahead, driving at 3 m/s.
scene: {token: 3d3d51e1c205dbdcbc0744e0bf1d153b_f91db2e566335846a9389b6b84ce2f42}
seed: 7
edits:
  - op: insert_agent
    id: slow_car
    category: vehicle.car
    placement:
      on_path_of: {agent: focal, at: 2 s}
    motion: {constant_speed: 3 m/s}
