# State of the planner (planner -> user, topic planner_status), sent on every change and at a low rate.

uint8 IDLE = 0
uint8 WALKING = 1
uint8 DONE = 2
uint8 REJECTED = 3
uint8 FAULT = 4

std_msgs/Header header     # stamp: when the status was issued
uint8 state                # one of the constants above
string message             # human-readable reason or progress (why a command was rejected, what failed)
uint32 steps_done          # steps completed in the current (or last) walk
