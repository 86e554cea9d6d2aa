"""parablend host package: numpy reference planner, checks, bounds, demo."""
