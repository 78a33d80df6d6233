# One detected marker. Same fields as ar_track_alvar_msgs/AlvarMarker, so a relay from Alvar (not
# packaged everywhere) is a field-for-field copy.
# pose: the marker frame in header.frame_id (normally the camera optical frame, REP-103: z forward,
# x right, y down). Marker frame as OpenCV ArUco: origin at the marker centre, x right and y up as
# seen by a viewer facing the marker, z out of the marker face toward the viewer. Metres.
Header header
uint32 id
uint32 confidence
geometry_msgs/PoseStamped pose
