"""What keeps the robot safe around the core: the lidar's zones and obstacle code, lidarSafety's
policies, and the command watchdog in front of the motors. Plain Python.
"""
