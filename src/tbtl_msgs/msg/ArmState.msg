# State of the end-effector, published by the simulator (or a hardware driver) every control tick.
# Two actuators: index 0 = x (horizontal, forward), index 1 = z (vertical, up).
# Frame "tbtl_home": origin at the end-effector's home (start) position, x forward, z up.

std_msgs/Header header   # stamp: time of this state (sim time in lockstep mode); frame_id: tbtl_home
float64 episode_time     # s, time since the episode started: the policy's input t (paper Eq. 2)
uint32 tick              # control tick k within the episode, 0-based (episode_time = k * control_period)
uint32 episode_id        # increases by one with every episode started by the simulator
bool in_episode          # true while an episode runs; false when idle (commands are then ignored)
float64[2] position      # m, end-effector position [x, z] in tbtl_home
float64[2] velocity      # m/s, end-effector velocity [x, z] in tbtl_home
