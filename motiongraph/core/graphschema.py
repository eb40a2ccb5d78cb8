"""What a baked graph holds: its kind tag and the meaning of its edge kinds.

Shared by the build side, which writes graph files, and the runtime, which reads them.
"""

#: What the "kind" metadata of a graph file says, so other files are told apart from graphs.
KIND = "motiongraph.graph"

#: Edge kinds: an edge plays a run of one clip, or a blended transition between two.
CLIP, TRANSITION = 0, 1
