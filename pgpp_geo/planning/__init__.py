"""What every planner shares: the registry of specs, the plan's frame, its result, smoothing.

And the recorder protocol the planners talk to (:mod:`.recorder`).
"""
