"""File formats: PaintNet trajectories, meshes and point clouds, dataset layout, safe writes."""
