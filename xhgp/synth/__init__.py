"""The synthetic town: a SUMO simulation exported in nuScenes format."""
