# Ground truth of one simulated person (evaluation only; no perception part may read it).
uint32 id
string kind                      # standing | queue | group | walking
int32 group_id                   # -1 when not in a group
geometry_msgs/Pose pose          # body centre, map frame; orientation = heading
geometry_msgs/Vector3 velocity   # m/s, map frame
geometry_msgs/Point[2] legs      # leg centres, map frame
float32[2] leg_radii             # m
