"""Live views of a running node set (optional): :mod:`.foxglove_bridge` streams the topics to Foxglove."""
