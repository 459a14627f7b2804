# Progress of a learning run, published on /tbtl/learner/progress and as Learn feedback.

std_msgs/Header header
string run_id               # {family}__{method}__{seed}
string family               # target family being learned
string method               # scratch | direct | matrix | tensor | curriculum
uint32 generation           # CMA-ES generations completed
uint32 rollouts_used        # episodes run so far
uint32 rollout_budget       # episodes allowed
float64 best_cost           # best episode cost seen
float64 mean_cost           # mean cost of the last generation
float64 success_rate        # fraction of target tasks whose current policy succeeds, 0..1
float64[] task_costs        # current cost per target task
bool[] task_success         # current success per target task
