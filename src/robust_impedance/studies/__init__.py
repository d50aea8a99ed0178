"""The studies built on the loop: scenario files and what they build, the comparison of
controllers, the loop-rate check of a scenario and the designed-by-simulation gains, and the
sweeps over an uncertainty box with their report.
"""
