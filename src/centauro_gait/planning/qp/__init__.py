"""The MPC quadratic program of D2.6: one module per cost and constraint family."""
