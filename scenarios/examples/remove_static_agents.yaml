# yaml-language-server: $schema=../../dsl/schema/scenario-1.schema.json
# CausalAgents' RemoveStatic: remove every agent that moved less than 0.5 m over its 2 s history.
version: 1
name: remove-static-agents
scene: {token: ddc989004eb890ae55b3187e929ab47e_e1e5e821781ef19658655311b68d83a5}
seed: 3
edits:
  - op: remove_agents
    agents: {static: {max_displacement: 0.5 m}, allow_empty: true}
