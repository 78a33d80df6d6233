"""The robot's docking core: geometry, the station, perception, guidance, control, the state
machine and the session around it. Plain Python: imports no rospy and nothing of sim/,
verification/ or analysis/ (test_layers.py checks).
"""
