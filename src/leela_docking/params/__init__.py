"""The package's parameter files (config/*.yaml) and their reference (docs/parameters.md),
generated from every node's parameter dataclasses, the robot's and the simulation's.
"""
