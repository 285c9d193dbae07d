"""MCAP bags in rosbag2's conventions: writer, reader, check and salvage, info, QoS, topics, schemas."""


class BagError(ValueError):
    """The one error of the bag package: a bag, a topic or a type that cannot be used as asked.

    str() is one line meant for the user and names the file where there is one. A ValueError, so
    callers that validate arguments catch it with the rest.
    """
