"""Seeing the swarm: marker builders (no rclpy), the arena picture of a run and the animation of a bag."""
