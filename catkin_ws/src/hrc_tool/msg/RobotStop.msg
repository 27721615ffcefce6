# Output of robot_stop: the robot action module holds the arm still while stop is true.
Header header
bool stop
string reason              # why (empty when stop is false)
