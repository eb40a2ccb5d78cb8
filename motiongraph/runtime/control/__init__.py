"""The stages of the runtime controller (:class:`motiongraph.runtime.controller.Controller`).

``intent`` reads commands, ``mode`` holds what the character is doing, ``navigate`` and
``planning`` choose the edges to queue, ``playhead`` plays them, ``posing`` turns the
playhead's frame into the pose shown, and ``telemetry`` reports; ``params`` holds their
settings and ``actions`` the graph's routes to jumps and runs.
"""
