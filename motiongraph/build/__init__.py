"""The offline side: clips in, one graph file out (manifest, clip set, distance, transitions,
graph structure and pruning, bake, the pipeline, its report, and the default-graph cache).

Nothing under :mod:`motiongraph.runtime` imports this package.
"""
