"""Files: world and path files, the worlds shipped in the package, run folders.

Every write is atomic (:mod:`.files`); every error names the file and the key.
"""
