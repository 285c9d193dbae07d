"""What a robot trusts from its neighbours, pure (no rclpy): who it hears (neighbourhood: the filter box, the
exact range check, the static checks on values), whether what they say is plausible (plausibility), and the
optional swarm key (swarm_key: the tag and the replay rules; signing: which bytes of each message it covers).
docs/security.md says what each stops."""
