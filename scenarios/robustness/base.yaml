# yaml-language-server: $schema=../../dsl/schema/scenario-1.schema.json
# A base for robustness studies: the scene and seed, no edits; other files extend it.
version: 1
name: robustness-base
scene: {token: ea9a9914e4e0efb8c1271f6f34121266_04f4487d336a5b846613d8458dc5e9f5}
seed: 11
checks: {focal_without_lane: ignore}
