# One task variant of a skill family.
#   reach: target_x, target_z  (m, goal position in tbtl_home)
#   throw: basket_x, basket_z  (m, centre of the basket's floor in tbtl_home)
#   bic:   string_length (m), ball_mass (kg)   ball-in-cup, cup on the end-effector
#   cast:  string_length (m), ball_mass (kg)   ball on a string into a fixed cup on the ground

string family               # reach | throw | bic | cast
string[] parameter_names    # names as above; all of the family's names must be given
float64[] parameter_values  # SI units (m, kg), same order as parameter_names
# Episodes are deterministic: the same task and weights give the same result (no seed).
