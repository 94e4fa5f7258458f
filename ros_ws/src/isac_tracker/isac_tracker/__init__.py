"""EKF tracking and one-slot prediction of the ground user Bob from echo ranges."""
