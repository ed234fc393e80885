# People detected by the person detector in one scan.
# header.frame_id is the frame of the poses (the input scan's frame, e.g. base_laser_link).
std_msgs/Header header
# One pose per person: position in metres; orientation is identity (the detector gives no heading).
geometry_msgs/Pose[] poses
# Detector confidence per pose, in [0, 1]; same length as poses.
float32[] confidences
# Per pose: the perception pipeline's tracker saw this person walk (consistent motion at walking speed);
# empty when the pipeline has no tracker, or the tracker did not run on this scan (unknown).
bool[] moving
# Per pose: the id of the perception pipeline's tracker track this detection belongs to (kept while the
# track lives, the ids of people_tracked); -1 for a pose no track took (PerceptionResult.people_track_id);
# empty when the pipeline has no tracker, or the tracker did not run on this scan (no fixed-frame pose):
# the policy's window then merges these poses by radius.
int32[] track_ids
