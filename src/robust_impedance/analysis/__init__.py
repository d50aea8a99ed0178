"""The loop-rate analysis: pure functions of a model, an uncertainty box and a controller's
gains (docs/derivations.md D15). It imports the arm and the controllers, never the loop, the
simulator or the scenarios.
"""
