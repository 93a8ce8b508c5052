# yaml-language-server: $schema=../../dsl/schema/scenario-1.schema.json
# Insert a cyclist 8 m to the focal car's right with explicit waypoints, and speed up the nearest car.
version: 1
name: inserted-cyclist-waypoints
scene: {token: ddc989004eb890ae55b3187e929ab47e_e1e5e821781ef19658655311b68d83a5}
seed: 3
checks: {off_road: ignore}
edits:
  - op: insert_agent
    id: cyclist
    category: vehicle.bicycle
    placement: {at: {x: 8 m, y: 10 m, yaw: 90 deg, frame: focal}}
    motion:
      waypoints:
        - {t: -2 s, x: 14 m, y: 10 m}
        - {t: 0 s, x: 8 m, y: 10 m}
  - op: modify_trajectory
    agents: {category: "vehicle.car", nearest: 1}
    scale_speed: 1.2
