# The object's oriented box on the palm (z = palm normal, x = the longer side).
# Flattened from the original's vision_msgs/BoundingBox3D, which Debian does not ship.
Header header
geometry_msgs/Pose center
geometry_msgs/Vector3 size
# The box score of SPEC 4 (fast/slow volume agreement times centre stability), 0..1.
float32 probability
