# Every tag detected in one camera image (apriltag_ros/AprilTagDetectionArray layout); header = the image's.
Header header
TagDetection[] detections
