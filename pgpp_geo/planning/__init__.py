"""What every planner shares: the registry, the plan's frame, its result, smoothing.

And the recorder protocol the planners talk to (:mod:`.recorder`), with the layouts the
comparators record (:mod:`.search_record`).
"""
