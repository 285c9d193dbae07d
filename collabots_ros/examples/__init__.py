"""Controller plug-ins of the classic swarm patterns, each a short file (docs/behaviours.md)."""
