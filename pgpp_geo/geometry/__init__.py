"""Exact geometry: the shapes, their closed-form kernels, the world and its raster.

And the exact judges: fcl validation (:mod:`.collision`) and the bucket-grid checks
(:mod:`.bucket_grid`, compiled in :mod:`.bucket_kernel`). Nothing here imports a planner.
"""
