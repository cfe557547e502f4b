"""Many plans at once: runs and their records, provenance, the benchmark, sweeps.

And the tables and reports made from their records, and the random worlds they run on.
"""
