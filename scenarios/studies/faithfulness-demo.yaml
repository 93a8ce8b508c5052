# yaml-language-server: $schema=../../dsl/schema/study-1.schema.json
# A small version of faithfulness.yaml on the shipped demo town (mini_train, every 6th sample): each world edit is applied where it is
# meaningful, the town is re-simulated with it (docs/resimulation.md), and the predicted change is scored
# against the simulated one, for the shipped checkpoint and the devkit's physics baselines.
# xhgp cf faithfulness scenarios/studies/faithfulness-demo.yaml
version: 1
name: faithfulness-demo
description: >-
  Remove the vehicle ahead on the focal lane (within 30 m), put a stopped car 30 m ahead on the focal
  lane (a car at up to 12 m/s stops in about 21 m at 3.5 m/s^2), two edits that should change nothing (a
  stopped car 30 m ahead one lane to the left, one 15 m behind), or a pedestrian walking onto the first
  crosswalk within 40 m ahead, on every 6th demo mini_train sample whose focal agent
  drives at most 12 m/s.
samples:
  split: mini_train
  category: "vehicle.car"
  max_speed: 12 m/s
  every: 6
model_seed: 0
scenarios:
  - name: remove_leader
    scenario:
      edits:
        - op: remove_agents
          agents: {category: "vehicle.*", ahead_of: focal, same_lane: true, within: {distance: 30 m}, nearest: 1}
  - name: stopped_ahead
    scenario:
      edits:
        - op: insert_agent
          id: stopped_car
          category: vehicle.car
          placement:
            ahead_of: {agent: focal, distance: 30 m, along: lane}
          motion: {stopped: true}
  - name: stopped_adjacent_lane
    scenario:
      edits:
        - op: insert_agent
          id: stopped_beside
          category: vehicle.car
          placement:
            ahead_of: {agent: focal, distance: 30 m, along: lane}
            lateral_offset: 3.5 m
          motion: {stopped: true}
  - name: stopped_behind
    scenario:
      edits:
        - op: insert_agent
          id: stopped_behind
          category: vehicle.car
          placement:
            behind: {agent: focal, distance: 15 m, along: lane}
          motion: {stopped: true}
  - name: pedestrian_crossing
    scenario:
      edits:
        - op: insert_agent
          id: walker
          category: human.pedestrian.adult
          placement:
            on_crosswalk: {agent: focal, within: 40 m}
          motion: {constant_speed: 1.3 m/s}
