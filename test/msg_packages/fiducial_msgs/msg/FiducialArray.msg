# A set of fiducial vertex messages
# to an image
std_msgs/Header header
int32 image_seq
fiducial_msgs/Fiducial[] fiducials
