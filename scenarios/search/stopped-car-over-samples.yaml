# yaml-language-server: $schema=../../dsl/schema/study-1.schema.json
# Where does the model stop in time for a car stopped ahead, sample by sample? The stopped car's distance
# searched on moving cars of the demo's mini_val (never trained on); the report gives the distribution of
# the boundaries over the samples, and each sample's failures as scenario files.
#   xhgp cf search scenarios/search/stopped-car-over-samples.yaml --boundary distance --tolerance 1
#   xhgp cf search scenarios/search/stopped-car-over-samples.yaml --budget 24 --workers 2
version: 1
name: stopped-car-over-samples
description: A car stopped 8-60 m ahead of moving cars of the demo's mini_val; no likely mode may drive through it.
samples:
  split: mini_val
  category: vehicle.car
  min_speed: 5 m/s
  every: 16
  limit: 8
model_seed: 0
scenarios:
  - name: stopped_car
    scenario:
      seed: 7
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
