# All markers detected in one camera frame (same layout as ar_track_alvar_msgs/AlvarMarkers).
# An empty list means "a frame was processed and nothing was seen".
Header header
ArMarker[] markers
