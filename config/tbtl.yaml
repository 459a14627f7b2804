# One parameter file for the whole system (scripts/bringup.sh, tbtl_learner/launch/tbtl.launch.py).
# Every parameter with its unit and range: README, "Nodes and parameters". Values here are the defaults
# unless a comment says otherwise.
/tbtl/sim_node:
  ros__parameters:
    family: bic                  # initial task: reach | throw | bic | cast
    task_parameters: [0.0]       # [0.0] = the family's first source variant; else its two values (SI units)
    mode: lockstep               # lockstep | realtime
    physics_rate: 240.0          # Hz
    control_rate: 120.0          # Hz
    max_acceleration: 40.0       # m/s^2 per axis
    max_speed: 4.0               # m/s per axis
    workspace_x: [-0.7, 0.7]     # m around home
    workspace_z: [-0.5, 0.5]     # m around home
    string_stiffness: 100.0      # N/m
    string_damping: 0.5          # N s/m
    episode_duration: 5.0        # s
    watchdog_timeout: 0.5        # s (wall)
    max_consecutive_timeouts: 3
    feedback_every: 12           # ticks
    marker_every: 4              # ticks
    idle_rate: 10.0              # Hz
/tbtl/policy_node:
  ros__parameters:
    use_sim_time: true           # follow the lockstep simulator's /clock (false for a real arm)
    control_rate: 120.0          # Hz, must equal the sim's
    max_acceleration: 40.0       # m/s^2 per axis
    weights_file: ""             # optional .npz with 'weights' (28 x 2)
/tbtl/learner_node:
  ros__parameters:
    family: bic
    episodes_on_start: 3         # not the default (0): the bring-up runs three episodes over ROS
    record_best: ""              # bag folder for the best one ("" = none)
    server_timeout: 30.0         # s
    runs_dir: out/runs           # learning runs: checkpoints, policies, latent skills
    pool_workers: 0              # processes of the pool evaluator / actors of the ray evaluator (0 = one per core)
    ray_address: ""              # ray evaluator: "" = start Ray locally, else a cluster (ray://head:10001)
    ros_workers: [""]            # ros evaluator: [""] = the pair in /tbtl; or [/w0, /w1] (scripts/ros_workers.sh)
