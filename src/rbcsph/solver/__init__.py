"""The solver: the particle state, the set-up of a case, the neighbour list, the integrators, the time loop
(simulation.py), a run with its output (runner.py) and the benchmark."""
