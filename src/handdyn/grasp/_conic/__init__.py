"""Private: the only way into Clarabel and the compiled cone solvers."""
