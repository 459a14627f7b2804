# Outcome of one episode (paper Sec. 4.1 costs).

std_msgs/Header header     # stamp: when the episode ended
string family              # reach | throw | bic | cast
float64 cost               # J of the episode (dimensionless; lower is better)
float64 action_cost        # sum_t alpha |a_t| part of J
float64 task_cost          # cost - action_cost: the discounted distance (reach) or catch term
bool success               # ball in cup/basket at t_m; reach: came within tolerance of the target
bool in_cup_at_end         # throw, bic, cast: the ball's centre is inside the cup/basket at the last tick
float64 end_distance       # m, throw, bic, cast: ball centre to the cup's inner centre at the last tick (reach: NaN)
bool heights_matched       # false when the descending ball never reached the cup/basket height
float64 match_time         # s, t_m (NaN when heights never matched; reach: NaN)
float64 miss_distance      # m, |x_ball - x_cup| at t_m (reach: closest approach to the target); NaN if undefined
uint32 ticks               # control ticks run
uint32 command_timeouts    # ticks without a valid command (none in time, or a non-finite one): braked
uint32 late_commands       # lockstep: ticks whose command had not arrived within watchdog_timeout (wall);
                           # such an episode depends on the machine's load, not on the policy alone
string fault               # empty when none; otherwise why the episode is not trustworthy
