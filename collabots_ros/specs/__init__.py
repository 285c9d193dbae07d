"""Every node's parameters, one table per node, pure of rclpy: robot.py, world.py, markers.py, and the
launcher's options with the measurement's (launcher.py). A default is written once, in its table (or the
dataclass a table is made from); nodes, launcher, launch file, config/*.yaml and docs/parameters.md read it."""
