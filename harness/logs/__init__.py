"""Trial logs: MCAP files, the 3-D scene in Foxglove's schemas, poses and replay."""
