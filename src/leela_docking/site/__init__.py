"""The pure core of the station manager (one ROS node per site): which robot holds which
charging station (``reservations``) and how far each station is from a robot on the site's map
(``paths``). No rospy: time and distances are inputs."""
