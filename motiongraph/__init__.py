"""motiongraph: motion-graph character control. See :mod:`motiongraph.core.conventions`."""

__version__ = "0.1.0"
