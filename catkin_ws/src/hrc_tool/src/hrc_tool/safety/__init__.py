"""The safety layer between the controller (tool or baseline) and the robot: speed and separation
monitoring (ISO/TS 15066), the photo guard (never on the human's WP), per-class log throttling."""
