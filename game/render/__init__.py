"""Drawing: the OpenGL renderer, meshes, the HUD and the camera.
"""
