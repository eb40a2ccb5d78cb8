"""Motion-capture files: the ASF, AMC and BVH readers and writers, their shared text helpers,
and loading or saving a clip whatever its format.
"""
