# A grasp target; lateral is true when the fingers close across the object's long side.
geometry_msgs/PoseStamped posestamped
bool lateral
