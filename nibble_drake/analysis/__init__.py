"""Studies on the Diagrams: signals, linear/periodic analysis, sweeps, diagnosis."""
