"""The runtime: the loaded graph and what plays it (steering search, A*, routes and the
standing loop, playback, heading assist, inertialization, IK, foot locking, the controller).

It reads graph files only; it never imports :mod:`motiongraph.build` or :mod:`motiongraph.mocap`.
"""
