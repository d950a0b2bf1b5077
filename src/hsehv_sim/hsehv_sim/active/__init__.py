"""The car with active guides (ROS-free), one module per part.

- :mod:`.actuator`: the actuator at each shoe (command -> delay -> first-order lag -> saturation).
- :mod:`.sensors`: what the guide's sensors read (acceleration, angular acceleration, gaps) with noise.
- :mod:`.plant`: the car stepped sample by sample with actuators and sensors, in lockstep with a
  controller (:class:`~.plant.ActiveRide`).
"""
