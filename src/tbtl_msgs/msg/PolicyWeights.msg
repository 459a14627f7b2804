# Weights W (D x A, D = N + 2) of the RBF+PD policy network (paper Sec. 3.1, Eqs. 1-4).
# Column i belongs to actuator i (0 = x, 1 = z).

uint32 basis_count        # N, number of Gaussian RBFs (26)
uint32 actuator_count     # A, number of actuators (2)
float64[] theta           # m, N x A row-major: RBF weights of the desired position x_d = Theta Phi(t) (Eq. 2)
float64[] psi             # 2 x A row-major: row 0 = proportional gain (1/s^2), row 1 = derivative gain (1/s) (Eq. 4)
float64 basis_first_centre  # s, centre of the first RBF (0)
float64 basis_last_centre   # s, centre of the last RBF (5); centres evenly spaced in between
float64 basis_width         # s, sigma of every RBF (0.6, Eq. 1)
float64 control_period      # s, Delta t of the central difference of Eq. 3 and of the control loop
