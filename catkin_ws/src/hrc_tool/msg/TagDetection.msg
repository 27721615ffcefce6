# One AprilTag detection, in the layout of apriltag_ros/AprilTagDetection (a bundle of one tag).
int32[] id                                    # the tag id (one element)
float64[] size                                # black-square edge, m (one element)
geometry_msgs/PoseWithCovarianceStamped pose  # T_camera_tag in the image's optical frame; covariance: see perception/README.md
