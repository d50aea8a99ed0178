"""Real robots: the robot seam (:class:`~robust_impedance.hardware.link.RobotLink`: read the state,
write a torque, the robot's own clock), its backends (the Franka FR3 through libfranka,
:mod:`~robust_impedance.hardware.franka`; the library's plants, :mod:`~robust_impedance.hardware.simulated`)
and the loop that runs a controller on one (:mod:`~robust_impedance.hardware.runner`;
docs/franka.md).
"""
