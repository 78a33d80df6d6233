"""The operator's tools on the robot: teach a station, calibrate the camera's mount, preflight,
print a marker sheet. Plain Python.
"""
