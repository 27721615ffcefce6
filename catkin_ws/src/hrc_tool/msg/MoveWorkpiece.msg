# Move one WP of the simulated station, as a person would (robot_sim's sim/move_workpiece; simulation only).
# The WP slides from where it is to ``pose`` along a straight line in duration_s of sim time (minimum-jerk
# timing: it starts and comes to rest smoothly), lifted by up to lift_m on the way (0 = slid on the table).
# Refused with a logged error, nothing moved: an unknown name, a non-finite or non-unit pose, a pose off the
# table or not lying on it, duration_s <= 0, lift_m < 0, or a move of a WP already moving.
Header header                # header.frame_id: the pose's frame, must be the base frame (robot_base) or empty
string name                  # WP name as in the scene (e.g. wp2)
geometry_msgs/Pose pose      # its pose at rest after the move: centre of the box, robot_base
float64 duration_s           # s of sim time from the command's arrival to rest (> 0)
float64 lift_m               # m, highest lift above the straight path, at mid-move (>= 0)
