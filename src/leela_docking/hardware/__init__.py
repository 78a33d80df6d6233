"""The robot's devices as seen from the core: the docking connector's serial protocol. Plain
Python; the connector's emulator lives in sim/.
"""
