"""Live view in Foxglove: a WebSocket bridge node (foxglove-sdk) for the loop's topics, sim time and parameters."""
