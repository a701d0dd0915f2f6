# An OctoMap, with exactly the fields (names, types, order) of octomap_msgs/Octomap, so tools that know that
# layout can read its bytes.
std_msgs/Header header
bool binary          # true: occupancy bits only (.bt stream); false: full probabilities (.ot stream)
string id            # class id of the tree, e.g. "OcTree"
float64 resolution   # leaf size [m]
int8[] data          # the serialised tree
