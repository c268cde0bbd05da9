"""Independent numpy/scipy reference solutions used by the test-suite to verify the solver."""
