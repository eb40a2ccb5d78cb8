"""``mgview``: the clip and graph viewer.

Layers
------
Files -> :func:`~game.view.sources.load_sources` (Motion list or MotionGraph) ->
:class:`~game.view.show.Show` (tracks of world joint positions on one timeline; a graph's
clips and transitions come from :class:`~game.view.browser.GraphBrowser`) ->
:class:`~game.view.viewer.Viewer` (the :class:`~game.view.playhead.Playhead`, the
:class:`~game.view.slider.Slider` and graph browsing; pure, no GL, unit-tested) ->
:class:`~game.view.app.ViewerApp` (window, camera, renderer, HUD; keys in
:mod:`game.view.keys`) or :func:`~game.view.export.export` (offscreen images or video), both
drawing through :mod:`game.view.frame`. :mod:`game.view.main` is the command line. Only
:mod:`game.window` touches pygame's display and events.
"""
