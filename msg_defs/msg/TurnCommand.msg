# A turning walk requested from the planner (user -> planner, topic turn_command).
# The planner answers on planner_status: WALKING when accepted, REJECTED with a reason otherwise.

std_msgs/Header header     # stamp: when the command was sent; frame_id unused
uint32 steps               # number of steps (swing phases, the last one closes the feet), 1..10000
float64 step_length        # m, arc length the COM advances per step (D_step of the paper)
float64 step_duration      # s, duration of one step: single support + double support (T_step)
float64 radius             # m, COM turning radius r_c; 0 or inf = straight walk
int8 direction             # +1 = turn left (counter-clockwise seen from above), -1 = turn right
string model               # planner model: "irf" (default when empty), "irf_full", "lip" or "world"

int8 LEFT = 1
int8 RIGHT = -1
