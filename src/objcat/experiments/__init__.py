"""PLOCRL's evaluation: the examples of simulated and mOSD scenes, cross-validation of the
learned rules and the paper's experiments with their reports."""
