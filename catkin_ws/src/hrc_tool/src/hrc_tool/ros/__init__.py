"""Node layer: message conversion and rospy helpers shared by the thin nodes."""
