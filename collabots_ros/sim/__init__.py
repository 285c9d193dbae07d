"""The simulation: scenario files, the pybullet World and its terrain, drive and sensors, and the loop without ROS."""


class SimError(ValueError):
    """The one error of the sim package: a scenario, a parameter or a call the simulation cannot run with.

    str() is one line for the user. A ValueError, so callers that validate arguments catch it with the rest.
    """
